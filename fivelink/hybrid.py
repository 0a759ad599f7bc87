"""The walker as a hybrid system on a staircase: single stance, touchdown, impact, relabel.

:class:`Staircase` is the world: the ground behind the start, the start tread and the
steps, each a vertical riser and a flat tread. :class:`HybridPlant` is the true walker
on it, a plant for :func:`nmpc.simulate` (attributes ``dt``, ``nx``, ``nu``; methods
``applied_input`` and ``step``) that integrates through impacts.

Geometry (world frame, x forward, z up; the gait library's geometry with step length
L = 0.75 m and nose setback s = 0.15 m, :class:`~fivelink.gait.GaitOptions`):

- The walker starts with its stance toe at (0, 0) on the *start tread*, which runs from
  the *start riser* at x = -s to the riser of step 0 at ``first_x`` (default L - s =
  0.60 m) and has its top at z = 0. Behind the start riser (x < -s) lies the *ground
  behind*, at z = -``start_rise`` (default: minus the rise of step 0), where the swing
  toe of a gait's initial state stands: a gait of rise h starts with its swing toe at
  (-L, -h) relative to the stance toe.
- Step i (0, 1, ...) has a riser at x = ``riser_x(i)`` (riser 0 at ``first_x``, riser
  i + 1 one tread further, ``riser_x(i) + tread_i``) and a tread from there to the next
  riser at height z_i = rise_0 + ... + rise_i. Beyond the last riser the last tread
  runs on for ever (the landing of :mod:`fivelink.viz`).
- The landing point of step i is s past its riser: ``(riser_x(i) + s, z_i)``. With
  treads of L this puts every landing point L after the previous one and every riser
  s before it, as the gait optimizer modelled them (previous riser at -s, next riser
  at L - s relative to the stance toe). Past the last step the landing points go on
  along the landing, L apart.
- The surface height is piecewise constant; a riser at x_r is vertical, and the
  surface at x = x_r itself is the tread past it.

Hybrid plant: the state x = [q, dq] (14,) is in the walker's coordinates with the stance
leg labelled "right" and in the world frame (base x, z absolute). ``step(x, u)``
integrates one control period by RK4 substeps. After every substep the swing toe
p_sw = (x_sw, z_sw) is compared with the stairs:

- Crossing a riser, the toe must be at or above the riser's top (the higher of the two
  treads); otherwise it ran into the riser ("swing toe hit riser").
- The guard is g = z_sw - surface(x_sw). A touchdown is a substep in which g goes from
  > 0 to <= 0 (the toe reaches a tread from above, moving down) once the touchdown is
  *armed*: the swing toe has risen more than ``arm_rise`` above its height at the start
  of the stance, or the stance has lasted ``arm_time``, and it is above the surface.
  Before that (the start of a step, the swing toe still on its tread), the toe may
  graze its tread down to ``penetration_tol`` below it.
- The touchdown time is located inside the substep by Brent's method on RK4 steps of
  variable length from the substep's start (to ``EVENT_TIME_TOL`` = 1e-12 s); the state
  there is x_minus. The plant's impact map (rigid impact, then relabel: the new stance
  is "right") gives x_plus, the rest of the period is integrated from x_plus with the
  input relabelled (:func:`relabel_input`: the same physical motors now drive the other
  coordinates), and the plant's stance toe, stance-leg flag and step index move on.

Failures (:class:`Failure`, :data:`FAILURE_CAUSES`) stop the plant: it keeps returning
the state at the failure. Thresholds are :class:`FailureLimits`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.optimize

from .errors import StateError
from .gait import GaitOptions

__all__ = [
    "FAILURE_CAUSES",
    "Failure",
    "FailureLimits",
    "HybridPlant",
    "Staircase",
    "Touchdown",
    "physical_q",
    "rebase_reference",
    "relabel_input",
    "stance_frame",
]

_GAIT_GEOMETRY = GaitOptions()
STEP_LENGTH = _GAIT_GEOMETRY.step_length
"""[m] step length L of the library's gaits"""
NOSE_SETBACK = _GAIT_GEOMETRY.nose_setback
"""[m] distance s from a riser to the landing point past it"""

NQ = 7
NX = 14
NU = 4
EVENT_TIME_TOL = 1e-12
"""[s] tolerance of the touchdown time inside a substep"""
_TIME_EPS = 1e-12  # [s] a remainder of a period shorter than this is not integrated
_STANCE_TOE_TOL = 1e-3  # [m] larger gaps between x and the plant's stance toe: wrong frame

FAILURE_CAUSES = (
    "torso pitch",
    "stance toe lift-off",
    "stance toe slip",
    "swing toe hit riser",
    "swing toe in stair",
    "wrong tread",
    "trailing toe not lifting",
    "impulse not compressive",
    "impact slip",
    "new stance toe moving",
    "state not finite",
    "input not finite",
)
"""Every :attr:`Failure.cause` the plant reports."""


def _finite(value, name: str, unit: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number):
        raise StateError(f"{name} is {value!r}; it must be a finite number [{unit}]")
    return number


