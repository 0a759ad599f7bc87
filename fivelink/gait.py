"""One step of a periodic stair gait by direct collocation, solved with IPOPT.

The step runs in single stance on the right toe, pinned at the origin, from just after
one impact to the next touchdown of the left (swing) toe on the next stair.

Formulation (:class:`GaitProblem`):

- **Dynamics.** Hermite–Simpson collocation in separated form of the
  stance-constrained dynamics: node and midpoint states and torques are decision
  variables, ``K = nodes - 1`` intervals of ``duration / K``. The dynamics enter in
  implicit form: at every node and midpoint the accelerations ``ddq`` and the stance
  force ``lam`` are variables too, tied to (x, u) by ``walker.residual = 0`` (the
  equations of motion with the toe's acceleration constraint, full Coriolis terms), so
  the collocation slopes ``[dq; ddq]`` equal ``walker.f(x, u)`` and ``lam`` equals
  ``walker.grf(x, u)``; this NLP's Hessian is about an eighth of the explicit one's. The
  initial node is pinned exactly: ``p_stance(q_0) = 0``, ``J(q_0) dq_0 = 0``. The
  continuous dynamics keep the toe pinned, the collocation lets it drift by O(dt^4);
  a safety bound (``max_toe_drift``, inactive) caps that drift at every node and
  midpoint, and the drift is reported (``meta["max_toe_drift_m"]``, below 0.05 mm).
- **Virtual constraints in a time phase.** The four actuated joints ``q[3:7]`` follow
  Bezier polynomials B of degree M in ``s = t / T``: positions and rates,
  ``q = B(s)`` and ``dq = B'(s) / T``, at every node, and the accelerations at the
  start, ``ddq(0) = B''(0) / T^2``. The phase is time, not the stance-leg angle that
  HZD feedback uses for a time-invariant controller, because the NMPC downstream tracks
  a time-indexed reference; time is monotone by construction (a stance-leg angle need
  not be), and FROST's reference gaits use a time phase too. Per joint these are
  2K + 3 rows; with the 4K collocation rows of its position and rate they fix all its
  6K + 3 node and midpoint positions, rates and accelerations, so the midpoint
  positions lie on the Hermite cubic through the nodes (within 3e-5 rad of B,
  ``meta["vc_midpoint_error"]``) and the accelerations follow ``B'' / T^2`` to
  0.15 rad/s^2 (``meta["vc_acceleration_error"]``, against up to 35 rad/s^2). Imposing
  positions at the nodes and midpoints instead leaves per joint one mode that the
  collocation rows do not see, accelerations +c at the nodes and -c/2 at the
  midpoints; the Simpson cost uses it, with up to 6 rad/s^2 of alternating
  acceleration error and 0.3 N m of torque ringing between node and midpoint, and the
  interpolated reference then leaves the friction cone between the collocation points
  (|lam_x| / lam_z = 0.77 on a 1 ms grid for the 0.20 m descent, with mu = 0.6 at
  every point).
- **Posture.** At every node and midpoint (as variable bounds) the torso pitch lies in
  [``pitch_min``, ``pitch_max``] (default [-0.1, 0.45] rad: upright, with some forward
  lean) and both knees in [``knee_min``, ``knee_max``] (default [0.1, 2.0] rad: a knee
  never hyperextends, and 0.1 rad keeps the leg away from the straight-leg
  singularity, hip at most 0.8 cos(0.05) = 0.799 m above the toe). Without them the
  torque-optimal gaits lean up to 1.2 rad forward, hyperextend the knees to -0.45 rad
  and straighten the stance leg. Every library height is feasible with the defaults:
  the torque optimum leans forward, so ``pitch_max`` is active on flat ground, on every
  rise up and on the descents to 0.075 m, while the 0.10-0.20 m descents stay at
  0.09-0.42 rad; a more upright bound costs torque (flat ground: cost 0.47 at 0.45 rad,
  0.55 at 0.3, 0.68 at 0.12).
- **Contact.** At every node and midpoint the stance normal force is at least
  ``normal_force_min`` and the force lies in the design friction cone
  ``|lam_x| <= mu_design lam_z``, ``mu_design`` (0.5) below the ground's ``friction``
  (0.6), so that a closed loop near the gait keeps a margin against slip; motor torques
  are bounded by ``torque_max``.
- **Swing toe and stairs.** For a rise h (> 0 up, < 0 down, 0 flat) the swing toe
  starts at (-L, -h) relative to the stance toe (by periodicity, up to the stance
  toe's drift at the previous touchdown) and touches down at
  (L, h), L = ``speed * duration``, with a downward velocity. "Clearance of 0.10 m above
  the start level at mid-step" is read as: at t = T/2 the swing toe is at least
  ``clearance`` above the stance toe (z >= 0.10 m), the stance stair's top being the
  level every step of a staircase starts from. The stairs are boxes: the previous
  stair (top -h) ends at the current riser x = -``nose_setback``, the stance stair
  (top 0) ends at the next riser x = L - ``nose_setback``, the next stair has top h.
  The swing toe stays above a C2 upper bound of that profile, in which each stair's
  top reaches ``edge_margin`` past its edge and then falls by a quintic ramp of width
  ``edge_ramp``, and over each riser it keeps ``riser_clearance`` above the higher
  top, at every node, midpoint and ``stair_checks_per_interval - 2`` further
  points of the Hermite cubic of each interval, except the two contact points (start
  and touchdown). The margin and the extra points keep the path from cutting a
  stair's corner between two checks (the toe moves up to 2.8 m/s, 7 cm per
  half-interval); the tests check the boxes themselves on a 1 ms grid.
- **Impact and periodicity.** The state at touchdown goes through ``walker.impact``
  (rigid swing-toe impact, then leg relabel), is re-based so that the new stance toe
  is at the origin (subtract ``p_swing(q_T)``) and must equal x_0. The rows of pitch,
  joints and their rates are imposed; base position and velocity then follow from the
  pinned initial toe (imposing all 14 rows as well would repeat those 4 constraints),
  and the tests check all 14. The impact must be physical: normal impulse at least
  ``impulse_min``, impulse in the design friction cone (``mu_design``), and the old
  stance toe leaves the ground (``v_trailing_z >= 0``).
- **Cost.** The integral of ``||u||^2`` over the step by Simpson's rule on each
  interval (weights dt/6, 4 dt/6, dt/6 on node, midpoint, node), the quadrature that
  matches Hermite–Simpson, plus an optional ``regularization`` times the same integral
  of ``||dq||^2`` (0 by default).

The stair height is a parameter of the NLP: a :class:`GaitProblem` is built once
(about 1 s) and solved for any height; :func:`optimize_gait` caches the problems it
builds. IPOPT runs with the monotone barrier strategy and tight tolerances, so a
rebuild from the same initial guess reproduces a gait.

**Transition steps.** Between two stairs of different rise a walker that tracked the
periodic gait of rise a starts its next step at that gait's start state x_0(a) and
must end it at x_0(b) (after the impact) to go on with the gait of rise b.
:class:`TransitionProblem` is the same NLP with the first node fixed at x_0(a), the
stair behind at -a, the stair ahead at b, and the reset target x_0(b)
(:func:`optimize_transition`); with a = b it is solved by the periodic gait.

**Late-reveal steps.** A walker that learns the rise of the stair it steps onto only
part-way through the step (perception preview) has by then walked the gait it assumed.
:class:`RevealProblem` is the transition NLP with everything up to the reveal node
fixed to the assumed gait (the walker's past) and only the rest of the step free:
from the reveal on, the joints follow their own Bezier polynomials in the phase of the
rest of the step, and the step lands on the revealed stair with the impact leading to
the start of that stair's gait (:func:`optimize_reveal`). With the reveal at node 0 it
is the transition step.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field, replace
from math import comb

import casadi as ca
import numpy as np

from .errors import GaitError, StateError

__all__ = [
    "Gait",
    "GaitOptions",
    "GaitProblem",
    "optimize_gait",
    "gait_problem",
    "TransitionProblem",
    "optimize_transition",
    "transition_problem",
    "transition_options",
    "transition_guess",
    "RevealProblem",
    "optimize_reveal",
    "reveal_problem",
    "reveal_node",
    "REVEAL_RESET_WEIGHT",
    "REVEAL_TAIL_SCALE",
    "blend_gaits",
    "gait_metrics",
    "cold_start_guess",
    "bezier",
    "bezier_derivative",
    "stair_profile",
    "reset_map",
]

NQ = 7
NX = 14
NU = 4
RESET_ROWS = [2, 3, 4, 5, 6, 9, 10, 11, 12, 13]  # pitch, joints and their rates
ACTUATED = slice(3, 7)
GRAVITY = 9.81  # [m/s^2], only to scale the force rows
# Variable scaling (IPOPT works on w / scale): contact forces in body weights,
# accelerations in units of 10 rad/s^2; without it IPOPT stalls on the cold start.
ACC_SCALE = 10.0
# Pivot ordering and scaling of MUMPS: its default scaling costs more than the whole
# rest of an iteration on this KKT system; METIS ordering with no scaling is 3x faster.
MUMPS_OPTIONS = {"mumps_permuting_scaling": 0, "mumps_scaling": 0, "mumps_pivot_order": 5}


# --------------------------------------------------------------------------- data
@dataclass(frozen=True)
class Gait:
    """One step of a periodic stair gait, stance (right) toe at the origin, ends at
    touchdown (the state before the impact)."""

    height: float
    """stair rise [m]: > 0 up, < 0 down, 0 flat"""
    t: np.ndarray
    """(K+1,) node times [s], t[0] = 0, t[-1] = duration"""
    x: np.ndarray
    """(14, K+1) states [q; dq] at the nodes"""
    u: np.ndarray
    """(4, K+1) motor torques at the nodes [N m]"""
    x_mid: np.ndarray
    """(14, K) Hermite–Simpson midpoint states"""
    u_mid: np.ndarray
    """(4, K) midpoint torques [N m]"""
    dx: np.ndarray
    """(14, K+1) f(x, u) at the nodes (slopes of the Hermite interpolant)"""
    lam: np.ndarray
    """(2, K+1) ground force [lam_x, lam_z] on the stance toe at the nodes [N]"""
    bezier: np.ndarray
    """(4, M+1) Bezier coefficients of q[3:7] in the phase s (:meth:`phase`) [rad]"""
    meta: dict = field(default_factory=dict)
    """status, iterations, solve_s, cost, max_abs_u, step_length_m, duration_s, ..."""

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        n = t.size
        shapes = {
            "x": (NX, n),
            "u": (NU, n),
            "x_mid": (NX, n - 1),
            "u_mid": (NU, n - 1),
            "dx": (NX, n),
            "lam": (2, n),
        }
        for name, shape in shapes.items():
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != shape:
                raise StateError(f"Gait.{name} has shape {arr.shape}; expected {shape}")
            object.__setattr__(self, name, arr)
        alpha = np.asarray(self.bezier, dtype=float)
        if alpha.ndim != 2 or alpha.shape[0] != NU or alpha.shape[1] < 2:
            raise StateError(f"Gait.bezier has shape {alpha.shape}; expected (4, M+1), M >= 1")
        if n < 2 or t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise StateError("Gait.t must start at 0 and increase, with at least 2 nodes")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "bezier", alpha)
        object.__setattr__(self, "height", float(self.height))

    @property
    def direction(self) -> str:
        """ "up", "down" or "flat"."""
        if self.height > 0:
            return "up"
        return "down" if self.height < 0 else "flat"

    @property
    def duration(self) -> float:
        """Step duration T [s]."""
        return float(self.t[-1])

    @property
    def nodes(self) -> int:
        """Number of collocation nodes K+1."""
        return int(self.t.size)

    def _interval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interval index k, local phase tau in [0, 1] and interval length for times t."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)
        h = self.t[k + 1] - self.t[k]
        return k, (t - self.t[k]) / h, h

    def state_at(self, t) -> np.ndarray:
        """States at times t [s] (clipped to [0, T]) by the Hermite cubic of each
        interval (through x_k, x_{k+1} with slopes dx_k, dx_{k+1}; it passes through the
        Hermite–Simpson midpoint): (14,) for a scalar t, (14, n) for n times."""
        scalar = np.ndim(t) == 0
        k, tau, h = self._interval(np.atleast_1d(t))
        h00, h10, h01, h11 = _hermite_basis(tau)
        x = (
            h00 * self.x[:, k]
            + h10 * h * self.dx[:, k]
            + h01 * self.x[:, k + 1]
            + h11 * h * self.dx[:, k + 1]
        )
        return x[:, 0] if scalar else x

    def input_at(self, t) -> np.ndarray:
        """Torques [N m] at times t (clipped to [0, T]) by the quadratic through u_k,
        u_mid_k, u_{k+1} on each interval: (4,) or (4, n)."""
        scalar = np.ndim(t) == 0
        k, tau, _ = self._interval(np.atleast_1d(t))
        w0 = 2 * (tau - 0.5) * (tau - 1)
        wm = -4 * tau * (tau - 1)
        w1 = 2 * tau * (tau - 0.5)
        u = w0 * self.u[:, k] + wm * self.u_mid[:, k] + w1 * self.u[:, k + 1]
        return u[:, 0] if scalar else u

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(x_ref (14, n+1), u_ref (4, n)) at period dt [s], n = round(duration / dt):
        states at t = 0, dt, ..., n dt by :meth:`state_at`, torques at
        t = 0, ..., (n-1) dt by :meth:`input_at`."""
        if not dt > 0:
            raise ValueError(f"sample period dt must be > 0, got {dt}")
        n = max(1, round(self.duration / dt))
        times = np.arange(n + 1) * dt
        return self.state_at(times), self.input_at(times[:-1])

    @property
    def bezier_start(self) -> float:
        """Time [s] from which the joints follow the Bezier polynomials: 0, or for a
        late-reveal step the reveal (before it, they follow the assumed gait's)."""
        return float(self.meta.get("bezier_start_s", 0.0))

    def phase(self, t):
        """Phase s = (t - t0) / (T - t0) of the virtual constraints at times t [s]
        (t0 = :attr:`bezier_start`; s = t / T for a gait or transition step). Not
        clipped, and works on CasADi expressions too."""
        t0 = self.bezier_start
        return (t - t0) / (self.duration - t0)

    def bezier_at(self, t) -> np.ndarray:
        """The virtual constraints q[3:7] at times t [s]: (4,) or (4, n)."""
        s = np.clip(self.phase(np.asarray(t, dtype=float)), 0.0, 1.0)
        return bezier(self.bezier, s)


