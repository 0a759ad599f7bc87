"""The simulated solo12: the full rigid-body model on its four held feet.

The plant's state is the configuration q (19,) and the velocity v (18,). Each
control period holds the joint torques (zero-order hold, saturated at
``limits.SOLO12_TORQUE_MAX``) and is integrated by RK4 substeps on the configuration
group: the stage velocities are tangent vectors at the substep's start and q moves by
``pin.integrate`` of their RK4 average. Accelerations and contact forces are the
symbolic layer's contact dynamics (:class:`fivelink.robot.contact.PointContacts`:
M, h, J_c and the drift, checked against Pinocchio in the tests), with the Baumgarte
gains of ``limits`` holding the feet at their anchors against the integrator's drift.

The contacts are bilateral in the integration; whether the ground could have held
the forces is checked, not assumed: every substep's forces are recorded and
:func:`cone_report` counts the records whose normal force is not positive (the foot
would lift) or whose tangential force leaves the ground's friction cone (it would
slip).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from .. import limits
from ..checks import integer, positive
from ..errors import StateError
from .solo12 import Solo12

__all__ = ["ContactPlant", "ContactRecord", "cone_report"]


@dataclass
class ContactRecord:
    """The contact forces of a stretch of simulation, one row per substep."""

    t: np.ndarray
    """(n,) [s] time of each record (the start of a substep)"""
    forces: np.ndarray
    """(n, 4, 3) [N] foot forces on the robot, world axes (x, y, z)"""
    drift: np.ndarray
    """(n,) [m] largest distance of a foot from its anchor"""


class ContactPlant:
    """solo12 on its feet over one control period, zero-order hold on the torques.

    Args:
        robot: the :class:`Solo12` (its contacts carry the Baumgarte gains).
        dt: control period [s]; substeps: RK4 substeps per period.
    """

    def __init__(self, robot: Solo12, dt: float, substeps: int = 10):
        self.robot, self.model = robot, robot.model
        self.dynamics = robot.contacts.dynamics()
        self.positions = _foot_positions(robot)
        self.dt = positive(dt, "plant period dt", "s")
        self.substeps = integer(substeps, "plant substeps", 1)
        self.h = self.dt / self.substeps
        self.time = 0.0
        self._t: list[float] = []
        self._f: list[np.ndarray] = []
        self._d: list[float] = []

    def applied(self, tau) -> np.ndarray:
        """tau (12,) saturated at the actuators' bound (what drives the plant)."""
        bound = limits.SOLO12_TORQUE_MAX
        return np.clip(np.asarray(tau, float).reshape(self.robot.nu), -bound, bound)

    def _rate(self, q, v, tau) -> tuple[np.ndarray, np.ndarray]:
        a, lam = self.dynamics(q, v, tau)
        return np.array(a).reshape(-1), np.array(lam).reshape(-1)

    def step(self, q, v, tau) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) one period later under the torques tau (12,), saturated."""
        q, v = np.asarray(q, float).copy(), np.asarray(v, float).copy()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise StateError("the plant state is not finite")
        tau = self.applied(tau)
        model, h = self.model, self.h
        for _ in range(self.substeps):
            a1, lam = self._rate(q, v, tau)
            self._record(q, lam)
            v1 = v
            v2 = v + 0.5 * h * a1
            a2, _ = self._rate(pin.integrate(model, q, 0.5 * h * v1), v2, tau)
            v3 = v + 0.5 * h * a2
            a3, _ = self._rate(pin.integrate(model, q, 0.5 * h * v2), v3, tau)
            v4 = v + h * a3
            a4, _ = self._rate(pin.integrate(model, q, h * v3), v4, tau)
            q = pin.integrate(model, q, h / 6 * (v1 + 2 * v2 + 2 * v3 + v4))
            v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            self.time += h
        return q, v

    def _record(self, q, lam) -> None:
        p = np.array(self.positions(q))
        self._t.append(self.time)
        self._f.append(lam.reshape(-1, 3))
        self._d.append(float(np.max(np.linalg.norm(p - self.robot.anchors, axis=0))))

    def record(self) -> ContactRecord:
        """Every substep's foot forces so far."""
        n = len(self._t)
        forces = np.array(self._f).reshape(n, -1, 3)
        return ContactRecord(t=np.array(self._t), forces=forces, drift=np.array(self._d))


def _foot_positions(robot: Solo12):
    """casadi.Function q -> (3, 4) [m], the feet in the world (symbolic layer)."""
    q = ca.SX.sym("q", robot.nq)
    kin = robot.sym.kinematics(q)
    p = ca.horzcat(*[robot.sym.frame_placement(kin, n)[1] for n in robot.contacts.frames])
    return ca.Function("foot_positions", [q], [p], ["q"], ["p"])


def cone_report(forces: np.ndarray, mu: float) -> dict:
    """How the forces (n, nc, 3) sit in the ground's circular friction cone of ``mu``
    (flat ground, normal z): the least normal force [N], the largest ratio |f_t| / f_n,
    the least margin mu f_n - |f_t| [N], and the number of records (samples x feet)
    whose normal force is not positive (lift-off) or whose tangential force leaves the
    cone (slip)."""
    f = np.asarray(forces, float)
    fn, ft = f[..., 2], np.hypot(f[..., 0], f[..., 1])
    pushing = fn > 0
    ratio = np.where(pushing, ft / np.where(pushing, fn, 1.0), np.inf)
    return {
        "min_normal_force_N": float(fn.min()),
        "max_friction_ratio": float(ratio.max()),
        "min_cone_margin_N": float((mu * fn - ft).min()),
        "lift_off_samples": int(np.count_nonzero(~pushing)),
        "slip_samples": int(np.count_nonzero(pushing & (ft > mu * fn))),
    }
