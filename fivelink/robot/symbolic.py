"""``pinocchio.Model`` -> CasADi SX rigid-body quantities, by recursive algorithms.

The PyPI ``pin`` wheels carry no ``pinocchio.casadi``, so this module walks the
numerical ``pinocchio.Model`` (tree, joint placements, joint axes, inertias, armature,
frames) and rebuilds the quantities Pinocchio computes as SX expressions:

- mass matrix D(q) with armature (composite rigid body algorithm),
- nonlinear effects C(q, dq) dq + G(q), gravity G(q), inverse dynamics (RNEA),
- the Christoffel-consistent Coriolis matrix C(q, dq) (Echeandia & Wensing, 2021, the
  algorithm behind ``pin.computeCoriolisMatrix``), so that dD/dt - 2C is skew,
- frame placements, frame Jacobians (LOCAL_WORLD_ALIGNED) and the classical
  acceleration of a frame origin, whose value at ddq = 0 is the drift dJ/dt dq.

Every recursion runs in the world frame (as Pinocchio's ``WORLD`` convention): spatial
vectors are 6-vectors [linear; angular] about the world origin, so composite inertias
are plain sums and no frame changes appear in the backward passes. Numeric model data
enter as constants, so SX folds the structural zeros of a planar robot away.

All vectors here are in Pinocchio's own coordinate order (``idx_q``, ``idx_v``); a
robot class maps them to its own order. Linear solves with D use the sparse
L^T diag L factorization of Featherstone (RBDA 6.5), which follows the kinematic tree
and has no fill-in: D is never inverted symbolically.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from ..errors import ModelError

__all__ = [
    "SUPPORTED_JOINTS",
    "Kinematics",
    "SymbolicModel",
    "ltdl",
    "ltdl_solve",
    "solve_spd",
]

# Pinocchio joint model short names this module can express, with their kind.
SUPPORTED_JOINTS: dict[str, str] = {
    "JointModelRX": "revolute",
    "JointModelRY": "revolute",
    "JointModelRZ": "revolute",
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelRUBX": "revolute_unbounded",
    "JointModelRUBY": "revolute_unbounded",
    "JointModelRUBZ": "revolute_unbounded",
    "JointModelRevoluteUnboundedUnaligned": "revolute_unbounded",
    "JointModelPX": "prismatic",
    "JointModelPY": "prismatic",
    "JointModelPZ": "prismatic",
    "JointModelPrismaticUnaligned": "prismatic",
}
# URDF names of the joint types above (fixed joints are merged into bodies by Pinocchio).
SUPPORTED_URDF_TYPES = ("revolute", "continuous", "prismatic", "fixed")

_ZERO_TOL = 1e-14  # numeric model coefficients below this are exact zeros


# ----------------------------------------------------------------------------- algebra
def _skew(a) -> ca.SX:
    return ca.vertcat(
        ca.horzcat(0, -a[2], a[1]),
        ca.horzcat(a[2], 0, -a[0]),
        ca.horzcat(-a[1], a[0], 0),
    )


def _cross_motion(v: ca.SX, m: ca.SX) -> ca.SX:
    """Spatial motion cross product v x m, vectors [linear; angular]."""
    vl, w = v[:3], v[3:]
    ml, mw = m[:3], m[3:]
    return ca.vertcat(ca.cross(w, ml) + ca.cross(vl, mw), ca.cross(w, mw))


def _cross_force(v: ca.SX, f: ca.SX) -> ca.SX:
    """Spatial force cross product v x* f, f = [force; moment]."""
    vl, w = v[:3], v[3:]
    fl, n = f[:3], f[3:]
    return ca.vertcat(ca.cross(w, fl), ca.cross(w, n) + ca.cross(vl, fl))


def _motion_cross_matrix(v: ca.SX) -> ca.SX:
    """6x6 matrix of m -> v x m."""
    wx, vx = _skew(v[3:]), _skew(v[:3])
    z = ca.SX.zeros(3, 3)
    return ca.vertcat(ca.horzcat(wx, vx), ca.horzcat(z, wx))


def _force_bar_matrix(f: ca.SX) -> ca.SX:
    """6x6 matrix of v -> v x* f (linear in v for a fixed force f)."""
    fx, nx = _skew(f[:3]), _skew(f[3:])
    z = ca.SX.zeros(3, 3)
    return ca.vertcat(ca.horzcat(z, -fx), ca.horzcat(-fx, -nx))


def _axis_rotation(axis: np.ndarray, c, s) -> ca.SX:
    """Rotation by the angle (c = cos, s = sin) about a numeric unit axis.

    Built entry by entry as a_i a_j + (delta_ij - a_i a_j) c + eps_ijk a_k s with the
    numerically zero coefficients dropped, so an aligned axis gives exact 0 and 1
    entries (Rodrigues' formula as a matrix sum would leave c + (1 - c) in them).
    """
    a = np.asarray(axis, dtype=float)
    ax = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    rows = []
    for i in range(3):
        row = []
        for j in range(3):
            alpha = a[i] * a[j]
            beta = (1.0 if i == j else 0.0) - a[i] * a[j]
            gamma = ax[i, j]  # R = c I + s [a]x + (1 - c) a a^T
            entry = ca.SX(0)
            if abs(alpha) > _ZERO_TOL:
                entry = entry + alpha
            if abs(beta) > _ZERO_TOL:
                entry = entry + beta * c
            if abs(gamma) > _ZERO_TOL:
                entry = entry + gamma * s
            row.append(entry)
        rows.append(ca.horzcat(*row))
    return ca.vertcat(*rows)


def _const(M: np.ndarray) -> ca.DM:
    """A numeric matrix with tiny entries made exact zeros (for SX folding)."""
    M = np.array(M, dtype=float, copy=True)
    M[np.abs(M) < _ZERO_TOL] = 0.0
    return ca.DM(M)


def _const_sx(M: np.ndarray) -> ca.SX:
    """A numeric matrix as SX whose zeros are structural (so products fold them)."""
    return ca.sparsify(ca.SX(_const(M)))


# ------------------------------------------------------------------------- structure
@dataclass(frozen=True)
class _Joint:
    """One Pinocchio joint of a supported type, with its numeric data."""

    name: str
    kind: str  # "revolute", "revolute_unbounded" or "prismatic"
    axis: np.ndarray  # (3,) unit axis in the joint frame
    parent: int  # index of the parent joint in SymbolicModel.joints, -1 = universe
    R_placement: np.ndarray  # (3, 3) parent joint frame -> this joint frame
    p_placement: np.ndarray  # (3,) [m]
    idx_q: int
    idx_v: int
    nq: int
    mass: float  # [kg] of the body moved by this joint
    com: np.ndarray  # (3,) [m] in the joint frame
    inertia_com: np.ndarray  # (3, 3) [kg m^2] rotational inertia about the COM


@dataclass
class Kinematics:
    """World-frame kinematic quantities of every joint, as SX (one forward pass).

    Spatial vectors are [linear; angular] about the world origin. ``vel`` and ``acc``
    are None when no velocity (acceleration) was given.
    """

    q: ca.SX
    v: ca.SX | None
    a: ca.SX | None
    R: list  # world rotation of each joint frame, SX (3, 3)
    p: list  # world position of each joint frame, SX (3, 1) [m]
    S: list  # world-frame motion subspace of each joint, SX (6, 1)
    vel: list | None  # world spatial velocity of each body, SX (6, 1)
    acc: list | None  # time derivative of vel (spatial acceleration), SX (6, 1)
    inertia: list  # world-frame spatial inertia of each body, SX (6, 6)
    dS: list | None  # time derivative of S, vel x S, SX (6, 1)


class SymbolicModel:
    """SX rigid-body algorithms for a ``pinocchio.Model`` of supported joint types.

    Construction validates the model (joint types, one velocity per joint) and keeps
    its numeric data; the methods build SX expressions for given SX arguments.
    """

    def __init__(self, model: pin.Model):
        self.model = model
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        self.gravity = np.array(model.gravity.linear, dtype=float)  # [m/s^2]
        self.armature = np.array(model.armature, dtype=float)  # [kg m^2] or [kg]
        self.joints: list[_Joint] = []
        for jid in range(1, model.njoints):
            self.joints.append(self._joint(model, jid))
        self.children: list[list[int]] = [[] for _ in self.joints]
        for k, jt in enumerate(self.joints):
            if jt.parent >= 0:
                self.children[jt.parent].append(k)
        self.frame_names = [f.name for f in model.frames]

    # ---------------------------------------------------------------- model reading
    @staticmethod
    def _joint(model: pin.Model, jid: int) -> _Joint:
        jmodel = model.joints[jid]
        short = jmodel.shortname()
        name = model.names[jid]
        if short not in SUPPORTED_JOINTS:
            raise ModelError(
                f"joint {name!r} has Pinocchio type {short}, which the symbolic layer "
                f"does not support; supported URDF joint types: "
                f"{', '.join(SUPPORTED_URDF_TYPES)} (Pinocchio: "
                f"{', '.join(sorted(SUPPORTED_JOINTS))})"
            )
        kind = SUPPORTED_JOINTS[short]
        # The motion subspace is constant for these joints: read the axis from it.
        jdata = jmodel.createData()
        jmodel.calc(jdata, pin.neutral(model))
        S = np.asarray(jdata.S).reshape(6)
        axis = S[:3] if kind == "prismatic" else S[3:]
        axis = axis / np.linalg.norm(axis)
        placement = model.jointPlacements[jid]
        inertia = model.inertias[jid]
        parent = int(model.parents[jid]) - 1
        return _Joint(
            name=name,
            kind=kind,
            axis=axis,
            parent=parent,
            R_placement=np.array(placement.rotation),
            p_placement=np.array(placement.translation),
            idx_q=int(jmodel.idx_q),
            idx_v=int(jmodel.idx_v),
            nq=int(jmodel.nq),
            mass=float(inertia.mass),
            com=np.array(inertia.lever),
            inertia_com=np.array(inertia.inertia),
        )

    def frame_id(self, name: str) -> int:
        """Index of the frame ``name``; a ModelError lists the valid names."""
        if name not in self.frame_names:
            raise ModelError(
                f"unknown frame {name!r}; frames of model {self.model.name!r}: "
                f"{', '.join(self.frame_names)}"
            )
        return self.frame_names.index(name)

    def support(self, k: int) -> list[int]:
        """Joint indices from the root to joint k, inclusive."""
        chain = []
        while k >= 0:
            chain.append(k)
            k = self.joints[k].parent
        return chain[::-1]

    # ------------------------------------------------------------ forward kinematics
    def _joint_transform(self, jt: _Joint, q: ca.SX):
        """Rotation and translation of the joint's own motion, joint frame coordinates."""
        if jt.kind == "prismatic":
            return ca.SX.eye(3), _const_sx(jt.axis) * q[jt.idx_q]
        if jt.kind == "revolute":
            c, s = ca.cos(q[jt.idx_q]), ca.sin(q[jt.idx_q])
        else:  # unbounded revolute: configuration (cos, sin), as Pinocchio stores it
            c, s = q[jt.idx_q], q[jt.idx_q + 1]
        return _axis_rotation(jt.axis, c, s), ca.SX.zeros(3, 1)

    def _local_subspace(self, jt: _Joint) -> ca.SX:
        ax = _const_sx(jt.axis)
        z = ca.SX.zeros(3, 1)
        return ca.vertcat(ax, z) if jt.kind == "prismatic" else ca.vertcat(z, ax)

    def kinematics(self, q: ca.SX, v: ca.SX | None = None, a: ca.SX | None = None) -> Kinematics:
        """One forward pass: placements, subspaces, inertias, velocities, accelerations.

        ``a`` defaults to zero when ``v`` is given (so ``acc`` is the velocity-product
        part, the drift). Gravity is not part of ``acc``.
        """
        self._check_sym(q, self.nq, "q")
        if v is not None:
            self._check_sym(v, self.nv, "v")
            if a is None:
                a = ca.SX.zeros(self.nv, 1)
            self._check_sym(a, self.nv, "a")
        R, p, S, vel, acc, inertia, dS = [], [], [], [], [], [], []
        for jt in self.joints:
            Rj, pj = self._joint_transform(jt, q)
            R_pl, p_pl = _const_sx(jt.R_placement), _const_sx(jt.p_placement)
            if jt.parent < 0:
                R_par, p_par = ca.SX.eye(3), ca.SX.zeros(3, 1)
            else:
                R_par, p_par = R[jt.parent], p[jt.parent]
            R_pp = ca.mtimes(R_par, R_pl)  # world rotation of the placement frame
            Ri = ca.mtimes(R_pp, Rj)
            pi = p_par + ca.mtimes(R_par, p_pl) + ca.mtimes(R_pp, pj)
            R.append(Ri)
            p.append(pi)
            # motion subspace in the world frame (SE3 action on a motion vector)
            s_loc = self._local_subspace(jt)
            s_ang = ca.mtimes(Ri, s_loc[3:])
            s_lin = ca.mtimes(Ri, s_loc[:3]) + ca.cross(pi, s_ang)
            Sj = ca.vertcat(s_lin, s_ang)
            S.append(Sj)
            inertia.append(self._world_inertia(jt, Ri, pi))
            if v is not None:
                v_par = ca.SX.zeros(6, 1) if jt.parent < 0 else vel[jt.parent]
                a_par = ca.SX.zeros(6, 1) if jt.parent < 0 else acc[jt.parent]
                vj = Sj * v[jt.idx_v]
                vel_i = v_par + vj
                # d/dt S = vel x S for a joint fixed in its body
                dSj = _cross_motion(vel_i, Sj)
                vel.append(vel_i)
                dS.append(dSj)
                acc.append(a_par + Sj * a[jt.idx_v] + dSj * v[jt.idx_v])
        if v is None:
            vel_out = acc_out = dS_out = None
        else:
            vel_out, acc_out, dS_out = vel, acc, dS
        return Kinematics(q, v, a, R, p, S, vel_out, acc_out, inertia, dS_out)

    @staticmethod
    def _world_inertia(jt: _Joint, R: ca.SX, p: ca.SX) -> ca.SX:
        """Spatial inertia of the joint's body about the world origin, world axes."""
        m = jt.mass
        c = p + ca.mtimes(R, _const_sx(jt.com))  # COM in the world [m]
        Ic = ca.mtimes([R, _const_sx(jt.inertia_com), R.T])
        cx = _skew(c)
        top = ca.horzcat(m * ca.SX.eye(3), -m * cx)
        bottom = ca.horzcat(m * cx, Ic - m * ca.mtimes(cx, cx))
        return ca.vertcat(top, bottom)

    def _check_sym(self, x, n: int, name: str) -> None:
        if x.numel() != n:
            raise ModelError(f"{name} has {x.numel()} entries, expected {n}")

    # --------------------------------------------------------------------- dynamics
    def _subtree_sums(self, per_body: list) -> list:
        """Sum of a per-body quantity over each joint's subtree (leaves first)."""
        total = list(per_body)
        for k in range(len(self.joints) - 1, -1, -1):
            par = self.joints[k].parent
            if par >= 0:
                total[par] = total[par] + total[k]
        return total

    def mass_matrix(self, kin: Kinematics) -> ca.SX:
        """D(q) (nv x nv) with armature, by the composite rigid body algorithm."""
        Ic = self._subtree_sums(kin.inertia)
        D = ca.SX.zeros(self.nv, self.nv)
        for k, jt in enumerate(self.joints):
            F = ca.mtimes(Ic[k], kin.S[k])  # composite momentum per unit joint rate
            for i in self.support(k):
                val = ca.mtimes(kin.S[i].T, F)
                D[self.joints[i].idx_v, jt.idx_v] = val
                D[jt.idx_v, self.joints[i].idx_v] = val
        for i, arm in enumerate(self.armature):
            if arm != 0.0:
                D[i, i] = D[i, i] + arm
        return D

    def rnea(self, kin: Kinematics, gravity: bool = True) -> ca.SX:
        """Inverse dynamics tau = D(q) a + C(q, v) v + G(q), armature included.

        ``kin`` needs v (and a; a = 0 gives the nonlinear effects). With
        ``gravity=False`` the G(q) term is left out.
        """
        if kin.vel is None:
            raise ModelError("rnea needs a kinematics pass with velocities")
        g_acc = ca.vertcat(-_const_sx(self.gravity), ca.SX.zeros(3, 1))
        forces = []
        for k in range(len(self.joints)):
            acc = kin.acc[k] + g_acc if gravity else kin.acc[k]
            I_k, v_k = kin.inertia[k], kin.vel[k]
            h_k = ca.mtimes(I_k, v_k)  # spatial momentum
            forces.append(ca.mtimes(I_k, acc) + _cross_force(v_k, h_k))
        F = self._subtree_sums(forces)
        tau = ca.SX.zeros(self.nv, 1)
        for k, jt in enumerate(self.joints):
            tau[jt.idx_v] = ca.mtimes(kin.S[k].T, F[k])
        for i, arm in enumerate(self.armature):
            if arm != 0.0:
                tau[i] = tau[i] + arm * kin.a[i]
        return tau

    def center_of_mass(self, kin: Kinematics) -> ca.SX:
        """World position (3, 1) [m] of the centre of mass of the whole tree."""
        total = sum(jt.mass for jt in self.joints)
        if total <= 0.0:
            raise ModelError(f"model {self.model.name!r} has no mass")
        weighted = ca.SX.zeros(3, 1)
        for jt, R, p in zip(self.joints, kin.R, kin.p):
            if jt.mass != 0.0:
                weighted = weighted + jt.mass * (p + ca.mtimes(R, _const_sx(jt.com)))
        return weighted / total

    def gravity_vector(self, q: ca.SX) -> ca.SX:
        """G(q) (nv,): generalized gravity, the RNEA at v = a = 0."""
        kin = self.kinematics(q, ca.SX.zeros(self.nv, 1))
        return self.rnea(kin, gravity=True)

    def coriolis_matrix(self, kin: Kinematics) -> ca.SX:
        """Christoffel-consistent C(q, v) (nv x nv), as ``pin.computeCoriolisMatrix``.

        C = sum over bodies b of J_b^T (I_b dJ_b + B_b J_b) with world-frame body
        Jacobians J_b, dJ_b = their time derivative, and
        B_b = 1/2 [(v_b x*) I_b - I_b (v_b x) + (I_b v_b) xbar*], the factorization of
        dI_b/dt that makes C consistent with the Christoffel symbols of D; here
        (f xbar*) v = v x* f. Both signs of the last term make dD/dt - 2C skew; only
        this one gives the Christoffel C that Pinocchio computes.
        """
        if kin.vel is None:
            raise ModelError("coriolis_matrix needs a kinematics pass with velocities")
        Bs = []
        for k in range(len(self.joints)):
            I_k, v_k = kin.inertia[k], kin.vel[k]
            vx = _motion_cross_matrix(v_k)
            vxs = -vx.T  # v x* as a matrix
            Bs.append(
                0.5
                * (
                    ca.mtimes(vxs, I_k)
                    - ca.mtimes(I_k, vx)
                    + _force_bar_matrix(ca.mtimes(I_k, v_k))
                )
            )
        Ic = self._subtree_sums(kin.inertia)
        Bc = self._subtree_sums(Bs)
        C = ca.SX.zeros(self.nv, self.nv)
        for k, jt in enumerate(self.joints):
            # ancestors i of k (and k): C[i, k] = S_i^T (Ic_k dS_k + Bc_k S_k)
            col = ca.mtimes(Ic[k], kin.dS[k]) + ca.mtimes(Bc[k], kin.S[k])
            for i in self.support(k):
                ii = self.joints[i].idx_v
                C[ii, jt.idx_v] = ca.mtimes(kin.S[i].T, col)
                if i != k:  # C[k, i] = S_k^T (Ic_k dS_i + Bc_k S_i)
                    row = ca.mtimes(Ic[k], kin.dS[i]) + ca.mtimes(Bc[k], kin.S[i])
                    C[jt.idx_v, ii] = ca.mtimes(kin.S[k].T, row)
        return C

    # ----------------------------------------------------------------------- frames
    def frame_placement(self, kin: Kinematics, frame: str):
        """World rotation (3, 3) and position (3, 1) [m] of a frame."""
        f = self.model.frames[self.frame_id(frame)]
        k = int(f.parentJoint) - 1
        R_f = _const_sx(np.array(f.placement.rotation))
        p_f = _const_sx(np.array(f.placement.translation))
        if k < 0:
            return R_f, p_f
        return ca.mtimes(kin.R[k], R_f), kin.p[k] + ca.mtimes(kin.R[k], p_f)

    def frame_jacobian(self, kin: Kinematics, frame: str) -> ca.SX:
        """Frame Jacobian (6 x nv), LOCAL_WORLD_ALIGNED: [linear; angular] velocity
        of the frame origin in world axes."""
        f = self.model.frames[self.frame_id(frame)]
        k = int(f.parentJoint) - 1
        _, p_f = self.frame_placement(kin, frame)
        J = ca.SX.zeros(6, self.nv)
        if k < 0:
            return J
        for i in self.support(k):
            S = kin.S[i]
            J[:3, self.joints[i].idx_v] = S[:3] + ca.cross(S[3:], p_f)
            J[3:, self.joints[i].idx_v] = S[3:]
        return J

    def frame_classical_acceleration(self, kin: Kinematics, frame: str) -> ca.SX:
        """Classical linear acceleration (3, 1) [m/s^2] of the frame origin, world axes.

        With ``kin`` built at a = 0 this is the drift dJ/dt v of the translational
        frame Jacobian.
        """
        if kin.acc is None:
            raise ModelError("frame acceleration needs a kinematics pass with velocities")
        f = self.model.frames[self.frame_id(frame)]
        k = int(f.parentJoint) - 1
        if k < 0:
            return ca.SX.zeros(3, 1)
        _, p_f = self.frame_placement(kin, frame)
        vl, w = kin.vel[k][:3], kin.vel[k][3:]
        al, alpha = kin.acc[k][:3], kin.acc[k][3:]
        v_point = vl + ca.cross(w, p_f)
        return al + ca.cross(alpha, p_f) + ca.cross(w, v_point)

    # ------------------------------------------------------------- linear algebra
    def dof_parents(self) -> list[int]:
        """Parent velocity index of each velocity index (-1 at the root), in
        Pinocchio's order; the tree the L^T diag L factorization follows."""
        lam = [-1] * self.nv
        for jt in self.joints:
            par = jt.parent
            lam[jt.idx_v] = -1 if par < 0 else self.joints[par].idx_v
        return lam


def ltdl(D: ca.SX, parents: list[int]):
    """Factor D = L^T diag(d) L, L unit lower triangular on the tree ``parents``.

    Featherstone's LTDL (RBDA, Table 6.3): with every parent index smaller than its
    child's, L has the sparsity of the tree (no fill-in). Returns (L, d) as SX.
    """
    n = D.shape[0]
    H = ca.SX(D)
    for k in range(n - 1, -1, -1):
        i = parents[k]
        while i >= 0:
            a = H[k, i] / H[k, k]
            j = i
            while j >= 0:
                H[i, j] = H[i, j] - a * H[k, j]
                j = parents[j]
            H[k, i] = a
            i = parents[i]
    d = ca.diag(H)
    L = ca.SX.eye(n)
    for k in range(n):
        i = parents[k]
        while i >= 0:
            L[k, i] = H[k, i]
            i = parents[i]
    return L, d


def ltdl_solve(L: ca.SX, d: ca.SX, parents: list[int], b: ca.SX) -> ca.SX:
    """Solve L^T diag(d) L x = b (b may have several columns), on the tree."""
    n = L.shape[0]
    z = ca.SX(b)
    for k in range(n - 1, -1, -1):  # L^T z = b: eliminate from the leaves up
        i = parents[k]
        while i >= 0:
            z[i, :] = z[i, :] - L[k, i] * z[k, :]
            i = parents[i]
    for k in range(n):
        z[k, :] = z[k, :] / d[k]
    for k in range(n):  # L x = w: substitute from the root down
        i = parents[k]
        while i >= 0:
            z[k, :] = z[k, :] - L[k, i] * z[i, :]
            i = parents[i]
    return z


def solve_spd(S: ca.SX, b: ca.SX) -> ca.SX:
    """Solve S x = b for a small dense SPD S (contact-space matrices), by L^T diag L."""
    chain = list(range(-1, S.shape[0] - 1))  # dense = a chain: parent of k is k-1
    L, d = ltdl(S, chain)
    return ltdl_solve(L, d, chain, b)
