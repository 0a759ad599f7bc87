"""One step of TT-NMPC on a stair against the true walker (the study's Section V).

The controller tracks a library gait sampled at dt (default: the study's settings,
dt = 5 ms, N = 10, Q = Q_term = I, R = I, the bounds of eq 14, shrinking horizon); the
plant is the hybrid walker (full dynamics, RK4 with 10 substeps per period) on a
one-step staircase of the gait's rise. The run stops at touchdown (located in time to
1e-12 s), at a failure, or EXTRA_SAMPLES after the reference end.

Touchdown figures: ``touchdown_error_m`` = |toe z at touchdown - stair height| (0 on the
right tread, the rise difference on a wrong one, the toe's height above the stair when
no touchdown happened), and the study's column of Table II, the swing toe height at
the reference end t = T (``swing_z_at_T_m``) with its error ``step_end_error_m``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import casadi as ca
import numpy as np

import nmpc

from .. import limits
from ..checks import finite, integer, nonnegative, one_of, positive
from ..control.stance_nmpc import controller_for, friction_cone, tracking_weights
from ..errors import ConfigError
from ..fileio import codegen_options
from ..gaits.library import GaitLibrary, default_library
from ..plant.events import FailureLimits
from ..plant.hybrid import HybridPlant
from ..robot.coordinates import NQ, NU, NX
from ..robot.model import Walker, default_walker
from ..world.staircase import Staircase

__all__ = [
    "EXTRA_SAMPLES",
    "TRACK_KEYS",
    "TrackConfig",
    "STUDY_SETTING",
    "TrackResult",
    "track",
    "reference",
    "track_metrics",
    "padded_reference",
    "config_params",
]

TRACK_KEYS = (
    "touchdown",
    "touchdown_error_m",
    "touchdown_x_m",
    "swing_z_at_T_m",
    "step_end_error_m",
    "pos_err_rms",
    "pos_err_max",
    "vel_err_rms",
    "vel_err_max",
    "pos_err_spectral",
    "vel_err_spectral",
    "max_bound_violation",
    "min_normal_force_N",
    "max_friction_ratio",
    "solve_ms_median",
    "solve_ms_p95",
    "failed_solves",
    "failure",
    "generated",
)
"""the figures of a tracked step that the command prints"""
EXTRA_SAMPLES = 20
"""samples past the reference end the plant may run to touch down"""
DT = limits.DT
GROUND_FRICTION = limits.GROUND_FRICTION


@dataclass(frozen=True)
class TrackConfig:
    """One step of TT-NMPC on a stair (the study's setting by default)."""

    height: float = 0.05  # [m] stair rise (> 0)
    direction: str = "up"  # "up" or "down"
    N: int = 10  # horizon
    dt: float = DT  # [s]
    backend: str | None = None  # None: the default (Gauss-Newton RTI, generated C)
    codegen: bool | None = None
    mass_scale: float = 1.0  # plant D scaled (the study's model mismatch)
    input_scale: float = 1.0  # plant B scaled
    torque_noise: float = 0.0  # [N m] sigma of white noise on the applied torques
    seed: int = 0
    start_from: float | None = None  # [m] start from the first state of this gait
    torque_limit: float | None = None  # [N m] input bound (controller and plant)
    slack: bool = False  # soft state bounds
    swing_foot_weight: float = 0.0  # weight of the swing-toe position cost
    preview_from: float | None = None  # [m] old gait tracked until t_d (Table IV)
    t_d: float = 0.055  # [s] switch time of the preview experiment
    contact_constraints: bool = True  # predicted stance force in a friction cone (not in the study)
    terminal_cost: str | None = None  # None: Q_term = I (the study); "tvlqr": cost-to-go
    solver_options: dict | None = None  # passed to the back end (see nmpc.solvers)
    coordinates: str = "stance"  # the controller's state: "stance" (10) or "full" (14)
    position_weight: float = 1.0  # Q = diag(position_weight I_7, velocity_weight I_7)
    velocity_weight: float = 1.0
    recover: bool = False  # with start_from: track the transition step onto the gait
    ground_friction: float = GROUND_FRICTION  # the plant's mu (NO_SLIP: the study's ground)

    def check(self) -> None:
        if self.direction not in ("up", "down"):
            raise ConfigError(f"direction {self.direction!r}: valid are 'up', 'down'")
        integer(self.N, "N", 1, error=ConfigError)
        integer(self.N, "N", 1, limits.MAX_HORIZON, ConfigError)
        nonnegative(self.torque_noise, "torque noise sigma", "N m", ConfigError)
        if self.torque_limit is not None:
            positive(self.torque_limit, "torque limit", "N m", ConfigError)
        for name in ("mass_scale", "input_scale"):
            positive(getattr(self, name), name, "1", ConfigError)
        one_of(self.coordinates, "coordinates", ("stance", "full"), ConfigError)
        nonnegative(self.swing_foot_weight, "swing-foot weight", "1", ConfigError)
        positive(self.ground_friction, "ground friction", "1", ConfigError)
        if self.recover and self.start_from is None:
            raise ConfigError(
                "recover tracks the transition from start_from's gait: give start_from"
            )
        self._check_ranges()

    def _check_ranges(self) -> None:
        """The settings added to the study's: each in its valid range."""
        integer(self.seed, "seed", 0, error=ConfigError)
        positive(self.dt, "dt", "s", ConfigError)
        nonnegative(self.t_d, "t_d", "s", ConfigError)
        if self.backend is not None:
            one_of(self.backend, "backend", nmpc.BACKENDS, ConfigError)
        one_of(self.terminal_cost, "terminal_cost", (None, "lqr", "tvlqr"), ConfigError)
        for name in ("position_weight", "velocity_weight"):
            nonnegative(getattr(self, name), name, "1", ConfigError)
        for name in ("height", "start_from", "preview_from"):
            value = getattr(self, name)
            if value is not None and finite(value, name, "m", ConfigError) < 0:
                raise ConfigError(
                    f"{name} is {value!r} m; give the rise (>= 0) and the direction apart"
                )

    @property
    def signed_height(self) -> float:
        return self.height if self.direction == "up" else -self.height


STUDY_SETTING = TrackConfig()
"""the study's setting of one tracked step (every default)"""


@dataclass
class TrackResult:
    """A tracked step: the run, its reference and its figures."""

    config: TrackConfig
    sim: nmpc.SimulationResult
    x_ref: np.ndarray  # (14, T+1) the reference the controller tracked
    u_ref: np.ndarray  # (4, T)
    plant: HybridPlant
    metrics: dict = field(default_factory=dict)
    generated: bool = False
    controller: object = None  # the nmpc.TrackingNMPC that ran (its back end, compile info)

    @property
    def pre_impact(self) -> int:
        """Number of samples before the touchdown (the last sample is post-impact)."""
        return self.sim.x.shape[1] - (1 if self.plant.events else 0)

    def errors(self, x_ref: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(t (n,) [s], x - x_ref (14, n)) up to the touchdown, against the tracked
        reference (or ``x_ref`` (14, T+1)), its last state held past its end."""
        n = self.pre_impact
        ref = padded_reference(self.x_ref if x_ref is None else x_ref, n)[:, :n]
        return self.sim.t[:n], self.sim.x[:, :n] - ref

    def error_norms(self, x_ref: np.ndarray | None = None):
        """(t (n,) [s], |q - q_ref| (n,), |dq - dq_ref| (n,)) up to the touchdown."""
        t, err = self.errors(x_ref)
        return t, np.linalg.norm(err[:NQ], axis=0), np.linalg.norm(err[NQ:], axis=0)


def reference(config: TrackConfig, library: GaitLibrary | None = None):
    """(x_ref (14, T+1), u_ref (4, T)) the controller tracks: the gait of the config's
    stair, or for the preview experiment the old gait until t_d and the correct one
    after (eq 17's switch), or with ``recover`` the transition step from the start
    gait onto it (it starts where the walker starts, and its touchdown state is the
    gait's)."""
    lib = library or default_library()
    gait = lib.get(config.height, config.direction)
    if config.recover:
        start = lib.get(config.start_from, config.direction)
        return lib.transition(start.height, gait.height).sample(config.dt)
    x_ref, u_ref = gait.sample(config.dt)
    if config.preview_from is None:
        return x_ref, u_ref
    old = lib.get(config.preview_from, config.direction)
    x_old, u_old = old.sample(config.dt)
    k_d = int(round(config.t_d / config.dt))
    x_mix, u_mix = x_old.copy(), u_old.copy()
    x_mix[:, k_d:] = x_ref[:, k_d:]
    u_mix[:, k_d:] = u_ref[:, k_d:]
    return x_mix, u_mix


def _controller(config: TrackConfig, walker: Walker, x_ref, u_ref) -> nmpc.TrackingNMPC:
    u_max = limits.U_MAX if config.torque_limit is None else config.torque_limit
    if config.coordinates == "stance":
        return controller_for(
            walker,
            x_ref,
            u_ref,
            config,
            u_max=u_max,
            contact=config.contact_constraints,
            soft_bounds=config.slack,
            solver_options=config.solver_options,
        )
    options = dict(
        soft_bounds=config.slack,
        codegen=config.codegen,
        terminal_cost=config.terminal_cost,
        solver_options=config.solver_options,
        backend=config.backend or nmpc.DEFAULT_BACKEND,
    )
    return _full_state_controller(config, walker, x_ref, u_ref, u_max, options)


def _full_state_controller(config, walker, x_ref, u_ref, u_max, options) -> nmpc.TrackingNMPC:
    """The study's controller on all 14 states (``coordinates="full"``)."""
    Q = tracking_weights(config.position_weight, config.velocity_weight)
    if config.swing_foot_weight > 0:
        x = ca.SX.sym("x", NX)
        swing = ca.Function("swing_toe", [x], [walker.p_swing(x[:NQ])])
        options.update(output=swing, output_weight=config.swing_foot_weight * np.eye(2))
    if config.contact_constraints:
        cone = friction_cone(walker.grf, limits.MU_CONTROL, limits.NORMAL_FORCE_MIN_CONTROL)
        options.update(path=cone[0], path_min=cone[1], path_max=cone[2])
    return nmpc.TrackingNMPC(
        walker.f,
        NX,
        NU,
        config.dt,
        config.N,
        Q,
        np.eye(NU),
        x_ref,
        u_ref,
        Q_term=Q,
        x_min=-limits.X_MAX,
        x_max=limits.X_MAX,
        u_min=-u_max,
        u_max=u_max,
        codegen_options=codegen_options(),
        **options,
    )


def track(
    config: TrackConfig = STUDY_SETTING,
    walker: Walker | None = None,
    library: GaitLibrary | None = None,
    progress: bool = False,
) -> TrackResult:
    """One step of TT-NMPC on the stair of ``config`` against the true walker."""
    config.check()
    walker = walker or default_walker()
    lib = library or default_library()
    x_ref, u_ref = reference(config, lib)  # every gait looked up before any work
    start_gait = config.start_from if config.start_from is not None else config.preview_from
    x0 = x_ref[:, 0] if start_gait is None else lib.get(start_gait, config.direction).x[:, 0]
    ctl = _controller(config, walker, x_ref, u_ref)
    if config.preview_from is not None:
        k_d = int(round(config.t_d / config.dt))
        x_old = lib.get(config.preview_from, config.direction).sample(config.dt)[0]
        new = lib.get(config.height, config.direction).sample(config.dt)[0]
        ctl.set_preview(k_d - 1, new[:, k_d] - x_old[:, k_d])
    start_rise = (
        None if start_gait is None else (start_gait if config.direction == "up" else -start_gait)
    )
    stairs = Staircase.from_rises([config.signed_height], start_rise=start_rise)
    u_max = limits.U_MAX if config.torque_limit is None else config.torque_limit
    failure = FailureLimits(friction=config.ground_friction)
    plant = HybridPlant.perturbed(walker, stairs, config, u_max, failure)

    def stop(x, k):
        if plant.last_event is not None:
            return "touchdown"
        return plant.stop_on_failure(x, k)

    steps = u_ref.shape[1] + EXTRA_SAMPLES
    sim = nmpc.simulate(ctl, plant, x0, steps, stop=stop, progress=progress)
    result = TrackResult(config, sim, x_ref, u_ref, plant, generated=ctl.generated, controller=ctl)
    result.metrics = track_metrics(result, walker)
    return result


def track_metrics(result: TrackResult, walker: Walker) -> dict:
    """The figures of a tracked step (keys as in the project's JSON format)."""
    cfg, sim, plant = result.config, result.sim, result.plant
    n = result.pre_impact
    T = result.u_ref.shape[1]
    ref = padded_reference(result.x_ref, result.x_ref.shape[1] + EXTRA_SAMPLES + 1)
    pre = nmpc.SimulationResult(
        sim.t[:n], sim.x[:, :n], sim.u[:, : n - 1], sim.u_cmd[:, : n - 1], sim.results[: n - 1]
    )
    u_max = limits.U_MAX if cfg.torque_limit is None else cfg.torque_limit
    m = nmpc.tracking_metrics(
        pre,
        ref,
        {"pos": slice(0, 7), "vel": slice(7, 14)},
        (-limits.X_MAX, limits.X_MAX),
        (-u_max * np.ones(4), u_max * np.ones(4)),
    )
    out = m.as_dict()
    out.pop("final_state")
    out["samples"] = int(n)
    pm = plant.metrics()
    target = cfg.signed_height
    event = plant.events[0] if plant.events else None
    if event is not None:
        out["touchdown"] = True
        out["touchdown_time_s"] = float(event.time)
        out["touchdown_x_m"] = float(event.toe[0])
        out["touchdown_z_m"] = float(event.toe[1])
        out["touchdown_error_m"] = float(abs(event.toe[1] - target))
        out["landing_offset_m"] = float(event.landing_offset_m)
    else:
        q_end = sim.x[:7, n - 1]
        toe = np.array(walker.p_swing(q_end)).ravel()
        out["touchdown"] = False
        out["touchdown_time_s"] = None
        out["touchdown_x_m"] = float(toe[0])
        out["touchdown_z_m"] = float(toe[1])
        out["touchdown_error_m"] = float(abs(toe[1] - target))
        out["landing_offset_m"] = None
    k_T = min(T, n - 1)
    z_T = float(np.array(walker.p_swing(sim.x[:7, k_T])).ravel()[1])
    out["swing_z_at_T_m"] = z_T
    out["step_end_error_m"] = abs(z_T - target)
    out["min_normal_force_N"] = pm["min_normal_force_N"]
    out["max_friction_ratio"] = pm["max_friction_ratio"]
    out["failure"] = pm["failure"] if event is None or pm["failure"] else None
    if event is None and out["failure"] is None:
        out["failure"] = "no touchdown"
    out["generated"] = result.generated
    out["u_ref_max"] = float(np.max(np.abs(result.u_ref)))
    if cfg.torque_limit is not None and out["u_ref_max"] > cfg.torque_limit:
        out["reference_exceeds_torque_limit"] = out["u_ref_max"] - cfg.torque_limit
    return out


def padded_reference(x_ref: np.ndarray, n: int) -> np.ndarray:
    """x_ref (nx, T+1) extended to n columns by repeating its last state."""
    extra = max(0, n - x_ref.shape[1])
    return np.hstack([x_ref, np.repeat(x_ref[:, -1:], extra, axis=1)])


def config_params(config: TrackConfig) -> dict:
    """The JSON ``params`` of a config."""
    d = asdict(config)
    d["backend"] = d["backend"] or nmpc.DEFAULT_BACKEND
    return d
