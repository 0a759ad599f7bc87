"""The balance controller's model: solo12 as one rigid body on four fixed feet.

Why this model. With its four feet held, solo12's 18 velocities meet 12 contact rows:
six degrees of freedom remain, the base's pose, and the 12 joint torques act on them
only through the contact forces they make (``torques_for_forces`` maps any forces to
the torques that produce them on the full model). The motion of the whole robot
under those forces is, exactly, its centroidal dynamics

    m c'' = sum_i f_i + m g,        d/dt L_G = sum_i (p_i - c) x f_i,

with c the centre of mass and L_G the angular momentum about it. The model here keeps
the first exactly (its position is the centre of mass) and takes L_G = R I w: the
robot's composite inertia I about c locked in the standing pose (base frame), turning
with the base at its angular velocity w. That is the one approximation: the legs (1.34
of the 2.50 kg) change their shape by a few centimetres while the base recovers, and
the controller's feedback absorbs the difference. Its state is x = (c (3) [m], base
quaternion (x, y, z, w), c' (3) [m/s], w (3) [rad/s], base frame), nx = 13, on
R^3 x SO(3) x R^6 (ndx = 12); its input u the 12 foot forces [N], world axes, foot by
foot. The feet sit at their standing positions.

Why not the full model (the symbolic contact dynamics, 37 states, 12 torques) in the
controller: one stage of its real-time iteration, the forward Euler step with its
Jacobians, is 237 k SX instructions (1.8 ms per evaluation in process) against 19 k
for this model's RK4 stage (0.09 ms), and its Riccati recursion runs on 37 + 12
variables per stage instead of 13 + 12. Scaled by instructions from this model's
generated step (under 0.5 ms at N = 20), the full model's would take about 5 ms, over
the 2 ms a control step may take (an estimate: the full stage's C was not built).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from .. import limits
from ..robot.lie import quat_to_rotation, so3_difference, so3_integrate
from ..robot.spatial import cross
from .solo12 import Solo12

__all__ = ["RigidBodyStance"]


class RigidBodyStance:
    """Single-rigid-body model of solo12 standing: Functions for the NMPC.

    Attributes: ``f`` (x, u) -> tangent rate (12,); ``difference`` (x0, x1) -> x1 (-) x0
    (12,); ``integrate`` (x, dx) -> x (+) dx (13,); ``cone`` (x, u) -> (20,) friction
    pyramid rows, >= ``cone_min``; ``x_set`` (13,) the standing state; ``u_set`` (12,)
    the forces that hold it.
    """

    nx, ndx, nu = 13, 12, 12

    def __init__(self, robot: Solo12):
        model, data = robot.model, robot.model.createData()
        q0 = robot.q_standing
        pin.ccrba(model, data, q0, np.zeros(model.nv))
        R0 = pin.Quaternion(q0[3:7]).toRotationMatrix()
        self.mass = robot.mass
        self.inertia = R0.T @ np.array(data.Ig.inertia) @ R0
        """(3, 3) [kg m^2] composite inertia about the centre of mass, base frame"""
        self.com = np.array(data.com[0])
        """(3,) [m] centre of mass standing"""
        self.feet = robot.anchors
        self.gravity = np.array(model.gravity.linear)
        self.x_set = np.concatenate([self.com, q0[3:7], np.zeros(6)])
        self.u_set = self._holding_forces()
        self._functions()

    def _holding_forces(self) -> np.ndarray:
        """(12,) [N] the least-norm foot forces whose sum and moment about the centre
        of mass balance gravity."""
        G = self._wrench_map()
        wrench = np.concatenate([-self.mass * self.gravity, np.zeros(3)])
        return np.linalg.lstsq(G, wrench, rcond=None)[0]

    def _wrench_map(self) -> np.ndarray:
        """(6, 12) foot forces -> (net force, net moment about the standing COM)."""
        cols = []
        for i in range(self.feet.shape[1]):
            r = self.feet[:, i] - self.com
            rx = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
            cols.append(np.vstack([np.eye(3), rx]))
        return np.hstack(cols)

    def _functions(self) -> None:
        x, x1, u = ca.SX.sym("x", 13), ca.SX.sym("x1", 13), ca.SX.sym("u", 12)
        dx = ca.SX.sym("dx", 12)
        c, quat, cdot, w = x[:3], x[3:7], x[7:10], x[10:13]
        R = quat_to_rotation(quat)
        force, moment = ca.SX.zeros(3), ca.SX.zeros(3)
        for i in range(self.feet.shape[1]):
            fi = u[3 * i : 3 * i + 3]
            force = force + fi
            moment = moment + cross(ca.DM(self.feet[:, i]) - c, fi)
        inertia, inertia_inv = ca.DM(self.inertia), ca.DM(np.linalg.inv(self.inertia))
        wdot = ca.mtimes(inertia_inv, ca.mtimes(R.T, moment) - cross(w, ca.mtimes(inertia, w)))
        rate = ca.vertcat(cdot, w, force / self.mass + ca.DM(self.gravity), wdot)
        self.f = ca.Function("f", [x, u], [rate], ["x", "u"], ["dx"])
        diff = ca.vertcat(x1[:3] - x[:3], so3_difference(x[3:7], x1[3:7]), x1[7:] - x[7:])
        self.difference = ca.Function("difference", [x, x1], [diff], ["x0", "x1"], ["dx"])
        moved = ca.vertcat(x[:3] + dx[:3], so3_integrate(x[3:7], dx[3:6]), x[7:] + dx[6:])
        self.integrate = ca.Function("integrate", [x, dx], [moved], ["x", "dx"], ["x_next"])
        mu = limits.SOLO12_MU_CONTROL / np.sqrt(2.0)  # the inscribed pyramid
        rows = []
        for i in range(self.feet.shape[1]):
            fx, fy, fz = u[3 * i], u[3 * i + 1], u[3 * i + 2]
            rows += [fz, mu * fz - fx, mu * fz + fx, mu * fz - fy, mu * fz + fy]
        self.cone = ca.Function("cone", [x, u], [ca.vertcat(*rows)], ["x", "u"], ["h"])
        self.cone_min = np.tile([limits.SOLO12_NORMAL_FORCE_MIN, 0, 0, 0, 0], 4).astype(float)

    def state_of(self, com, vcom, q, v) -> np.ndarray:
        """(13,) the model's state of the robot at (q (19,), v (18,)) whose centre of
        mass is at ``com`` (3,) [m] moving at ``vcom`` (3,) [m/s]."""
        return np.concatenate([com, q[3:7], vcom, v[3:6]])