def _positive(value, name: str, unit: str) -> float:
    number = _finite(value, name, unit)
    if number <= 0:
        raise StateError(f"{name} is {value!r}; it must be > 0 [{unit}]")
    return number


# ============================================================================ staircase
@dataclass(frozen=True)
class Staircase:
    """Steps of (rise [m], tread [m]) in front of the start tread (see the module
    docstring for the exact geometry); flat ground is rise 0.

    Built directly or with :meth:`from_rises`. Invalid values raise
    :class:`~fivelink.errors.StateError` naming them.
    """

    steps: tuple[tuple[float, float], ...]
    """(rise [m] above the previous tread, tread length [m] > 0) of each step"""
    first_x: float = STEP_LENGTH - NOSE_SETBACK
    """[m] x of step 0's riser (> 0: the stance toe at x = 0 is on the start tread)"""
    nose_setback: float = NOSE_SETBACK
    """[m] from each riser to the landing point past it; the start riser is at -this"""
    start_rise: float | None = None
    """[m] rise of the start tread above the ground behind it; None: step 0's rise"""
    step_length: float = STEP_LENGTH
    """[m] spacing of the landing points past the last step"""

    def __post_init__(self) -> None:
        try:
            rows = [tuple(step) for step in self.steps]
        except TypeError:
            raise StateError(
                f"steps is {self.steps!r}; expected a sequence of (rise [m], tread [m])"
            ) from None
        if not rows:
            raise StateError("a staircase needs at least one step (rise [m], tread [m])")
        steps = []
        for i, row in enumerate(rows):
            if len(row) != 2:
                raise StateError(f"steps[{i}] = {row!r}; each step is (rise [m], tread [m])")
            rise = _finite(row[0], f"steps[{i}] rise", "m")
            tread = _positive(row[1], f"steps[{i}] tread", "m")
            steps.append((rise, tread))
        object.__setattr__(self, "steps", tuple(steps))
        setback = _finite(self.nose_setback, "nose_setback", "m")
        if setback < 0:
            raise StateError(f"nose_setback is {self.nose_setback!r}; it must be >= 0 [m]")
        short = [i for i, (_, tread) in enumerate(steps) if tread <= setback]
        if short:
            i = short[0]
            raise StateError(
                f"steps[{i}] tread {steps[i][1]:g} m is not longer than the nose setback "
                f"{setback:g} m: its landing point would lie past its end"
            )
        object.__setattr__(self, "nose_setback", setback)
        object.__setattr__(self, "first_x", _positive(self.first_x, "first_x", "m"))
        object.__setattr__(self, "step_length", _positive(self.step_length, "step_length", "m"))
        start_rise = steps[0][0] if self.start_rise is None else self.start_rise
        object.__setattr__(self, "start_rise", _finite(start_rise, "start_rise", "m"))
        rises = np.array([rise for rise, _ in steps])
        treads = np.array([tread for _, tread in steps])
        risers = self.first_x + np.concatenate([[0.0], np.cumsum(treads[:-1])])
        # edges[k] separates levels[k] (before) from levels[k + 1] (past it)
        object.__setattr__(self, "_edges", np.concatenate([[-setback], risers]))
        object.__setattr__(
            self, "_levels", np.concatenate([[0.0 - self.start_rise, 0.0], np.cumsum(rises)])
        )

    @classmethod
    def from_rises(
        cls,
        rises: Sequence[float],
        tread: float | Sequence[float] = STEP_LENGTH,
        first_x: float | None = None,
        nose_setback: float = NOSE_SETBACK,
        start_rise: float | None = None,
    ) -> Staircase:
        """Steps of the given rises [m] (> 0 up, < 0 down, 0 flat), all with tread
        ``tread`` [m] or one tread per step; ``first_x`` None puts riser 0 at L - s."""
        rises = list(rises)
        try:
            treads = np.broadcast_to(np.asarray(tread, dtype=object), (len(rises),)).tolist()
        except ValueError:
            raise StateError(
                f"tread is {tread!r}; expected one tread length [m] or one per rise "
                f"({len(rises)} rises)"
            ) from None
        if first_x is None:
            first_x = STEP_LENGTH - nose_setback
        return cls(
            steps=tuple(zip(rises, treads)),
            first_x=first_x,
            nose_setback=nose_setback,
            start_rise=start_rise,
        )

    # ---------------------------------------------------------------- per step
    @property
    def n_steps(self) -> int:
        return len(self.steps)

    @property
    def rises(self) -> np.ndarray:
        """(n,) [m] rise of each step"""
        return np.array([rise for rise, _ in self.steps])

    @property
    def heights(self) -> np.ndarray:
        """(n,) [m] tread height z_i of each step"""
        return self._levels[2:].copy()

    @property
    def behind_z(self) -> float:
        """[m] height of the ground behind the start riser"""
        return float(self._levels[0])

    @property
    def start_riser_x(self) -> float:
        """[m] x of the riser behind the start tread (-nose_setback)"""
        return float(self._edges[0])

    def _check_index(self, i: int, beyond: bool) -> int:
        if not isinstance(i, (int, np.integer)) or i < 0 or (not beyond and i >= self.n_steps):
            valid = "0, 1, ..." if beyond else f"0 to {self.n_steps - 1}"
            raise StateError(f"step index {i!r} is not a step of this staircase; valid: {valid}")
        return int(i)

    def rise(self, i: int) -> float:
        """[m] rise of step i; 0 past the last step (the landing is flat)."""
        i = self._check_index(i, beyond=True)
        return self.steps[i][0] if i < self.n_steps else 0.0

    def tread_height(self, i: int) -> float:
        """[m] height of step i's tread; the landing's height past the last step."""
        i = self._check_index(i, beyond=True)
        return float(self._levels[2 + min(i, self.n_steps - 1)])

    def riser_x(self, i: int) -> float:
        """[m] x of step i's riser (i < n_steps)."""
        return float(self._edges[1 + self._check_index(i, beyond=False)])

    def nose(self, i: int) -> np.ndarray:
        """(2,) [m] top corner of step i's riser: its x and the higher of its two treads."""
        i = self._check_index(i, beyond=False)
        return np.array([self._edges[1 + i], max(self._levels[1 + i], self._levels[2 + i])])

    def landing_point(self, i: int) -> np.ndarray:
        """(2,) [m] world position where the swing toe of step i is meant to land:
        nose_setback past step i's riser on its tread; past the last step, step_length
        apart along the landing."""
        i = self._check_index(i, beyond=True)
        last = self.n_steps - 1
        x = self._edges[1 + min(i, last)] + self.nose_setback
        x += max(i - last, 0) * self.step_length
        return np.array([x, self.tread_height(i)])

    # ---------------------------------------------------------------- surface
    def surface(self, x):
        """Surface height [m] under x [m] (a number or an array of any shape)."""
        index = np.searchsorted(self._edges, np.asarray(x, dtype=float), side="right")
        z = self._levels[index]
        return float(z) if np.ndim(z) == 0 else z

    def risers_between(self, x_a: float, x_b: float) -> list[tuple[float, float]]:
        """(x [m], top [m]) of the risers of non-zero height that a point moving from
        x_a to x_b crosses, in the order it meets them."""
        lo, hi = min(x_a, x_b), max(x_a, x_b)
        out = []
        for k, edge in enumerate(self._edges):
            before, past = self._levels[k], self._levels[k + 1]
            if before != past and lo < edge <= hi:
                out.append((float(edge), float(max(before, past))))
        return out if x_b >= x_a else out[::-1]

    def boxes(self, behind_length: float = 1.5) -> list[tuple[float, float, float]]:
        """The stairs for :mod:`fivelink.viz`: treads (x_start, x_end, z_top) [m] in
        order, the ground behind (``behind_length`` [m] of it), the start tread, then
        each step's tread; the viewer carries the last one on as the landing."""
        behind_length = _positive(behind_length, "behind_length", "m")
        edges = np.concatenate([[self._edges[0] - behind_length], self._edges])
        ends = np.concatenate([edges[1:], [edges[-1] + self.steps[-1][1]]])
        return [(float(x0), float(x1), float(z)) for x0, x1, z in zip(edges, ends, self._levels)]