@dataclass(frozen=True)
class GaitOptions:
    """Settings of the gait NLP (the stair height is a parameter of the solve)."""

    nodes: int = 21
    """collocation nodes K+1 (K Hermite–Simpson intervals)"""
    duration: float = 1.0
    """step duration T [s]"""
    bezier_degree: int = 5
    """degree M of the virtual constraints"""
    speed: float = 0.75
    """average forward speed [m/s]; step length L = speed * duration"""
    normal_force_min: float = 20.0
    """lower bound on the stance normal force [N]"""
    friction: float = 0.6
    """friction coefficient of the ground, stance toe and impact (the plant's); the
    gaits are designed with the smaller mu_design"""
    mu_design: float = 0.5
    """friction coefficient the gaits are designed with, for the stance force and the
    impact impulse (<= friction: the difference is the closed loop's slip margin)"""
    knee_min: float = 0.1
    """lower bound on both knee angles q2R, q2L [rad] (> 0: no hyperextension, and the
    legs stay away from the straight-leg singularity)"""
    knee_max: float = 2.0
    """upper bound on both knee angles [rad]"""
    pitch_min: float = -0.1
    """lower bound on the torso pitch [rad] (< 0: leaning back)"""
    pitch_max: float = 0.45
    """upper bound on the torso pitch [rad] (> 0: leaning forward; 26 degrees, active
    in the torque-optimal gaits of flat ground, every rise up and the shallow descents)"""
    torque_max: float = 100.0
    """motor torque bound |u| [N m]"""
    clearance: float = 0.10
    """swing-toe height above the stance toe at t = T/2 [m]"""
    nose_setback: float = 0.15
    """distance of each stair's riser before the landing point [m]"""
    edge_margin: float = 0.02
    """how far the stair bound carries each stair's top past its edge [m]"""
    edge_ramp: float = 0.02
    """width of the ramp that then takes the bound down to the lower stair [m]"""
    riser_clearance: float = 0.03
    """height the swing toe keeps above the higher stair's top over each riser, from
    edge_margin before it to edge_margin after it [m]. Without it the optimal gaits
    skim the stair's corner at zero height, and the closed loop, which tracks the swing
    toe within a few millimetres, clipped it (0.4 mm below on a 0.10 m rise). 1 cm was
    enough for the nominal walker; with the plant 10 % heavier than the model (D x 1.1)
    its swing toe sags more, and 3 cm took random staircases of seeds 0 and 1 from 6/8
    and 4/8 steps to 8/8"""
    stair_checks_per_interval: int = 6
    """swing-toe stair checks per interval: the node and n - 1 points of the Hermite
    cubic (n even, so that the midpoint is one of them)"""
    touchdown_vz_max: float = -0.05
    """upper bound on the swing-toe vertical velocity at touchdown [m/s]"""
    impulse_min: float = 1.0
    """lower bound on the normal impact impulse [N s]"""
    max_toe_drift: float = 1e-3
    """bound on the stance-toe drift at the nodes and midpoints [m] (safety, inactive)"""
    regularization: float = 0.0
    """weight of the integral of ||dq||^2 added to the cost"""
    tol: float = 1e-10
    """IPOPT tolerance (tight, so that rebuilds reproduce the cost)"""
    max_iter: int = 3000
    """IPOPT iteration limit"""
    print_level: int = 0
    """IPOPT print level (0 silent, 5 one line per iteration)"""

    def __post_init__(self) -> None:
        checks = {
            "nodes": self.nodes >= 3,
            "duration": self.duration > 0,
            "bezier_degree": self.bezier_degree >= 2,
            "speed": self.speed > 0,
            "normal_force_min": self.normal_force_min >= 0,
            "friction": self.friction > 0,
            "mu_design": 0 < self.mu_design <= self.friction,
            "knee_min": 0 <= self.knee_min < self.knee_max,
            "knee_max": self.knee_max <= math.pi,
            "pitch_min": -1.5 <= self.pitch_min < self.pitch_max,
            "pitch_max": self.pitch_max <= 1.5,
            "torque_max": self.torque_max > 0,
            "nose_setback": self.nose_setback > 0,
            "edge_margin": self.edge_margin >= 0,
            "edge_ramp": self.edge_ramp > 0,
            "stair_checks_per_interval": self.stair_checks_per_interval >= 2
            and self.stair_checks_per_interval % 2 == 0,
            "impulse_min": self.impulse_min >= 0,
            "max_toe_drift": self.max_toe_drift > 0,
            "regularization": self.regularization >= 0,
            "tol": self.tol > 0,
            "max_iter": self.max_iter > 0,
            "print_level": 0 <= self.print_level <= 12,
        }
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            values = ", ".join(f"{name} = {getattr(self, name)!r}" for name in bad)
            raise ValueError(f"invalid gait options: {values}")

    @property
    def step_length(self) -> float:
        """Step length L [m]."""
        return self.speed * self.duration


