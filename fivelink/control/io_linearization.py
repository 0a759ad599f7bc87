"""Input–output feedback linearization on the gait's virtual constraints (Section VII).

The outputs are the four actuated joints minus their Bezier references,
y = q_a - b(t), q_a = q[3:7], b(t) = Bezier(alpha, t / T), and the torque makes them obey
d2y + Kd dy + Kp y = 0 exactly on the stance-constrained model: with
ddq = a(x) + Bq(x) u (:func:`stance_affine`, exact because f is affine in u),

    u = (L_g L_f y)^-1 (-L_f^2 y + v),   v = -Kp y - Kd dy,
    L_g L_f y = Bq[3:7, :],   L_f^2 y = a[3:7] - d2b/dt2.

The whole law is one SX ``casadi.Function`` (x, t) -> u. When the decoupling matrix is
ill-conditioned, the state is not finite or the torque is not, the step falls back to
the gait's feedforward torque and says so. Why the phase is time, why the matrix is
never singular here, and what the sampling costs: docs/decisions.md.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import limits
from ..errors import ConfigError, StateError
from ..gaits.bezier import bezier
from ..gaits.gait import Gait
from ..robot.coordinates import ACTUATED, NQ

__all__ = [
    "IOController",
    "IOResult",
    "stance_affine",
    "virtual_constraint_reference",
    "io_law",
    "DEFAULT_KP",
    "DEFAULT_KD",
    "MAX_CONDITION",
]

DEFAULT_KP = 100.0
"""output stiffness [1/s^2]: with DEFAULT_KD, natural frequency 10 rad/s, damping 1"""
DEFAULT_KD = 20.0
"""output damping [1/s]"""
MAX_CONDITION = 1e10
"""1-norm condition number of the decoupling matrix above which it counts as singular
(its inverse would then amplify rounding errors to the size of the torques)"""


@dataclass
class IOResult:
    """One step of the input–output linearizing controller (the fields that
    :func:`nmpc.simulate` and :func:`nmpc.tracking_metrics` read, and its own)."""

    u0: np.ndarray
    """(4,) torque to apply [N m] (after saturation, or the fallback)"""
    success: bool
    """False when the fallback torque was used"""
    solve_time: float
    """[s] wall time of the law's evaluation"""
    iterations: int
    """always 0: the law is explicit"""
    saturated: bool
    """True when some entry of the requested torque exceeded the torque limit"""
    y: np.ndarray
    """(4,) output q_a - b(t) [rad]"""
    dy: np.ndarray
    """(4,) its rate dq_a - db/dt [rad/s]"""
    t: float = 0.0
    """[s] time of the step, k * dt"""
    status: str = "ok"
    """'ok', or why the fallback was used"""
    fallback: bool = False
    """True when u0 is the gait's feedforward torque instead of the law's"""
    u_law: np.ndarray | None = None
    """(4,) the law's torque before saturation [N m] (None when it was not evaluated)"""
    condition: float = math.nan
    """1-norm condition number of the decoupling matrix L_g L_f y (nan: not evaluated)"""


# ------------------------------------------------------------------ building blocks
def stance_affine(walker) -> ca.Function:
    """``x -> (a (7,), Bq (7, 4))`` with ``walker.f(x, u)[7:] = a(x) + Bq(x) u``.

    a [m/s^2, rad/s^2] is the acceleration with zero torque, Bq [(m/s^2, rad/s^2) per
    N m] the input matrix of the stance-constrained dynamics, exact because f is
    affine in u."""
    x = ca.SX.sym("x", walker.nx)
    u = ca.SX.sym("u", walker.nu)
    ddq = walker.f(x, u)[walker.nv :]
    drift = ca.substitute(ddq, u, ca.DM.zeros(walker.nu))
    input_matrix = ca.jacobian(ddq, u)
    return ca.Function("stance_affine", [x], [drift, input_matrix], ["x"], ["a", "Bq"])


