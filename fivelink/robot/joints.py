"""Joint models of the symbolic layer: configuration size, joint transform, motion
subspace and the joint's Lie group (integrate, difference), as Pinocchio defines them.

Every supported joint has a constant motion subspace S (6, nv) in its own frame and no
bias acceleration (Pinocchio's c_j = 0 for all of them), so the recursions need only
the joint transform M_j(q) (joint frame -> placement frame) and S. Velocities are
Pinocchio's: the joint frame's spatial velocity in its own coordinates (for a free
flyer, the base twist in the base frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from ..errors import ModelError
from . import lie
from .spatial import ZERO_TOL, Transform, const

__all__ = ["SUPPORTED_JOINTS", "SUPPORTED_URDF_TYPES", "JointModel", "joint_from_pinocchio"]

# Pinocchio joint model short names this layer can express, with their kind.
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
    "JointModelFreeFlyer": "free_flyer",
    "JointModelSpherical": "spherical",
    "JointModelPlanar": "planar",
    "JointModelTranslation": "translation",
}
# URDF joint types that Pinocchio turns into the joints above (fixed joints are merged
# into bodies; "floating" is a free flyer).
SUPPORTED_URDF_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")

_SIZES = {  # kind -> (nq, nv)
    "revolute": (1, 1),
    "revolute_unbounded": (2, 1),
    "prismatic": (1, 1),
    "free_flyer": (7, 6),
    "spherical": (4, 3),
    "planar": (4, 3),
    "translation": (3, 3),
}


def _axis_rotation(axis: np.ndarray, c: ca.SX, s: ca.SX) -> ca.SX:
    """Rotation by the angle (c = cos, s = sin) about a numeric unit axis.

    Entry by entry a_i a_j + (delta_ij - a_i a_j) c + eps_ijk a_k s with the zero
    coefficients dropped, so an aligned axis gives exact 0 and 1 entries.
    """
    a = axis
    ax = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    rows = []
    for i in range(3):
        row = []
        for j in range(3):
            alpha = a[i] * a[j]
            beta = (1.0 if i == j else 0.0) - alpha
            entry = ca.SX(0)
            if abs(alpha) > ZERO_TOL:
                entry = entry + alpha
            if abs(beta) > ZERO_TOL:
                entry = entry + beta * c
            if abs(ax[i, j]) > ZERO_TOL:
                entry = entry + ax[i, j] * s
            row.append(entry)
        rows.append(ca.horzcat(*row))
    return ca.vertcat(*rows)


def _rz(c: ca.SX, s: ca.SX) -> ca.SX:
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


@dataclass(frozen=True)
class JointModel:
    """One joint: its kind, numeric axis (1-dof joints) and sizes.

    ``S`` is the constant motion subspace (6, nv), [linear; angular] rows, in the
    joint frame.
    """

    name: str
    kind: str
    axis: np.ndarray | None  # (3,) unit axis in the joint frame, 1-dof joints only
    nq: int
    nv: int
    S: np.ndarray

    def transform(self, qj: ca.SX) -> Transform:
        """Joint motion M_j(q) (joint frame -> placement frame) for qj (nq,)."""
        k = self.kind
        if k == "prismatic":
            return Transform(None, const(self.axis) * qj[0])
        if k == "revolute":
            c, s = ca.cos(qj[0]), ca.sin(qj[0])
            return Transform(_axis_rotation(self.axis, c, s), None, self._elementary(c, s))
        if k == "revolute_unbounded":
            return Transform(_axis_rotation(self.axis, qj[0], qj[1]), None)
        if k == "free_flyer":
            return Transform(lie.quat_to_rotation(qj[3:7]), qj[:3])
        if k == "spherical":
            return Transform(lie.quat_to_rotation(qj), None)
        if k == "planar":
            return Transform(_rz(qj[2], qj[3]), ca.vertcat(qj[0], qj[1], 0))
        return Transform(None, qj[:3])  # translation

    def _elementary(self, c: ca.SX, s: ca.SX) -> tuple[int, ca.SX, ca.SX] | None:
        """(i, c, s) when the axis is +-e_i: the rotation about e_i by +-the angle."""
        nz = np.flatnonzero(self.axis)
        if len(nz) != 1:
            return None
        i = int(nz[0])
        return (i, c, s) if self.axis[i] > 0 else (i, c, -s)

    def integrate(self, qj: ca.SX, vj: ca.SX) -> ca.SX:
        """The configuration reached from qj (nq,) with velocity vj (nv,) in unit time."""
        group = _LIE_GROUPS.get(self.kind)
        return group[0](qj, vj) if group else qj + vj

    def difference(self, q0: ca.SX, q1: ca.SX) -> ca.SX:
        """The velocity (nv,) that moves q0 to q1 in unit time: q1 = integrate(q0, .)."""
        group = _LIE_GROUPS.get(self.kind)
        return group[1](q0, q1) if group else q1 - q0

    def neutral(self) -> np.ndarray:
        """Pinocchio's neutral configuration (nq,)."""
        k = self.kind
        if k == "revolute_unbounded":
            return np.array([1.0, 0.0])
        if k in ("free_flyer", "spherical"):
            return np.r_[np.zeros(self.nq - 4), 0.0, 0.0, 0.0, 1.0]
        if k == "planar":
            return np.array([0.0, 0.0, 1.0, 0.0])
        return np.zeros(self.nq)