# ----------------------------------------------------------------- math helpers
def bezier(alpha, s):
    """Bezier polynomial with coefficients alpha (n, M+1) at phase s: numbers (s scalar
    or (m,), result (n,) or (n, m)) or CasADi symbols (s a Python number)."""
    m = alpha.shape[1] - 1
    if isinstance(alpha, np.ndarray):
        s = np.asarray(s, dtype=float)
        basis = np.array([comb(m, i) * s**i * (1 - s) ** (m - i) for i in range(m + 1)])
        return alpha @ basis
    return sum(comb(m, i) * s**i * (1 - s) ** (m - i) * alpha[:, i] for i in range(m + 1))


def bezier_derivative(alpha, s):
    """d/ds of :func:`bezier` (same arguments)."""
    return bezier(_derivative_coefficients(alpha), s)


def _derivative_coefficients(alpha):
    """Coefficients (n, M) of the derivative of the Bezier polynomial alpha (n, M+1)."""
    m = alpha.shape[1] - 1
    return m * (alpha[:, 1:] - alpha[:, :-1])


def _fit_bezier(joints: np.ndarray, s: np.ndarray, degree: int) -> np.ndarray:
    """Least-squares Bezier coefficients (4, degree+1) of joint samples (4, n) at phases s."""
    basis = np.array([comb(degree, i) * s**i * (1 - s) ** (degree - i) for i in range(degree + 1)])
    coef, *_ = np.linalg.lstsq(basis.T, joints.T, rcond=None)
    return coef.T


def _hermite_basis(tau):
    """Cubic Hermite basis (h00, h10, h01, h11) at local phase tau in [0, 1]."""
    return (
        2 * tau**3 - 3 * tau**2 + 1,
        tau**3 - 2 * tau**2 + tau,
        -2 * tau**3 + 3 * tau**2,
        tau**3 - tau**2,
    )


def _hermite_positions(X, tau: float, dt: float):
    """Positions (7, K) at local phase tau of every interval, on the Hermite cubic
    through the node states X (14, K+1) (position slopes dq)."""
    h00, h10, h01, h11 = _hermite_basis(tau)
    q, dq = X[:NQ, :], X[NQ:, :]
    return h00 * q[:, :-1] + h10 * dt * dq[:, :-1] + h01 * q[:, 1:] + h11 * dt * dq[:, 1:]


def _ramp(xi, width: float):
    """0 for xi <= 0, 1 for xi >= width, quintic smootherstep in between (C2)."""
    r = ca.fmin(ca.fmax(xi / width, 0), 1)
    return r**3 * (10 - 15 * r + 6 * r**2)


def stair_profile(
    x,
    height: float,
    step_length: float = 0.75,
    nose_setback: float = 0.15,
    from_height: float | None = None,
):
    """Top of the stair boxes [m] under swing-toe positions x [m] (stance toe at the
    origin): -from_height before the current riser (the rise of the step that ended on
    the stance stair; None: height, as on a uniform staircase), 0 on the stance stair,
    height past the next riser."""
    x = np.asarray(x, dtype=float)
    behind = height if from_height is None else from_height
    return np.where(
        x < -nose_setback, -behind, np.where(x < step_length - nose_setback, 0.0, height)
    )


