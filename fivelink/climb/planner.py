"""The climb's one decision point: which reference each step tracks, and when it is
re-planned.

A step's reference is the planned step of its rise re-based to the stance toe (world
frame). At a change of rise a -> b it is the transition step T(a -> b), which starts
where the gait of a starts and whose impact leads to the start of the gait of b, so
nothing is left to absorb. With a preview, the rise becomes known ``preview_s`` before
the planned touchdown; until then the previous rise is assumed, and at the reveal the
reference becomes the late-reveal step (the walked past kept, the rest planned onto the
revealed stair). With re-planning (default with a preview) each step is planned at its
start from the walker's own state after the impact, landing on the planned point.
Where a plan cannot be had, the reference blends between the two periodic gaits, or
switches with the jump as eq 17's preview (``transition="switch"``). The plans are
IPOPT solves (:class:`~fivelink.gaits.library.GaitLibrary`); the planner returns a
:class:`StepReference` and the loop alone applies it to the controller.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, GaitError, GaitLibraryError, StateError
from ..gaits.deadline import solve_deadline
from ..gaits.gait import Gait, interpolate_plans
from ..gaits.library import GaitLibrary
from ..gaits.problems import (
    PLAN_HELD_TORQUE,
    REVEAL_RESET_WEIGHT,
    perturbed_step_plan,
    plan_options,
    reveal_node,
    reveal_problem,
    step_plan_options,
    transition_problem,
)
from ..robot.coordinates import rebase_reference, stance_frame, stance_functions
from ..robot.model import default_walker
from .config import ClimbConfig

__all__ = ["StepReference", "StepPlan", "StepPlanner", "gait_for_rise", "blend_references"]

_SAME_RISE = 1e-12  # [m] two rises closer than this need no transition step
_RESET_SETTLED = 1e-6  # a planned impact this close to its gait's start leads onto that gait
SLOW_PLAN_SHARE = 0.3
"""a real-time climb warns when the plan-speed check takes more than this share of the
step deadline. The check is a mild plan (about 9 IPOPT iterations, the climb's took
11-14) and a step plan's wall time also holds the prediction to the touchdown: on a
machine where the check took 0.092 s the step plans took 0.228 s (median) and seeds
0-19 climbed 0 of 20 in real time; the deadlines were chosen on one about 2.6x faster
(the check would take about 0.035 s there, by that ratio)"""
PREBUILT_LAG_S = 0.4
"""[s] the reveal NLPs of a real-time climb are built before it starts for a walker up
to this late on its reference (a plant with D x 1.1 lagged 0.2-0.4 s at the reveal); a
reveal at a node not built is refused there (:meth:`StepPlanner.plan_candidate`)"""


@dataclass
class StepReference:
    """What the controller tracks over one step, in world coordinates."""

    x_ref: np.ndarray
    """(14, T+1) reference states"""
    u_ref: np.ndarray
    """(4, T) reference torques [N m]"""
    toe: np.ndarray
    """(2,) [m] where the reference puts the stance toe"""
    target_z: float
    """[m] world height of the tread this step lands on"""
    known: bool
    """False while the previous step's rise is assumed (before the reveal)"""
    gait: Gait | None = None
    """the planned step it samples (None: a blend of two gaits)"""
    restart: bool = True
    """a new step: the controller drops its warm start"""
    preview: tuple[int, np.ndarray] | None = None
    """eq 17: (sample k, jump (14,)) on the dynamics row from k to k + 1"""
    phase_start: int | None = None
    """the sample the phase index restarts from (a reveal planned from the walker)"""
    reveal_sample: int | None = None
    """the sample at which the true rise becomes known (None: known already)"""
    plan_start_s: float = 0.0
    """[s] wall time of the plan at the step's start"""
    plan_reveal_s: float | None = None
    """[s] wall time of the plan at the reveal"""
    shift_m: float | None = None
    """[m] how far the stance toe stands past its planned landing point, measured at
    the touchdown, where the step's plan may have assumed another (real time: planned
    from a predicted touchdown); the late reveal lands on the planned point from it.
    None: as the plan assumed"""

    @property
    def samples(self) -> int:
        """T, the reference's number of intervals."""
        return self.u_ref.shape[1]

    def next_start(self) -> tuple[np.ndarray, float] | None:
        """(state, shift 0): where this step's planned impact leads (stance frame) when
        that is not the start of its rise's gait (a late-reveal step's), else None."""
        meta = self.gait.meta if self.gait is not None else {}
        if "reset_state" in meta and meta.get("reset_error", 0.0) > _RESET_SETTLED:
            return np.asarray(meta["reset_state"], dtype=float), 0.0
        return None

    def phase_index(self, x: np.ndarray, k_prev: int, toe: np.ndarray) -> int:
        """Reference sample whose hip position over the stance toe matches the walker's.

        The hip moves forward monotonically over the stance toe during a step, so its
        distance to the toe is a phase variable (the role the stance-leg angle plays in
        HZD): a walker that is late or early is not pulled along by the clock. The index
        never moves back; velocities stay in the cost, so the pace is still tracked.
        """
        hip = self.x_ref[0] - self.toe[0]
        T = self.samples
        k = int(np.searchsorted(hip[:T], x[0] - toe[0]))
        return int(min(max(k, k_prev), T - 1))


