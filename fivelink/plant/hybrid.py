"""The true walker on a staircase, through impacts: a plant for :func:`nmpc.simulate`.

The state x = [q, dq] (14,) is in the world frame with the stance leg labelled
"right". ``step(x, u)`` integrates one control period by RK4 substeps; after each the
swing toe is compared with the stairs:

- Crossing a riser, the toe must be at or above the riser's top ("swing toe hit riser").
- The guard is g = z_sw - surface(x_sw). A touchdown is a substep in which g goes from
  > 0 to <= 0 once the touchdown is *armed* (the swing toe has risen ``arm_rise`` above
  its start height, or the stance has lasted ``arm_time``, and it is above the
  surface); before that the toe may graze its tread down to ``penetration_tol``.
- The touchdown time is located inside the substep by Brent's method on RK4 steps of
  variable length (to ``EVENT_TIME_TOL``); the impact map (rigid impact, then
  relabel) gives x_plus, the rest of the period is integrated from there with the
  input relabelled (the same physical motors keep their torques), and the stance toe,
  stance-leg flag and step index move on.

Failures (:class:`~fivelink.plant.events.Failure`) stop the plant: it keeps returning
the state at the failure. Thresholds: :class:`~fivelink.plant.events.FailureLimits`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.optimize

from codegen.fastcall import FastCall

from ..checks import nonnegative, positive
from ..errors import StateError
from ..robot.coordinates import NQ, NU, NX, relabel_input
from ..world.staircase import Staircase
from .events import Failure, FailureLimits, Touchdown

__all__ = ["HybridPlant", "EVENT_TIME_TOL"]

EVENT_TIME_TOL = 1e-12
"""[s] tolerance of the touchdown time inside a substep"""
_TIME_EPS = 1e-12  # [s] a remainder of a period shorter than this is not integrated
_STANCE_TOE_TOL = 1e-3  # [m] larger gaps between x and the plant's stance toe: wrong frame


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
        self.dt = positive(dt, "dt", "s")
        if not isinstance(substeps, (int, np.integer)) or substeps < 1:
            raise StateError(f"substeps is {substeps!r}; it must be an integer >= 1")
        self.substeps = int(substeps)
        self.staircase = Staircase.from_rises([0.0]) if staircase is None else staircase
        self.limits = FailureLimits() if limits is None else limits
        _require_type(self.staircase, Staircase, "staircase")
        _require_type(self.limits, FailureLimits, "limits")
        self.u_min, self.u_max = self._bounds(u_min, u_max)
        self.input_noise = nonnegative(input_noise, "input_noise", "N m")
        self.rng = np.random.default_rng(seed)
        self.mass_scale = positive(mass_scale, "mass_scale", "1")
        self.input_scale = positive(input_scale, "input_scale", "1")
        self.f, self.grf, self.impact = walker.scaled_dynamics(mass_scale, input_scale)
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

    @classmethod
    def perturbed(
        cls, walker, staircase: Staircase, settings, u_max: float, limits=None
    ) -> HybridPlant:
        """The plant of an experiment: ``settings`` gives its period ``dt`` [s], torque
        noise ``torque_noise`` [N m] and its ``seed``, and the model mismatch
        ``mass_scale``, ``input_scale``; torques saturate at +-u_max [N m]."""
        noise, seed = settings.torque_noise, settings.seed
        scales = {"mass_scale": settings.mass_scale, "input_scale": settings.input_scale}
        bounds = {"u_min": -u_max, "u_max": u_max, "limits": limits}
        return cls(walker, settings.dt, staircase, input_noise=noise, seed=seed, **scales, **bounds)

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
        # called through preallocated buffers: a plain call's conversions to DM cost
        # three times the substep itself (111 against 25 us, the same bits)
        self._advance_fast, self._probe_fast = FastCall(self._advance), FastCall(self._probe)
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

    def nominal_model(self, substeps: int | None = None, mass_scale: float = 1.0) -> HybridPlant:
        """A plant of the controller's model for predictions: the walker's own
        dynamics (no input scale; the mass matrix scaled by `mass_scale`, an estimate's,
        1 for the model itself), no input noise, the same staircase, period, torque
        bounds and failure limits; ``substeps`` (default: this plant's) may be fewer for
        a cheap prediction. Its state follows a plant with :meth:`follow`."""
        return HybridPlant(
            self.walker,
            self.dt,
            self.staircase,
            substeps=self.substeps if substeps is None else substeps,
            u_min=self.u_min,
            u_max=self.u_max,
            mass_scale=mass_scale,
            limits=self.limits,
        )

    def follow(self, plant: HybridPlant) -> None:
        """Take over the discrete state of `plant` (time, stance toe and leg, step,
        the touchdown guard's arming), with a fresh record of events and failures:
        this plant then runs on from where `plant` is."""
        self.time, self._periods = plant.time, plant._periods
        self.stance_toe = plant.stance_toe.copy()
        self.stance_is_right_physical = plant.stance_is_right_physical
        self.step_index = plant.step_index
        self._stance_start, self._swing_start_z = plant._stance_start, plant._swing_start_z
        self._armed = plant._armed
        self._stance_min_lam, self._stance_max_ratio = math.inf, 0.0
        self.events, self.last_event, self.failure = [], None, None
        self.min_normal_force, self.max_friction_ratio = math.inf, 0.0
        self.max_stance_toe_drift = 0.0
        self.stance_is_right_samples = [self.stance_is_right_physical]
        self.stance_toe_samples = [self.stance_toe.copy()]

    def stop_on_failure(self, x, k) -> str | None:
        """``stop`` hook of nmpc.simulate: the failure cause, None while running."""
        return None if self.failure is None else self.failure.cause

    def metrics(self) -> dict:
        """The run's figures under the keys of the JSON output: ``steps_completed``
        (touchdowns that were not themselves a failure), ``failure`` (cause or None),
        ``failure_time_s``, ``failure_detail`` (its figures), ``touchdown_x_m`` /
        ``touchdown_z_m`` of the last touchdown, ``touchdown_error_m`` (largest over the
        touchdowns), ``min_normal_force_N``, ``max_friction_ratio``; None where the run
        has no such figure."""
        failed_at_impact = self.failure is not None and any(
            event.time == self.failure.time for event in self.events
        )
        last = self.events[-1] if self.events else None
        return {
            "steps_completed": len(self.events) - int(failed_at_impact),
            "failure": None if self.failure is None else self.failure.cause,
            "failure_time_s": None if self.failure is None else self.failure.time,
            "failure_detail": None if self.failure is None else self.failure.detail,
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

    def stance_flow(self, x: np.ndarray, u: np.ndarray, clock: bool = False) -> np.ndarray:
        """(14,) the state one period after x under the held input u [N m] on the stance
        dynamics alone: RK4 substeps, no events, checks or noise, the plant untouched
        but for its clock when `clock` (advanced as :meth:`step` advances it)."""
        h = self.dt / self.substeps
        for _ in range(self.substeps):
            x = self._advance_fast.views(x, u, h)[0][:NX].copy()
        if clock:
            self._periods += 1
            self.time = self._periods * self.dt
        return x

    def _advance_by(self, x: np.ndarray, u: np.ndarray, h: float) -> tuple[np.ndarray, _Probe]:
        out = self._advance_fast(x, u, h)[0]
        return out[:NX], _unpack_probe(out[NX:])

    def _probe_state(self, x: np.ndarray, u: np.ndarray) -> _Probe:
        return _unpack_probe(self._probe_fast(x, u)[0])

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


def _require_type(value, kind: type, name: str) -> None:
    if not isinstance(value, kind):
        raise StateError(f"{name} is {value!r}; it must be a {kind.__name__} (or None)")