def _stair_bound(x, behind, ahead, step_length: float, options: GaitOptions):
    """C2 lower bound of the swing toe's height (symbolic in x and the two rises: behind
    the stance stair, its top at -behind, and ahead, the next stair's top): each stair's
    top reaches edge_margin past its edge, then a ramp of width edge_ramp joins the
    lower stair; the ramps sit before a rising riser (rise > 0), after a falling one.
    Over each riser (rise != 0) a bump of riser_clearance rises on a ramp that ends
    edge_margin before the riser and falls on one that starts edge_margin after it."""
    ramp, margin, lift = options.edge_ramp, options.edge_margin, options.riser_clearance

    def shift(rise):
        return ca.if_else(rise > 0, margin + ramp, -margin)

    def bump(rise, riser):
        height = ca.if_else(ca.fabs(rise) > 0, lift, 0.0)
        return height * (_ramp(x - riser + margin + ramp, ramp) - _ramp(x - riser - margin, ramp))

    riser_now = -options.nose_setback
    riser_next = step_length - options.nose_setback
    return (
        -behind
        + behind * _ramp(x - riser_now + shift(behind), ramp)
        + ahead * _ramp(x - riser_next + shift(ahead), ramp)
        + bump(behind, riser_now)
        + bump(ahead, riser_next)
    )


def reset_map(walker, x_minus):
    """Impact, relabel and re-base to the new stance toe: x_T -> x_0 of the next step.
    Returns (x_plus (14,), impulse (2,) [N s], v_trailing (2,) [m/s]) as numpy arrays
    for a numeric state, as CasADi expressions for a symbolic one."""
    x_plus, impulse, v_trailing = walker.impact(x_minus)
    toe = walker.p_swing(x_minus[:NQ])
    if isinstance(x_plus, ca.DM):
        x_plus = np.array(x_plus).ravel()
        x_plus[:2] -= np.array(toe).ravel()
        return x_plus, np.array(impulse).ravel(), np.array(v_trailing).ravel()
    x_plus = ca.vertcat(x_plus[0] - toe[0], x_plus[1] - toe[1], x_plus[2:])
    return x_plus, impulse, v_trailing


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
        bezier=_fit_bezier(joints, s_all, opt.bezier_degree),
        meta={"status": "cold start guess"},
    )


# ------------------------------------------------------------------ the NLP
class _Rows:
    """Constraint rows with their bounds, collected while building the NLP."""

    def __init__(self) -> None:
        self.exprs: list = []
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []

    def equal(self, expr) -> None:
        self.add(expr, 0.0, 0.0)

    def add(self, expr, lower: float, upper: float) -> None:
        expr = ca.vec(expr)
        self.exprs.append(expr)
        self.lower.append(np.full(expr.numel(), lower))
        self.upper.append(np.full(expr.numel(), upper))

    def stacked(self):
        return ca.vertcat(*self.exprs), np.concatenate(self.lower), np.concatenate(self.upper)