def gait_for_rise(
    library: GaitLibrary, rise: float, failures: list | None = None, solve: bool = True
) -> Gait:
    """The periodic gait of this signed rise: the library's, or optimized for it. When
    that optimization fails (or ``solve`` is False and none is stored), the linear
    blend of the two library gaits that bracket the rise (not a solution of the
    dynamics; the feedback corrects it), with a warning and a record in ``failures``
    for a failure."""
    if not solve:
        return library.seed(rise)
    try:
        return library.gait_at(rise)
    except GaitError as exc:
        warnings.warn(f"{exc}; blending the library gaits around it instead", stacklevel=2)
        if failures is not None:
            failures.append({"kind": "gait", "rise_m": rise, "reason": str(exc)})
        return library.seed(rise)


def interpolated(plans: dict, rise: float) -> Gait | None:
    """The plan for `rise` from the plans of the candidate rises around it (keys [m]):
    the one plan, or the interpolation of the two (None when one is missing)."""
    if not plans or any(plan is None or "reveal_s" not in plan.meta for plan in plans.values()):
        return None  # a missing plan, or the walked step itself (a candidate it lands on)
    (lo, a), (hi, b) = min(plans.items()), max(plans.items())
    if hi - lo <= _SAME_RISE:
        return a
    w = float(np.clip((rise - lo) / (hi - lo), 0.0, 1.0))
    try:
        return interpolate_plans(a, b, w, rise)
    except StateError:
        return None


def blend_references(x_a, u_a, x_b, u_b, dt: float, k_start: int = 0):
    """A reference that follows (x_a, u_a) until sample k_start and then moves smoothly
    onto (x_b, u_b), reaching it at the end: s(k) = 3 tau^2 - 2 tau^3 with tau running
    from 0 at k_start to 1 at T. Positions and torques blend as (1 - s) a + s b; rates
    carry the blend's own rate, (1 - s) dq_a + s dq_b + ds/dt (q_b - q_a), so the
    reference stays consistent (its rates are its positions' derivatives)."""
    T = u_a.shape[1]
    if x_b.shape != x_a.shape or u_b.shape != u_a.shape:
        raise ConfigError(f"references of different lengths: {x_a.shape} and {x_b.shape}")
    k = np.arange(T + 1)
    span = max(T - k_start, 1)
    tau = np.clip((k - k_start) / span, 0.0, 1.0)
    s = 3 * tau**2 - 2 * tau**3
    ds = np.where((k >= k_start) & (k <= T), 6 * tau * (1 - tau) / (span * dt), 0.0)
    x = (1 - s) * x_a + s * x_b
    x[7:] += ds * (x_b[:7] - x_a[:7])
    u = (1 - s[:-1]) * u_a + s[:-1] * u_b
    return x, u


