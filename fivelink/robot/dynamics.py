"""Joint-space dynamics by local-frame recursions (Pinocchio's algorithms), as SX.

- :func:`mass_matrix`: the composite rigid body algorithm (``pin.crba``) with armature;
  composite inertias and the columns Ic_k S_k are carried up the tree in the bodies'
  own frames, so the constant body inertias are never rotated into the world.
- :func:`rnea`: inverse dynamics tau = M(q) a + C(q, v) v + g(q) (``pin.rnea``).
- :func:`coriolis_matrix`: the Christoffel-consistent C(q, v) of
  ``pin.computeCoriolisMatrix`` (Echeandia & Wensing 2021), in local frames.

All vectors are in Pinocchio's coordinate order (``idx_v``). M and C come out with the
tree's structural zeros (entries of two joints on different branches) as SX zeros.
"""

from __future__ import annotations

import casadi as ca

from .kinematics import Kinematics
from .spatial import RigidInertia, force_cross, matTvec, motion_cross

__all__ = ["mass_matrix", "rnea", "coriolis_matrix", "composite_inertias", "composites"]


def _set_block(M: ca.SX, rows: slice, cols: slice, blk: ca.SX, symmetric: bool) -> None:
    """M[rows, cols] = blk and M[cols, rows] = blk^T (the same nodes)."""
    for a in range(blk.shape[0]):
        for b in range(blk.shape[1]):
            if rows == cols and b < a and symmetric:
                continue
            M[rows.start + a, cols.start + b] = blk[a, b]
            M[cols.start + b, rows.start + a] = blk[a, b]


def _add_armature(M: ca.SX, armature) -> None:
    for i, arm in enumerate(armature):
        if arm != 0.0:
            M[i, i] = M[i, i] + float(arm)


def composite_inertias(kin: Kinematics) -> list[RigidInertia]:
    """Ic_k (about body k's frame, its axes): the inertia of the subtree of body k."""
    tree = kin.tree
    Ic = [b.inertia for b in tree.bodies]
    for k in range(len(tree.bodies) - 1, -1, -1):
        par = tree.bodies[k].parent
        if par >= 0:
            Ic[par] = Ic[par] + kin.up_inertia(k, Ic[k])
    return Ic


def mass_matrix(kin: Kinematics, Ic: list[RigidInertia] | None = None) -> ca.SX:
    """M(q) (nv, nv) with armature, by the composite rigid body algorithm."""
    tree = kin.tree
    Ic = composite_inertias(kin) if Ic is None else Ic
    M = ca.SX(tree.nv, tree.nv)
    for k, b in enumerate(tree.bodies):
        F = Ic[k].apply(kin.S[k])  # composite momentum per unit joint rate, frame k
        _set_block(M, b.iv, b.iv, matTvec(kin.S[k], F), symmetric=True)
        j = k
        while tree.bodies[j].parent >= 0:
            F = kin.up_force(j, F)
            j = tree.bodies[j].parent
            _set_block(M, tree.bodies[j].iv, b.iv, matTvec(kin.S[j], F), symmetric=False)
    _add_armature(M, tree.armature)
    return M


def rnea(kin: Kinematics, gravity: bool = True) -> ca.SX:
    """tau (nv, 1) = M(q) a + C(q, v) v + g(q), armature included.

    ``kin`` needs v (and a; a = 0 gives the nonlinear effects); ``gravity=False``
    leaves g(q) out.
    """
    tree = kin.tree
    kin._need_velocity("rnea")
    acc = kin.acc_gravity if gravity else kin.acc
    f = []
    for k, b in enumerate(tree.bodies):
        f.append(b.inertia.body_force(acc[k], kin.vel[k]))
    tau = ca.SX(tree.nv, 1)
    for k in range(len(tree.bodies) - 1, -1, -1):
        b = tree.bodies[k]
        tau[b.iv] = matTvec(kin.S[k], f[k])
        if b.parent >= 0:
            f[b.parent] = f[b.parent] + kin.up_force(k, f[k])
    for i, arm in enumerate(tree.armature):
        if arm != 0.0:
            tau[i] = tau[i] + float(arm) * kin.a[i]
    return tau


def composites(kin: Kinematics) -> tuple[list[RigidInertia], list[RigidInertia], list[ca.SX]]:
    """Composite inertia Ic, its rate dIc and the composite momentum hc of each subtree,
    in the subtree root's frame."""
    tree = kin.tree
    Ic = [b.inertia for b in tree.bodies]
    dIc = [b.inertia.variation(kin.vel[k]) for k, b in enumerate(tree.bodies)]
    hc = [b.inertia.apply(kin.vel[k]) for k, b in enumerate(tree.bodies)]
    for k in range(len(tree.bodies) - 1, -1, -1):
        par = tree.bodies[k].parent
        if par >= 0:
            Ic[par] = Ic[par] + kin.up_inertia(k, Ic[k])
            dIc[par] = dIc[par] + kin.up_inertia(k, dIc[k])
            hc[par] = hc[par] + kin.up_force(k, hc[k])
    return Ic, dIc, hc


def coriolis_matrix(kin: Kinematics) -> ca.SX:
    """Christoffel-consistent C(q, v) (nv, nv), as ``pin.computeCoriolisMatrix``.

    C = sum over bodies of J^T (I dJ + B J) with B = 1/2 [(v x*) I - I (v x) +
    (I v) xbar*], (f xbar*) m = m x* f; with composites over subtrees, for joint i an
    ancestor of (or equal to) k:
    C[i, k] = S_i^T (Ic_k dS_k + Bc_k S_k) and C[k, i] = dS_i^T Ic_k S_k + S_i^T Bc_k^T S_k,
    dS = v x S. Bc_k S_k = P + Q and Bc_k^T S_k = P - Q with P = 1/2 dIc_k S_k and
    Q = 1/2 S_k x* hc_k; the three forces are carried up the support of k.
    """
    tree = kin.tree
    kin._need_velocity("coriolis_matrix")
    Ic, dIc, hc = composites(kin)
    dS = [motion_cross(kin.vel[k], kin.S[k]) for k in range(len(tree.bodies))]
    C = ca.SX(tree.nv, tree.nv)
    for k, b in enumerate(tree.bodies):
        S = kin.S[k]
        P = 0.5 * dIc[k].apply(S)
        Q = 0.5 * ca.horzcat(*[force_cross(S[:, c], hc[k]) for c in range(b.nv)])
        col = Ic[k].apply(dS[k]) + P + Q
        F1, F2 = Ic[k].apply(S), P - Q
        C[b.iv, b.iv] = matTvec(S, col)
        j = k
        while tree.bodies[j].parent >= 0:
            col, F1, F2 = (kin.up_force(j, X) for X in (col, F1, F2))
            j = tree.bodies[j].parent
            bj = tree.bodies[j]
            C[bj.iv, b.iv] = matTvec(kin.S[j], col)
            C[b.iv, bj.iv] = (matTvec(dS[j], F1) + matTvec(kin.S[j], F2)).T
    return C