def _reference_expressions(gait: Gait, t: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """b, db/dt, d2b/dt2 (each (4,)) as expressions of the symbol t."""
    b = bezier(ca.DM(gait.bezier), t / gait.duration)
    db = ca.jacobian(b, t)
    ddb = ca.jacobian(db, t)
    return b, db, ddb


def virtual_constraint_reference(gait: Gait) -> ca.Function:
    """``t -> (b, db, ddb)``: the virtual constraints of q[3:7] [rad] and their first
    and second time derivatives [rad/s, rad/s^2] at time t [s] (extrapolated outside
    [0, T])."""
    t = ca.SX.sym("t")
    return ca.Function(
        "vc_reference", [t], list(_reference_expressions(gait, t)), ["t"], ["b", "db", "ddb"]
    )


def io_law(walker, gait: Gait, Kp=DEFAULT_KP, Kd=DEFAULT_KD) -> ca.Function:
    """``(x, t) -> (u (4,), y (4,), dy (4,), decoupling (4, 4), condition)``: the
    linearizing torque [N m] (unsaturated), the output [rad] and its rate [rad/s],
    L_g L_f y, and its 1-norm condition number ``||A||_1 ||A^-1||_1`` (within a factor
    4 of the 2-norm one; inf or nan when A is singular).

    Kp [1/s^2], Kd [1/s]: positive scalars or (4,) per output (not validated here;
    :class:`IOController` validates them)."""
    x = ca.SX.sym("x", walker.nx)
    t = ca.SX.sym("t")
    drift, input_matrix = stance_affine(walker)(x)
    b, db, ddb = _reference_expressions(gait, t)
    nv = walker.nv
    y = x[ACTUATED] - b
    dy = x[nv + 3 : nv + 7] - db
    decoupling = input_matrix[ACTUATED, :]  # L_g L_f y
    lf2 = drift[ACTUATED] - ddb  # L_f^2 y
    v = -ca.DM(Kp) * y - ca.DM(Kd) * dy
    u = ca.solve(decoupling, v - lf2)
    condition = _norm_1(decoupling) * _norm_1(ca.inv(decoupling))
    return ca.Function(
        "io_law",
        [x, t],
        [u, y, dy, decoupling, condition],
        ["x", "t"],
        ["u", "y", "dy", "decoupling", "condition"],
    )


def _norm_1(matrix: ca.SX) -> ca.SX:
    """Induced 1-norm: the largest column sum of |matrix|."""
    return ca.mmax(ca.sum1(ca.fabs(matrix)))


def _packed(law: ca.Function) -> ca.Function:
    """The law with its vector outputs stacked into one (13,) column [u; y; dy; condition],
    so that a step converts one CasADi matrix to numpy instead of four (half the time
    of a step from Python)."""
    x = ca.SX.sym("x", law.numel_in(0))
    t = ca.SX.sym("t")
    u, y, dy, _, condition = law(x, t)
    return ca.Function("io_law_packed", [x, t], [ca.vertcat(u, y, dy, condition)])


# ------------------------------------------------------------------ validation
def _positive_gain(name: str, value, n: int) -> np.ndarray:
    """A gain as a float array (n,): a positive finite scalar or n of them."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if arr.ndim > 1 or arr.size not in (1, n):
        raise ConfigError(
            f"{name} has shape {arr.shape}; expected a scalar or ({n},) (one per output)"
        )
    bad = np.flatnonzero(~(np.isfinite(arr.reshape(-1)) & (arr.reshape(-1) > 0)))
    if bad.size:
        raise ConfigError(f"{name} must be finite and > 0, got {value!r} (entry {int(bad[0])})")
    return np.broadcast_to(arr.reshape(-1), (n,)).astype(float)


def _positive_scalar(name: str, value, unit: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number [{unit}], got {value!r}") from None
    if not (math.isfinite(number) and number > 0):
        raise ConfigError(f"{name} must be finite and > 0 [{unit}], got {value!r}")
    return number


def _check_pair(walker, gait) -> None:
    if not isinstance(gait, Gait):
        raise ConfigError(f"gait must be a fivelink Gait, got {type(gait).__name__}")
    for attr in ("f", "nx", "nv", "nu"):
        if not hasattr(walker, attr):
            raise ConfigError(
                f"walker must be a fivelink Walker (with f, nx, nv, nu); "
                f"{type(walker).__name__} has no {attr!r}"
            )
    if walker.nx != 2 * NQ or walker.nu != gait.bezier.shape[0]:
        raise ConfigError(
            f"walker has nx = {walker.nx}, nu = {walker.nu}; the gait's virtual "
            f"constraints need nx = {2 * NQ} and nu = {gait.bezier.shape[0]}"
        )


# ------------------------------------------------------------------ controller
class IOController:
    """Input–output feedback linearization of q[3:7] onto the gait's Bezier references.

    Args:
        walker: the model (:class:`~fivelink.Walker`); its nominal f is linearized.
        gait: the reference (:class:`~fivelink.Gait`), virtual constraints in s = t / T.
        Kp: output stiffness [1/s^2], Kd: output damping [1/s]; scalars or (4,), > 0.
        torque_limit: |u| bound [N m] applied after the law (None: no limit).
        dt: sampling period [s]; step k runs at t = k dt.
        max_condition: condition number of L_g L_f y above which the step fails over
            to the gait's feedforward torque.

    ``step(x, k)`` returns an :class:`IOResult`; the counters ``steps``,
    ``saturated_steps``, ``failed_steps`` and ``worst_condition`` run until
    :meth:`reset`.
    """

    def __init__(
        self,
        walker,
        gait: Gait,
        Kp=DEFAULT_KP,
        Kd=DEFAULT_KD,
        torque_limit: float | None = None,
        dt: float = limits.DT,
        max_condition: float = MAX_CONDITION,
    ):
        _check_pair(walker, gait)
        self.walker, self.gait = walker, gait
        self.nu = walker.nu
        self.Kp = _positive_gain("Kp", Kp, self.nu)
        self.Kd = _positive_gain("Kd", Kd, self.nu)
        self.torque_limit = (
            None if torque_limit is None else _positive_scalar("torque_limit", torque_limit, "N m")
        )
        self.dt = _positive_scalar("dt", dt, "s")
        self.max_condition = _positive_scalar("max_condition", max_condition, "-")
        self.law = io_law(walker, gait, self.Kp, self.Kd)
        self._law_packed = _packed(self.law)
        self.reference = virtual_constraint_reference(gait)
        self.reset()

    def reset(self) -> None:
        """Zero the counters."""
        self.steps = 0
        self.saturated_steps = 0
        self.failed_steps = 0
        self.worst_condition = 0.0

    @property
    def saturation_ratio(self) -> float:
        """Fraction of the steps since :meth:`reset` whose torque was clipped."""
        return self.saturated_steps / self.steps if self.steps else 0.0

    def feedforward(self, t: float) -> np.ndarray:
        """The gait's torque at t [s] (t clipped to [0, T]), clipped to the limit: (4,)."""
        return self._saturate(self.gait.input_at(t))[0]

    def step(self, x, k: int = 0) -> IOResult:
        """Torque for state x (14,) at sample k (t = k dt)."""
        state = self._check_state(x)
        t = self._time(k)
        start = time.perf_counter()
        bad = np.flatnonzero(~np.isfinite(state))
        if bad.size:
            i = int(bad[0])
            name = self.walker.state_names[i] if hasattr(self.walker, "state_names") else i
            result = self._fallback(state, t, start, f"state entry {i} ({name}) is {state[i]}")
        else:
            result = self._linearize(state, t, start)
        self._count(result)
        return result

    # ---------------------------------------------------------------- internals
    def _linearize(self, state: np.ndarray, t: float, start: float) -> IOResult:
        packed = self._law_packed(state, t).full().reshape(-1)
        elapsed = time.perf_counter() - start
        n = self.nu
        u, y, dy = packed[:n], packed[n : 2 * n], packed[2 * n : 3 * n]
        condition = float(packed[3 * n])
        if not condition <= self.max_condition:
            status = (
                f"decoupling matrix near-singular: condition {condition:.3g} > "
                f"max_condition {self.max_condition:.3g}"
            )
            return self._fallback(state, t, start, status, u, condition)
        if not np.all(np.isfinite(u)):
            return self._fallback(state, t, start, "law torque not finite", u, condition)
        u0, saturated = self._saturate(u)
        return IOResult(
            u0=u0,
            success=True,
            solve_time=elapsed,
            iterations=0,
            saturated=saturated,
            y=y,
            dy=dy,
            t=t,
            u_law=u,
            condition=condition,
        )

    def _fallback(
        self,
        state: np.ndarray,
        t: float,
        start: float,
        status: str,
        u_law: np.ndarray | None = None,
        condition: float = math.nan,
    ) -> IOResult:
        """The gait's feedforward torque, and the outputs computed from the reference."""
        b, db, _ = (np.array(out).reshape(-1) for out in self.reference(t))
        nv = self.walker.nv
        u0, saturated = self._saturate(self.gait.input_at(t))
        return IOResult(
            u0=u0,
            success=False,
            solve_time=time.perf_counter() - start,
            iterations=0,
            saturated=saturated,
            y=state[ACTUATED] - b,
            dy=state[nv + 3 : nv + 7] - db,
            t=t,
            status=status,
            fallback=True,
            u_law=u_law,
            condition=condition,
        )

    def _saturate(self, u: np.ndarray) -> tuple[np.ndarray, bool]:
        u = np.asarray(u, dtype=float).reshape(self.nu)
        if self.torque_limit is None:
            return u.copy(), False
        saturated = bool(np.any(np.abs(u) > self.torque_limit))
        return np.clip(u, -self.torque_limit, self.torque_limit), saturated

    def _count(self, result: IOResult) -> None:
        self.steps += 1
        self.saturated_steps += int(result.saturated)
        self.failed_steps += int(not result.success)
        if math.isfinite(result.condition):
            self.worst_condition = max(self.worst_condition, result.condition)

    def _check_state(self, x) -> np.ndarray:
        """x as a float array (14,); StateError for a wrong shape (a non-finite entry is
        left to :meth:`step`, which falls back)."""
        try:
            state = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise StateError(f"IOController.step: state must be numeric, got {x!r}") from None
        nx = self.walker.nx
        if state.size != nx or (state.ndim == 2 and 1 not in state.shape):
            raise StateError(
                f"IOController.step: state has shape {state.shape}; expected ({nx},) "
                f"[{', '.join(getattr(self.walker, 'state_names', ()))}]"
            )
        return state.reshape(-1)

    def _time(self, k) -> float:
        try:
            index = float(k)
        except (TypeError, ValueError):
            raise StateError(
                f"IOController.step: sample index k must be a number, got {k!r}"
            ) from None
        if not (math.isfinite(index) and index >= 0):
            raise StateError(
                f"IOController.step: sample index k must be finite and >= 0, got {k!r}"
            )
        return index * self.dt
