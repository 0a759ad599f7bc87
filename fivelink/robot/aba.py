"""Forward dynamics a = M(q)^-1 (tau - C(q, v) v - g(q)) by the articulated body
algorithm (Featherstone; ``pin.aba``), in local frames, as SX.

Articulated inertias are symmetric 6x6 SX built from one triangle. Where a joint's
motion subspace is a set of coordinate axes and the joint has no armature, the
projected inertia Ia - U D^-1 U^T has exact zero rows and columns on those axes; they
are set to zero rather than left as x - x, so the transform to the parent skips them.
Multi-dof joints (free flyer, spherical, planar) solve their small D by L^T diag L.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .kinematics import Kinematics, sx_vector
from .linalg import ltdl, ltdl_solve
from .spatial import const, force_cross, lincomb, matTvec, matvec, sym_add

__all__ = ["aba"]


def _axis_indices(S: np.ndarray) -> list[int] | None:
    """Rows of S's unit columns when every column is a coordinate axis, else None."""
    idx = []
    for c in range(S.shape[1]):
        nz = np.flatnonzero(S[:, c])
        if len(nz) != 1 or S[nz[0], c] != 1.0:
            return None
        idx.append(int(nz[0]))
    return idx


class _JointSolve:
    """D = S^T Ia S (+ armature) of one joint and products with its inverse."""

    def __init__(self, D: ca.SX):
        self.n = D.shape[0]
        if self.n == 1:
            self.inv = 1 / D[0, 0]
        else:
            self.chain = list(range(-1, self.n - 1))
            self.L, self.d = ltdl(D, self.chain)

    def solve(self, b: ca.SX) -> ca.SX:
        """D^-1 b for b (n, k)."""
        if self.n == 1:
            return self.inv * b
        return ltdl_solve(self.L, self.d, self.chain, b)


def _projected(Ia: ca.SX, U: ca.SX, Ud: ca.SX, zero: list[int]) -> ca.SX:
    """Ia - U Ud^T (6, 6), symmetric, rows and columns in ``zero`` exactly 0."""
    out = ca.SX(6, 6)
    keep = [i for i in range(6) if i not in zero]
    for a, i in enumerate(keep):
        for j in keep[a:]:
            terms = [(Ia[i, j], None)] + [(-U[i, c], Ud[j, c]) for c in range(U.shape[1])]
            e = lincomb(terms)
            out[i, j] = e
            if i != j:
                out[j, i] = e
    return out


def aba(kin: Kinematics, tau: ca.SX, gravity: bool = True) -> ca.SX:
    """Joint accelerations (nv, 1) for torques tau (nv,) at kin's (q, v), armature
    included; ``gravity=False`` leaves gravity out."""
    tree = kin.tree
    kin._need_velocity("aba")
    nb = len(tree.bodies)
    tau = sx_vector(tau, tree.nv, "tau")
    Ia = [b.inertia.matrix() for b in tree.bodies]
    pA = [force_cross(kin.vel[k], b.inertia.apply(kin.vel[k])) for k, b in enumerate(tree.bodies)]
    c = [kin.bias(k) for k in range(nb)]
    U, Ud, solves, u = [None] * nb, [None] * nb, [None] * nb, [None] * nb
    for k in range(nb - 1, -1, -1):
        b = tree.bodies[k]
        S = kin.S[k]
        U[k] = ca.mtimes(Ia[k], S)
        arm = tree.armature[b.iv]
        D = matTvec(S, U[k])
        for i in range(b.nv):
            if arm[i] != 0.0:
                D[i, i] = D[i, i] + float(arm[i])
        solves[k] = _JointSolve(D)
        u[k] = tau[b.iv] - matTvec(S, pA[k])
        if b.parent < 0:
            continue
        Ud[k] = solves[k].solve(U[k].T).T  # U D^-1 (6, nv)
        axes = _axis_indices(b.joint.S)
        zero = axes if axes is not None and not arm.any() else []
        Ia_a = _projected(Ia[k], U[k], Ud[k], zero)
        pa = pA[k] + matvec(Ia_a, c[k]) + matvec(Ud[k], u[k])
        Ia[b.parent] = sym_add(Ia[b.parent], kin.up_sym6(k, Ia_a))
        pA[b.parent] = pA[b.parent] + kin.up_force(k, pa)
    g = tree.gravity
    a_root = ca.vertcat(const(-g), ca.SX.zeros(3, 1)) if gravity and g.any() else None
    acc = [None] * nb
    qdd = ca.SX(tree.nv, 1)
    for k, b in enumerate(tree.bodies):
        if b.parent >= 0:
            a_in = kin.down_motion(k, acc[b.parent]) + c[k]
        elif a_root is not None:
            a_in = kin.down_motion(k, a_root)
        else:
            a_in = ca.SX.zeros(6, 1)
        if np.array_equal(b.joint.S, np.eye(6)) and not tree.armature[b.iv].any():
            qk = solves[k].solve(u[k]) - a_in  # free flyer: U = D = Ia
        elif Ud[k] is not None:  # D^-1 u is ready before a_in: no solve after it
            qk = solves[k].solve(u[k]) - matTvec(Ud[k], a_in)
        else:
            qk = solves[k].solve(u[k] - matTvec(U[k], a_in))
        qdd[b.iv] = qk
        acc[k] = a_in + ca.mtimes(kin.S[k], qk)
    return qdd