# ============================================================================ records
@dataclass(frozen=True)
class FailureLimits:
    """Thresholds of the failure checks of a :class:`HybridPlant`."""

    max_pitch: float = 1.5
    """[rad] largest |torso pitch|: the gait optimizer's bound (86 degrees, the torso
    nearly horizontal); the shipped up-stair gaits lean forward to 1.21 rad"""
    min_normal_force: float = 0.0
    """[N] the stance normal force must stay above this"""
    friction: float = 0.6
    """friction coefficient mu: |lam_x| <= mu lam_z, also for the impact impulse"""
    penetration_tol: float = 1e-3
    """[m] how far the swing toe may be below its tread before a touchdown is armed"""
    arm_rise: float = 5e-3
    """[m] rise of the swing toe above its start that arms the touchdown"""
    arm_time: float = 0.1
    """[s] stance time that arms the touchdown"""
    tread_tol: float = 1e-3
    """[m] a touchdown on a surface farther than this from the step's tread height is
    on the wrong tread"""
    toe_speed_tol: float = 1e-6
    """[m/s] largest speed of the new stance toe right after an impact"""

    def __post_init__(self) -> None:
        for name, unit in (
            ("max_pitch", "rad"),
            ("friction", "1"),
            ("penetration_tol", "m"),
            ("arm_rise", "m"),
            ("arm_time", "s"),
            ("tread_tol", "m"),
            ("toe_speed_tol", "m/s"),
        ):
            object.__setattr__(self, name, _positive(getattr(self, name), name, unit))
        object.__setattr__(
            self, "min_normal_force", _finite(self.min_normal_force, "min_normal_force", "N")
        )


@dataclass(frozen=True)
class Failure:
    """Why and when a :class:`HybridPlant` stopped."""

    cause: str
    """one of :data:`FAILURE_CAUSES`"""
    time: float
    """[s] plant time of the failure (to a substep, or the event time for impacts)"""
    detail: str
    """the offending values, in words"""
    state: np.ndarray = field(repr=False)
    """(14,) the state the plant stays at"""


