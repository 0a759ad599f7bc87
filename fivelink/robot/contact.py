"""Rigid point contacts of a symbolic model: the dynamics with the feet held, and the
torques that make given contact forces.

A robot standing on point contacts (frames of a :class:`SymbolicModel`, e.g. feet)
obeys the dynamics and the contact constraint together,

    M(q) a + h(q, v) = S^T tau + J_c(q)^T lambda,
    J_c(q) a = -gamma,   gamma = dJ_c v + kd J_c v + kp (p_c(q) - p_anchor),

with J_c (3 nc, nv) the stacked linear Jacobians of the contact frames in world axes
(LOCAL_WORLD_ALIGNED), dJ_c v their classical acceleration at a = 0, lambda (3 nc,)
the contact forces on the robot in world axes (contact by contact: x, y, z) and S the
selection of the actuated velocities. Without Baumgarte gains the contact points keep
their velocity; with them a drift of the points from their anchors (the integrator's)
decays as a damped oscillator (kp [1/s^2], kd [1/s]).

The solve never inverts M: its tree-sparse L^T D L factor gives M^-1 [rhs, J_c^T],
and the contact-space matrix J_c M^-1 J_c^T (3 nc, 3 nc) is solved densely.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..errors import ModelError
from .kinematics import sx_vector
from .linalg import ltdl, ltdl_solve, solve_spd
from .symbolic import SymbolicModel

__all__ = ["PointContacts", "default_actuation", "torques_for_forces"]

_FLOATING = ("JointModelFreeFlyer", "JointModelPlanar")


def default_actuation(sym: SymbolicModel) -> np.ndarray:
    """Velocity indices driven by a torque: all but a floating root's (a free flyer's
    or a planar root's velocities are not actuated)."""
    model = sym.model
    skip = 0
    if model.njoints > 1 and model.joints[1].shortname() in _FLOATING:
        skip = model.joints[1].nv
    return np.arange(skip, model.nv)


