"""A gait: one step of a stair gait, and the settings of the NLP that makes it.

A :class:`Gait` is one step in single stance on the right toe, pinned at the origin,
from just after one impact to the next touchdown (the state before that impact): node
states, torques, Hermite–Simpson midpoints, slopes and stance forces, and the Bezier
coefficients of the virtual constraints. Between the nodes the states follow the cubic
Hermite interpolant of each interval (it passes through the midpoint), the torques the
quadratic through node, midpoint and node: the interpolants that match the collocation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import limits
from ..checks import number
from ..errors import ConfigError, StateError
from ..robot.coordinates import NU, NX
from ..world.staircase import NOSE_SETBACK, STEP_LENGTH
from .bezier import bezier, fit_bezier, hermite_basis

__all__ = ["Gait", "GaitOptions", "blend_gaits", "interpolate_plans", "MAX_SAMPLES"]

MAX_SAMPLES = 1_000_000
"""most samples a gait is sampled at (a 1 s step at 1 us)"""


def _sample_period(dt, duration: float) -> float:
    try:
        value = float(dt)
    except (TypeError, ValueError):
        value = float("nan")
    if not (math.isfinite(value) and 0 < value <= duration):
        raise StateError(
            f"sample period dt must be in (0, {duration:g}] s (the step's duration), got {dt!r}"
        )
    if duration / value > MAX_SAMPLES:
        raise StateError(
            f"sample period dt = {dt!r} s would make {duration / value:.3g} samples of a "
            f"{duration:g} s step; at most {MAX_SAMPLES} (dt >= {duration / MAX_SAMPLES:g} s)"
        )
    return value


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
        t = np.clip(self._times(t), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)
        h = self.t[k + 1] - self.t[k]
        return k, (t - self.t[k]) / h, h

    def _times(self, t) -> np.ndarray:
        """t as a float array; StateError naming it when it is not finite numbers."""
        try:
            if np.asarray(t).dtype.kind not in "biuf":
                raise ValueError
            times = np.asarray(t, dtype=float)
        except (TypeError, ValueError):
            times = None
        if times is None or not np.all(np.isfinite(times)):
            raise StateError(
                f"times t = {t!r} [s]; they must be finite numbers"
                f" (clipped to the step's [0, {self.duration:g}] s)"
            )
        return times

    def state_at(self, t) -> np.ndarray:
        """States at times t [s] (clipped to [0, T]) by the Hermite cubic of each
        interval (through x_k, x_{k+1} with slopes dx_k, dx_{k+1}; it passes through the
        Hermite–Simpson midpoint): (14,) for a scalar t, (14, n) for n times."""
        scalar = np.ndim(t) == 0
        k, tau, h = self._interval(np.atleast_1d(t))
        h00, h10, h01, h11 = hermite_basis(tau)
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

    def slope_at(self, t) -> np.ndarray:
        """Time derivative of :meth:`state_at` at times t: (14,) or (14, n)."""
        scalar = np.ndim(t) == 0
        k, tau, h = self._interval(np.atleast_1d(t))
        d00, d01 = 6 * tau**2 - 6 * tau, -6 * tau**2 + 6 * tau
        d10, d11 = 3 * tau**2 - 4 * tau + 1, 3 * tau**2 - 2 * tau
        dx = (d00 * self.x[:, k] + d01 * self.x[:, k + 1]) / h
        dx = dx + d10 * self.dx[:, k] + d11 * self.dx[:, k + 1]
        return dx[:, 0] if scalar else dx

    def on_grid(self, nodes: int) -> Gait:
        """This gait on `nodes` equally spaced nodes: its interpolants' states, slopes
        and torques there and at the new midpoints, forces linear between its nodes,
        the same Bezier coefficients (a step planned on a coarse grid, walked and then
        re-planned on the library's)."""
        if nodes == self.nodes and np.allclose(np.diff(self.t), self.duration / (nodes - 1)):
            return self
        t = np.linspace(0.0, self.duration, int(nodes))
        tm = (t[:-1] + t[1:]) / 2
        lam = np.stack([np.interp(t, self.t, row) for row in self.lam])
        return Gait(
            height=self.height,
            t=t,
            x=self.state_at(t),
            u=self.input_at(t),
            x_mid=self.state_at(tm),
            u_mid=self.input_at(tm),
            dx=self.slope_at(t),
            lam=lam,
            bezier=self.bezier,
            meta=dict(self.meta, resampled_from_nodes=self.nodes),
        )

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(x_ref (14, n+1), u_ref (4, n)) at period dt [s], n = round(duration / dt):
        states at t = 0, dt, ..., n dt by :meth:`state_at`, torques at
        t = 0, ..., (n-1) dt by :meth:`input_at`. StateError for a period that is not
        finite, not in (0, duration], or that would make more than MAX_SAMPLES samples."""
        dt = _sample_period(dt, self.duration)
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
    speed: float = STEP_LENGTH / 1.0
    """average forward speed [m/s]; step length L = speed * duration"""
    normal_force_min: float = limits.NORMAL_FORCE_MIN_GAIT
    """lower bound on the stance normal force [N]"""
    friction: float = limits.GROUND_FRICTION
    """friction coefficient of the ground, stance toe and impact (the plant's); the
    gaits are designed with the smaller mu_design"""
    mu_design: float = limits.MU_GAIT
    """friction coefficient the gaits are designed with, for the stance force and the
    impact impulse (<= friction: the difference is the closed loop's slip margin)"""
    knee_min: float = limits.GAIT_KNEE_RANGE[0]
    """lower bound on both knee angles q2R, q2L [rad] (> 0: no hyperextension, and the
    legs stay away from the straight-leg singularity)"""
    knee_max: float = limits.GAIT_KNEE_RANGE[1]
    """upper bound on both knee angles [rad]"""
    pitch_min: float = limits.GAIT_PITCH_RANGE[0]
    """lower bound on the torso pitch [rad] (< 0: leaning back)"""
    pitch_max: float = limits.GAIT_PITCH_RANGE[1]
    """upper bound on the torso pitch [rad] (> 0: leaning forward)"""
    torque_max: float = limits.GAIT_TORQUE_MAX
    """motor torque bound |u| [N m]"""
    clearance: float = limits.SWING_CLEARANCE
    """swing-toe height above the stance toe at t = T/2 [m]"""
    nose_setback: float = NOSE_SETBACK
    """distance of each stair's riser before the landing point [m]"""
    edge_margin: float = limits.EDGE_MARGIN
    """how far the stair bound carries each stair's top past its edge [m]"""
    edge_ramp: float = limits.EDGE_RAMP
    """width of the ramp that then takes the bound down to the lower stair [m]"""
    riser_clearance: float = limits.RISER_CLEARANCE
    """height the swing toe keeps above the higher stair's top over each riser, from
    edge_margin before it to edge_margin after it [m]"""
    tread_clearance: float = 0.0
    """height the swing toe keeps above the tread it lifted off from, reached over
    :data:`~fivelink.limits.TREAD_LIFT_RUN` past its lift-off point and kept up to that
    tread's edge [m] (0: the tread itself bounds it)"""
    stair_checks_per_interval: int = 6
    """swing-toe stair checks per interval: the node and n - 1 points of the Hermite
    cubic (n even, so that the midpoint is one of them)"""
    landing_window: float = 0.0
    """[m] how far from its planned landing point the swing toe may come down, either
    way along the tread (0: on it; the risers' clearances hold all the same)"""
    landing_weight: float = 0.0
    """[1/m^2 in the cost's units, N^2 m^2 s] weight of the squared landing offset in
    the cost (with a landing window): how much a planned point is preferred"""
    touchdown_vz_max: float = limits.TOUCHDOWN_VZ_MAX
    """upper bound on the swing-toe vertical velocity at touchdown [m/s]"""
    impulse_min: float = limits.IMPULSE_MIN
    """lower bound on the normal impact impulse [N s]"""
    max_toe_drift: float = limits.MAX_TOE_DRIFT
    """bound on the stance-toe drift at the nodes and midpoints [m] (safety, inactive)"""
    regularization: float = 0.0
    """weight of the integral of ||dq||^2 added to the cost"""
    stair_curvature: bool = True
    """whether IPOPT's Hessian holds the curvature of the swing toe's stair checks (False:
    it leaves them out, two thirds of the Hessian's evaluation and a third of its
    nonzeros, for plans made against a deadline; the checks themselves stay exact)"""
    tol: float = 1e-10
    """IPOPT tolerance (tight, so that rebuilds reproduce the cost)"""
    max_iter: int = 3000
    """IPOPT iteration limit"""
    max_wall_s: float = math.inf
    """[s] IPOPT wall-time limit"""
    accept_violation: float = 0.0
    """largest row violation of an iterate stopped at its deadline
    (:func:`~fivelink.gaits.deadline.solve_deadline`) or wall-time limit that is
    still returned as the solution, in the rows' units (rad, rad/s, m, N m, body
    weights); 0: a stopped solve fails"""
    generated: bool = False
    """IPOPT's functions (rows, derivatives, Hessian) from generated C, compiled once per
    NLP into the package's cache (:mod:`~fivelink.gaits.generated`): the same NLP and
    iterates, its functions in a third of the time (a plan 10-50 % faster), after a
    compile of about a minute"""
    print_level: int = 0
    """IPOPT print level (0 silent, 5 one line per iteration)"""

    def __post_init__(self) -> None:
        bad = [
            f"{name} = {getattr(self, name)!r} (valid: {valid})"
            for name, valid, ok in self._valid_ranges()
            if not ok(number(getattr(self, name)))
        ]
        for flag in ("stair_curvature", "generated"):
            if not isinstance(getattr(self, flag), bool):
                bad.append(f"{flag} = {getattr(self, flag)!r} (valid: True or False)")
        if bad:
            raise ConfigError(f"invalid gait options: {'; '.join(bad)}")

    def _valid_ranges(self):
        """(name, valid range in words, test of the value as a float; nan when the
        value is not a number, which every test refuses)."""
        whole = float.is_integer
        friction = number(self.friction)
        knee_max, pitch_max = number(self.knee_max), number(self.pitch_max)
        setback = number(self.nose_setback)
        return [
            ("nodes", "an integer >= 3", lambda v: whole(v) and v >= 3),
            ("duration", "> 0 s", lambda v: v > 0),
            ("bezier_degree", "an integer >= 2", lambda v: whole(v) and v >= 2),
            ("speed", "> 0 m/s", lambda v: v > 0),
            ("normal_force_min", ">= 0 N", lambda v: v >= 0),
            ("friction", "> 0", lambda v: v > 0),
            ("mu_design", f"in (0, friction = {self.friction!r}]", lambda v: 0 < v <= friction),
            ("knee_min", "in [0, knee_max) rad", lambda v: 0 <= v < knee_max),
            ("knee_max", "<= pi rad", lambda v: v <= math.pi),
            ("pitch_min", "in [-1.5, pitch_max) rad", lambda v: -1.5 <= v < pitch_max),
            ("pitch_max", "<= 1.5 rad", lambda v: v <= 1.5),
            ("torque_max", "> 0 N m", lambda v: v > 0),
            ("clearance", "a finite number [m]", lambda v: math.isfinite(v)),
            ("nose_setback", "> 0 m", lambda v: v > 0),
            ("edge_margin", ">= 0 m", lambda v: v >= 0),
            ("edge_ramp", "> 0 m", lambda v: v > 0),
            ("riser_clearance", "a finite number [m]", lambda v: math.isfinite(v)),
            ("tread_clearance", "in [0, 0.1] m", lambda v: 0 <= v <= 0.1),
            (
                "stair_checks_per_interval",
                "an even integer >= 2",
                lambda v: whole(v) and v >= 2 and v % 2 == 0,
            ),
            (
                "landing_window",
                f"in [0, nose_setback / 2 = {setback / 2!r}] m",
                lambda v: 0 <= v <= setback / 2,
            ),
            ("landing_weight", ">= 0", lambda v: v >= 0),
            ("touchdown_vz_max", "a finite number [m/s]", lambda v: math.isfinite(v)),
            ("impulse_min", ">= 0 N s", lambda v: v >= 0),
            ("max_toe_drift", "> 0 m", lambda v: v > 0),
            ("regularization", ">= 0", lambda v: v >= 0),
            ("tol", "> 0", lambda v: v > 0),
            ("max_iter", "an integer >= 1", lambda v: whole(v) and v >= 1),
            ("max_wall_s", "> 0 s (inf: no limit)", lambda v: v > 0),
            ("accept_violation", ">= 0", lambda v: v >= 0),
            ("print_level", "an integer in [0, 12]", lambda v: whole(v) and 0 <= v <= 12),
        ]

    @property
    def step_length(self) -> float:
        """Step length L [m]."""
        return self.speed * self.duration


def blend_gaits(first: Gait, second: Gait, weight) -> Gait:
    """The gait (1 - w(s)) first + w(s) second in the phase s = t / T of two gaits on
    the same grid: states, torques, slopes and forces blended node by node and
    midpoint by midpoint, the Bezier coefficients fitted to the blended joints (exact
    for a constant w). `weight`: a number in [0, 1] or a function of s (numpy arrays)
    to [0, 1]. An initial guess, not a solution: it meets the dynamics only where w is
    constant."""
    if first.nodes != second.nodes or not np.isclose(first.duration, second.duration):
        raise StateError(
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
        bezier=fit_bezier(joints, s_fit, M),
        meta={"status": "blend"},
    )


def interpolate_plans(first: Gait, second: Gait, weight: float, height: float) -> Gait:
    """The plan (1 - w) first + w second of two plans of one problem for two rises
    (the same nodes; their node times may differ, as a late-reveal step's free
    duration does): node times, states, torques, slopes, forces, Bezier coefficients
    and the reset state blended node by node, for the rise `height` [m] between
    theirs. Not a solution of the dynamics (it meets them to second order in the rise
    difference); the feedback absorbs the rest."""
    if first.nodes != second.nodes or first.bezier.shape != second.bezier.shape:
        raise StateError(
            f"interpolate_plans needs two plans of one problem; got {first.nodes} and "
            f"{second.nodes} nodes, Bezier {first.bezier.shape} and {second.bezier.shape}"
        )
    w = float(weight)
    if not 0.0 <= w <= 1.0:
        raise StateError(f"weight is {weight!r}; it must be in [0, 1]")

    def mix(a, b):
        return (1 - w) * np.asarray(a, float) + w * np.asarray(b, float)

    meta = {k: v for k, v in second.meta.items() if k not in ("status", "iterations", "solve_s")}
    for key in ("reset_state", "reset_error", "shift_m", "cost", "reveal_s", "bezier_start_s"):
        if key in first.meta and key in second.meta:
            meta[key] = mix(first.meta[key], second.meta[key]).tolist()
            if np.ndim(meta[key]) == 0:
                meta[key] = float(meta[key])
    meta.update(status="interpolated", from_plans=[first.height, second.height], weight=w)
    names = ("t", "x", "u", "x_mid", "u_mid", "dx", "lam", "bezier")
    fields = {name: mix(getattr(first, name), getattr(second, name)) for name in names}
    return Gait(height=height, meta=meta, **fields)


def transition_guess(before: Gait, after: Gait) -> Gait:
    """The initial guess of a transition T(a -> b): the gait of rise a at its start,
    moving linearly in the phase onto the gait of rise b at touchdown."""
    return blend_gaits(before, after, lambda s: s)
