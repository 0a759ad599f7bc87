"""Climbing a staircase: TT-NMPC step after step through impacts.

For each step the controller tracks the library gait of that step's rise, re-based to
the current stance toe (world frame). At touchdown the plant applies the impact map
and the relabel map (:class:`~fivelink.hybrid.HybridPlant`); the controller then
switches to the next step's reference; the previous solution is not a warm start for
a new reference, so each step starts cold.

A change of rise (a -> b) is taken with the transition step T(a -> b) of the library
(:meth:`~fivelink.library.GaitLibrary.transition`): it starts at the start state of
the gait of a, where the walker is after tracking that gait, and its impact leads to
the start state of the gait of b, so the walker goes on with that gait with nothing
to absorb. Without transition steps (``transition_gaits=False``) the reference blends
smoothly from the gait of a into the gait of b over the step, and feedback absorbs
the difference: on the default staircase its landing points drift up to 19 mm from
the planned ones (2 mm with the transition steps), and with a 10-sample horizon it
lands on the wrong tread on step 11.

Rises between the library's (e.g. 0.083 m) get their own periodic gait, optimized
from the nearest library gait on first use and cached
(:meth:`~fivelink.library.GaitLibrary.gait_at`), and their transitions likewise.

Perception preview: the rise of the step being taken becomes known ``preview_s``
before that step's planned touchdown (the gait's duration). Until then the controller
assumes the previous step's rise (a staircase of constant height). When the true rise
becomes known, the reference becomes the late-reveal step
(:meth:`~fivelink.library.GaitLibrary.reveal`): the walked part kept, the rest planned
from the walker's state at that moment onto the revealed stair. With a preview
(``replan``, also on its own), each step is planned at its start from the walker's
state after the impact (:meth:`~fivelink.library.GaitLibrary.transition_from`),
landing on the planned point of its tread. These plans are IPOPT solves during the
climb (median 0.10 s for a reveal, 0.6-0.9 s for a step, on 2 cores; the plant is
held while they run), with margins against the model's errors (friction cone 0.35,
normal force >= 100 N). Without transition steps, or when a plan fails, the reference
blends onto the true gait ("blend"), or switches to it with the jump as the preview
right-hand side of eq 17 ("switch"), as in Table IV.

Offset-free NMPC (``model_error_gain`` > 0): the controller's one-step prediction
error, filtered, is added to the right-hand side of every dynamics row of the horizon.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import asdict, dataclass, field, replace

import numpy as np

import nmpc

from .errors import FiveLinkError, GaitLibraryError
from .experiments import DT, MU_CONTROL, NORMAL_FORCE_MIN, U_MAX, X_MAX
from .gait import Gait, blend_gaits
from .hybrid import HybridPlant, Staircase, physical_q, rebase_reference, stance_frame
from .library import GaitLibrary
from .robot.model import Walker
from .stance import REDUCED, StanceTrackingNMPC

__all__ = ["ClimbConfig", "ClimbResult", "climb", "DEFAULT_RISES", "gait_for_rise"]

# the README's main job: 6 steps up of 0.10 m, a landing, 4 steps down of 0.05 m
DEFAULT_RISES = (0.10,) * 6 + (0.0,) + (-0.05,) * 4
TREAD = 0.75  # [m] = the gaits' step length, so every step lands where its gait does


@dataclass(frozen=True)
class ClimbConfig:
    """A staircase and how to climb it."""

    rises: tuple[float, ...] = DEFAULT_RISES  # [m] one per step (> 0 up, < 0 down)
    tread: float = TREAD  # [m]
    N: int = 20
    dt: float = DT
    backend: str | None = None
    codegen: bool | None = None
    preview_s: float | None = None  # [s] rise known this long before touchdown; None: always
    swing_foot_weight: float = 30.0  # the swing toe against its reference path (stance frame)
    position_weight: float = 100.0  # Q = diag(position_weight I_7, velocity_weight I_7)
    velocity_weight: float = 1.0
    terminal_cost: str | None = None
    torque_noise: float = 0.0  # [N m]
    seed: int = 0
    mass_scale: float = 1.0
    input_scale: float = 1.0
    phase_indexing: bool = True  # reference sample from the hip's progress, not the clock
    transition_gaits: bool = True  # a change of rise: track the transition step T(a -> b)
    transition: str = "blend"  # how a previewed rise enters: "blend" or "switch" (eq 17)
    failures_in_row: int = 20  # this many failed solves in a row end the run
    start_from: float | None = None  # [m] start from the first state of this rise's gait
    extra_samples: int = 100  # samples past a gait's end (0.5 s) before "no touchdown"
    replan: bool | None = None  # plan each step from the walker's own state; None: with a preview
    model_error_gain: float = 0.0  # per-sample gain of the model-error estimate; 0: off

    def check(self) -> None:
        if not self.rises:
            raise FiveLinkError("a staircase needs at least one step")
        bad = [r for r in self.rises if not np.isfinite(r) or abs(r) > 0.2 + 1e-9]
        if bad:
            raise FiveLinkError(f"rises {bad} are outside the gait library's range [-0.20, 0.20] m")
        if self.preview_s is not None and not self.preview_s > 0:
            raise FiveLinkError(f"preview must be > 0 s, got {self.preview_s}")
        if not 0 <= self.model_error_gain <= 1:
            raise FiveLinkError(f"model error gain must be in [0, 1], got {self.model_error_gain}")
        if self.torque_noise < 0:
            raise FiveLinkError(f"torque noise sigma must be >= 0, got {self.torque_noise}")
        if self.transition not in ("blend", "switch"):
            raise FiveLinkError(f"transition {self.transition!r}: valid are 'blend', 'switch'")


@dataclass
class ClimbResult:
    """A climb: the run in world coordinates, one row per completed step."""

    config: ClimbConfig
    staircase: Staircase
    t: np.ndarray  # (n,) [s]
    x: np.ndarray  # (14, n) plant states, stance leg labelled "right"
    q_physical: np.ndarray  # (7, n) configurations with physical leg labels
    u: np.ndarray  # (4, n-1) applied torques [N m]
    rows: list[dict] = field(default_factory=list)
    metrics: dict = field(default_factory=dict)


def gait_for_rise(library: GaitLibrary, rise: float) -> Gait:
    """The periodic gait of this signed rise: the library's, or optimized for it
    (:meth:`~fivelink.library.GaitLibrary.gait_at`). When that optimization fails, a
    warning and the linear blend of the two library gaits that bracket the rise (not
    a solution of the dynamics; the feedback corrects it)."""
    try:
        return library.gait_at(rise)
    except GaitLibraryError as exc:
        levels = sorted(g.height for g in library)
        if not levels[0] <= rise <= levels[-1]:
            raise
        warnings.warn(f"{exc}; blending the library gaits around it instead", stacklevel=2)
        hi = next(h for h in levels if h > rise)
        lo = max(h for h in levels if h < rise)
        blend = blend_gaits(library.get(lo), library.get(hi), (rise - lo) / (hi - lo))
        return replace(blend, height=rise, meta={"blend_of": [lo, hi]})


class _ModelError:
    """Offset-free NMPC: the controller model's one-step prediction error in the stance
    coordinates, e_k = x_{k+1} - F(x_k, u_k) with the input applied, low-pass filtered
    (w <- w + gain (e_k - w)), is the right-hand side of every dynamics row of the
    horizon, so that a persistent model error (a plant heavier than the model) is
    predicted instead of being left to the feedback. Cleared at every impact (the
    state jump is the impact's, and the legs swap roles)."""

    def __init__(self, ctl, gain: float):
        self.ctl, self.gain = ctl, gain
        self.w = np.zeros(REDUCED.size)

    def update(self, x_prev: np.ndarray, u: np.ndarray, x_next: np.ndarray) -> None:
        if self.gain <= 0:
            return
        error = self.ctl.controller_state(x_next) - self.ctl.predict(x_prev, u)
        self.w = self.w + self.gain * (error - self.w)
        self.ctl.set_disturbance(self.w)

    def clear(self) -> None:
        self.w = np.zeros(REDUCED.size)
        self.ctl.set_disturbance(None)


class _StepReference:
    """The reference of one step in world coordinates."""

    def __init__(
        self,
        x_ref: np.ndarray,
        u_ref: np.ndarray,
        target_z: float,
        known: bool,
        toe: np.ndarray,
        gait: Gait | None = None,
    ):
        self.toe = toe  # (2,) [m] where the reference puts the stance toe
        self.x_ref = x_ref  # (14, T+1)
        self.u_ref = u_ref  # (4, T)
        self.target_z = target_z  # [m] world height of the tread this step lands on
        self.known = known  # False while the controller assumes the previous rise
        self.gait = gait  # the planned step it samples (None: a blend of two)
        self.phase_start: int | None = None  # the sample the phase index restarts from
        self.plan_start_s = 0.0  # [s] wall time to plan the step at its start
        self.plan_reveal_s: float | None = None  # [s] and at the reveal

    def next_start(self) -> tuple[np.ndarray, float] | None:
        """(state, shift 0): where this step's planned impact leads (stance frame) when
        that is not the start of its rise's gait (a late-reveal step's), else None."""
        meta = self.gait.meta if self.gait is not None else {}
        if "reset_state" in meta and meta.get("reset_error", 0.0) > 1e-6:
            return np.asarray(meta["reset_state"], dtype=float), 0.0
        return None


def climb(
    config: ClimbConfig = ClimbConfig(),
    walker: Walker | None = None,
    library: GaitLibrary | None = None,
    progress: bool = False,
) -> ClimbResult:
    """Walk the staircase of ``config`` with TT-NMPC through every impact."""
    config.check()
    walker = walker or Walker()
    lib = library or GaitLibrary.load()
    stairs = Staircase.from_rises(list(config.rises), tread=config.tread)
    plant = HybridPlant(
        walker,
        config.dt,
        stairs,
        u_min=-U_MAX,
        u_max=U_MAX,
        input_noise=config.torque_noise,
        seed=config.seed,
        mass_scale=config.mass_scale,
        input_scale=config.input_scale,
    )
    first = gait_for_rise(lib, config.rises[0])
    known_at_start = _known_at_start(config, first.duration)
    ctl = _controller(config, walker, first)
    start_gait = first if config.start_from is None else gait_for_rise(lib, config.start_from)
    x = start_gait.x[:, 0].copy()
    t_start = time.perf_counter()
    xs, us, rows = [x.copy()], [], []
    step, k, fails_in_row, failure = 0, 0, 0, None
    solve_ms: list[float] = []
    replan = config.preview_s is not None if config.replan is None else config.replan
    model_error = _ModelError(ctl, config.model_error_gain)
    ref = _begin_step(ctl, lib, config, plant, step, known_at_start, None)
    k_known = _known_sample(config, ref)
    k_ref = 0
    k_refs: list[int] = []  # reference sample tracked at each sample of the step
    while failure is None:
        if k_known is not None and k == k_known:  # the true rise becomes known now
            measured = stance_frame(x, plant.stance_toe) if replan else None
            ref = _switch_to_true_rise(ctl, lib, config, step, ref, k, measured)
            k_ref = k_ref if ref.phase_start is None else ref.phase_start
            k_known = None
        k_ref = _phase_index(ref, x, k_ref, plant.stance_toe) if config.phase_indexing else k
        res = ctl.step(x, k_ref)
        solve_ms.append(1e3 * res.solve_time)
        k_refs.append(k_ref)
        fails_in_row = 0 if res.success else fails_in_row + 1
        applied = plant.applied_input(res.u0)
        x_prev, x = x, plant.step(x, applied)
        if plant.last_event is None:
            model_error.update(x_prev, applied, x)
        else:
            model_error.clear()
        us.append(applied)
        xs.append(x.copy())
        if plant.failure is not None:
            failure = plant.failure.cause
            break
        if fails_in_row >= config.failures_in_row:
            failure = f"{fails_in_row} solver failures in a row"
            break
        if plant.last_event is not None:
            rows.append(_step_row(step, plant, ref, xs, solve_ms, k_refs, config))
            if progress:
                print(
                    f"  step {step + 1}/{len(config.rises)}: touchdown error "
                    f"{1e3 * rows[-1]['touchdown_error_m']:.2f} mm",
                    flush=True,
                )
            step += 1
            solve_ms, k_refs = [], []
            if step >= len(config.rises):
                break
            start = _measured_start(plant, x) if replan else ref.next_start()
            ref = _begin_step(ctl, lib, config, plant, step, known_at_start, start)
            k_known = _known_sample(config, ref)
            k, k_ref = 0, 0
            continue
        k += 1
        if k > ref.u_ref.shape[1] + config.extra_samples:
            failure = "no touchdown"
    x_arr = np.stack(xs, axis=1)
    n = x_arr.shape[1]
    flags = np.array(plant.stance_is_right_samples[:n], bool)
    q_phys = physical_q(x_arr[:7], flags)
    result = ClimbResult(
        config,
        stairs,
        config.dt * np.arange(n),
        x_arr,
        q_phys,
        np.stack(us, axis=1) if us else np.zeros((4, 0)),
        rows,
    )
    result.metrics = _metrics(result, plant, failure, time.perf_counter() - t_start)
    return result


def _phase_index(ref: _StepReference, x: np.ndarray, k_prev: int, toe: np.ndarray) -> int:
    """Reference sample whose hip position over the stance toe matches the walker's.

    The hip moves forward monotonically over the stance toe during a step, so its
    horizontal distance to the toe is a phase variable (the role the stance-leg angle
    plays in HZD): tracking the reference at the walker's own phase, not the clock's,
    keeps a walker that is late or early from being pulled along by time. The index
    never moves back, and the phase only picks the sample (velocities stay in the
    cost, so the walker is still driven to the gait's pace).
    """
    hip = ref.x_ref[0] - ref.toe[0]  # hip ahead of the stance toe, reference and walker
    T = ref.u_ref.shape[1]
    k = int(np.searchsorted(hip[:T], x[0] - toe[0]))
    return int(min(max(k, k_prev), T - 1))


def _known_at_start(config: ClimbConfig, duration: float) -> bool:
    """Whether a step's rise is known when it starts (a preview at least as long as
    the step, `duration` [s])."""
    return config.preview_s is None or config.preview_s >= duration - 1e-9


def _known_sample(config: ClimbConfig, ref: _StepReference) -> int | None:
    """Sample of the step at which its true rise becomes known (None: known already)."""
    if config.preview_s is None or ref.known:
        return None
    T = ref.u_ref.shape[1]
    return max(1, T - int(round(config.preview_s / config.dt)))


def blend_references(x_a, u_a, x_b, u_b, dt: float, k_start: int = 0):
    """A reference that follows (x_a, u_a) until sample k_start and then moves smoothly
    onto (x_b, u_b), reaching it at the end: s(k) = 3 tau^2 - 2 tau^3 with tau running
    from 0 at k_start to 1 at T. Positions and torques blend as (1 - s) a + s b; rates
    carry the blend's own rate, (1 - s) dq_a + s dq_b + ds/dt (q_b - q_a), so the
    reference stays consistent (its rates are its positions' derivatives)."""
    T = u_a.shape[1]
    if x_b.shape != x_a.shape or u_b.shape != u_a.shape:
        raise FiveLinkError(f"references of different lengths: {x_a.shape} and {x_b.shape}")
    k = np.arange(T + 1)
    span = max(T - k_start, 1)
    tau = np.clip((k - k_start) / span, 0.0, 1.0)
    s = 3 * tau**2 - 2 * tau**3
    ds = np.where((k >= k_start) & (k <= T), 6 * tau * (1 - tau) / (span * dt), 0.0)
    x = (1 - s) * x_a + s * x_b
    x[7:] += ds * (x_b[:7] - x_a[:7])
    u = (1 - s[:-1]) * u_a + s[:-1] * u_b
    return x, u


def _reference_toe(plant: HybridPlant, step: int) -> np.ndarray:
    """Where a step's reference puts its stance toe: where it actually came down (the
    gait is a motion over the stance toe). Landing offsets then add up from step to
    step; they stay millimetres per step (the rows report them), well inside the
    0.15 m between a landing point and its riser."""
    return plant.stance_toe.copy()


def _previous_rise(config: ClimbConfig, step: int) -> float:
    """The rise of the step before ``step`` (the first step: its own)."""
    return config.rises[step - 1] if step > 0 else config.rises[step]


def _measured_start(plant: HybridPlant, x: np.ndarray) -> tuple[np.ndarray, float]:
    """The walker's state after the impact in the stance frame, and how far [m] its
    stance toe stands past the point it was meant to land on."""
    planned = plant.staircase.landing_point(plant.step_index - 1)[0]
    return stance_frame(x, plant.stance_toe), float(plant.stance_toe[0] - planned)


def _planned(lib, config, previous: float, rise: float, start):
    """The planned step of rise `rise` after a step of rise `previous`: from `start`
    ((state, shift): the walker's own, or where a late-reveal step's impact leads) the
    transition from that state; else, with transition gaits and a change of
    rise, the transition step T(previous -> rise); else the periodic gait of `rise`.
    None, with a warning, when a transition cannot be had (IPOPT failed)."""
    if config.transition_gaits and (start is not None or abs(previous - rise) > 1e-12):
        try:
            if start is not None:
                state, shift = start
                return lib.transition_from(state, previous, rise, shift)
            return lib.transition(previous, rise)
        except GaitLibraryError as exc:
            warnings.warn(
                f"no transition step {previous:+.3f} -> {rise:+.3f} m ({exc}); "
                f"blending the two periodic gaits instead",
                stacklevel=3,
            )
            return None
    return gait_for_rise(lib, rise)


def _sampled(gait: Gait, dt: float, toe: np.ndarray):
    x_ref, u_ref = gait.sample(dt)
    return rebase_reference(x_ref, toe), u_ref


def _begin_step(ctl, lib, config, plant, step, known: bool, start) -> _StepReference:
    """Reference of step ``step``, whose plan starts at `start` ((state, shift); None:
    the start of the previous rise's gait). Its rise known (or the same as the previous
    step's): :func:`_planned` for it, or where that fails, a smooth blend from the
    previous gait into the new one. Unknown yet: the planned step for the previous
    step's rise (a staircase of constant height is assumed until the preview arrives)."""
    rise = config.rises[step]
    previous = _previous_rise(config, step)
    known = known or step == 0 or abs(previous - rise) < 1e-12
    target = rise if known else previous
    toe = _reference_toe(plant, step)
    t0 = time.perf_counter()
    gait = _planned(lib, config, previous, target, start)
    plan_s = time.perf_counter() - t0
    if gait is not None:
        x_ref, u_ref = _sampled(gait, config.dt, toe)
    else:
        x_prev, u_prev = _sampled(gait_for_rise(lib, previous), config.dt, toe)
        x_new, u_new = _sampled(gait_for_rise(lib, target), config.dt, toe)
        x_ref, u_ref = blend_references(x_prev, u_prev, x_new, u_new, config.dt, 0)
    ref = _StepReference(x_ref, u_ref, toe[1] + target, known, toe, gait)
    ref.plan_start_s = plan_s
    ctl.set_reference(ref.x_ref, ref.u_ref)
    ctl.reset()  # a new reference: the shifted previous plan is no warm start
    return ref


def _reveal(lib, config, ref: _StepReference, rise: float, measured) -> Gait | None:
    """The late-reveal step from the step being walked onto the stair of `rise`
    (:meth:`~fivelink.library.GaitLibrary.reveal`), from the walker's state `measured`
    (stance frame) when given; None, with a warning, when it cannot be had."""
    if not config.transition_gaits or ref.gait is None:
        return None
    try:
        return lib.reveal(ref.gait, rise, config.preview_s, start=measured)
    except GaitLibraryError as exc:
        warnings.warn(
            f"no late-reveal step {ref.gait.height:+.3f} -> {rise:+.3f} m ({exc}); "
            f"moving onto the periodic gait instead",
            stacklevel=3,
        )
        return None


def _switch_to_true_rise(ctl, lib, config, step, ref, k, measured) -> _StepReference:
    """The step's true rise is known from sample k on. With transition gaits, the
    reference becomes the late-reveal step, which is the walked step up to the reveal
    and lands on the true stair: from the reference's state at the reveal (no jump), or
    with `measured` (the walker's state, stance frame) from there, the phase index
    then starting again at the reveal. Else, or when that step cannot be had,
    the reference moves from the assumed gait onto the true one's over the rest of the
    step ("blend"), or jumps to it at k with the jump as the preview right-hand side of
    eq 17 ("switch")."""
    rise = config.rises[step]
    toe = ref.toe
    t0 = time.perf_counter()
    gait = _reveal(lib, config, ref, rise, measured)
    plan_s = time.perf_counter() - t0
    if gait is not None:
        x_new, u_new = _sampled(gait, config.dt, toe)
        # the walked past, then the new step (its own length: its duration is free)
        k_r = int(round(gait.meta["reveal_s"] / config.dt))
        x_mix = np.hstack([ref.x_ref[:, :k_r], x_new[:, k_r:]])
        u_mix = np.hstack([ref.u_ref[:, :k_r], u_new[:, k_r:]])
        ctl.set_reference(x_mix, u_mix)
        new = _StepReference(x_mix, u_mix, toe[1] + rise, True, toe, gait)
        new.phase_start = k_r if measured is not None else None
        new.plan_start_s, new.plan_reveal_s = ref.plan_start_s, plan_s
        return new
    x_new, u_new = _sampled(gait_for_rise(lib, rise), config.dt, toe)
    if config.transition == "blend":
        x_mix, u_mix = blend_references(ref.x_ref, ref.u_ref, x_new, u_new, config.dt, k)
        ctl.set_reference(x_mix, u_mix)
    else:
        x_mix, u_mix = ref.x_ref.copy(), ref.u_ref.copy()
        x_mix[:, k:] = x_new[:, k:]
        u_mix[:, k:] = u_new[:, k:]
        ctl.set_reference(x_mix, u_mix)
        ctl.set_preview(k - 1, x_new[:, k] - ref.x_ref[:, k])  # eq 17
    return _StepReference(x_mix, u_mix, toe[1] + rise, True, toe)


def _controller(config: ClimbConfig, walker: Walker, gait: Gait) -> nmpc.TrackingNMPC:
    """TT-NMPC in the stance coordinates (base x, the one unbounded coordinate on a
    staircase, is not among them)."""
    x_ref, u_ref = gait.sample(config.dt)
    Q = np.diag([config.position_weight] * 7 + [config.velocity_weight] * 7)
    return StanceTrackingNMPC(
        walker,
        config.dt,
        config.N,
        Q,
        np.eye(4),
        x_ref,
        u_ref,
        x_min=-X_MAX,
        x_max=X_MAX,
        u_min=-U_MAX,
        u_max=U_MAX,
        Q_term=Q,
        contact=(MU_CONTROL, NORMAL_FORCE_MIN),
        swing_foot_weight=config.swing_foot_weight,
        backend=config.backend or nmpc.DEFAULT_BACKEND,
        codegen=config.codegen,
        terminal_cost=config.terminal_cost,
    )


def _step_row(step, plant, ref, xs, solve_ms, k_refs, config) -> dict:
    """The figures of a completed step. Tracking errors are against the reference
    sample the controller tracked (the phase-indexed one), 7 positions, 2-norm."""
    event = plant.last_event
    T_step = len(solve_ms)
    seg = np.stack(xs[-T_step - 1 : -1], axis=1)  # this step's pre-impact states
    err = np.linalg.norm(seg[:7] - ref.x_ref[:7, np.asarray(k_refs)], axis=0)
    return {
        "step": step,
        "rise_m": config.rises[step],
        "start_state_error": float(np.linalg.norm(seg[:, 0] - ref.x_ref[:, 0])),
        "time_s": float(event.time),
        "touchdown_x_m": float(event.toe[0]),
        "touchdown_z_m": float(event.toe[1]),
        "touchdown_error_m": float(event.touchdown_error_m),
        "landing_offset_m": float(event.landing_offset_m),
        "pos_err_max": float(np.max(err)),
        "pos_err_rms": float(np.sqrt(np.mean(err**2))),
        "min_normal_force_N": float(event.min_normal_force_N),
        "max_friction_ratio": float(event.max_friction_ratio),
        "plan_start_s": ref.plan_start_s,
        "plan_reveal_s": ref.plan_reveal_s,
        "plan_ipopt_s": ref.gait.meta.get("solve_s") if ref.gait is not None else None,
        "solve_ms_median": float(np.median(solve_ms)),
        "solve_ms_p95": float(np.percentile(solve_ms, 95)),
    }


def _metrics(result: ClimbResult, plant: HybridPlant, failure, wall_s: float) -> dict:
    rows = result.rows
    pm = plant.metrics()
    return {
        "steps_completed": len(rows),
        "steps_planned": len(result.config.rises),
        "failure": failure,
        "failure_time_s": pm["failure_time_s"] if failure == pm["failure"] else None,
        "touchdown_error_m_max": max((r["touchdown_error_m"] for r in rows), default=None),
        "min_normal_force_N": pm["min_normal_force_N"],
        "max_friction_ratio": pm["max_friction_ratio"],
        "max_bound_violation": _state_violation(result),
        "solve_ms_median": float(np.median([r["solve_ms_median"] for r in rows])) if rows else None,
        "wall_s": wall_s,
    }


def _state_violation(result: ClimbResult) -> float:
    """Largest amount by which a state (base x excluded) or input left eq 14's bounds."""
    x = result.x[1:]
    lo, hi = -X_MAX[1:, None], X_MAX[1:, None]
    v = max(float(np.max(lo - x, initial=0.0)), float(np.max(x - hi, initial=0.0)), 0.0)
    if result.u.size:
        v = max(v, float(np.max(np.abs(result.u) - U_MAX, initial=0.0)))
    return v


def config_params(config: ClimbConfig) -> dict:
    d = asdict(config)
    d["rises"] = list(config.rises)
    d["backend"] = d["backend"] or nmpc.DEFAULT_BACKEND
    return d