@dataclass
class StepPlan:
    """The planned step of one staircase step, before it is placed on the stance toe."""

    step: int
    previous: float
    """[m] rise of the step before"""
    target: float
    """[m] rise the plan lands on (the previous one while the true one is unknown)"""
    known: bool
    """whether the true rise was known when it was planned"""
    gait: Gait | None
    """the planned step (None: blend the two periodic gaits)"""


class StepPlanner:
    """The references of a climb's steps, from its config and a gait library.

    Each decision has two halves: a plan (``plan_step``, ``plan_reveal``: library
    lookups or IPOPT solves, which the loop may run against a deadline) and the
    reference made from it (``step_reference``, ``reveal_reference``: instant). A plan
    asked with ``solve=False`` never optimizes: it is the fallback when a plan is late.
    """

    def __init__(self, config: ClimbConfig, library: GaitLibrary, walker=None):
        self.config, self.library = config, library
        self.failures: list[dict] = []
        """one record per plan that could not be had (kind, rises, reason)"""
        self.mass_estimate = None
        """the online estimate of the plant's mass scale whose
        :attr:`~fivelink.climb.mass_estimate.MassScaleEstimate.plan_scale` the plans
        are made on (None: the walker's own model)"""
        self.first_gait = gait_for_rise(library, config.rises[0], self.failures)
        """the periodic gait of the first rise (the controller is built on it)"""
        self._known_at_start = config.known_at_start(self.first_gait.duration)
        self._options = plan_options(self.first_gait)
        self.walker = walker or default_walker()
        self._to_full = stance_functions(self.walker)[1]
        self._last_reveals: dict[tuple[float, int], Gait] = {}
        """the last late-reveal step solved onto each (rise, reveal node) in real time:
        the next one's initial guess"""
        self._prebuilt_nodes: set[int] = set()
        """the reveal nodes whose NLPs were built (and compiled) before the climb"""
        self.speed_check_s: float | None = None
        """[s] the plan-speed check's wall time (None: no step is planned from a
        predicted state in this climb)"""
        if config.realtime and config.transition_gaits:
            self._build_plans()
            if config.replans:
                self.speed_check_s = self._check_plan_speed()
        if config.preview_s is not None and not self._known_at_start:
            # a preview that no late-reveal step can take is refused before the climb
            reveal_node(config.preview_s, self._options)

    def _build_plans(self) -> None:
        """Build the NLPs of the plans before the climb starts (the step's about 1 s,
        each reveal's 0.15-0.4 s), so that a plan's wall time inside the loop is its
        solve."""
        cfg, generated = self.config, self.config.plan_codegen
        options = plan_options(self.first_gait, True, generated, cfg.landing_window)
        step = step_plan_options(self.first_gait, fast=True, generated=generated)
        transition_problem(self.walker, step, REVEAL_RESET_WEIGHT, PLAN_HELD_TORQUE, True)
        if cfg.preview_s is None or self._known_at_start:
            return
        h = options.duration / (options.nodes - 1)
        at = options.duration - cfg.preview_s + cfg.last_reveal_deadline_s
        node = int(np.ceil(at / h - 1e-9))
        # the node after the deadline, a node later, and the earlier ones a walker late
        # on its reference reveals at
        lag = int(np.ceil(PREBUILT_LAG_S / h - 1e-9))
        nodes = set(range(node - lag, node + 2))
        if cfg.spacing > 0:
            nodes.add(reveal_node(cfg.preview_s, options))  # the candidates' node
        for n in sorted(nodes):
            if 1 <= n <= options.nodes - 3:
                reveal_problem(self.walker, options, n, REVEAL_RESET_WEIGHT, PLAN_HELD_TORQUE, True)
                self._prebuilt_nodes.add(n)

    def _check_plan_speed(self) -> float:
        """[s] the wall time of one step plan on this machine, before the climb: from
        the first gait's start state onto its own rise
        (:func:`~fivelink.gaits.problems.perturbed_step_plan`), on the NLP the climb's
        step plans use (stopped at the step deadline as
        they are); solved twice, the second timed (the first pays the solver's set-up,
        and leaves the climb's first plan without it). A warning when it takes more
        than :data:`SLOW_PLAN_SHARE` of the step deadline: the plans will then come in
        late (docs/robustness.md, "Real time on a slower machine")."""
        cfg, gait = self.config, self.first_gait
        options = step_plan_options(gait, fast=True, generated=cfg.plan_codegen)
        for _ in range(2):
            t0 = time.perf_counter()
            with solve_deadline(t0 + cfg.step_deadline_s):
                try:
                    perturbed_step_plan(self.walker, gait, gait, options, gait)
                except GaitError:
                    pass  # stopped at the deadline: its wall time says so
            wall = time.perf_counter() - t0
        if wall > SLOW_PLAN_SHARE * cfg.step_deadline_s:
            warnings.warn(
                f"a step plan took {wall:.3f} s on this machine before the climb, more "
                f"than {SLOW_PLAN_SHARE:g} of the step deadline ({cfg.step_deadline_s:g} "
                f"s), which also holds the prediction and the climb's harder plans: expect "
                f"late plans and the fallback steps (`fivelink bench --quick` has the plan "
                f"rows; --step-deadline and --reveal-deadline, or --planning offline)",
                stacklevel=3,
            )
        return wall

    def start_state(self) -> np.ndarray:
        """(14,) the walker's first state (stance frame): the first state of the first
        rise's gait, or of ``start_from``'s."""
        start_from = self.config.start_from
        if start_from is None:
            return self.first_gait.x[:, 0].copy()
        gait = gait_for_rise(self.library, start_from, self.failures)  # before the loop
        return gait.x[:, 0].copy()

    def first_start(self) -> tuple[np.ndarray, float] | None:
        """(state, shift 0) the first step is planned from with re-planning: the
        walker's first state, so that the first step too keeps the plan margins (the
        library's down gaits unload the stance toe to their 20 N minimum before the
        touchdown; a plant that lands a little late slips there); None without."""
        return (self.start_state(), 0.0) if self.config.replans else None

    # ------------------------------------------------------------ steps
    def plan_step(self, step: int, start=None, solve: bool = True) -> StepPlan:
        """The plan of step `step` from `start` ((state, shift), stance frame; None: the
        start of the previous rise's gait). Its rise known (or the one assumed): the
        planned step onto it; unknown yet: onto the assumed rise
        (:meth:`~fivelink.climb.config.ClimbConfig.assumed_rise`: the previous one,
        raised to a floor in real time) until the preview arrives."""
        rises = self.config.rises
        rise, previous = rises[step], rises[step - 1] if step > 0 else rises[step]
        assumed = self.config.assumed_rise(previous)
        known = self._known_at_start or step == 0 or abs(assumed - rise) < _SAME_RISE
        target = rise if known else assumed
        gait = self._planned(previous, target, start, solve)
        return StepPlan(step, previous, target, known, gait)

    def step_reference(self, plan: StepPlan, toe: np.ndarray, plan_s: float = 0.0):
        """The reference of a planned step with its stance toe at `toe` (world) [m]; a
        blend of the two periodic gaits where the plan has none."""
        toe = np.asarray(toe, dtype=float).copy()
        if plan.gait is not None:
            x_ref, u_ref = self._sampled(plan.gait, toe)
        else:
            x_prev, u_prev = self._sampled(self._gait(plan.previous), toe)
            x_new, u_new = self._sampled(self._gait(plan.target), toe)
            x_ref, u_ref = blend_references(x_prev, u_prev, x_new, u_new, self.config.dt, 0)
        ref = StepReference(
            x_ref, u_ref, toe, toe[1] + plan.target, plan.known, plan.gait, plan_start_s=plan_s
        )
        ref.reveal_sample = self._reveal_sample(ref)
        return ref

    def begin(
        self, step: int, toe: np.ndarray, start: tuple[np.ndarray, float] | None
    ) -> StepReference:
        """The reference of step `step` planned now: :meth:`plan_step`, then
        :meth:`step_reference` on the stance toe `toe` [m]."""
        t0 = time.perf_counter()
        plan = self.plan_step(step, start)
        return self.step_reference(plan, toe, time.perf_counter() - t0)

    def after_touchdown(self, step: int, plant, x: np.ndarray, ref: StepReference):
        """The reference of step `step`, planned at the plant's touchdown: from the
        walker's own state after the impact with re-planning, else from where the
        previous step's planned impact led."""
        start = self.measured_start(plant, x) if self.config.replans else ref.next_start()
        return self.begin(step, plant.stance_toe, start)

    # ------------------------------------------------------------ reveals
    def plan_reveal(self, ref: StepReference, rise: float, start=None, at_s=None):
        """The late-reveal step from the step being walked onto the stair of `rise`,
        its free part from `start` (14,, stance frame; None: the walked reference's
        state) at `at_s` [s] into the step (None: the preview's reveal node). None, with
        a warning, when it cannot be had."""
        if not self.config.transition_gaits or ref.gait is None:
            return None
        if self.config.spacing > 0:
            rises = self.candidate_rises(rise)
            plans = {r: self.plan_candidate(ref, r, start, at_s) for r in rises}
            return interpolated(plans, rise)
        return self.plan_candidate(ref, rise, start, at_s)

    def plan_candidate(self, ref: StepReference, rise: float, start=None, at_s=None):
        """The late-reveal step onto the stair of `rise` (as :meth:`plan_reveal`
        without candidates); None, with a warning, when it cannot be had, and None when
        the step walked has no planned step to go on from (a blend of two gaits)."""
        if ref.gait is None:
            return None
        preview = self.config.preview_s if at_s is None else self._options.duration - at_s
        try:
            node = reveal_node(preview, self._options)
            if self.config.realtime and node not in self._prebuilt_nodes:
                # built now, its NLP held the planner for 0.7-1.4 s: the plan late
                raise ConfigError(f"no reveal NLP was built for node {node} before the climb")
            warm = self._warm_key(rise, preview)
            gait = self.library.reveal(
                ref.gait,
                rise,
                preview,
                self.walker,
                start=start,
                shift=ref.shift_m,
                initial=self._last_reveals.get(warm),
                fast=self.config.realtime,
                # in real time the node's NLP was built (and compiled) before the climb
                generated=self.config.plan_codegen,
                landing_window=self.config.landing_window,
                **self._model(),
            )
            if warm is not None and gait.meta.get("reveal_node") == warm[1]:
                self._last_reveals[warm] = gait
            return gait
        except (GaitError, GaitLibraryError, ConfigError, StateError) as exc:
            warnings.warn(
                f"no late-reveal step {ref.gait.height:+.3f} -> {rise:+.3f} m ({exc}); "
                f"moving onto the periodic gait instead",
                stacklevel=3,
            )
            self._failed("reveal", ref.gait.height, rise, exc)
            return None

    def candidate_rises(self, rise: float | None = None) -> tuple[float, ...]:
        """The grid of candidate rises (the multiples of ``config.spacing`` within
        ``config.rise_bound``, else the library's range, and its ends), or the one or
        two around `rise`."""
        top = self.config.rise_bound or max(self.library.heights)
        spacing = self.config.spacing
        n = int(np.floor(top / spacing + 1e-9))
        # the range's ends too, so that every rise that may come is bracketed
        grid = sorted({round(k * spacing, 12) for k in range(-n, n + 1)} | {-top, top})
        if rise is None:
            return tuple(grid)
        below = [r for r in grid if r <= rise + _SAME_RISE] or [grid[0]]
        above = [r for r in grid if r >= rise - _SAME_RISE] or [grid[-1]]
        return tuple(sorted({below[-1], above[0]}))

    def reveal_reference(
        self, step: int, ref: StepReference, gait, k: int, restart_phase: bool, plan_s=0.0
    ) -> StepReference:
        """The reference once step `step`'s true rise is in, from sample k on: the
        late-reveal step `gait` (the walked step up to its reveal, then onto the true
        stair; the phase index restarting at the reveal with ``restart_phase``), or
        without one a move from the assumed gait onto the true one over the rest of the
        step ("blend"), or a jump to it at k with eq 17's preview ("switch")."""
        rise, toe = self.config.rises[step], ref.toe
        if gait is None:
            return self._unplanned_reveal(ref, rise, k)
        x_new, u_new = self._sampled(gait, toe)
        k_r = int(round(gait.meta["reveal_s"] / self.config.dt))
        x_mix = np.hstack([ref.x_ref[:, :k_r], x_new[:, k_r:]])
        u_mix = np.hstack([ref.u_ref[:, :k_r], u_new[:, k_r:]])
        return StepReference(
            x_mix,
            u_mix,
            toe,
            toe[1] + rise,
            True,
            gait,
            restart=False,
            phase_start=k_r if restart_phase else None,
            plan_start_s=ref.plan_start_s,
            plan_reveal_s=plan_s,
        )

    def reveal(
        self, step: int, ref: StepReference, k: int, measured: np.ndarray | None
    ) -> StepReference:
        """Step `step`'s true rise is known from sample k on, planned now: the
        late-reveal step from the reference's state at the reveal, or from `measured`
        (the walker's state, stance frame), or its fallbacks (:meth:`reveal_reference`)."""
        t0 = time.perf_counter()
        gait = self.plan_reveal(ref, self.config.rises[step], measured)
        return self.reveal_reference(
            step, ref, gait, k, measured is not None, time.perf_counter() - t0
        )

    # ------------------------------------------------------------ reveal nodes
    def reveal_node_sample(self) -> int:
        """Reference sample of the node a late reveal is planned from when planned at
        the reveal (the last node at or before T - preview)."""
        opts = self._options
        node = reveal_node(self.config.preview_s, opts)
        return int(round(node * opts.duration / (opts.nodes - 1) / self.config.dt))

    def walked_node_s(self, k_ref: int) -> float | None:
        """[s] the node a reveal planned from the walker's own state is planned at when
        the walker lags its reference by more than a node: the last node at or before
        its phase k_ref (reference sample), so that the walked past the plan keeps and
        the state it starts from agree (planned at the preview's node, a walker 0.2 s
        late had 0.2 s less to land than it had, its phase stuck at the node while it
        caught up, and it came down short of the riser); None on schedule (the
        preview's node)."""
        dt, opts = self.config.dt, self._options
        h = opts.duration / (opts.nodes - 1)
        node = int(np.floor(k_ref * dt / h + 1e-9))
        if node >= reveal_node(self.config.preview_s, opts):
            return None
        return max(node, 1) * h

    def first_node_after(self, k: int) -> tuple[float, int] | None:
        """(time [s], reference sample) of the first collocation node at or after
        reference sample k: where a reveal that takes effect then is planned from.
        None when the step has no node left for a late reveal."""
        dt, opts = self.config.dt, self._options
        h = opts.duration / (opts.nodes - 1)
        node = int(np.ceil(k * dt / h - 1e-9))
        if not 1 <= node <= opts.nodes - 3:
            return None
        return node * h, int(round(node * h / dt))

    # ------------------------------------------------------------ plans
    def _planned(self, previous: float, rise: float, start, solve: bool) -> Gait | None:
        """The planned step of rise `rise` after a step of rise `previous`: from `start`
        the step planned from that state; else, with transition gaits and a change of
        rise, the transition step; else the periodic gait. Without ``solve`` (the
        fallback of a late plan) the stored transition, else the blend of the stored
        ones around the two rises (:meth:`~fivelink.gaits.library.GaitLibrary.
        transition_guess`): a step that late reveals can be planned from, where the
        blend of the two periodic gaits (no planned step) left the reveal on its own
        fallback too. A plan that fails (IPOPT, or a stopped iterate too far from
        feasible) falls back on that blend as well, with a warning; None when none is
        stored around the rises."""
        config, lib = self.config, self.library
        changes = start is not None or abs(previous - rise) > _SAME_RISE
        if not (config.transition_gaits and changes):
            return self._gait(rise, solve)
        if not solve:
            return lib.transition_guess(previous, rise)
        if config.realtime and start is None:
            stored = lib.transition(previous, rise, solve=False)
            if stored is not None:
                return stored
            start = (lib.seed(previous).x[:, 0], 0.0)  # no exact T(a -> b) inside the loop
        try:
            if start is not None:
                state, shift = start
                return lib.transition_from(
                    state,
                    previous,
                    rise,
                    shift,
                    self.walker,
                    fast=self.config.realtime,
                    generated=self.config.plan_codegen,
                    **self._model(),
                )
            return lib.transition(previous, rise)
        except (GaitError, GaitLibraryError, StateError) as exc:
            # a failed plan falls back as a late one does: on a planned step, from
            # which the step's late reveal can still be planned
            guess = lib.transition_guess(previous, rise)
            instead = "the two periodic gaits'" if guess is None else "the stored steps'"
            warnings.warn(
                f"no transition step {previous:+.3f} -> {rise:+.3f} m ({exc}); "
                f"walking {instead} blend instead",
                stacklevel=3,
            )
            self._failed("step", previous, rise, exc)
            return guess

    def _unplanned_reveal(self, ref: StepReference, rise: float, k: int) -> StepReference:
        """The blend onto, or the eq 17 switch to, the true rise's periodic gait."""
        x_new, u_new = self._sampled(self._gait(rise), ref.toe)
        preview = None
        if self.config.transition == "blend":
            x_mix, u_mix = blend_references(ref.x_ref, ref.u_ref, x_new, u_new, self.config.dt, k)
        else:
            x_mix, u_mix = ref.x_ref.copy(), ref.u_ref.copy()
            x_mix[:, k:] = x_new[:, k:]
            u_mix[:, k:] = u_new[:, k:]
            preview = (k - 1, x_new[:, k] - ref.x_ref[:, k])
        return StepReference(
            x_mix, u_mix, ref.toe, ref.toe[1] + rise, True, restart=False, preview=preview
        )

    # ------------------------------------------------------------ helpers
    def _warm_key(self, rise: float, preview_s: float) -> tuple[float, int] | None:
        """Where a real-time reveal onto `rise` keeps its solution as the next one's
        initial guess (None: offline, where plans are solved from their own guess). The
        last solution onto the same stair from the same node is a closer start than the
        walked step blended onto the stair's gait: on seven reveals from one library
        gait's node to another's (onto -0.15 to +0.15 m) IPOPT took 6-9 iterations
        instead of 10-21, 0.04-0.06 s instead of 0.07-0.14 s, to the same costs."""
        if not self.config.realtime:
            return None
        return round(float(rise), 9), reveal_node(preview_s, self._options)

    def _model(self) -> dict:
        """The model a plan is made on: the walker's with the estimate's mass scale."""
        estimate = self.mass_estimate
        return {"mass_scale": 1.0 if estimate is None else estimate.plan_scale}

    def _gait(self, rise: float, solve: bool = True) -> Gait:
        """The periodic gait of a rise during the climb: never optimized inside a
        real-time loop (a rise off the library took 0.3-1.1 s there, holding the
        planner), the blend of the library gaits around it instead."""
        return gait_for_rise(self.library, rise, self.failures, solve and not self.config.realtime)

    def _failed(self, kind: str, before: float, after: float, exc: Exception) -> None:
        self.failures.append(
            {"kind": kind, "from_m": before, "to_m": after, "reason": str(exc).splitlines()[0]}
        )

    def _sampled(self, gait: Gait, toe: np.ndarray):
        x_ref, u_ref = gait.sample(self.config.dt)
        return rebase_reference(x_ref, toe), u_ref

    def _reveal_sample(self, ref: StepReference) -> int | None:
        """Sample of the step at which its true rise becomes known (None: known)."""
        config = self.config
        if config.preview_s is None or ref.known:
            return None
        return max(1, ref.samples - int(round(config.preview_s / config.dt)))

    @staticmethod
    def measured_start(plant, x: np.ndarray) -> tuple[np.ndarray, float]:
        """The walker's state after the impact in the stance frame, and how far [m] its
        stance toe stands past the point it was meant to land on."""
        planned = plant.staircase.landing_point(plant.step_index - 1)[0]
        return stance_frame(x, plant.stance_toe), float(plant.stance_toe[0] - planned)