@dataclass(frozen=True)
class Touchdown:
    """One impact of the swing toe on a tread."""

    time: float
    """[s] located touchdown time"""
    step: int
    """index of the staircase step the toe was meant to land on"""
    x_minus: np.ndarray
    """(14,) state just before the impact (world frame, old labels)"""
    x_plus: np.ndarray
    """(14,) state just after the impact, relabelled (the new stance leg is "right")"""
    impulse: np.ndarray
    """(2,) [N s] impulse on the touchdown toe (x, z)"""
    v_trailing: np.ndarray
    """(2,) [m/s] velocity of the old stance toe right after the impact"""
    toe: np.ndarray
    """(2,) [m] world position of the touchdown toe, the new stance toe"""
    toe_velocity: np.ndarray
    """(2,) [m/s] velocity of the swing toe just before the impact"""
    target_z: float
    """[m] tread height of step ``step``"""
    surface_z: float
    """[m] surface height under the toe (target_z unless on the wrong tread)"""
    touchdown_error_m: float
    """[m] |toe z - target_z|"""
    landing_offset_m: float
    """[m] toe x minus the x of step ``step``'s landing point"""
    guard_m: float
    """[m] toe z - surface_z at the located time (the event location's residual)"""
    new_stance_toe_speed: float
    """[m/s] |J(q+) dq+|, the new stance toe's speed after the impact (0 in theory)"""
    stance_duration: float
    """[s] length of the stance that ended"""
    min_normal_force_N: float
    """[N] smallest stance normal force over that stance"""
    max_friction_ratio: float
    """largest |lam_x| / lam_z over that stance"""
    stance_is_right_physical: bool
    """whether the new stance leg is the physical right leg"""


@dataclass(frozen=True)
class _Probe:
    """Contact quantities at one state."""

    swing_toe: np.ndarray  # (2,) [m]
    swing_velocity: np.ndarray  # (2,) [m/s]
    lam: np.ndarray  # (2,) [N] stance force under the input held
    stance_toe: np.ndarray  # (2,) [m]


def _probe_expressions(walker, grf: ca.Function, x, u) -> ca.SX:
    q, dq = x[:NQ], x[NQ:]
    return ca.vertcat(
        walker.p_swing(q), ca.mtimes(walker.J_swing(q), dq), grf(x, u), walker.p_stance(q)
    )


def _unpack_probe(values: np.ndarray) -> _Probe:
    return _Probe(values[0:2], values[2:4], values[4:6], values[6:8])