def _subspace(kind: str, axis: np.ndarray | None) -> np.ndarray:
    S = np.zeros((6, _SIZES[kind][1]))
    if kind in ("revolute", "revolute_unbounded"):
        S[3:, 0] = axis
    elif kind == "prismatic":
        S[:3, 0] = axis
    elif kind == "free_flyer":
        S[:, :] = np.eye(6)
    elif kind == "spherical":
        S[3:, :] = np.eye(3)
    elif kind == "planar":
        S[0, 0] = S[1, 1] = S[5, 2] = 1.0
    else:  # translation
        S[:3, :] = np.eye(3)
    return S


def joint_from_pinocchio(model: pin.Model, jid: int) -> JointModel:
    """The JointModel of Pinocchio joint ``jid``; a ModelError names an unsupported
    joint and lists the supported types."""
    jmodel = model.joints[jid]
    short = jmodel.shortname()
    name = model.names[jid]
    if short not in SUPPORTED_JOINTS:
        raise ModelError(
            f"joint {name!r} has Pinocchio type {short}, which the symbolic layer does "
            f"not support; supported Pinocchio joint types: "
            f"{', '.join(sorted(SUPPORTED_JOINTS))} (URDF joint types "
            f"{', '.join(SUPPORTED_URDF_TYPES)})"
        )
    kind = SUPPORTED_JOINTS[short]
    nq, nv = _SIZES[kind]
    if (int(jmodel.nq), int(jmodel.nv)) != (nq, nv):
        raise ModelError(
            f"joint {name!r} ({short}) has nq = {jmodel.nq}, nv = {jmodel.nv}; "
            f"expected nq = {nq}, nv = {nv}"
        )
    axis = None
    if kind in ("revolute", "revolute_unbounded", "prismatic"):
        # The motion subspace is constant for these joints: read the axis from it.
        jdata = jmodel.createData()
        jmodel.calc(jdata, pin.neutral(model))
        S = np.asarray(jdata.S).reshape(6)
        axis = S[:3] if kind == "prismatic" else S[3:]
        axis = axis / np.linalg.norm(axis)
        axis = np.where(np.abs(axis) < ZERO_TOL, 0.0, axis)
    return JointModel(name, kind, axis, nq, nv, _subspace(kind, axis))


_LIE_GROUPS = {
    "revolute_unbounded": (lie.so2_integrate, lie.so2_difference),
    "free_flyer": (lie.se3_integrate, lie.se3_difference),
    "spherical": (lie.so3_integrate, lie.so3_difference),
    "planar": (lie.se2_integrate, lie.se2_difference),
}
"""(integrate, difference) of the joints whose configuration is not a vector space"""
