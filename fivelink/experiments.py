"""The five-link experiments of the study (Sections V-VIII): one step of TT-NMPC on a
stair, its tables, R-NMPC, perturbed starts, model mismatch, torque noise, the
disturbance preview and the comparison with input-output linearization.

One step of tracking (:func:`track`): the controller tracks a library gait sampled at
dt (default: the study's settings, ΔT = 5 ms, N = 10, Q = Q_term = I, R = I, the bounds
of eq 14, shrinking horizon) and the plant is the true walker (full dynamics, RK4 with
10 substeps per period, :class:`~fivelink.hybrid.HybridPlant`) on a one-step staircase
of the gait's rise. The run stops at touchdown (the swing toe meets a tread; located
in time to 1e-12 s), at a failure, or 20 samples after the reference end.

Touchdown figures: ``touchdown_error_m`` = |toe z at touchdown - stair height| (0 on
the right tread: the event is located exactly; the rise difference on a wrong one; the
toe's height above the stair when no touchdown happened), and, the study's column of
Table II, the swing toe height at the reference end t = T (``swing_z_at_T_m``) with its
error ``step_end_error_m``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np

import nmpc

from .errors import FiveLinkError
from .hybrid import FailureLimits, HybridPlant, Staircase, stance_frame
from .library import GaitLibrary
from .robot.model import Walker
from .stance import StanceTrackingNMPC

__all__ = [
    "X_MAX",
    "U_MAX",
    "TrackConfig",
    "TrackResult",
    "track",
    "STUDY_TABLE_II",
    "STUDY_TABLE_III",
    "STUDY_TABLE_IV",
    "reference",
    "track_metrics",
    "swing_toe_output",
    "config_params",
    "DT",
    "EXTRA_SAMPLES",
    "HEIGHTS",
    "TABLE4_PAIRS",
    "table2_configs",
    "table3_configs",
    "table4_configs",
    "run_rows",
    "format_rows",
    "regulate",
    "equilibrium_pose",
    "robustness_configs",
    "convergence",
    "noise_study",
    "compare_io",
    "padded_reference",
]

# eq 14 of the study
X_MAX = np.array([10.0, 2.0, 1.3, 5.3, 2.3, 5.3, 2.3] + [20.0] * 7)
U_MAX = 10.0  # [N m] motor side
DT = 0.005  # [s]
EXTRA_SAMPLES = 20  # samples past the reference end the plant may run to touch down

# (height, direction) -> (pos err, vel err, swing foot z [m]) of the study's Table II
STUDY_TABLE_II = {
    (0.04, "up"): (0.0125, 0.157, 0.0449),
    (0.04, "down"): (0.0113, 0.218, -0.0318),
    (0.05, "up"): (0.0125, 0.159, 0.0544),
    (0.05, "down"): (0.0113, 0.248, -0.0403),
    (0.06, "up"): (0.0128, 0.162, 0.0641),
    (0.06, "down"): (0.0111, 0.2584, -0.0507),
    (0.075, "up"): (0.0131, 0.167, 0.0787),
    (0.075, "down"): (0.0115, 0.308, -0.0625),
    (0.10, "up"): (0.0134, 0.171, 0.104),
    (0.10, "down"): (0.0119, 0.301, -0.0888),
    (0.15, "up"): (0.0152, 0.205, 0.1512),
    (0.15, "down"): (0.0137, 0.377, -0.136),
    (0.20, "up"): (0.0179, 0.230, 0.202),
    (0.20, "down"): (0.0159, 0.412, -0.182),
}
STUDY_TABLE_III = {
    10: (0.0125, 0.159, 0.0544),
    30: (0.0127, 0.151, 0.0541),
    50: (0.0127, 0.148, 0.0541),
    100: (0.0129, 0.144, 0.0538),
}
# (old h, correct h) -> (end swing foot z, pos err, vel err)
STUDY_TABLE_IV = {
    (0.06, 0.04): (0.057, 0.128, 0.485),
    (0.20, 0.04): (0.1364, 0.018, 3.376),
    (0.04, 0.06): (0.0518, 0.012, 0.456),
    (0.04, 0.20): (0.105, 0.012, 3.435),
}


GROUND_FRICTION = 0.6  # the plant's friction coefficient (the controller plans with 0.5)
NO_SLIP = 1e6  # a ground friction coefficient no force reaches: the study's plant, no slip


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
            raise FiveLinkError(f"direction {self.direction!r}: valid are 'up', 'down'")
        if not (isinstance(self.N, int) and self.N >= 1):
            raise FiveLinkError(f"N must be an integer >= 1, got {self.N!r}")
        if not self.torque_noise >= 0:
            raise FiveLinkError(f"torque noise sigma must be >= 0 [N m], got {self.torque_noise}")
        if self.torque_limit is not None and not self.torque_limit > 0:
            raise FiveLinkError(f"torque limit must be > 0 [N m], got {self.torque_limit}")
        for name in ("mass_scale", "input_scale"):
            if not getattr(self, name) > 0:
                raise FiveLinkError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.coordinates not in ("stance", "full"):
            raise FiveLinkError(f"coordinates {self.coordinates!r}: valid are 'stance', 'full'")
        if self.swing_foot_weight < 0:
            raise FiveLinkError(f"swing-foot weight must be >= 0, got {self.swing_foot_weight}")
        if not self.ground_friction > 0:
            raise FiveLinkError(f"ground friction must be > 0, got {self.ground_friction}")
        if self.recover and self.start_from is None:
            raise FiveLinkError("recover tracks the transition from start_from's gait: give start_from")

    @property
    def signed_height(self) -> float:
        return self.height if self.direction == "up" else -self.height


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


_CACHE: dict = {}


def _walker() -> Walker:
    if "walker" not in _CACHE:
        _CACHE["walker"] = Walker()
    return _CACHE["walker"]


def _library() -> GaitLibrary:
    if "library" not in _CACHE:
        _CACHE["library"] = GaitLibrary.load()
    return _CACHE["library"]


MU_CONTROL = 0.5  # friction coefficient the controller plans with (the plant's is 0.6)
NORMAL_FORCE_MIN = 10.0  # [N] least normal force the controller plans with


def contact_path(walker: Walker):
    """casadi.Function (x, u) -> [lam_z, lam_x - mu lam_z, -lam_x - mu lam_z] and its
    bounds: the predicted stance force inside a friction cone with a margin (mu 0.5
    against the plant's 0.6, normal force >= 10 N), so the plan never asks the toe
    to slip or lift."""
    import casadi as ca

    x, u = ca.SX.sym("x", 14), ca.SX.sym("u", 4)
    lam = walker.grf(x, u)
    h = ca.vertcat(lam[1], lam[0] - MU_CONTROL * lam[1], -lam[0] - MU_CONTROL * lam[1])
    fun = ca.Function("contact", [x, u], [h])
    return fun, np.array([NORMAL_FORCE_MIN, -np.inf, -np.inf]), np.array([np.inf, 0.0, 0.0])


def swing_toe_output(walker: Walker):
    """casadi.Function x (14,) -> swing toe [x, z] (2,): the output of the swing-foot cost."""
    import casadi as ca

    x = ca.SX.sym("x", 14)
    return ca.Function("swing_toe", [x], [walker.p_swing(x[:7])])


def reference(config: TrackConfig, library: GaitLibrary | None = None):
    """(x_ref (14, T+1), u_ref (4, T)) the controller tracks: the gait of the config's
    stair, or for the preview experiment the old gait until t_d and the correct one
    after (eq 17's switch), or with ``recover`` the transition step from the start
    gait onto it (it starts where the walker starts, and its touchdown state is the
    gait's)."""
    lib = library or _library()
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
    u_max = U_MAX if config.torque_limit is None else config.torque_limit
    Q = np.diag([config.position_weight] * 7 + [config.velocity_weight] * 7)
    common = dict(
        Q_term=Q,
        x_min=-X_MAX,
        x_max=X_MAX,
        u_min=-u_max,
        u_max=u_max,
        soft_bounds=config.slack,
        codegen=config.codegen,
        terminal_cost=config.terminal_cost,
        solver_options=config.solver_options,
        backend=config.backend or nmpc.DEFAULT_BACKEND,
    )
    if config.coordinates == "stance":
        contact = (MU_CONTROL, NORMAL_FORCE_MIN) if config.contact_constraints else None
        return StanceTrackingNMPC(
            walker,
            config.dt,
            config.N,
            Q,
            np.eye(4),
            x_ref,
            u_ref,
            contact=contact,
            swing_foot_weight=config.swing_foot_weight,
            **common,
        )
    if config.swing_foot_weight > 0:
        common.update(
            output=swing_toe_output(walker), output_weight=config.swing_foot_weight * np.eye(2)
        )
    if config.contact_constraints:
        path, lo, hi = contact_path(walker)
        common.update(path=path, path_min=lo, path_max=hi)
    return nmpc.TrackingNMPC(
        walker.f, 14, 4, config.dt, config.N, Q, np.eye(4), x_ref, u_ref, **common
    )


def track(
    config: TrackConfig = TrackConfig(),
    walker: Walker | None = None,
    library: GaitLibrary | None = None,
    progress: bool = False,
) -> TrackResult:
    """One step of TT-NMPC on the stair of ``config`` against the true walker."""
    config.check()
    walker = walker or _walker()
    lib = library or _library()
    x_ref, u_ref = reference(config, lib)
    ctl = _controller(config, walker, x_ref, u_ref)
    if config.preview_from is not None:
        k_d = int(round(config.t_d / config.dt))
        x_old = lib.get(config.preview_from, config.direction).sample(config.dt)[0]
        new = lib.get(config.height, config.direction).sample(config.dt)[0]
        ctl.set_preview(k_d - 1, new[:, k_d] - x_old[:, k_d])
    start_gait = config.start_from if config.start_from is not None else config.preview_from
    x0 = x_ref[:, 0] if start_gait is None else lib.get(start_gait, config.direction).x[:, 0]
    start_rise = (
        None if start_gait is None else (start_gait if config.direction == "up" else -start_gait)
    )
    stairs = Staircase.from_rises([config.signed_height], start_rise=start_rise)
    u_max = U_MAX if config.torque_limit is None else config.torque_limit
    plant = HybridPlant(
        walker,
        config.dt,
        stairs,
        u_min=-u_max,
        u_max=u_max,
        input_noise=config.torque_noise,
        seed=config.seed,
        mass_scale=config.mass_scale,
        input_scale=config.input_scale,
        limits=FailureLimits(friction=config.ground_friction),
    )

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
    ref = np.hstack([result.x_ref, np.repeat(result.x_ref[:, -1:], EXTRA_SAMPLES + 1, axis=1)])
    pre = nmpc.SimulationResult(
        sim.t[:n], sim.x[:, :n], sim.u[:, : n - 1], sim.u_cmd[:, : n - 1], sim.results[: n - 1]
    )
    u_max = U_MAX if cfg.torque_limit is None else cfg.torque_limit
    m = nmpc.tracking_metrics(
        pre,
        ref,
        {"pos": slice(0, 7), "vel": slice(7, 14)},
        (-X_MAX, X_MAX),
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


# ------------------------------------------------------------------------ tables
HEIGHTS = (0.04, 0.05, 0.06, 0.075, 0.10, 0.15, 0.20)
TABLE_KEYS = (
    "height",
    "direction",
    "N",
    "touchdown_error_m",
    "step_end_error_m",
    "swing_z_at_T_m",
    "touchdown_x_m",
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
)


def _row(result: TrackResult, **extra) -> dict:
    cfg = result.config
    row = {"height": cfg.height, "direction": cfg.direction, "N": cfg.N, **extra}
    row.update(result.metrics)
    return row


def run_rows(configs, progress=None) -> list[dict]:
    """Track every config; one JSON row each. ``progress(i, n, row)`` after each."""
    rows = []
    for i, cfg in enumerate(configs):
        rows.append(_row(track(cfg)))
        if progress:
            progress(i + 1, len(configs), rows[-1])
    return rows


def table2_configs(base: TrackConfig = TrackConfig()) -> list[TrackConfig]:
    """Table II: every height, up and down, the study's settings."""
    return [replace(base, height=h, direction=d) for h in HEIGHTS for d in ("up", "down")]


def table3_configs(base: TrackConfig = TrackConfig()) -> list[TrackConfig]:
    """Table III: 0.05 m up, N = 10, 30, 50, 100."""
    return [replace(base, height=0.05, direction="up", N=n) for n in (10, 30, 50, 100)]


TABLE4_PAIRS = ((0.06, 0.04), (0.20, 0.04), (0.04, 0.06), (0.04, 0.20))


def table4_configs(base: TrackConfig = TrackConfig(), swing_foot_weight: float = 100.0):
    """Table IV: the old gait is tracked until t_d = 0.055 s, then the correct one,
    with the preview of eq 17 (and a swing-foot cost, the study's proposed fix)."""
    return [
        replace(
            base, height=new, direction="up", preview_from=old, swing_foot_weight=swing_foot_weight
        )
        for old, new in TABLE4_PAIRS
    ]


def study_figures(row: dict, table: str) -> dict:
    """The study's figures for the same row, where it has them."""
    if table == "table2":
        ref = STUDY_TABLE_II.get((round(row["height"], 3), row["direction"]))
        keys = ("study_pos_err", "study_vel_err", "study_swing_z_m")
    elif table == "table3":
        ref = STUDY_TABLE_III.get(row["N"])
        keys = ("study_pos_err", "study_vel_err", "study_swing_z_m")
    else:
        ref = STUDY_TABLE_IV.get((round(row["old_height"], 3), round(row["height"], 3)))
        keys = ("study_swing_z_m", "study_pos_err", "study_vel_err")
    return {} if ref is None else dict(zip(keys, ref))


def format_rows(rows: list[dict], table: str) -> str:
    """Markdown table: ours beside the study's (its error norms are not comparable
    one to one: see paper.md; ours are RMS over the step, the spectral norms of the
    7 x T error matrices beside them)."""
    head = ["h [m]", "dir"]
    if table == "table3":
        head.append("N")
    if table == "table4":
        head.append("old h [m]")
    head += [
        "touchdown err [mm]",
        "z at T [m]",
        "study z [m]",
        "pos rms",
        "pos spectral",
        "study pos",
        "vel rms",
        "vel spectral",
        "study vel",
        "bound viol",
        "min λz [N]",
        "solve ms (med/p95)",
        "failed",
        "failure",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        s = study_figures(r, table)
        cells = [f"{r['height']:.3f}", r["direction"]]
        if table == "table3":
            cells.append(str(r["N"]))
        if table == "table4":
            cells.append(f"{r['old_height']:.3f}")
        cells += [
            f"{1e3 * r['touchdown_error_m']:.2f}",
            f"{r['swing_z_at_T_m']:+.4f}",
            _num(s.get("study_swing_z_m")),
            f"{r['pos_err_rms']:.4f}",
            f"{r['pos_err_spectral']:.4f}",
            _num(s.get("study_pos_err")),
            f"{r['vel_err_rms']:.4f}",
            f"{r['vel_err_spectral']:.4f}",
            _num(s.get("study_vel_err")),
            f"{r['max_bound_violation']:.1e}",
            f"{r['min_normal_force_N']:.1f}" if r["min_normal_force_N"] is not None else "-",
            f"{r['solve_ms_median']:.2f}/{r['solve_ms_p95']:.2f}",
            str(r["failed_solves"]),
            r["failure"] or "-",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _num(value) -> str:
    return "-" if value is None else f"{value:.4g}"


# ------------------------------------------------------------- R-NMPC (V-C)
@dataclass
class RegulateResult:
    """R-NMPC of the walker to a static pose of a gait."""

    sim: nmpc.SimulationResult
    x_set: np.ndarray  # (14,) the set point (zero velocity)
    u_set: np.ndarray  # (4,) the torque that holds it [N m]
    pose_time_s: float  # [s] the gait instant the pose comes from
    plant: HybridPlant
    metrics: dict = field(default_factory=dict)


def equilibrium_pose(walker: Walker, gait) -> tuple[np.ndarray, np.ndarray, float]:
    """A static equilibrium near the gait's mid-stance: (x_set, u_set, pose time).

    A pose with zero velocity is an equilibrium of the pinned walker only if its
    centre of mass is above the stance toe (the point foot carries no moment); the
    pose of the gait closest to that is moved the least distance to satisfy it
    exactly (toe at the origin, COM over it), and u_set solves B u + J^T lam = G.
    """
    import casadi as ca

    com_x = np.array([float(walker.com(gait.x[:7, k])[0]) for k in range(gait.x.shape[1])])
    k = int(np.argmin(np.abs(com_x)))
    q0 = gait.x[:7, k]
    q = ca.SX.sym("q", 7)
    g = ca.vertcat(walker.p_stance(q), walker.com(q)[0])
    solver = ca.nlpsol(
        "pose",
        "ipopt",
        {"x": q, "f": ca.sumsqr(q - q0), "g": g},
        {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False},
    )
    sol = solver(x0=q0, lbg=0, ubg=0)
    if not solver.stats()["success"]:
        raise FiveLinkError(f"no static pose near the gait: {solver.stats()['return_status']}")
    q_s = np.array(sol["x"]).ravel()
    M = np.hstack([walker.B, np.array(walker.J(q_s)).T])  # B u + J^T lam = G
    sol_ul, *_ = np.linalg.lstsq(M, np.array(walker.G(q_s)).ravel(), rcond=None)
    residual = M @ sol_ul - np.array(walker.G(q_s)).ravel()
    if np.max(np.abs(residual)) > 1e-8:
        raise FiveLinkError(f"the pose is not an equilibrium (residual {np.max(np.abs(residual))})")
    return np.concatenate([q_s, np.zeros(7)]), sol_ul[:4], float(gait.t[k])


def regulate(
    height: float = 0.05,
    direction: str = "up",
    N: int = 40,
    duration: float = 5.0,
    perturbation: float = 0.02,
    backend: str | None = None,
    codegen: bool | None = None,
    terminal: str = "lqr",
    contact_constraints: bool = True,
    progress: bool = False,
) -> RegulateResult:
    """R-NMPC (eq 3) to a static pose of the gait, terminal cost from the LQR of the
    constrained linearization (the modes of the pinned toe, which no input reaches,
    keep Q). The walker starts at the set point with every actuated joint off by
    ``perturbation`` [rad] and must reach it and hold it for ``duration`` [s]."""
    walker, lib = _walker(), _library()
    gait = lib.get(height, direction)
    x_set, u_set, t_pose = equilibrium_pose(walker, gait)
    extra = {}
    if contact_constraints:
        path, lo, hi = contact_path(walker)
        extra = dict(path=path, path_min=lo, path_max=hi)
    ctl = nmpc.RegulatorNMPC(
        walker.f,
        14,
        4,
        DT,
        N,
        np.eye(14),
        np.eye(4),
        x_set=x_set,
        u_set=u_set,
        Q_term=np.eye(14),
        x_min=-X_MAX,
        x_max=X_MAX,
        u_min=-U_MAX,
        u_max=U_MAX,
        backend=backend or nmpc.DEFAULT_BACKEND,
        codegen=codegen,
        terminal_cost="lqr" if terminal == "lqr" else None,
        **extra,
    )
    signed = height if direction == "up" else -height
    plant = HybridPlant(walker, DT, Staircase.from_rises([signed]), u_min=-U_MAX, u_max=U_MAX)
    x0 = x_set.copy()
    x0[3:7] += perturbation
    x0[:2] -= np.array(walker.p_stance(x0[:7])).ravel()  # keep the stance toe at the origin
    sim = nmpc.simulate(
        ctl, plant, x0, int(round(duration / DT)), stop=plant.stop_on_failure, progress=progress
    )
    ref = np.repeat(x_set[:, None], sim.x.shape[1], axis=1)
    m = nmpc.tracking_metrics(
        sim,
        ref,
        {"pos": slice(0, 7), "vel": slice(7, 14)},
        (-X_MAX, X_MAX),
        (-U_MAX * np.ones(4), U_MAX * np.ones(4)),
    )
    out = m.as_dict()
    out["initial_error"] = float(np.linalg.norm(sim.x[:, 0] - x_set))
    hold = sim.x[:, -int(0.5 / DT) :] - x_set[:, None]
    out["hold_error_max"] = float(np.max(np.linalg.norm(hold, axis=0)))  # last 0.5 s
    out["failure"] = plant.metrics()["failure"]
    out["pose_time_s"] = t_pose
    out["settling_time_s"] = settling_time(sim.t, np.linalg.norm(sim.x - x_set[:, None], axis=0))
    return RegulateResult(sim, x_set, u_set, t_pose, plant, out)


def settling_time(t: np.ndarray, err: np.ndarray, tol: float = 0.02) -> float | None:
    """[s] time after which err stays below tol; None if it never does."""
    above = np.flatnonzero(err > tol)
    if above.size == 0:
        return 0.0
    return None if above[-1] + 1 >= err.size else float(t[above[-1] + 1])


# ------------------------------------------------- perturbations (VI-A..C)
RECOVER_WEIGHTS = (100.0, 30.0)
"""(position, velocity) weights of Q for a perturbed start tracked on the transition
step: the touchdown state holds rates, and with the study's Q = I the run ends 0.025
from the gait's touchdown state, with (100, 10) 0.008, with (100, 30) 0.002 (start
0.04)."""


def robustness_configs(base: TrackConfig = TrackConfig()) -> list[tuple[str, TrackConfig]]:
    """The study's perturbation experiments on 0.05 m up: perturbed starts (the first
    states of the 0.04 and 0.06 m gaits), tracking the gait as the study did and
    tracking the transition step from the start gait onto it; plant D and B scaled 0.9
    and 1.1."""
    b = replace(base, height=0.05, direction="up")
    pw, vw = RECOVER_WEIGHTS
    recover = dict(recover=True, position_weight=pw, velocity_weight=vw)
    return [
        ("start 0.04", replace(b, start_from=0.04)),
        ("start 0.06", replace(b, start_from=0.06)),
        ("start 0.04, transition", replace(b, start_from=0.04, **recover)),
        ("start 0.06, transition", replace(b, start_from=0.06, **recover)),
        ("D x 0.9", replace(b, mass_scale=0.9)),
        ("D x 1.1", replace(b, mass_scale=1.1)),
        ("B x 0.9", replace(b, input_scale=0.9)),
        ("B x 1.1", replace(b, input_scale=1.1)),
    ]


def convergence(result: TrackResult, library: GaitLibrary | None = None) -> dict:
    """How far the walker is from the gait of the config's stair (the perturbed-start
    figure), 2-norm of the 14 states: at the start, against the gait's start state; at
    touchdown, the state at the located touchdown event (stance frame) against the
    gait's touchdown state (when the run ends without a touchdown: the last state
    against the gait's at that sample)."""
    cfg = result.config
    gait = (library or _library()).get(cfg.height, cfg.direction)
    toe = result.plant.stance_toe_samples[0]
    initial = float(np.linalg.norm(stance_frame(result.sim.x[:, 0], toe) - gait.x[:, 0]))
    if result.plant.events:
        x_td = stance_frame(result.plant.events[0].x_minus, toe)
        final = float(np.linalg.norm(x_td - gait.x[:, -1]))
    else:
        x_ref = gait.sample(cfg.dt)[0]
        k = min(result.sim.x.shape[1] - 1, x_ref.shape[1] - 1)
        final = float(np.linalg.norm(stance_frame(result.sim.x[:, -1], toe) - x_ref[:, k]))
    return {
        "initial_error": initial,
        "touchdown_state_error": final,
        "error_ratio": final / initial if initial > 0 else 0.0,
    }


NOISE_KEYS = (
    "pos_err_rms",
    "vel_err_rms",
    "touchdown_error_m",
    "step_end_error_m",
    "max_bound_violation",
    "max_friction_ratio",
)


def noise_study(
    sigmas=(0.1, 0.5),
    seeds=range(10),
    base: TrackConfig = TrackConfig(),
    progress=None,
    grounds=(GROUND_FRICTION, NO_SLIP),
) -> list[dict]:
    """Torque noise N(0, sigma^2) on every applied torque, several seeds, on each
    ground (friction coefficient; NO_SLIP: the study's plant, whose toe never slips):
    mean and standard deviation of the errors and of the friction the stance force
    needed (max |lam_x| / lam_z), falls counted.

    Why both grounds: the noise acts on the torque within the sample, before any
    feedback, and the stance force is affine in the torque. On the 0.05 m gait a
    torque noise of 0.5 N m moves lam_x by 23-34 N and lam_z by 25-65 N (one sigma)
    against a friction margin 0.6 lam_z - |lam_x| of 40-180 N: 1.0-3.4 sigma, 1.0-1.3 in
    the last 0.2 s. So on a ground of friction 0.6 the noise alone slips the toe at
    some sample of nearly every step, whatever the controller does."""
    rows = []
    for ground in grounds:
        for sigma in sigmas:
            rows.append(_noise_row(base, sigma, seeds, ground, progress))
    return rows


def _noise_row(base: TrackConfig, sigma: float, seeds, ground: float, progress) -> dict:
    runs = []
    for seed in seeds:
        cfg = replace(base, torque_noise=sigma, seed=seed, ground_friction=ground)
        runs.append(track(cfg).metrics)
        if progress:
            progress(sigma, seed, runs[-1])
    row = {
        "height": base.height,
        "direction": base.direction,
        "N": base.N,
        "torque_noise": sigma,
        "ground_friction": ground,
        "seeds": len(runs),
        "falls": sum(r["failure"] is not None for r in runs),
    }
    for key in NOISE_KEYS:
        values = np.array([r[key] for r in runs], float)
        row[f"{key}_mean"] = float(np.mean(values))
        row[f"{key}_std"] = float(np.std(values))
    return row


# ------------------------------------------- I/O linearization comparison (VII)
def compare_io(
    torque_limit: float,
    height: float = 0.05,
    direction: str = "up",
    base: TrackConfig = TrackConfig(),
) -> list[dict]:
    """TT-NMPC (soft state bounds) and input-output linearization on the same gait,
    both with the torques saturated at +-torque_limit: actuated-joint errors and state
    bound violations (one JSON row per controller)."""
    from .io_control import IOController

    walker, lib = _walker(), _library()
    cfg = replace(base, height=height, direction=direction, torque_limit=torque_limit, slack=True)
    rows = [{"controller": "nmpc", **_joint_figures(track(cfg), walker)}]
    gait = lib.get(height, direction)
    io = IOController(walker, gait, torque_limit=torque_limit, dt=cfg.dt)
    x_ref, u_ref = gait.sample(cfg.dt)
    plant = HybridPlant(
        walker,
        cfg.dt,
        Staircase.from_rises([cfg.signed_height]),
        u_min=-torque_limit,
        u_max=torque_limit,
    )

    def stop(x, k):
        return "touchdown" if plant.last_event is not None else plant.stop_on_failure(x, k)

    sim = nmpc.simulate(io, plant, x_ref[:, 0], u_ref.shape[1] + EXTRA_SAMPLES, stop=stop)
    result = TrackResult(cfg, sim, x_ref, u_ref, plant)
    result.metrics = track_metrics(result, walker)
    row = {"controller": "io", **_joint_figures(result, walker)}
    row["saturated_fraction"] = io.saturation_ratio
    rows.append(row)
    for r in rows:
        r.update(torque_limit=torque_limit, height=height, direction=direction)
    return rows


def _joint_figures(result: TrackResult, walker: Walker) -> dict:
    n = result.pre_impact
    ref = np.hstack([result.x_ref, np.repeat(result.x_ref[:, -1:], EXTRA_SAMPLES + 1, axis=1)])
    err = result.sim.x[3:7, :n] - ref[3:7, :n]
    norms = np.linalg.norm(err, axis=0)
    m = result.metrics
    return {
        "joint_err_rms": float(np.sqrt(np.mean(norms**2))),
        "joint_err_max": float(np.max(norms)),
        "max_bound_violation": m["max_bound_violation"],
        "state_bound_violation": float(
            nmpc.metrics.bound_violation(result.sim.x[:, :n], -X_MAX, X_MAX)
        ),
        "touchdown_error_m": m["touchdown_error_m"],
        "failure": m["failure"],
        "failed_solves": m["failed_solves"],
        "samples": m["samples"],
    }
