"""One forward pass of the tree in local frames, as SX (Pinocchio's ``forwardKinematics``).

Each body keeps its joint transform M_j(q) and its constant placement apart, so a
vector crosses a joint as "rotate by the constant placement, then by the joint's
elementary rotation" (a revolute joint's rotation is four products, a product with
the full parent-child rotation nine). World placements, accelerations and the
gravity-including accelerations that the RNEA uses are built on first use and kept.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import ModelError
from .spatial import RigidInertia, Transform, const, motion_cross, sym6_transform
from .tree import Tree

__all__ = ["Kinematics", "sx_vector"]


def sx_vector(x, n: int, name: str) -> ca.SX:
    """x as an SX column of n entries (numbers become constants); ModelError otherwise."""
    if isinstance(x, (ca.DM, np.ndarray, list, tuple, float, int)):
        x = ca.SX(ca.DM(np.asarray(x, dtype=float).reshape(-1, 1)))
    if not isinstance(x, ca.SX):
        raise ModelError(
            f"{name} must be a casadi.SX (or numbers) of {n} entries, got {type(x).__name__}"
        )
    if x.numel() != n:
        raise ModelError(f"{name} has {x.numel()} entries, expected {n}")
    return ca.reshape(x, n, 1)


class Kinematics:
    """Local-frame kinematics of every body for SX q (nq,), v (nv,), a (nv,).

    ``vel[k]`` is body k's spatial velocity in its own frame (6, 1), None without v;
    ``vel_parent[k]`` its parent's velocity in body k's frame; ``acc[k]`` its
    spatial acceleration (gravity excluded, a = 0 when not given, so
    that it is the velocity-product drift), ``acc_gravity[k]`` the same with the
    universe accelerating by -g (the RNEA's), ``world(k)`` its placement in the world.
    """

    def __init__(self, tree: Tree, q: ca.SX, v: ca.SX | None = None, a: ca.SX | None = None):
        self.tree = tree
        self.q = sx_vector(q, tree.nq, "q")
        self.v = None if v is None else sx_vector(v, tree.nv, "v")
        if a is not None and v is None:
            raise ModelError("an acceleration a needs a velocity v")
        if self.v is not None and a is None:
            a = ca.SX.zeros(tree.nv, 1)
        self.a = None if a is None else sx_vector(a, tree.nv, "a")
        self.joint = [b.joint.transform(self.q[b.iq]) for b in tree.bodies]
        self.S = [const(b.joint.S) for b in tree.bodies]
        self._world: dict[int, Transform] = {}
        self._vj: list = [None] * len(tree.bodies)
        self._acc: list | None = None
        self._acc_g: list | None = None
        self.vel = None if self.v is None else self._velocities()

    # ------------------------------------------------------------- frame changes
    def up_force(self, k: int, f: ca.SX) -> ca.SX:
        """Forces (6, n) in body k's frame -> its parent's frame."""
        return self.tree.bodies[k].placement.act_force(self.joint[k].act_force(f))

    def up_motion(self, k: int, m: ca.SX) -> ca.SX:
        """Motions (6, n) in body k's frame -> its parent's frame."""
        return self.tree.bodies[k].placement.act_motion(self.joint[k].act_motion(m))

    def down_motion(self, k: int, m: ca.SX) -> ca.SX:
        """Motions (6, n) in body k's parent's frame -> body k's frame."""
        return self.joint[k].inv_act_motion(self.tree.bodies[k].placement.inv_act_motion(m))

    def up_inertia(self, k: int, Y: RigidInertia) -> RigidInertia:
        """A rigid inertia about body k's frame -> about its parent's frame."""
        return Y.transformed(self.joint[k]).transformed(self.tree.bodies[k].placement)

    def up_sym6(self, k: int, M: ca.SX) -> ca.SX:
        """A symmetric motion -> force map (6, 6) in body k's frame -> parent's frame."""
        return sym6_transform(self.tree.bodies[k].placement, sym6_transform(self.joint[k], M))

    def joint_velocity(self, k: int) -> ca.SX:
        """S_k v_k (6, 1): body k's velocity relative to its parent, its frame."""
        if self._vj[k] is None:
            self._vj[k] = ca.mtimes(self.S[k], self.v[self.tree.bodies[k].iv])
        return self._vj[k]

    # ----------------------------------------------------------------- passes
    def _velocities(self) -> list:
        vel, self.vel_parent = [], []
        for k, b in enumerate(self.tree.bodies):
            vj = self.joint_velocity(k)
            if b.parent < 0:
                self.vel_parent.append(None)
                vel.append(vj)
            else:
                self.vel_parent.append(self.down_motion(k, vel[b.parent]))
                vel.append(self.vel_parent[k] + vj)
        return vel

    def bias(self, k: int) -> ca.SX | None:
        """(X^-1 v_parent) x S v_j (6, 1): body k's velocity-product acceleration
        (None at a root, whose parent does not move)."""
        if self.vel_parent[k] is None:
            return None
        return motion_cross(self.vel_parent[k], self.joint_velocity(k))

    def _accelerations(self, a_root: ca.SX | None) -> list:
        """a_k = X^-1 a_parent + S a_j + (X^-1 v_parent) x S v_j; universe at a_root."""
        acc = []
        for k, b in enumerate(self.tree.bodies):
            aj = ca.mtimes(self.S[k], self.a[b.iv])
            if b.parent < 0:
                acc.append(aj if a_root is None else self.down_motion(k, a_root) + aj)
                continue
            acc.append(self.down_motion(k, acc[b.parent]) + aj + self.bias(k))
        return acc

    def _need_velocity(self, what: str) -> None:
        if self.vel is None:
            raise ModelError(f"{what} needs a kinematics pass with velocities (v)")

    @property
    def acc(self) -> list:
        """Spatial accelerations (6, 1) of the bodies, own frames, gravity excluded."""
        self._need_velocity("acc")
        if self._acc is None:
            self._acc = self._accelerations(None)
        return self._acc

    @property
    def acc_gravity(self) -> list:
        """Spatial accelerations with the universe accelerating by -g (RNEA's)."""
        self._need_velocity("acc_gravity")
        if self._acc_g is None:
            g = self.tree.gravity
            a_root = None if not g.any() else ca.vertcat(const(-g), ca.SX.zeros(3, 1))
            self._acc_g = self._accelerations(a_root)
        return self._acc_g

    def world(self, k: int) -> Transform:
        """Placement of body k's frame in the world (R (3, 3), p (3, 1) [m])."""
        if k < 0:
            return Transform(None, None)
        if k not in self._world:
            b = self.tree.bodies[k]
            self._world[k] = self.world(b.parent).compose(b.placement).compose(self.joint[k])
        return self._world[k]