# ============================================================================ plant
class HybridPlant:
    """The true walker on a staircase, through impacts; a plant for nmpc.simulate.

    Args:
        walker: the :class:`~fivelink.model.Walker` (kinematics and, scaled, dynamics).
        dt: control period [s]; the input is held over it.
        staircase: the world; None: flat ground.
        substeps: RK4 substeps per period.
        u_min, u_max: saturation of the motor torques [N m] (scalar or (4,)), applied
            after the noise.
        input_noise: sigma of white Gaussian noise on each torque [N m]; seed: its RNG.
        mass_scale, input_scale: the plant's mass matrix and input matrix are these
            times the walker's (``walker.scaled_dynamics``), for model mismatch.
        stance_toe: world position [m] (2,) of the stance toe at the start.
        stance_is_right_physical: whether the stance leg is the physical right leg.
        step_index: the staircase step the swing toe goes to first.
        limits: failure thresholds.

    State after construction and after every :meth:`step`: ``time`` [s],
    ``stance_toe`` (2,) [m], ``stance_is_right_physical``, ``step_index``, ``events``
    (list of :class:`Touchdown`), ``last_event`` (the touchdown of the last step() call
    or None), ``failure`` (None or :class:`Failure`), ``min_normal_force`` [N] and
    ``max_friction_ratio`` over the run (per stance in each Touchdown),
    ``max_stance_toe_drift`` [m] (integration drift of the pinned toe),
    ``stance_is_right_samples`` / ``stance_toe_samples``: one entry per state the
    plant has returned, the initial state first (they line up with the columns of
    ``nmpc.simulate``'s ``x``).
    """

    nx = NX
    nu = NU

    def __init__(
        self,
        walker,
        dt: float,
        staircase: Staircase | None = None,
        *,
        substeps: int = 10,
        u_min=None,
        u_max=None,
        input_noise: float = 0.0,
        seed: int | None = None,
        mass_scale: float = 1.0,
        input_scale: float = 1.0,
        stance_toe: Sequence[float] = (0.0, 0.0),
        stance_is_right_physical: bool = True,
        step_index: int = 0,
        limits: FailureLimits | None = None,
    ):
        self.walker = walker
        self.dt = _positive(dt, "dt", "s")
        if not isinstance(substeps, (int, np.integer)) or substeps < 1:
            raise StateError(f"substeps is {substeps!r}; it must be an integer >= 1")
        self.substeps = int(substeps)
        self.staircase = Staircase.from_rises([0.0]) if staircase is None else staircase
        self.u_min, self.u_max = self._bounds(u_min, u_max)
        noise = _finite(input_noise, "input_noise", "N m")
        if noise < 0:
            raise StateError(f"input_noise is {input_noise!r}; it must be >= 0 [N m]")
        self.input_noise = noise
        self.rng = np.random.default_rng(seed)
        self.mass_scale, self.input_scale = float(mass_scale), float(input_scale)
        self.f, self.grf, self.impact = walker.scaled_dynamics(mass_scale, input_scale)
        self.limits = limits or FailureLimits()
        toe = np.asarray(stance_toe, dtype=float).reshape(-1)
        if toe.shape != (2,) or not np.all(np.isfinite(toe)):
            raise StateError(f"stance_toe is {stance_toe!r}; expected finite (x, z) [m]")
        if not isinstance(step_index, (int, np.integer)) or step_index < 0:
            raise StateError(f"step_index is {step_index!r}; it must be an integer >= 0")
        self.stance_toe = toe
        self.stance_is_right_physical = bool(stance_is_right_physical)
        self.step_index = int(step_index)
        self._build_functions()

        self._periods = 0
        self.time = 0.0
        self.events: list[Touchdown] = []
        self.last_event: Touchdown | None = None
        self.failure: Failure | None = None
        self.min_normal_force = math.inf
        self.max_friction_ratio = 0.0
        self.max_stance_toe_drift = 0.0
        self.stance_is_right_samples = [self.stance_is_right_physical]
        self.stance_toe_samples = [self.stance_toe.copy()]
        self._stance_start = 0.0
        self._swing_start_z: float | None = None  # swing toe height at the stance start
        self._armed = False
        self._stance_min_lam = math.inf
        self._stance_max_ratio = 0.0

    def _bounds(self, u_min, u_max) -> tuple[np.ndarray, np.ndarray]:
        def vector(value, default: float, name: str) -> np.ndarray:
            if value is None:
                return np.full(NU, default)
            try:
                return np.broadcast_to(np.asarray(value, dtype=float), (NU,)).copy()
            except ValueError:
                raise StateError(f"{name} is {value!r}; expected a number or 4 [N m]") from None

        lo, hi = vector(u_min, -np.inf, "u_min"), vector(u_max, np.inf, "u_max")
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
            raise StateError(f"u_min {lo.tolist()} and u_max {hi.tolist()}: need u_min <= u_max")
        return lo, hi

    def _build_functions(self) -> None:
        """RK4 substep of variable length with the contact quantities at its end, and
        the contact quantities alone; one output vector each (fewer conversions)."""
        walker = self.walker
        x, u, h = ca.SX.sym("x", NX), ca.SX.sym("u", NU), ca.SX.sym("h")
        k1 = self.f(x, u)
        k2 = self.f(x + h / 2 * k1, u)
        k3 = self.f(x + h / 2 * k2, u)
        k4 = self.f(x + h * k3, u)
        x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self._advance = ca.Function(
            "hybrid_advance",
            [x, u, h],
            [ca.vertcat(x_next, _probe_expressions(walker, self.grf, x_next, u))],
        )
        self._probe = ca.Function(
            "hybrid_probe", [x, u], [_probe_expressions(walker, self.grf, x, u)]
        )
        q, dq = x[:NQ], x[NQ:]
        self._stance_velocity = ca.Function("stance_velocity", [x], [ca.mtimes(walker.J(q), dq)])

    # ---------------------------------------------------------------- protocol
    def applied_input(self, u) -> np.ndarray:
        """u with the plant's noise, then saturation (what actually drives the plant)."""
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.shape != (NU,):
            raise StateError(f"u has shape {u.shape}; expected ({NU},) [N m]")
        if self.input_noise > 0:
            u = u + self.rng.normal(0.0, self.input_noise, NU)
        return np.clip(u, self.u_min, self.u_max)

    def step(self, x, u_applied) -> np.ndarray:
        """State (14,) after one period from x (world frame, stance leg "right") under
        the held input u_applied (4,) [N m] in the same labels, through any touchdown.
        After a failure, the state at the failure."""
        self.last_event = None
        t_end = (self._periods + 1) * self.dt
        if self.failure is None:
            x = self._run_period(x, u_applied, t_end)
        else:
            x = self.failure.state.copy()
        self._periods += 1
        self.time = t_end
        self.stance_is_right_samples.append(self.stance_is_right_physical)
        self.stance_toe_samples.append(self.stance_toe.copy())
        return x

    def stop_on_failure(self, x, k) -> str | None:
        """``stop`` hook of nmpc.simulate: the failure cause, None while running."""
        return None if self.failure is None else self.failure.cause

    def metrics(self) -> dict:
        """The run's figures under the keys of the JSON output: ``steps_completed``
        (touchdowns that were not themselves a failure), ``failure`` (cause or None),
        ``failure_time_s``, ``touchdown_x_m`` / ``touchdown_z_m`` of the last touchdown,
        ``touchdown_error_m`` (largest over the touchdowns), ``min_normal_force_N``,
        ``max_friction_ratio``; None where the run has no such figure."""
        failed_at_impact = self.failure is not None and any(
            event.time == self.failure.time for event in self.events
        )
        last = self.events[-1] if self.events else None
        return {
            "steps_completed": len(self.events) - int(failed_at_impact),
            "failure": None if self.failure is None else self.failure.cause,
            "failure_time_s": None if self.failure is None else self.failure.time,
            "touchdown_x_m": None if last is None else float(last.toe[0]),
            "touchdown_z_m": None if last is None else float(last.toe[1]),
            "touchdown_error_m": (
                max(event.touchdown_error_m for event in self.events) if self.events else None
            ),
            "min_normal_force_N": (
                None if math.isinf(self.min_normal_force) else self.min_normal_force
            ),
            "max_friction_ratio": self.max_friction_ratio,
        }

    def touchdown_rows(self) -> list[dict]:
        """One JSON row per touchdown: step, time [s], toe position, errors, impulse."""
        return [
            {
                "step": event.step,
                "time_s": event.time,
                "touchdown_x_m": float(event.toe[0]),
                "touchdown_z_m": float(event.toe[1]),
                "touchdown_error_m": event.touchdown_error_m,
                "landing_offset_m": event.landing_offset_m,
                "impulse_Ns": event.impulse.tolist(),
                "stance_duration_s": event.stance_duration,
                "min_normal_force_N": event.min_normal_force_N,
                "max_friction_ratio": event.max_friction_ratio,
            }
            for event in self.events
        ]

    @property
    def stance_time(self) -> float:
        """[s] time since the current stance began"""
        return self.time - self._stance_start

    # ---------------------------------------------------------------- integration
    def _run_period(self, x, u_applied, t_end: float) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1)
        u = np.asarray(u_applied, dtype=float).reshape(-1)
        if x.shape != (NX,):
            raise StateError(f"x has shape {x.shape}; expected ({NX},) = [q, dq]")
        if u.shape != (NU,):
            raise StateError(f"u_applied has shape {u.shape}; expected ({NU},) [N m]")
        t = self.time
        if not np.all(np.isfinite(x)):
            return self._fail("state not finite", t, f"x = {x.tolist()}", x)
        if not np.all(np.isfinite(u)):
            return self._fail("input not finite", t, f"u = {u.tolist()}", x)
        probe = self._probe_state(x, u)
        self._check_frame(probe)
        if self._swing_start_z is None:
            self._swing_start_z = float(probe.swing_toe[1])
        if self._check_contact(x, probe, t):
            return x
        h_sub = self.dt / self.substeps
        while t_end - t > _TIME_EPS:
            h = min(h_sub, t_end - t)
            x_next, probe_next = self._advance_by(x, u, h)
            if not np.all(np.isfinite(x_next)) or not np.all(np.isfinite(probe_next.swing_toe)):
                return self._fail(
                    "state not finite", t + h, "the integration left the finite numbers", x
                )
            tau = self._contact_in_substep(x, u, h, t, probe, probe_next)
            if self.failure is not None:
                return self.failure.state.copy()
            if tau is None:
                x, probe, t = x_next, probe_next, t + h
                self._update_arming(probe, t)
                if self._check_contact(x, probe, t):
                    return x
                continue
            x, u, probe, t = self._touchdown(x, u, tau, t)
            if self.failure is not None:
                return self.failure.state.copy()
        return x

    def _advance_by(self, x: np.ndarray, u: np.ndarray, h: float) -> tuple[np.ndarray, _Probe]:
        out = np.array(self._advance(x, u, h)).reshape(-1)
        return out[:NX], _unpack_probe(out[NX:])

    def _probe_state(self, x: np.ndarray, u: np.ndarray) -> _Probe:
        return _unpack_probe(np.array(self._probe(x, u)).reshape(-1))

    def _check_frame(self, probe: _Probe) -> None:
        gap = float(np.max(np.abs(probe.stance_toe - self.stance_toe)))
        if gap > _STANCE_TOE_TOL:
            raise StateError(
                f"x puts the stance toe at {probe.stance_toe.round(4).tolist()} m but the "
                f"plant's stance toe is at {self.stance_toe.round(4).tolist()} m: the plant "
                f"state is in world coordinates (rebase_reference maps a gait's states)"
            )

    def _swing_toe_after(self, x: np.ndarray, u: np.ndarray, s: float) -> np.ndarray:
        """(2,) [m] swing toe after an RK4 step of length s from x."""
        return self._advance_by(x, u, s)[1].swing_toe

    def _root(self, fun, lo: float, hi: float) -> float:
        """Root of fun on [lo, hi] with fun(lo) >= 0 >= fun(hi) (Brent's method);
        lo itself when fun(lo) <= 0 already."""
        f_lo = fun(lo)
        if f_lo <= 0:
            return lo
        if fun(hi) > 0:
            return hi
        return scipy.optimize.brentq(fun, lo, hi, xtol=EVENT_TIME_TOL, rtol=4 * np.finfo(float).eps)

    def _contact_in_substep(
        self, x: np.ndarray, u: np.ndarray, h: float, t: float, probe: _Probe, probe_next: _Probe
    ) -> float | None:
        """Time into the substep [0, h] of a touchdown, or None; records a failure when
        the swing toe runs into a riser or too deep into a tread."""
        stairs, limits = self.staircase, self.limits
        x_a, x_b = float(probe.swing_toe[0]), float(probe_next.swing_toe[0])
        tau_from = 0.0
        direction = 1.0 if x_b >= x_a else -1.0  # > 0: the toe moves forward
        for edge, top in stairs.risers_between(x_a, x_b):
            tau_c = self._root(
                lambda s, edge=edge: direction * (edge - self._swing_toe_after(x, u, s)[0]),
                tau_from,
                h,
            )
            z_c = float(self._swing_toe_after(x, u, tau_c)[1])
            if z_c < top:
                self._fail(
                    "swing toe hit riser",
                    t + tau_c,
                    f"the swing toe crossed the riser at x = {edge:.4f} m at z = {z_c:.4f} m, "
                    f"below its top {top:.4f} m",
                    x,
                )
                return None
            tau_from = tau_c
        level = stairs.surface(x_b)
        guard = float(probe_next.swing_toe[1]) - level
        if guard > 0:
            return None
        if not self._armed:
            if guard < -limits.penetration_tol:
                self._fail(
                    "swing toe in stair",
                    t + h,
                    f"the swing toe is {-guard * 1e3:.2f} mm below the tread at z = "
                    f"{level:.4f} m before lifting off (tolerance "
                    f"{limits.penetration_tol * 1e3:g} mm)",
                    x,
                )
            return None
        return self._root(lambda s: float(self._swing_toe_after(x, u, s)[1]) - level, tau_from, h)

    def _update_arming(self, probe: _Probe, t: float) -> None:
        if self._armed:
            return
        level = self.staircase.surface(float(probe.swing_toe[0]))
        above = float(probe.swing_toe[1]) > level
        risen = float(probe.swing_toe[1]) - self._swing_start_z > self.limits.arm_rise
        lasted = t - self._stance_start > self.limits.arm_time
        self._armed = above and (risen or lasted)

    def _check_contact(self, x: np.ndarray, probe: _Probe, t: float) -> bool:
        """Pitch, normal force and friction at an accepted state; True on failure."""
        limits = self.limits
        drift = float(np.max(np.abs(probe.stance_toe - self.stance_toe)))
        self.max_stance_toe_drift = max(self.max_stance_toe_drift, drift)
        lam_x, lam_z = float(probe.lam[0]), float(probe.lam[1])
        self._stance_min_lam = min(self._stance_min_lam, lam_z)
        self.min_normal_force = min(self.min_normal_force, lam_z)
        if abs(x[2]) > limits.max_pitch:
            self._fail(
                "torso pitch",
                t,
                f"|pitch| = {abs(x[2]):.3f} rad > {limits.max_pitch:g} rad",
                x,
            )
            return True
        if lam_z <= limits.min_normal_force:
            self._fail(
                "stance toe lift-off",
                t,
                f"normal force {lam_z:.2f} N <= {limits.min_normal_force:g} N",
                x,
            )
            return True
        ratio = abs(lam_x) / lam_z
        self._stance_max_ratio = max(self._stance_max_ratio, ratio)
        self.max_friction_ratio = max(self.max_friction_ratio, ratio)
        if ratio > limits.friction:
            self._fail(
                "stance toe slip",
                t,
                f"|lam_x| / lam_z = {abs(lam_x):.2f} / {lam_z:.2f} = {ratio:.3f} > "
                f"mu = {limits.friction:g}",
                x,
            )
            return True
        return False

    # ---------------------------------------------------------------- impact
    def _touchdown(self, x_a: np.ndarray, u: np.ndarray, tau: float, t_a: float):
        """Impact at tau into the substep from x_a: record it, relabel, check it.
        Returns (x_plus, relabelled u, probe at x_plus, event time)."""
        limits, stairs = self.limits, self.staircase
        x_minus, probe_minus = self._advance_by(x_a, u, tau)
        t_event = t_a + tau
        if self._check_contact(x_minus, probe_minus, t_event):
            return x_minus, u, probe_minus, t_event
        toe = probe_minus.swing_toe.copy()
        x_plus, impulse, v_trailing = (np.array(a).reshape(-1) for a in self.impact(x_minus))
        u_plus = relabel_input(u)
        surface_z = stairs.surface(float(toe[0]))
        target_z = stairs.tread_height(self.step_index)
        event = Touchdown(
            time=t_event,
            step=self.step_index,
            x_minus=x_minus,
            x_plus=x_plus,
            impulse=impulse,
            v_trailing=v_trailing,
            toe=toe,
            toe_velocity=probe_minus.swing_velocity.copy(),
            target_z=target_z,
            surface_z=surface_z,
            touchdown_error_m=abs(float(toe[1]) - target_z),
            landing_offset_m=float(toe[0] - stairs.landing_point(self.step_index)[0]),
            guard_m=float(toe[1]) - surface_z,
            new_stance_toe_speed=float(
                np.linalg.norm(np.array(self._stance_velocity(x_plus)).reshape(-1))
            ),
            stance_duration=t_event - self._stance_start,
            min_normal_force_N=self._stance_min_lam,
            max_friction_ratio=self._stance_max_ratio,
            stance_is_right_physical=not self.stance_is_right_physical,
        )
        self.events.append(event)
        self.last_event = event
        self._begin_stance(event, float(probe_minus.stance_toe[1]))
        self._check_impact(event, limits)
        probe_plus = self._probe_state(x_plus, u_plus)
        if self.failure is None:
            self._check_contact(x_plus, probe_plus, t_event)
        return x_plus, u_plus, probe_plus, t_event

    def _begin_stance(self, event: Touchdown, trailing_z: float) -> None:
        self.stance_toe = event.toe.copy()
        self.stance_is_right_physical = event.stance_is_right_physical
        self.step_index += 1
        self._stance_start = event.time
        self._swing_start_z = trailing_z  # the new swing toe is the old stance toe
        self._armed = False
        self._stance_min_lam = math.inf
        self._stance_max_ratio = 0.0

    def _check_impact(self, event: Touchdown, limits: FailureLimits) -> None:
        impulse_x, impulse_z = (float(v) for v in event.impulse)
        checks = [
            (
                abs(event.surface_z - event.target_z) > limits.tread_tol,
                "wrong tread",
                f"the toe landed at x = {event.toe[0]:.4f} m on the surface at "
                f"z = {event.surface_z:.4f} m; step {event.step}'s tread is at "
                f"z = {event.target_z:.4f} m",
            ),
            (
                event.v_trailing[1] < 0,
                "trailing toe not lifting",
                f"the old stance toe moves down at {event.v_trailing[1]:.4f} m/s after the impact",
            ),
            (
                impulse_z <= 0,
                "impulse not compressive",
                f"normal impulse {impulse_z:.4f} N s <= 0",
            ),
            (
                impulse_z > 0 and abs(impulse_x) > limits.friction * impulse_z,
                "impact slip",
                f"|impulse_x| / impulse_z = {abs(impulse_x):.3f} / {impulse_z:.3f} > "
                f"mu = {limits.friction:g}",
            ),
            (
                event.new_stance_toe_speed > limits.toe_speed_tol,
                "new stance toe moving",
                f"|J dq+| = {event.new_stance_toe_speed:.3g} m/s > {limits.toe_speed_tol:g} m/s",
            ),
        ]
        for failed, cause, detail in checks:
            if failed:
                self._fail(cause, event.time, detail, event.x_plus)
                return

    def _fail(self, cause: str, t: float, detail: str, state: np.ndarray) -> np.ndarray:
        self.failure = Failure(cause=cause, time=float(t), detail=detail, state=state.copy())
        return state.copy()