class _StepNLP(ABC):
    """One step in single stance on the right toe by Hermite–Simpson collocation, for
    one walker and one set of options: the decision vector, the rows every step has
    (dynamics, virtual constraints, contact, swing toe and stairs, impact), the bounds,
    the solve. The subclasses choose the NLP parameters and the boundary conditions.

    Decision vector, by blocks: node states x (14, K+1) and torques u (4, K+1),
    midpoint states and torques, accelerations and stance forces at nodes and
    midpoints, Bezier coefficients (4, M+1).
    """

    _name = "step"
    _held_torque = False
    """True: the touchdown torque, held through the impact (legs relabelled), must keep
    the new stance toe's force in the design cone"""
    _reset_weight: float | None = None
    """None: the impact must reach the target exactly; a weight: its squared error in the
    cost instead"""
    _free = 0
    """first free node: the nodes before it, the intervals before it and its state are
    fixed by the variable bounds, and no row is built on them alone"""
    _tail_range: tuple[float, float] | None = None
    """None: the step's duration is the options'; (lo, hi): the duration of the free
    part is a decision variable ("tail", [s]) in these bounds"""

    def __init__(self, walker, options: GaitOptions | None = None):
        self.walker = walker
        self.options = options or GaitOptions()
        t0 = time.perf_counter()
        self._layout()
        self._build()
        self.build_s = time.perf_counter() - t0
        """time to build the NLP and the solver [s]"""

    # -------------------------------------------------------------- layout
    def _layout(self) -> None:
        K = self.options.nodes - 1
        sizes = {
            "x": (NX, K + 1),
            "u": (NU, K + 1),
            "x_mid": (NX, K),
            "u_mid": (NU, K),
            "ddq": (NQ, K + 1),
            "ddq_mid": (NQ, K),
            "lam": (2, K + 1),
            "lam_mid": (2, K),
            "bezier": (NU, self.options.bezier_degree + 1),
        }
        if self._tail_range is not None:
            sizes["tail"] = (1, 1)
        self._blocks, n = {}, 0
        for name, (rows, cols) in sizes.items():
            self._blocks[name] = (n, rows, cols)
            n += rows * cols
        self.n_variables = n
        weight = self.walker.total_mass * GRAVITY
        self._scale = {"lam": weight, "lam_mid": weight, "ddq": ACC_SCALE, "ddq_mid": ACC_SCALE}

    def _unpack(self, w) -> dict:
        """Decision vector -> dict of (rows, cols) blocks in physical units."""
        out = {}
        for name, (start, rows, cols) in self._blocks.items():
            block = w[start : start + rows * cols] * self._scale.get(name, 1.0)
            if isinstance(block, np.ndarray):
                out[name] = block.reshape(cols, rows).T
            else:
                out[name] = ca.reshape(block, rows, cols)
        return out

    def _pack(self, blocks: dict) -> np.ndarray:
        """dict of blocks in physical units -> (scaled) decision vector."""
        w = np.zeros(self.n_variables)
        for name, (start, rows, cols) in self._blocks.items():
            block = np.asarray(blocks[name], dtype=float).reshape(rows, cols).T.ravel()
            w[start : start + rows * cols] = block / self._scale.get(name, 1.0)
        return w

    # -------------------------------------------------------------- build
    def _build(self) -> None:
        walker, opt = self.walker, self.options
        xs, us = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
        qs = xs[:NQ]
        self._stance = ca.Function("stance", [xs, us], [walker.f(xs, us), walker.grf(xs, us)])
        self._toe_swing = ca.Function(
            "toe_swing", [xs], [walker.p_swing(qs), ca.mtimes(walker.J_swing(qs), xs[NQ:])]
        )
        self._toe_swing_q = ca.Function("toe_swing_q", [qs], [walker.p_swing(qs)])
        self._toe_stance_q = ca.Function("toe_stance_q", [qs], [walker.p_stance(qs)])

        w = ca.SX.sym("w", self.n_variables)
        v = self._unpack(w)
        params, behind, ahead, target, shift = self._parameters(v)
        rows = _Rows()
        self._dynamics_rows(v, rows)
        self._virtual_constraint_rows(v, rows)
        self._contact_rows(v, rows)
        self._swing_rows(v, behind, ahead, shift, rows)
        self._impact_rows(v, target, rows)
        cost = self._cost(v)
        g, self._lbg, self._ubg = rows.stacked()
        self.n_constraints = g.numel()
        self._lbw, self._ubw = self._variable_bounds()

        ipopt = {
            "tol": opt.tol,
            "acceptable_tol": opt.tol,
            "constr_viol_tol": opt.tol,
            "max_iter": opt.max_iter,
            "mu_strategy": "monotone",  # the adaptive strategy fails on cold starts
            "print_level": opt.print_level,
            "sb": "yes",
            "linear_solver": "mumps",
            **MUMPS_OPTIONS,
        }
        nlp = {"x": w, "p": params, "f": cost, "g": g}
        self.solver = ca.nlpsol(
            self._name, "ipopt", nlp, {"ipopt": ipopt, "print_time": False, "expand": True}
        )
        self._cost_fun = ca.Function("cost", [w, params], [cost])

    def _tail(self, v: dict):
        """Duration of the free part [s]: T - t0, or the decision variable."""
        if self._tail_range is not None:
            return v["tail"][0, 0]
        opt = self.options
        return opt.duration * (opt.nodes - 1 - self._free) / (opt.nodes - 1)

    def _interval_lengths(self, v: dict) -> list:
        """Length [s] of each of the K intervals: T / K in the fixed part, the free
        part's duration over its intervals after it."""
        opt = self.options
        K, f = opt.nodes - 1, self._free
        return [opt.duration / K] * f + [self._tail(v) / (K - f)] * (K - f)

    @abstractmethod
    def _parameters(self, v: dict) -> tuple:
        """(NLP parameter vector, rise behind the stance stair, rise ahead, the state
        (14,) the reset map must send the touchdown state to, how far [m] the stance
        toe stands past its planned landing point)."""

    @abstractmethod
    def _start_rows(self, X, rows: _Rows) -> None:
        """Rows of the initial node X[:, 0] (the stance toe pinned there)."""

    def _dynamics_rows(self, v: dict, rows: _Rows) -> None:
        """Implicit stance dynamics at nodes and midpoints, Hermite–Simpson defects."""
        opt = self.options
        K = opt.nodes - 1
        h = self._interval_lengths(v)
        f = self._free
        X, Xm = v["x"], v["x_mid"]
        nodes = [X[:, f:], v["u"][:, f:], v["ddq"][:, f:], v["lam"][:, f:]]
        mids = [Xm[:, f:], v["u_mid"][:, f:], v["ddq_mid"][:, f:], v["lam_mid"][:, f:]]
        rows.equal(self.walker.residual.map(K + 1 - f)(*nodes))
        rows.equal(self.walker.residual.map(K - f)(*mids))
        F = ca.vertcat(X[NQ:, :], v["ddq"])
        Fm = ca.vertcat(Xm[NQ:, :], v["ddq_mid"])
        for k in range(f, K):
            mid = (X[:, k] + X[:, k + 1]) / 2 + h[k] / 8 * (F[:, k] - F[:, k + 1])
            rows.equal(Xm[:, k] - mid)
            rows.equal(X[:, k + 1] - X[:, k] - h[k] / 6 * (F[:, k] + 4 * Fm[:, k] + F[:, k + 1]))
        # the stance toe: pinned at the start, its collocation drift bounded elsewhere
        self._start_rows(X, rows)
        toe = self._toe_stance_q.map(K - f)
        drift = ca.horzcat(toe(X[:NQ, f + 1 :]), toe(Xm[:NQ, f:]))
        rows.add(drift, -opt.max_toe_drift, opt.max_toe_drift)

    def _virtual_constraint_rows(self, v: dict, rows: _Rows) -> None:
        """q[3:7] = B(s) and dq[3:7] = B'(s) / T_vc at every free node, in the phase
        s = (t - t0) / T_vc of the free part (t0 its start, T_vc = T - t0; s = t / T
        when the whole step is free); at its first node ddq[3:7] = B''(0) / T_vc^2."""
        opt = self.options
        K, f = opt.nodes - 1, self._free
        T_vc = self._tail(v)
        alpha = v["bezier"]
        for k in range(f, K + 1):
            s = (k - f) / (K - f)
            rows.equal(v["x"][ACTUATED, k] - bezier(alpha, s))
            rows.equal(v["x"][NQ + 3 : NX, k] - bezier_derivative(alpha, s) / T_vc)
        ddalpha = _derivative_coefficients(alpha)
        rows.equal(v["ddq"][ACTUATED, f] - bezier_derivative(ddalpha, 0.0) / T_vc**2)

    def _contact_rows(self, v: dict, rows: _Rows) -> None:
        """Normal force margin and design friction cone at every node and midpoint, in
        body weights so that the rows are O(1)."""
        opt = self.options
        weight = self.walker.total_mass * GRAVITY
        f = self._free
        lam = ca.horzcat(v["lam"][:, f:], v["lam_mid"][:, f:]) / weight
        rows.add(lam[1, :], opt.normal_force_min / weight, ca.inf)
        rows.add(lam[0, :] - opt.mu_design * lam[1, :], -ca.inf, 0.0)
        rows.add(-lam[0, :] - opt.mu_design * lam[1, :], -ca.inf, 0.0)

    def _swing_rows(self, v: dict, behind, ahead, shift, rows: _Rows) -> None:
        """Touchdown at (L - shift, ahead) moving down, mid-step clearance, stair boxes
        (the stance stair's top at 0, the one behind at -behind, the next at ahead;
        the risers `shift` nearer than for a stance toe on its planned landing point),
        so that a step from a toe that landed `shift` long lands where it was meant to."""
        opt = self.options
        K = opt.nodes - 1
        f = self._free
        dt = self._interval_lengths(v)[f]  # every free interval's
        X, Xm = v["x"], v["x_mid"]
        L = opt.step_length
        p_T, v_T = self._toe_swing(X[:, K])
        rows.equal(p_T - ca.vertcat(L - shift, ahead))
        rows.add(v_T[1], -ca.inf, opt.touchdown_vz_max)
        if (K % 2 == 0 and K // 2 > f) or (K % 2 == 1 and K // 2 >= f):  # else fixed
            x_half = X[:, K // 2] if K % 2 == 0 else Xm[:, K // 2]
            rows.add(self._toe_swing(x_half)[0][1], opt.clearance, ca.inf)
        # stair checks at the free inner nodes (the contact points are exempt) and
        # inside each free interval on the Hermite cubic of the positions (its midpoint
        # is x_mid)
        points = [self._toe_swing_q.map(K - 1 - f)(X[:NQ, f + 1 : K])]
        toe = self._toe_swing_q.map(K - f)
        n_sub = opt.stair_checks_per_interval
        for j in range(1, n_sub):
            q_sub = Xm[:NQ, :] if 2 * j == n_sub else _hermite_positions(X, j / n_sub, dt)
            points.append(toe(q_sub[:, f:]))
        p = ca.horzcat(*points)
        rows.add(p[1, :] - _stair_bound(p[0, :] + shift, behind, ahead, L, opt), 0.0, ca.inf)

    def _impact_rows(self, v: dict, target, rows: _Rows) -> None:
        """Reset map sends x_T to the target (or, with a reset weight, near it: see
        :meth:`_cost`); physical impulse; trailing toe lifts off."""
        opt = self.options
        x_reset, impulse, v_trailing = reset_map(self.walker, v["x"][:, -1])
        # pitch, joints and their rates; base x, z and their rates follow from the new
        # stance toe at the origin and at rest, as in the target (imposing them too
        # would repeat those rows)
        self._reset_residual = x_reset[RESET_ROWS] - target[RESET_ROWS]
        if self._reset_weight is None:
            rows.equal(self._reset_residual)
        mu = opt.mu_design
        rows.add(impulse[1], opt.impulse_min, ca.inf)
        rows.add(impulse[0] - mu * impulse[1], -ca.inf, 0.0)
        rows.add(-impulse[0] - mu * impulse[1], -ca.inf, 0.0)
        rows.add(v_trailing[1], 0.0, ca.inf)
        if self._held_torque:
            # the torque of the touchdown sample is held through the impact until the
            # next control update: on the new stance toe (legs relabelled) it must
            # keep that toe's force in the design cone too
            u_held = v["u"][[2, 3, 0, 1], -1]
            weight = self.walker.total_mass * GRAVITY
            lam = self.walker.grf(x_reset, u_held) / weight
            rows.add(lam[1], opt.normal_force_min / weight, ca.inf)
            rows.add(lam[0] - mu * lam[1], -ca.inf, 0.0)
            rows.add(-lam[0] - mu * lam[1], -ca.inf, 0.0)

    def _cost(self, v: dict):
        """Simpson quadrature of ||u||^2 (+ regularization times that of ||dq||^2,
        + the reset weight times the squared reset error)."""
        opt = self.options
        h = ca.horzcat(*self._interval_lengths(v))

        def simpson(nodes, mids):
            return ca.sum2(h / 6 * (nodes[:, :-1] + 4 * mids + nodes[:, 1:]))

        cost = simpson(ca.sum1(v["u"] ** 2), ca.sum1(v["u_mid"] ** 2))
        if self._reset_weight is not None:
            cost = cost + self._reset_weight * ca.sumsqr(self._reset_residual)
        if opt.regularization > 0:
            dq2 = ca.sum1(v["x"][NQ:, :] ** 2)
            dq2_mid = ca.sum1(v["x_mid"][NQ:, :] ** 2)
            cost = cost + opt.regularization * simpson(dq2, dq2_mid)
        return cost

    def _variable_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Torque bounds; the posture bounds on the torso pitch and the knees; wide
        bounds on the rest of the state that keep IPOPT's iterates where the model is
        meaningful (hip above the toe, hips within one turn)."""
        opt = self.options
        K = opt.nodes - 1
        q_lo = np.array([-3.0, 0.0, opt.pitch_min, 0.0, opt.knee_min, 0.0, opt.knee_min])
        q_hi = np.array([3.0, 2.0, opt.pitch_max, 2 * np.pi, opt.knee_max, 2 * np.pi, opt.knee_max])
        dq_max = np.full(NQ, 30.0)  # [m/s], [rad/s]
        x_lo, x_hi = np.r_[q_lo, -dq_max], np.r_[q_hi, dq_max]
        ddq_max, alpha_max = 1000.0, 10.0
        lo, hi = {}, {}
        for suffix, n in (("", K + 1), ("_mid", K)):
            lo["x" + suffix] = np.tile(x_lo[:, None], n)
            hi["x" + suffix] = np.tile(x_hi[:, None], n)
            lo["u" + suffix] = np.full((NU, n), -opt.torque_max)
            hi["u" + suffix] = np.full((NU, n), opt.torque_max)
            lo["ddq" + suffix] = np.full((NQ, n), -ddq_max)
            hi["ddq" + suffix] = np.full((NQ, n), ddq_max)
            lo["lam" + suffix] = np.full((2, n), -np.inf)
            hi["lam" + suffix] = np.full((2, n), np.inf)
        lo["bezier"] = np.full((NU, opt.bezier_degree + 1), -alpha_max)
        hi["bezier"] = np.full((NU, opt.bezier_degree + 1), alpha_max)
        if self._tail_range is not None:
            lo["tail"], hi["tail"] = np.array([[self._tail_range[0]]]), np.array([[self._tail_range[1]]])
        return self._pack(lo), self._pack(hi)

    # -------------------------------------------------------------- solve
    def initial_vector(self, initial: Gait) -> np.ndarray:
        """Decision vector from a gait, resampled with its own interpolants when its grid
        or Bezier degree differ from this problem's; accelerations and forces from
        walker.f and walker.grf at its states and torques."""
        opt = self.options
        K = opt.nodes - 1
        if initial.nodes == opt.nodes and np.isclose(initial.duration, opt.duration):
            x, u, xm, um = initial.x, initial.u, initial.x_mid, initial.u_mid
        else:
            t = np.linspace(0.0, initial.duration, opt.nodes)
            tm = (t[:-1] + t[1:]) / 2
            x, u = initial.state_at(t), initial.input_at(t)
            xm, um = initial.state_at(tm), initial.input_at(tm)
        t0 = self._bezier_start()
        if initial.bezier.shape[1] == opt.bezier_degree + 1 and initial.bezier_start == t0:
            alpha = initial.bezier
        else:  # fitted in this problem's phase to the guess's own polynomials
            s = np.linspace(0.0, 1.0, 2 * K + 1)
            t_fit = (t0 + s * (opt.duration - t0)) * initial.duration / opt.duration
            alpha = _fit_bezier(initial.bezier_at(t_fit), s, opt.bezier_degree)
        dx, lam = (np.array(a) for a in self._stance.map(K + 1)(x, u))
        dx_mid, lam_mid = (np.array(a) for a in self._stance.map(K)(xm, um))
        blocks = {"x": x, "u": u, "x_mid": xm, "u_mid": um, "bezier": alpha}
        if self._tail_range is not None:
            blocks["tail"] = np.array([[opt.duration - t0]])
        blocks.update(ddq=dx[NQ:], ddq_mid=dx_mid[NQ:], lam=lam, lam_mid=lam_mid)
        return self._pack(blocks)

    def _bezier_start(self) -> float:
        """Time [s] of the first free node, where the virtual constraints start."""
        opt = self.options
        return opt.duration * self._free / (opt.nodes - 1)

    def _fixed_bounds(self, past: Gait) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds with everything before the first free node, and its state,
        fixed to the gait `past` (on this problem's grid)."""
        if past.nodes != self.options.nodes or not np.isclose(past.duration, self.options.duration):
            raise ValueError(
                f"the fixed part must come from a gait on this problem's grid "
                f"({self.options.nodes} nodes over {self.options.duration:g} s); got "
                f"{past.nodes} nodes over {past.duration:g} s"
            )
        w_past = self.initial_vector(past)
        lbw, ubw = self._lbw.copy(), self._ubw.copy()
        for name, (start, rows, _) in self._blocks.items():
            cols = {"x": self._free + 1, "bezier": 0, "tail": 0}.get(name, self._free)
            fixed = slice(start, start + rows * cols)
            lbw[fixed] = ubw[fixed] = w_past[fixed]
        return lbw, ubw

    def _run(self, w0: np.ndarray, params, bounds: tuple, what: str) -> tuple[np.ndarray, dict]:
        """Solve from w0 with parameters params and variable bounds (lbw, ubw); returns
        the solution and its meta (status, iterations, solve_s, cost). Raises GaitError
        when IPOPT fails, its message starting with `what`."""
        lbw, ubw = bounds
        t0 = time.perf_counter()
        sol = self.solver(
            x0=np.clip(w0, lbw, ubw), p=params, lbx=lbw, ubx=ubw, lbg=self._lbg, ubg=self._ubg
        )
        solve_s = time.perf_counter() - t0
        stats = self.solver.stats()
        status = str(stats["return_status"])
        iterations = int(stats["iter_count"])
        if not stats["success"]:
            raise GaitError(
                f"{what} failed: IPOPT status {status!r} after {iterations} iterations",
                status=status,
                iterations=iterations,
            )
        w = np.array(sol["x"]).ravel()
        meta = {"status": status, "iterations": iterations, "solve_s": solve_s}
        meta["cost"] = float(self._cost_fun(w, params))
        return w, meta

    def _gait(self, height: float, w: np.ndarray, meta: dict, target=None) -> Gait:
        opt = self.options
        K = opt.nodes - 1
        v = self._unpack(w)
        # slopes and forces from the explicit model (they equal the solved ddq, lam to
        # the solver tolerance), so that the interpolant uses walker.f exactly
        dx, lam = (np.array(a) for a in self._stance.map(K + 1)(v["x"], v["u"]))
        if self._free:
            meta.update(bezier_start_s=self._bezier_start(), reveal_node=self._free)
        t0, f = self._bezier_start(), self._free
        tail = float(v["tail"][0, 0]) if self._tail_range is not None else opt.duration - t0
        t = np.r_[np.linspace(0.0, t0, f + 1)[:-1], t0 + np.linspace(0.0, tail, K - f + 1)]
        gait = Gait(
            height=height,
            t=t,
            x=v["x"],
            u=v["u"],
            x_mid=v["x_mid"],
            u_mid=v["u_mid"],
            dx=dx,
            lam=lam,
            bezier=v["bezier"],
            meta=meta,
        )
        lam_mid = np.array(self._stance.map(K)(v["x_mid"], v["u_mid"])[1])
        meta.update(gait_metrics(self.walker, gait, lam_mid=lam_mid, target=target))
        meta["options"] = asdict(opt)
        return gait


class GaitProblem(_StepNLP):
    """The periodic gait NLP for one walker and one set of options, built once;
    :meth:`solve` takes the stair height as a parameter (the rise behind the stance
    stair and the rise ahead are both the height, and the reset map must send the
    touchdown state to the step's own start state)."""

    _name = "gait"

    def _parameters(self, v: dict) -> tuple:
        height = ca.SX.sym("h")
        return height, height, height, v["x"][:, 0], 0.0

    def _start_rows(self, X, rows: _Rows) -> None:
        q0, dq0 = X[:NQ, 0], X[NQ:, 0]
        rows.equal(self.walker.p_stance(q0))
        rows.equal(ca.mtimes(self.walker.J(q0), dq0))

    def solve(self, height: float, initial: Gait | None = None) -> Gait:
        """Optimal gait for stair rise `height` [m] from the initial guess `initial`
        (None: :func:`cold_start_guess`). Raises GaitError when IPOPT fails."""
        height = float(height)
        if not math.isfinite(height):
            raise ValueError(f"stair height must be finite, got {height}")
        if initial is None:
            initial = cold_start_guess(self.walker, height, self.options)
        w, meta = self._run(
            self.initial_vector(initial),
            height,
            (self._lbw, self._ubw),
            f"gait optimization for stair height {height:+.3f} m",
        )
        return self._gait(height, w, meta)


class TransitionProblem(_StepNLP):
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

    def __init__(
        self,
        walker,
        options: GaitOptions | None = None,
        reset_weight: float | None = None,
        held_torque: bool = False,
    ):
        if reset_weight is not None and not reset_weight > 0:
            raise ValueError(f"reset weight must be > 0 or None, got {reset_weight}")
        self._reset_weight = reset_weight
        self._held_torque = bool(held_torque)
        super().__init__(walker, options)

    def _guess(self, before: Gait, after: Gait) -> Gait:
        return transition_guess(before, after)

    def _parameters(self, v: dict) -> tuple:
        params = ca.SX.sym("p", 3 + NX)
        return params, params[0], params[1], params[3:], params[2]

    def _start_rows(self, X, rows: _Rows) -> None:
        """None: the bounds fix the whole initial node."""

    def solve(
        self,
        before: Gait,
        after: Gait,
        initial: Gait | None = None,
        start: np.ndarray | None = None,
        shift: float = 0.0,
    ) -> Gait:
        """The transition from the gait `before` (rise a; this step starts at its start
        state, or at `start` (14,) when given, e.g. the walker's own state after an
        impact) to the periodic gait `after` (rise b; this step's impact leads to its
        start state), from the initial guess `initial` (None: :func:`transition_guess`).
        `shift` [m]: how far the stance toe stands past its planned landing point (the
        step then lands at L - shift, on the planned point). The result has height b,
        meta["from_height"] = a, meta["to_height"] = b, meta["shift_m"] = shift.
        Raises GaitError when IPOPT fails."""
        if not (math.isfinite(shift) and abs(shift) < self.options.nose_setback):
            raise ValueError(
                f"shift {shift} m: the stance toe must stand within the nose setback "
                f"({self.options.nose_setback} m) of its planned landing point"
            )
        if "from_height" in after.meta:
            raise ValueError(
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
        w, meta = self._run(
            self.initial_vector(initial),
            np.r_[a, b, shift, x_target],
            (lbw, ubw),
            f"{self._what} from stair height {a:+.3f} m to {b:+.3f} m",
        )
        meta.update(from_height=a, to_height=b, shift_m=float(shift))
        gait = self._gait(b, w, meta, target=x_target)
        gait.meta["start_error"] = float(np.abs(gait.x[:, self._free] - x_start).max())
        gait.meta["reset_state"] = reset_map(self.walker, gait.x[:, -1])[0].tolist()
        return gait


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

    With the reveal 0.3 s before touchdown, the exact reset onto x_0(b) is infeasible
    for 15 of the 20 ordered pairs of rises in {0, +-0.075, +-0.15} m (IPOPT:
    infeasible), so by default (`reset_weight`) the reset error enters the cost with
    that weight instead, and the walker starts its next step near, not at, x_0(b);
    ``meta["reset_error"]`` says how near. ``reset_weight=None``: the exact reset."""

    _name = "reveal"
    _what = "late-reveal step"

    def __init__(
        self,
        walker,
        options: GaitOptions | None = None,
        node: int = 1,
        reset_weight: float | None = REVEAL_RESET_WEIGHT,
        held_torque: bool = False,
    ):
        K = (options or GaitOptions()).nodes - 1
        if not 1 <= node <= K - 2:
            raise ValueError(f"reveal node must be in [1, {K - 2}] (K = {K}), got {node}")
        self._free = int(node)
        rest = (options or GaitOptions()).duration * (K - node) / K
        self._tail_range = (REVEAL_TAIL_SCALE[0] * rest, REVEAL_TAIL_SCALE[1] * rest)
        super().__init__(walker, options, reset_weight, held_torque)

    def _guess(self, before: Gait, after: Gait) -> Gait:
        """The gait of a up to the reveal, then moving linearly in the phase onto the
        gait of b at touchdown."""
        s_r = self._free / (self.options.nodes - 1)
        return blend_gaits(before, after, lambda s: np.clip((s - s_r) / (1 - s_r), 0.0, 1.0))

    def solve(
        self,
        before: Gait,
        after: Gait,
        initial: Gait | None = None,
        start: np.ndarray | None = None,
    ) -> Gait:
        """The late-reveal step from the gait `before` (rise a, walked up to the reveal;
        any step on this problem's grid) onto the periodic gait `after` (rise b), its
        impact leading to meta["reset_state"]. `start` (14,): the state at the reveal
        (the walker's own, measured) instead of before's; the step then goes on from
        there, and before only fills in the past. The result has height b,
        meta["from_height"] = a, meta["to_height"] = b, meta["reveal_s"] = t_r and
        meta["past_error"], the largest deviation from `before` before the reveal.
        Raises GaitError when IPOPT fails."""
        shift = before.meta.get("shift_m", 0.0)
        gait = super().solve(before, after, initial, start=start, shift=shift)
        f = self._free
        past = np.abs(gait.x[:, :f] - before.x[:, :f]).max()
        gait.meta.update(reveal_s=self._bezier_start(), past_error=float(past))
        return gait


def gait_metrics(
    walker, gait: Gait, lam_mid: np.ndarray | None = None, target: np.ndarray | None = None
) -> dict:
    """Figures of a gait computed from its arrays: torque size and cost, step length,
    touchdown height, stance-toe drift, impact-reset error (max |reset(x_T) - target|,
    target None: the gait's own start x_0), contact-force and impulse margins, posture
    (pitch and knee ranges, hip height) at the nodes and midpoints, agreement of the
    joints with the Bezier polynomials and their derivatives."""
    K, T = gait.nodes - 1, gait.duration
    q_all = np.hstack([gait.x[:NQ], gait.x_mid[:NQ]])
    drift = np.abs(np.array(walker.p_stance.map(q_all.shape[1])(q_all))).max()
    x_reset, impulse, v_trailing = reset_map(walker, gait.x[:, K])
    target = gait.x[:, 0] if target is None else np.asarray(target, dtype=float)
    lam = gait.lam if lam_mid is None else np.hstack([gait.lam, lam_mid])
    toe_T = np.array(walker.p_swing(gait.x[:NQ, K])).ravel()
    # the virtual constraints hold from gait.bezier_start on (0 but for a late reveal)
    s_nodes, s_mid = gait.phase(gait.t), gait.phase((gait.t[:-1] + gait.t[1:]) / 2)
    on, on_mid = s_nodes > -1e-9, s_mid > 0
    T_vc = T - gait.bezier_start
    vc_velocity = bezier_derivative(gait.bezier, s_nodes[on]) / T_vc
    ddalpha = _derivative_coefficients(gait.bezier)
    vc_acceleration = bezier_derivative(ddalpha, s_nodes[on]) / T_vc**2
    vc_joints = bezier(gait.bezier, s_mid[on_mid])
    knees = q_all[[4, 6]]
    dt = np.diff(gait.t)
    u2, um2 = np.sum(gait.u**2, axis=0), np.sum(gait.u_mid**2, axis=0)
    return {
        "height": gait.height,
        "direction": gait.direction,
        "nodes": gait.nodes,
        "bezier_degree": gait.bezier.shape[1] - 1,
        "duration_s": gait.duration,
        "step_length_m": float(toe_T[0]),
        "touchdown_z_m": float(toe_T[1]),
        "torque_cost": float(np.sum(dt / 6 * (u2[:-1] + 4 * um2 + u2[1:]))),
        "max_abs_u": float(max(np.abs(gait.u).max(), np.abs(gait.u_mid).max())),
        "max_toe_drift_m": float(drift),
        "reset_error": float(np.abs(x_reset - target).max()),
        "impulse_Ns": impulse.tolist(),
        "v_trailing_mps": v_trailing.tolist(),
        "min_normal_force_N": float(lam[1].min()),
        "max_friction_ratio": float(np.max(np.abs(lam[0]) / lam[1])),
        "impulse_friction_ratio": float(abs(impulse[0]) / impulse[1]),
        "pitch_range_rad": [float(q_all[2].min()), float(q_all[2].max())],
        "knee_range_rad": [float(knees.min()), float(knees.max())],
        "hip_z_max_m": float(q_all[1].max()),
        "vc_midpoint_error": float(np.abs(gait.x_mid[ACTUATED][:, on_mid] - vc_joints).max()),
        "vc_velocity_error": float(np.abs(gait.x[NQ + 3 :, on] - vc_velocity).max()),
        "vc_acceleration_error": float(np.abs(gait.dx[NQ + 3 :, on] - vc_acceleration).max()),
    }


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
) -> TransitionProblem:
    """The :class:`TransitionProblem` of this walker, these options, this reset weight
    (None: exact reset) and held-torque rows, built on first use and kept for the life
    of the process."""
    return _problem(TransitionProblem, walker, options, reset_weight, bool(held_torque))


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
) -> Gait:
    """Optimal transition step T(a -> b) from the periodic gait `before` (rise a) to the
    periodic gait `after` (rise b): starts at before's start state (or at the state
    `start`, with the stance toe `shift` [m] past its planned landing point), lands on
    the stair of rise b, and its impact leads to after's start state (see
    :class:`TransitionProblem`). A shift changes the step length, which the joint
    angles of after's start fix: such a step needs a `reset_weight` (the reset error
    in the cost) to be feasible. `initial`: the initial guess, None for
    :func:`transition_guess`; `options`: None for :func:`transition_options` of
    `after`. Raises :class:`~fivelink.errors.GaitError` with IPOPT's status when the
    optimization fails."""
    options = options or transition_options(after)
    problem = transition_problem(walker, options, reset_weight, held_torque)
    return problem.solve(before, after, initial, start, shift)


def blend_gaits(first: Gait, second: Gait, weight) -> Gait:
    """The gait (1 - w(s)) first + w(s) second in the phase s = t / T of two gaits on
    the same grid: states, torques, slopes and forces blended node by node and
    midpoint by midpoint, the Bezier coefficients fitted to the blended joints (exact
    for a constant w). `weight`: a number in [0, 1] or a function of s (numpy arrays)
    to [0, 1]. An initial guess, not a solution: it meets the dynamics only where w is
    constant."""
    if first.nodes != second.nodes or not np.isclose(first.duration, second.duration):
        raise ValueError(
            f"blend_gaits needs two gaits on the same grid; got {first.nodes} nodes over "
            f"{first.duration:g} s and {second.nodes} nodes over {second.duration:g} s"
        )
    weigh = weight if callable(weight) else (lambda s: np.full_like(s, float(weight)))
    s = second.t / second.duration
    s_mid = (s[:-1] + s[1:]) / 2

    def mix(name: str, phase: np.ndarray) -> np.ndarray:
        w = weigh(phase)
        return (1 - w) * getattr(first, name) + w * getattr(second, name)

    M = second.bezier.shape[1] - 1
    s_fit = np.linspace(0.0, 1.0, 8 * M + 1)
    w_fit = weigh(s_fit)
    joints = (1 - w_fit) * bezier(first.bezier, s_fit) + w_fit * bezier(second.bezier, s_fit)
    return Gait(
        height=second.height,
        t=second.t,
        x=mix("x", s),
        u=mix("u", s),
        x_mid=mix("x_mid", s_mid),
        u_mid=mix("u_mid", s_mid),
        dx=mix("dx", s),
        lam=mix("lam", s),
        bezier=_fit_bezier(joints, s_fit, M),
        meta={"status": "blend"},
    )


def transition_guess(before: Gait, after: Gait) -> Gait:
    """The initial guess of a transition T(a -> b): the gait of rise a at its start,
    moving linearly in the phase onto the gait of rise b at touchdown."""
    return blend_gaits(before, after, lambda s: s)


def reveal_node(preview_s: float, options: GaitOptions) -> int:
    """The node of a late-reveal step whose rise becomes known `preview_s` [s] before
    the step's planned end: the last node at or before T - preview_s (the walker has
    followed the assumed gait at least that far). Raises ValueError when that leaves
    fewer than two intervals after it or no node before it (preview >= T is not a late
    reveal: the rise is known at the start, a transition step)."""
    K, T = options.nodes - 1, options.duration
    node = math.floor((T - preview_s) / (T / K) + 1e-9)
    if not 1 <= node <= K - 2:
        raise ValueError(
            f"a preview of {preview_s:g} s puts the reveal at node {node}; a late reveal "
            f"needs a preview in [{2 * T / K:g}, {T - T / K:g}] s for {K} intervals of "
            f"{T / K:g} s"
        )
    return node


def reveal_problem(
    walker,
    options: GaitOptions,
    node: int,
    reset_weight: float | None = REVEAL_RESET_WEIGHT,
    held_torque: bool = False,
) -> RevealProblem:
    """The :class:`RevealProblem` of this walker, these options, this reveal node,
    reset weight and held-torque rows, built on first use and kept for the life of the
    process."""
    return _problem(RevealProblem, walker, options, int(node), reset_weight, bool(held_torque))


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
) -> Gait:
    """Optimal late-reveal step (see :class:`RevealProblem`): the periodic gait
    `before` (rise a) walked until the rise b of `after` becomes known, `preview_s` [s]
    before the planned touchdown (at :func:`reveal_node`), then onto the stair of rise b
    with the impact leading to the start of `after`. `options`: None for
    :func:`transition_options` of `after`. `start`: the state at the reveal when it is
    not before's (the walker's own). Raises GaitError when IPOPT fails, ValueError for
    a preview that is not a late reveal."""
    options = options or transition_options(after)
    node = reveal_node(preview_s, options)
    problem = reveal_problem(walker, options, node, reset_weight, held_torque)
    return problem.solve(before, after, initial, start)
