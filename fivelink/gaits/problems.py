"""The gait NLPs: the periodic gait, the transition step T(a -> b), the late-reveal step.

Each is :class:`~fivelink.gaits.collocation.StepNLP` with its own parameters and
boundary conditions, built once per walker and options (about 1 s) and solved many
times (the problem objects are kept for the life of the process):

- :class:`GaitProblem`: the periodic step of a stair rise (a parameter); its impact,
  relabel and re-basing lead back to its own start.
- :class:`TransitionProblem`: from the start x_0(a) of one gait (or a given state) onto
  the stair of rise b, its impact leading to x_0(b) (exactly, or with the reset error
  weighted in the cost).
- :class:`RevealProblem`: the transition with everything before the reveal fixed to
  the walked past and a free remaining duration (perception preview).
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np

from .. import limits
from ..checks import number, positive
from ..errors import ConfigError, StateError
from ..robot.coordinates import NQ, NU, NX, reset_map
from .bezier import fit_bezier
from .collocation import Rows, StepNLP
from .gait import Gait, GaitOptions, blend_gaits
from .ipopt_settings import STEP_PLAN_WARM_START_OPTIONS, WARM_START_OPTIONS

__all__ = [
    "GaitProblem",
    "TransitionProblem",
    "RevealProblem",
    "gait_problem",
    "transition_problem",
    "reveal_problem",
    "optimize_gait",
    "optimize_transition",
    "optimize_reveal",
    "transition_options",
    "plan_options",
    "step_plan_options",
    "PLAN_STEP_NODES",
    "transition_guess",
    "reveal_node",
    "cold_start_guess",
    "REVEAL_RESET_WEIGHT",
    "REVEAL_TAIL_SCALE",
    "TRANSITION_EXTRA_DEGREE",
    "PLAN_HELD_TORQUE",
    "PLAN_TOL",
    "PLAN_MAX_ITER",
    "PLAN_ACCEPT_VIOLATION",
]

# ------------------------------------------------------------------ cold start
# Start of a 0.75 m step on flat ground: torso pitch, stance hip and knee, swing hip and
# knee [rad] (stance leg ahead of the hip, swing leg behind).
_START_ANGLES = np.array([0.12, 2.17, 0.50, 3.09, 0.71])
_SWING_KNEE_LIFT = 0.6  # extra swing-knee bend at mid-step in the guess [rad]


def _pose_on_toe(walker, angles: np.ndarray) -> np.ndarray:
    """q (7,) with the given pitch and joint angles (5,) and the stance toe at the origin."""
    q = np.concatenate([[0.0, 0.0], angles])
    q[:2] -= np.array(walker.p_stance(q)).ravel()
    return q


def cold_start_guess(walker, height: float = 0.0, options: GaitOptions | None = None) -> Gait:
    """An initial guess that needs no stored gait: the actuated joints move linearly
    from a start pose to its mirror image (legs swapped), the swing knee bends by up to
    0.6 rad more at mid-step, the pitch stays constant, the base follows from the pinned
    stance toe; velocities and accelerations by differentiation, torques zero."""
    opt = options or GaitOptions()
    nodes, T = opt.nodes, opt.duration
    s_all = np.linspace(0.0, 1.0, 2 * nodes - 1)  # nodes and midpoints
    start = _START_ANGLES[1:]
    end = start[[2, 3, 0, 1]]
    joints = start[:, None] * (1 - s_all) + end[:, None] * s_all
    joints[3] += _SWING_KNEE_LIFT * np.sin(np.pi * s_all)
    pitch = _START_ANGLES[0]
    q = np.array([_pose_on_toe(walker, np.r_[pitch, j]) for j in joints.T]).T
    t_all = s_all * T
    dq = np.gradient(q, t_all, axis=1)
    ddq = np.gradient(dq, t_all, axis=1)
    x_all = np.vstack([q, dq])
    return Gait(
        height=height,
        t=t_all[::2],
        x=x_all[:, ::2],
        u=np.zeros((NU, nodes)),
        x_mid=x_all[:, 1::2],
        u_mid=np.zeros((NU, nodes - 1)),
        dx=np.vstack([dq, ddq])[:, ::2],
        lam=np.zeros((2, nodes)),
        bezier=fit_bezier(joints, s_all, opt.bezier_degree),
        meta={"status": "cold start guess"},
    )


class GaitProblem(StepNLP):
    """The periodic gait NLP for one walker and one set of options, built once;
    :meth:`solve` takes the stair height as a parameter (the rise behind the stance
    stair and the rise ahead are both the height, and the reset map must send the
    touchdown state to the step's own start state)."""

    _name = "gait"

    def _parameters(self, v: dict) -> tuple:
        height = ca.SX.sym("h")
        return height, height, height, v["x"][:, 0], 0.0

    def _start_rows(self, X, rows: Rows) -> None:
        q0, dq0 = X[:NQ, 0], X[NQ:, 0]
        rows.equal(self.walker.p_stance(q0))
        rows.equal(ca.mtimes(self.walker.J(q0), dq0))

    def solve(self, height: float, initial: Gait | None = None) -> Gait:
        """Optimal gait for stair rise `height` [m] from the initial guess `initial`
        (None: :func:`cold_start_guess`). Raises GaitError when IPOPT fails."""
        height = float(height)
        if not math.isfinite(height):
            raise StateError(f"stair height must be finite, got {height}")
        if initial is None:
            initial = cold_start_guess(self.walker, height, self.options)
        w, meta = self._run(
            self.initial_vector(initial),
            height,
            (self._lbw, self._ubw),
            f"gait optimization for stair height {height:+.3f} m",
        )
        return self._gait(height, w, meta)


class TransitionProblem(StepNLP):
    """The NLP of a transition step T(a -> b) for one walker and one set of options,
    built once; :meth:`solve` takes the periodic gaits of the rises a and b.

    The step starts at x_0(a), the start state of the periodic gait of rise a: the
    first node is fixed by its variable bounds (IPOPT takes fixed variables out of the
    problem, so it starts there exactly; the stance toe is then pinned by x_0(a)
    itself). The swing toe starts at (-L, -a), the stair behind the stance stair has
    its top at -a, the next stair at b, and the swing toe lands on it at (L, b). The
    touchdown state, through the impact, the relabel and the re-basing, must equal
    x_0(b), the start state of the periodic gait of rise b. Every other row is the
    periodic gait's. NLP parameters: [a, b, x_0(b) (14)]; for a = b the periodic gait of
    a is feasible and optimal (the periodic NLP with its start fixed at its optimum).
    """

    _name = "transition"
    _what = "transition gait"
    _warm_start_options = STEP_PLAN_WARM_START_OPTIONS

    def __init__(
        self,
        walker,
        options: GaitOptions | None = None,
        reset_weight: float | None = None,
        held_torque: bool = False,
        warm_start: bool = False,
    ):
        if reset_weight is not None and not reset_weight > 0:
            raise ConfigError(f"reset weight must be > 0 or None, got {reset_weight}")
        self._reset_weight = reset_weight
        self._held_torque = bool(held_torque)
        self._warm_start = bool(warm_start)
        super().__init__(walker, options)

    def _guess(self, before: Gait, after: Gait) -> Gait:
        return transition_guess(before, after)

    def _parameters(self, v: dict) -> tuple:
        params = ca.SX.sym("p", 3 + NX)
        return params, params[0], params[1], params[3:], params[2]

    def _start_rows(self, X, rows: Rows) -> None:
        """None: the bounds fix the whole initial node."""

    def solve(
        self,
        before: Gait,
        after: Gait,
        initial: Gait | None = None,
        start: np.ndarray | None = None,
        shift: float | None = None,
        mass_scale: float = 1.0,
    ) -> Gait:
        """The step from the gait `before` (rise a; this step starts at its start state,
        or at `start` (14,) when given, e.g. the walker's own state after an impact) to
        the periodic gait `after` (rise b; this step's impact leads to its start state),
        from the initial guess `initial` (None: :meth:`_guess`). `shift` [m]: how far
        the stance toe stands past its planned landing point (the step then lands at
        L - shift, on the planned point; None: :meth:`_shift`). `mass_scale`: the step
        is planned on the walker with its mass matrix scaled by it (an estimate of the
        plant's; ``meta["mass_scale"]``). The result has height b,
        meta["from_height"] = a, meta["to_height"] = b, meta["shift_m"] = shift.
        Raises GaitError when IPOPT fails."""
        # on this problem's grid (a walked plan, or the library's gaits for a coarse plan)
        before, after = before.on_grid(self.options.nodes), after.on_grid(self.options.nodes)
        shift = self._shift(before) if shift is None else float(shift)
        if not (math.isfinite(shift) and abs(shift) < self.options.nose_setback):
            raise StateError(
                f"shift {shift} m: the stance toe must stand within the nose setback "
                f"({self.options.nose_setback} m) of its planned landing point"
            )
        if "from_height" in after.meta:
            raise StateError(
                f"after must be a periodic gait; got the step "
                f"{after.meta['from_height']:+.3f} -> {after.meta['to_height']:+.3f} m"
            )
        a, b = before.height, after.height
        x_target = after.x[:, 0]
        if initial is None:
            initial = self._guess(before, after)
        lbw, ubw = self._fixed_bounds(before)
        first = self._blocks["x"][0] + NX * self._free  # the first free node's state
        if start is not None:
            start = np.asarray(start, dtype=float)
            if start.shape != (NX,) or not np.all(np.isfinite(start)):
                raise StateError(f"start must be a finite state of shape ({NX},), got {start}")
            lbw[first : first + NX] = ubw[first : first + NX] = start
        x_start = lbw[first : first + NX].copy()
        mass_scale = positive(mass_scale, "mass_scale", "1", ConfigError)
        w, meta = self._run(
            self.initial_vector(initial),
            np.r_[a, b, shift, x_target],
            (lbw, ubw),
            f"{self._what} from stair height {a:+.3f} m to {b:+.3f} m",
            mass_scale,
        )
        meta.update(from_height=a, to_height=b, shift_m=float(shift))
        gait = self._gait(b, w, meta, target=x_target)
        gait.meta["start_error"] = float(np.abs(gait.x[:, self._free] - x_start).max())
        gait.meta["reset_state"] = reset_map(self.walker, gait.x[:, -1])[0].tolist()
        self._finish(gait, before)
        return gait

    def _shift(self, before: Gait) -> float:
        """The stance toe's offset [m] when none is given: a transition starts on its
        planned landing point."""
        return 0.0

    def _finish(self, gait: Gait, before: Gait) -> None:
        """Figures of the solved step that only this kind of step has."""


REVEAL_RESET_WEIGHT = 100.0
"""Weight of the squared reset error (rad, rad/s) in a late-reveal step's cost."""
REVEAL_TAIL_SCALE = (0.5, 2.0)
"""Bounds of a late-reveal step's duration after the reveal, in multiples of the
assumed gait's rest of the step (0.15-0.6 s for a reveal 0.3 s before touchdown)."""


class RevealProblem(TransitionProblem):
    """The NLP of a late-reveal step: the walker has walked the periodic gait of rise a
    up to node `node` (time t_r = node T / K) when it learns that the stair it steps
    onto has rise b. Everything up to t_r is fixed to the gait of a by the variable
    bounds (nodes before `node` with their torques, accelerations and forces, the
    intervals before it, and the state at `node`); from t_r on it is the transition
    step's NLP: its rows at the free nodes and intervals, the swing toe over the
    stairs of rises a (behind) and b (ahead), touchdown on b, and the impact leading to
    x_0(b). The joints follow Bezier polynomials in the phase s = (t - t_r) / (T - t_r)
    of the free part (``meta["bezier_start_s"] = t_r``); the cost is the whole step's
    (the fixed part adds a constant). The free part's duration is a decision variable
    (:data:`REVEAL_TAIL_SCALE`): a walker that learns late of a lower stair may take
    longer to come down to it, so the step ends at t_r plus that duration and its node
    times are not uniform.

    By default the reset error enters the cost with `reset_weight` (the exact reset is
    mostly infeasible in the time left: docs/decisions.md), so the walker starts its
    next step near, not at, x_0(b); ``meta["reset_error"]`` says how near.
    ``reset_weight=None``: the exact reset."""

    _name = "reveal"
    _what = "late-reveal step"
    _warm_start_options = WARM_START_OPTIONS  # not a step plan's slack push

    def __init__(
        self,
        walker,
        options: GaitOptions | None = None,
        node: int = 1,
        reset_weight: float | None = REVEAL_RESET_WEIGHT,
        held_torque: bool = False,
        warm_start: bool = False,
    ):
        K = (options or GaitOptions()).nodes - 1
        if not 1 <= node <= K - 2:
            raise ConfigError(f"reveal node must be in [1, {K - 2}] (K = {K}), got {node}")
        self._free = int(node)
        rest = (options or GaitOptions()).duration * (K - node) / K
        self._tail_range = (REVEAL_TAIL_SCALE[0] * rest, REVEAL_TAIL_SCALE[1] * rest)
        super().__init__(walker, options, reset_weight, held_torque, warm_start)

    def _guess(self, before: Gait, after: Gait) -> Gait:
        """The gait of a up to the reveal, then moving linearly in the phase onto the
        gait of b at touchdown."""
        s_r = self._free / (self.options.nodes - 1)
        return blend_gaits(before, after, lambda s: np.clip((s - s_r) / (1 - s_r), 0.0, 1.0))

    def _shift(self, before: Gait) -> float:
        """A late-reveal step goes on from the walked step, with its shift."""
        return before.meta.get("shift_m", 0.0)

    def _finish(self, gait: Gait, before: Gait) -> None:
        """meta["reveal_s"] = t_r, and meta["past_error"], the largest deviation from
        `before` before the reveal (the walked past is fixed: 0 up to round-off)."""
        f = self._free
        past = np.abs(gait.x[:, :f] - before.x[:, :f]).max()
        gait.meta.update(reveal_s=self._bezier_start(), past_error=float(past))


_PROBLEMS: dict = {}


def _problem(cls, walker, options: GaitOptions | None, *args):
    options = options or GaitOptions()
    key = (cls, id(walker), options, *args)
    problem = _PROBLEMS.get(key)
    if problem is None or problem.walker is not walker:
        problem = _PROBLEMS[key] = cls(walker, options, *args)
    return problem


def gait_problem(walker, options: GaitOptions | None = None) -> GaitProblem:
    """The :class:`GaitProblem` of this walker and these options, built on first use
    and kept for the life of the process."""
    return _problem(GaitProblem, walker, options)


def transition_problem(
    walker,
    options: GaitOptions | None = None,
    reset_weight: float | None = None,
    held_torque: bool = False,
    warm_start: bool = False,
) -> TransitionProblem:
    """The :class:`TransitionProblem` of this walker, these options, this reset weight
    (None: exact reset), held-torque rows and IPOPT warm start (for plans against a
    deadline), built on first use and kept for the life of the process."""
    args = (reset_weight, bool(held_torque), bool(warm_start))
    return _problem(TransitionProblem, walker, options, *args)


def optimize_gait(
    walker,
    height: float,
    *,
    nodes: int = 21,
    duration: float = 1.0,
    bezier_degree: int = 5,
    initial: Gait | None = None,
    **options,
) -> Gait:
    """Optimal periodic step for stair rise `height` [m] (> 0 up, < 0 down, 0 flat).

    `initial`: the initial guess (a Gait on any grid, e.g. the solution for a nearby
    height), None for :func:`cold_start_guess`. Further keyword arguments are
    :class:`GaitOptions` fields. Raises :class:`~fivelink.errors.GaitError` with
    IPOPT's status when the optimization fails.
    """
    opts = GaitOptions(nodes=nodes, duration=duration, bezier_degree=bezier_degree, **options)
    return gait_problem(walker, opts).solve(height, initial)


TRANSITION_EXTRA_DEGREE = 2
"""Bezier degree a transition step adds to its periodic gaits'. A periodic step chooses
its start; a transition's start is fixed (positions and rates), which takes two of
each joint polynomial's coefficients, and its end is fixed by the next gait's start
through the impact, which takes two more: with degree 5 the up-to-landing transitions
(0.10 -> 0 m, 0.10 -> -0.05 m) are infeasible, with degree 7 every pair tried solves."""


PLAN_HELD_TORQUE = True
"""Steps planned during a climb keep the new stance toe's force in the design cone
under the touchdown torque held through the impact (see :class:`TransitionProblem`)."""


LANDING_WEIGHT = 1000.0
"""weight of the squared landing offset [m] in a plan's cost when it has a landing
window: 2.5 at 5 cm, against costs of 1-25 for the late reveals at 0.2 s; a reveal
onto a stair up after one down then lands at the window's near end, the others within
5-36 mm of the planned point (0.2 s preview, from the library gaits' states)"""


PLAN_TOL = 1e-6
"""IPOPT tolerance of a plan made against a deadline (the library's 1e-10 is for
reproducible builds; a controller tracks the plan, so 1e-6 on the dynamics defects is
far below what it can see)"""
PLAN_MAX_ITER = 150
"""iteration cap of a plan made against a deadline (warm-started plans take 15-60)"""
PLAN_ACCEPT_VIOLATION = 1e-2
"""largest row violation of a plan stopped at its deadline that is still applied: 10 mm
of stair clearance or touchdown position (against the plans' 30 mm riser and tread
clearances), 10 mrad (10 mrad/s) of collocation defect, 0.01 N m of dynamics residual,
0.01 body weights (3 N) of contact rows (against the plans' 100 N force margin): an
order below the tracking errors the controller corrects in a climb (0.03-0.3 m or rad
at most per step), and far nearer a solution than the fallback that takes its place (a
blend of stored steps). Nearly every stopped plan that failed was held by its dynamics
or collocation rows (102 of 115 in a real-time campaign of the tuning seeds 0-19); 20
of the 115 were within 1e-2, 1 within 1e-3"""
STEP_DEADLINE_S = 0.20
"""[s] default deadline of a whole step's plan in a real-time climb"""
REVEAL_DEADLINE_S = 0.10
"""[s] default deadline of a late reveal's plan in a real-time climb"""
LAST_REVEAL_DEADLINE_S = 0.15
"""[s] default deadline of the late reveal planned once the rise is known in a real-time
climb. It has no plan after it, and the blend it falls back on follows no dynamics. With
noise 0.1, side by side: 0.15 s for every reveal plan left 1 of these reveals failed
against 3 at 0.10 s, but 103 candidate batches failed against 12 (tuning seeds
1000-1019), so the candidates keep REVEAL_DEADLINE_S; 0.15 s for this one alone left 0
failed against 3 (seeds 1020-1039, about 412 reveals)"""
PREDICTION_ERROR = np.r_[np.zeros(9), 0.05, -0.05, 0.0, 0.05, 0.0]
"""(14,) what a step plan's start state is moved by in a real-time climb's plan-speed
check and the bench's plan rows (joint rates off by 0.05 rad/s, as a prediction's
error is)"""
PREDICTION_SHIFT_M = 0.005
"""[m] how far past its planned point the stance toe stands in those plans"""


PLAN_STEP_NODES = 11
"""collocation nodes of a whole step planned against a deadline (the library's 21 halve
its time per IPOPT iteration; a late reveal keeps the walked step's grid)"""


def step_plan_options(after: Gait, fast: bool = False, generated: bool = False) -> GaitOptions:
    """:func:`plan_options` of a whole step planned during a climb; with ``fast`` on
    :data:`PLAN_STEP_NODES` nodes."""
    options = plan_options(after, fast, generated)
    return replace(options, nodes=PLAN_STEP_NODES) if fast else options


def plan_options(
    after: Gait, fast: bool = False, generated: bool = False, landing_window: float = 0.0
) -> GaitOptions:
    """Options of a step planned during a climb towards the gait `after`: its
    transition options with the plan's contact margins (:data:`~fivelink.limits.MU_PLAN`,
    :data:`~fivelink.limits.NORMAL_FORCE_MIN_PLAN`) and swing-toe clearance above the
    tread it leaves (:data:`~fivelink.limits.TREAD_CLEARANCE_PLAN`), against the model's
    errors and the plant's; with
    ``fast``, the tolerance, iteration cap and Hessian (no stair-check curvature) of a
    plan made against a deadline, and its iterate accepted when the deadline
    (:func:`~fivelink.gaits.deadline.solve_deadline`) stops it within
    :data:`PLAN_ACCEPT_VIOLATION`. ``generated``: its NLP's functions from generated C
    (:attr:`~fivelink.gaits.gait.GaitOptions.generated`). `landing_window` [m]: how far
    from its planned landing point the step may come down (with
    :data:`LANDING_WEIGHT`; 0: on it)."""
    options = replace(
        transition_options(after),
        landing_window=landing_window,
        landing_weight=LANDING_WEIGHT if landing_window > 0 else 0.0,
        mu_design=limits.MU_PLAN,
        normal_force_min=limits.NORMAL_FORCE_MIN_PLAN,
        tread_clearance=limits.TREAD_CLEARANCE_PLAN,
        generated=bool(generated),
    )
    if not fast:
        return options
    return replace(
        options,
        tol=PLAN_TOL,
        max_iter=PLAN_MAX_ITER,
        stair_curvature=False,
        accept_violation=PLAN_ACCEPT_VIOLATION,
    )


def transition_options(gait: Gait) -> GaitOptions:
    """The options of a transition step between gaits built like `gait`: its own
    options with :data:`TRANSITION_EXTRA_DEGREE` more Bezier degree."""
    known = {f for f in GaitOptions.__dataclass_fields__}
    stored = {k: v for k, v in gait.meta.get("options", {}).items() if k in known}
    base = GaitOptions(**stored)
    return replace(base, bezier_degree=base.bezier_degree + TRANSITION_EXTRA_DEGREE)


def optimize_transition(
    walker,
    before: Gait,
    after: Gait,
    *,
    initial: Gait | None = None,
    options: GaitOptions | None = None,
    start: np.ndarray | None = None,
    shift: float = 0.0,
    reset_weight: float | None = None,
    held_torque: bool = False,
    warm_start: bool = False,
    mass_scale: float = 1.0,
) -> Gait:
    """Optimal transition step T(a -> b) from the periodic gait `before` (rise a) to the
    periodic gait `after` (rise b): starts at before's start state (or at the state
    `start`, with the stance toe `shift` [m] past its planned landing point), lands on
    the stair of rise b, and its impact leads to after's start state (see
    :class:`TransitionProblem`). A shift changes the step length, which the joint
    angles of after's start fix: such a step needs a `reset_weight` (the reset error
    in the cost) to be feasible. `initial`: the initial guess, None for
    :func:`transition_guess`; `options`: None for :func:`transition_options` of
    `after`; `mass_scale`: the walker's mass matrix scaled by it. Raises
    :class:`~fivelink.errors.GaitError` with IPOPT's status when the optimization
    fails."""
    options = options or transition_options(after)
    problem = transition_problem(walker, options, reset_weight, held_torque, warm_start)
    return problem.solve(before, after, initial, start, shift, mass_scale)


def perturbed_step_plan(walker, before: Gait, after: Gait, options: GaitOptions, initial: Gait):
    """A whole step planned as a real-time climb plans one, on fixed terms: from
    before's start state moved by :data:`PREDICTION_ERROR`, the toe
    :data:`PREDICTION_SHIFT_M` past its planned point, onto `after`, from `initial`, on
    the plans' NLP (`options`; the held-torque rows and IPOPT's warm start). The
    plan-speed check of a climb and the bench's plan rows time it. Raises GaitError as
    :func:`optimize_transition`."""
    return optimize_transition(
        walker,
        before,
        after,
        initial=initial,
        options=options,
        start=before.x[:, 0] + PREDICTION_ERROR,
        shift=PREDICTION_SHIFT_M,
        reset_weight=REVEAL_RESET_WEIGHT,
        held_torque=PLAN_HELD_TORQUE,
        warm_start=True,
    )


def transition_guess(before: Gait, after: Gait) -> Gait:
    """The initial guess of a transition T(a -> b): the gait of rise a at its start,
    moving linearly in the phase onto the gait of rise b at touchdown."""
    return blend_gaits(before, after, lambda s: s)


def reveal_node(preview_s: float, options: GaitOptions) -> int:
    """The node of a late-reveal step whose rise becomes known `preview_s` [s] before
    the step's planned end: the last node at or before T - preview_s (the walker has
    followed the assumed gait at least that far). Raises ConfigError when that leaves
    fewer than two intervals after it or no node before it (preview >= T is not a late
    reveal: the rise is known at the start, a transition step)."""
    K, T = options.nodes - 1, options.duration
    valid = f"a late reveal needs a preview in [{2 * T / K:g}, {T - T / K:g}] s for {K} "
    valid += f"intervals of {T / K:g} s"
    preview = number(preview_s)
    if not math.isfinite(preview):
        raise ConfigError(f"the preview is {preview_s!r}; {valid}")
    node = math.floor((T - preview) / (T / K) + 1e-9)
    if not 1 <= node <= K - 2:
        raise ConfigError(f"a preview of {preview:g} s puts the reveal at node {node}; {valid}")
    return node


def reveal_problem(
    walker,
    options: GaitOptions,
    node: int,
    reset_weight: float | None = REVEAL_RESET_WEIGHT,
    held_torque: bool = False,
    warm_start: bool = False,
) -> RevealProblem:
    """The :class:`RevealProblem` of this walker, these options, this reveal node,
    reset weight, held-torque rows and IPOPT warm start, built on first use and kept
    for the life of the process."""
    args = (int(node), reset_weight, bool(held_torque), bool(warm_start))
    return _problem(RevealProblem, walker, options, *args)


def optimize_reveal(
    walker,
    before: Gait,
    after: Gait,
    preview_s: float,
    *,
    initial: Gait | None = None,
    options: GaitOptions | None = None,
    reset_weight: float | None = REVEAL_RESET_WEIGHT,
    start: np.ndarray | None = None,
    held_torque: bool = False,
    warm_start: bool = False,
    shift: float | None = None,
    mass_scale: float = 1.0,
) -> Gait:
    """Optimal late-reveal step (see :class:`RevealProblem`): the periodic gait
    `before` (rise a) walked until the rise b of `after` becomes known, `preview_s` [s]
    before the planned touchdown (at :func:`reveal_node`), then onto the stair of rise b
    with the impact leading to the start of `after`. `options`: None for
    :func:`transition_options` of `after`. `start`: the state at the reveal when it is
    not before's (the walker's own). `shift` [m]: the stance toe's distance past its
    planned landing point (None: before's ``meta["shift_m"]``); `mass_scale`: the
    walker's mass matrix scaled by it. Raises GaitError when IPOPT fails, ConfigError
    for a preview that is not a late reveal."""
    options = options or transition_options(after)
    node = reveal_node(preview_s, options)
    problem = reveal_problem(walker, options, node, reset_weight, held_torque, warm_start)
    return problem.solve(before, after, initial, start, shift, mass_scale)