# ============================================================================ helpers
def relabel_input(u) -> np.ndarray:
    """Motor torques (4,) in the labels after an impact: the stance leg's motors
    (u[0:2]) become the swing leg's and vice versa, so the same physical motors keep
    their torques."""
    u = np.asarray(u, dtype=float).reshape(-1)
    if u.shape != (NU,):
        raise StateError(f"u has shape {u.shape}; expected ({NU},) [N m]")
    return u[[2, 3, 0, 1]]


def _shift_base(x, offset: np.ndarray, name: str) -> np.ndarray:
    arr = np.array(x, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[0] not in (NQ, NX):
        raise StateError(f"{name} has shape {arr.shape}; expected (14,) / (14, T) or (7, ...)")
    arr[:2] += offset.reshape((2,) + (1,) * (arr.ndim - 1))
    return arr


def _toe(stance_toe) -> np.ndarray:
    toe = np.asarray(stance_toe, dtype=float).reshape(-1)
    if toe.shape != (2,) or not np.all(np.isfinite(toe)):
        raise StateError(f"stance toe is {stance_toe!r}; expected finite (x, z) [m]")
    return toe


def rebase_reference(x_ref, stance_toe_world) -> np.ndarray:
    """A gait's states (stance toe at the origin) in the world frame of a stance toe at
    ``stance_toe_world`` (x, z) [m]: the toe is added to the base x and z (rows 0, 1).
    x_ref (14,), (14, T+1) or positions (7, ...); returns a new array."""
    return _shift_base(x_ref, _toe(stance_toe_world), "x_ref")


def stance_frame(x, stance_toe_world) -> np.ndarray:
    """The inverse of :func:`rebase_reference`: world states relative to the stance toe."""
    return _shift_base(x, -_toe(stance_toe_world), "x")


def physical_q(q, stance_is_right_physical) -> np.ndarray:
    """Configurations in physical leg labels (rows 3, 4 the physical right leg) for the
    animation: q (7,) with one flag, or (7, T) with one flag or T flags (the plant's
    ``stance_is_right_samples``). Uses :func:`fivelink.viz.physical_labels`."""
    from .viz import physical_labels  # the viewer pulls in meshcat; only load it here

    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    q2 = q.reshape(q.shape[0], -1) if single else q
    flags = np.asarray(stance_is_right_physical)
    if flags.ndim == 0:
        flags = np.full(q2.shape[1], bool(flags))
    out = physical_labels(q2, flags)
    return out[:, 0] if single else out
