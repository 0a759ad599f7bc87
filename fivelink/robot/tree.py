"""The kinematic tree of a ``pinocchio.Model`` as the symbolic layer reads it.

One :class:`Body` per Pinocchio joint (the body that joint moves): its joint model, its
parent, its constant placement in the parent joint's frame, its index ranges in q and
v, and its spatial inertia about its joint frame's origin. Numeric data become SX
constants with round-off zeros (|x| < 1e-14) made exact, so the recursions fold them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .joints import JointModel, joint_from_pinocchio
from .spatial import ZERO_TOL, RigidInertia, Transform, const

__all__ = ["Body", "Tree", "placement_transform"]


def placement_transform(M: pin.SE3) -> Transform:
    """A numeric SE3 as a Transform of constants; identity parts become None."""
    R = np.array(M.rotation, dtype=float)
    p = np.array(M.translation, dtype=float)
    R = np.where(np.abs(R) < ZERO_TOL, 0.0, R)
    p = np.where(np.abs(p) < ZERO_TOL, 0.0, p)
    R_sx = None if np.array_equal(R, np.eye(3)) else const(R)
    p_sx = None if not p.any() else const(p)
    return Transform(R_sx, p_sx)


@dataclass(frozen=True)
class Body:
    """The body moved by one joint, with the joint's data."""

    name: str  # the joint's name
    joint: JointModel
    parent: int  # index of the parent body in Tree.bodies, -1 = the universe
    placement: Transform  # parent joint frame <- this joint's frame at q = neutral
    idx_q: int
    idx_v: int
    inertia: RigidInertia  # about this joint frame's origin, constant
    mass: float  # [kg]

    @property
    def nq(self) -> int:
        return self.joint.nq

    @property
    def nv(self) -> int:
        return self.joint.nv

    @property
    def iq(self) -> slice:
        return slice(self.idx_q, self.idx_q + self.joint.nq)

    @property
    def iv(self) -> slice:
        return slice(self.idx_v, self.idx_v + self.joint.nv)


class Tree:
    """The bodies of a Pinocchio model in Pinocchio's joint order (parents first)."""

    def __init__(self, model: pin.Model):
        self.model = model
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        self.gravity = np.array(model.gravity.linear, dtype=float)  # [m/s^2]
        self.armature = np.array(model.armature, dtype=float)  # [kg m^2] or [kg]
        self.bodies: list[Body] = [self._body(model, jid) for jid in range(1, model.njoints)]
        self.children: list[list[int]] = [[] for _ in self.bodies]
        for k, b in enumerate(self.bodies):
            if b.parent >= 0:
                self.children[b.parent].append(k)
        self.frame_names = [f.name for f in model.frames]
        self.total_mass = float(sum(b.mass for b in self.bodies))

    @staticmethod
    def _body(model: pin.Model, jid: int) -> Body:
        joint = joint_from_pinocchio(model, jid)
        jmodel = model.joints[jid]
        inertia = model.inertias[jid]
        return Body(
            name=model.names[jid],
            joint=joint,
            parent=int(model.parents[jid]) - 1,
            placement=placement_transform(model.jointPlacements[jid]),
            idx_q=int(jmodel.idx_q),
            idx_v=int(jmodel.idx_v),
            inertia=RigidInertia.from_pinocchio(
                float(inertia.mass), np.array(inertia.lever), np.array(inertia.inertia)
            ),
            mass=float(inertia.mass),
        )

    # ------------------------------------------------------------------ lookups
    def frame_id(self, name: str) -> int:
        """Index of the frame ``name``; a ModelError lists the valid names."""
        if name not in self.frame_names:
            raise ModelError(
                f"unknown frame {name!r}; frames of model {self.model.name!r}: "
                f"{', '.join(self.frame_names)}"
            )
        return self.frame_names.index(name)

    def frame(self, name: str) -> tuple[int, Transform]:
        """(parent body index or -1, placement in that body's frame) of a frame."""
        f = self.model.frames[self.frame_id(name)]
        return int(f.parentJoint) - 1, placement_transform(f.placement)

    def support(self, k: int) -> list[int]:
        """Body indices from the root to body k, inclusive."""
        chain = []
        while k >= 0:
            chain.append(k)
            k = self.bodies[k].parent
        return chain[::-1]

    def dof_parents(self) -> list[int]:
        """Parent velocity index of each velocity index (-1 at a root), in Pinocchio's
        order: the tree that the L^T diag L factorization of D follows (the dofs of a
        multi-dof joint form a chain)."""
        lam = [-1] * self.nv
        for b in self.bodies:
            par = self.bodies[b.parent] if b.parent >= 0 else None
            first = -1 if par is None else par.idx_v + par.nv - 1
            for i in range(b.nv):
                lam[b.idx_v + i] = first if i == 0 else b.idx_v + i - 1
        return lam

    def neutral(self) -> np.ndarray:
        """Pinocchio's neutral configuration (nq,)."""
        q = np.zeros(self.nq)
        for b in self.bodies:
            q[b.iq] = b.joint.neutral()
        return q