class PointContacts:
    """Point contacts at frames of a symbolic model.

    Args:
        sym: the robot's :class:`SymbolicModel`.
        frames: names of the contact frames (each a point of 3 force components).
        anchors: (3, nc) world positions the contact points are held at [m]; needed
            when ``kp`` > 0.
        kp, kd: Baumgarte gains of the constraint [1/s^2], [1/s] (0: none).
        actuated: velocity indices the input tau drives (default: all but a floating
            root's, :func:`default_actuation`).
    """

    def __init__(
        self,
        sym: SymbolicModel,
        frames: Sequence[str],
        anchors=None,
        kp: float = 0.0,
        kd: float = 0.0,
        actuated: Sequence[int] | None = None,
    ):
        self.sym = sym
        if isinstance(frames, str) or len(frames) == 0:
            raise ModelError(f"frames is {frames!r}; give a list of one or more frame names")
        for name in frames:
            sym.frame_id(name)  # a ModelError lists the valid names
        if len(set(frames)) != len(frames):
            raise ModelError(f"frames {list(frames)} name a frame twice")
        self.frames, self.nc = list(frames), len(frames)
        act = default_actuation(sym) if actuated is None else np.asarray(actuated, int)
        if act.ndim != 1 or np.any(act < 0) or np.any(act >= sym.nv) or len(set(act)) != act.size:
            raise ModelError(
                f"actuated velocity indices {act.tolist()} must be distinct and in [0, {sym.nv})"
            )
        self.actuated, self.nu = act, int(act.size)
        self.kp, self.kd = float(kp), float(kd)
        if not (np.isfinite(self.kp) and np.isfinite(self.kd)) or self.kp < 0 or self.kd < 0:
            raise ModelError(f"Baumgarte gains kp = {kp!r}, kd = {kd!r}: valid are finite and >= 0")
        self.anchors = None
        if anchors is not None:
            A = np.asarray(anchors, float)
            if A.shape != (3, self.nc) or not np.all(np.isfinite(A)):
                raise ModelError(
                    f"anchors of shape {np.shape(anchors)}; valid: finite, (3, {self.nc})"
                )
            self.anchors = A
        if self.kp > 0 and self.anchors is None:
            raise ModelError("a Baumgarte gain kp > 0 needs the contact anchors (3, nc)")
        self.S = np.zeros((self.nu, sym.nv))
        self.S[np.arange(self.nu), act] = 1.0

    # -------------------------------------------------------------- expressions
    def terms(self, q, v) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX, ca.SX]:
        """(M (nv, nv), h (nv, 1), J_c (3 nc, nv), gamma (3 nc, 1), p (3 nc, 1)) at SX
        q, v: mass matrix, nonlinear effects with gravity, contact Jacobian, the
        right-hand side of J_c a = -gamma, and the contact points [m]."""
        sym = self.sym
        kin = sym.kinematics(sx_vector(q, sym.nq, "q"), sx_vector(v, sym.nv, "v"))
        p, J, drift = [], [], []
        for name in self.frames:
            p.append(sym.frame_placement(kin, name)[1])
            J.append(sym.frame_jacobian(kin, name, "LOCAL_WORLD_ALIGNED")[:3, :])
            drift.append(sym.frame_classical_acceleration(kin, name, "LOCAL_WORLD_ALIGNED"))
        p, J, gamma = ca.vertcat(*p), ca.vertcat(*J), ca.vertcat(*drift)
        if self.kd > 0:
            gamma = gamma + self.kd * ca.mtimes(J, kin.v)
        if self.kp > 0:
            gamma = gamma + self.kp * (p - ca.DM(self.anchors.reshape(-1, order="F")))
        return sym.mass_matrix(kin), sym.rnea(kin), J, gamma, p

    def dynamics_expressions(self, q, v, tau) -> tuple[ca.SX, ca.SX]:
        """(a (nv, 1) [m/s^2, rad/s^2], lambda (3 nc, 1) [N]) for SX q, v, tau."""
        M, h, J, gamma, _ = self.terms(q, v)
        parents = self.sym.dof_parents()
        L, d = ltdl(M, parents)
        rhs = ca.mtimes(ca.DM(self.S.T), sx_vector(tau, self.nu, "tau")) - h
        Y = ltdl_solve(L, d, parents, ca.horzcat(rhs, J.T))
        a_free, MiJt = Y[:, 0], Y[:, 1:]
        lam = solve_spd(ca.mtimes(J, MiJt), -gamma - ca.mtimes(J, a_free))
        a = a_free + ca.mtimes(MiJt, lam)
        a, lam = ca.cse([a, lam])
        return a, lam

    # -------------------------------------------------------------- functions
    def dynamics(self) -> ca.Function:
        """casadi.Function (q (nq,), v (nv,), tau (nu,)) -> (a (nv,), lam (3 nc,))."""
        q, v = ca.SX.sym("q", self.sym.nq), ca.SX.sym("v", self.sym.nv)
        tau = ca.SX.sym("tau", self.nu)
        a, lam = self.dynamics_expressions(q, v, tau)
        return ca.Function(
            "contact_dynamics", [q, v, tau], [a, lam], ["q", "v", "tau"], ["a", "lam"]
        )

    def terms_function(self) -> ca.Function:
        """casadi.Function (q, v) -> (M, h, J, gamma, p) of :meth:`terms`."""
        q, v = ca.SX.sym("q", self.sym.nq), ca.SX.sym("v", self.sym.nv)
        return ca.Function(
            "contact_terms",
            [q, v],
            list(self.terms(q, v)),
            ["q", "v"],
            ["M", "h", "J", "gamma", "p"],
        )


def torques_for_forces(contacts: PointContacts, terms, lam) -> np.ndarray:
    """(nu,) the torques under which the contacts carry the forces ``lam`` (3 nc,) [N],
    from the numbers ``terms`` = (M, h, J, gamma, p) of :meth:`PointContacts.terms`.

    The unactuated rows of the dynamics, M_u a + h_u = J_u^T lam, and the constraint
    J a = -gamma fix the acceleration a when they are nv rows (solo12 on four feet:
    6 + 12 = 18), and the actuated rows then give tau = (M a + h - J^T lam)_act. The
    dynamics solved under that tau return a and exactly these forces.
    """
    M, h, J, gamma = (np.asarray(t, float) for t in terms[:4])
    h, gamma, lam = h.reshape(-1), gamma.reshape(-1), np.asarray(lam, float).reshape(-1)
    free = np.setdiff1d(np.arange(M.shape[0]), contacts.actuated)
    if free.size + J.shape[0] != M.shape[0]:
        raise ModelError(
            f"{free.size} unactuated velocities and {J.shape[0]} contact rows do not fix "
            f"the {M.shape[0]} accelerations; the forces do not determine the torques"
        )
    lhs = np.vstack([M[free], J])
    rhs = np.concatenate([J[:, free].T @ lam - h[free], -gamma])
    a = np.linalg.solve(lhs, rhs)
    return (M @ a + h - J.T @ lam)[contacts.actuated]
