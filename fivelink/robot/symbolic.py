"""``pinocchio.Model`` -> CasADi SX rigid-body quantities, by Pinocchio's recursive
algorithms in local frames.

The PyPI ``pin`` wheels carry no ``pinocchio.casadi``, so this layer walks the
numerical ``pinocchio.Model`` (tree, joint placements, joint types and axes, inertias,
armature, frames) and rebuilds the quantities Pinocchio computes as SX expressions:

- mass matrix M(q) with armature (CRBA), inverse dynamics (RNEA), gravity g(q),
  forward dynamics (ABA), the Christoffel-consistent Coriolis matrix C(q, v)
  (``pin.computeCoriolisMatrix``, so that dM/dt - 2C is skew);
- frame placements, velocities, accelerations, classical accelerations and Jacobians
  in the LOCAL, WORLD and LOCAL_WORLD_ALIGNED reference frames;
- centre of mass, its Jacobian, the centroidal momentum matrix Ag and its rate dAg;
- ``integrate(q, v)`` and ``difference(q0, q1)`` on the configuration Lie group.

Joints: revolute (aligned or not, bounded or unbounded (cos, sin)), prismatic, free
flyer (position and unit quaternion (x, y, z, w), nq 7, nv 6), spherical (quaternion),
planar (x, y, cos, sin) and translation. Vectors are in Pinocchio's coordinate order
(``idx_q``, ``idx_v``); velocities of multi-dof joints are Pinocchio's (the joint
frame's twist in its own coordinates). See docs/symbolic.md for conventions and the
size of the expressions.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np
import pinocchio as pin

from ..errors import ModelError
from . import centroidal, dynamics, frames
from .aba import aba
from .joints import SUPPORTED_JOINTS, SUPPORTED_URDF_TYPES
from .kinematics import Kinematics, sx_vector
from .linalg import ltdl, ltdl_solve, solve_spd
from .tree import Body, Tree

__all__ = [
    "SUPPORTED_JOINTS",
    "SUPPORTED_URDF_TYPES",
    "Kinematics",
    "SymbolicModel",
    "ltdl",
    "ltdl_solve",
    "solve_spd",
]


class SymbolicModel:
    """SX rigid-body algorithms for a ``pinocchio.Model`` of supported joint types.

    Construction validates the model (joint types) and keeps its numeric data; the
    methods build SX expressions for given SX arguments. Most take a
    :class:`Kinematics` (one forward pass, ``kinematics(q, v, a)``) so that several
    quantities of one state share their expressions.
    """

    def __init__(self, model: pin.Model):
        self.model = model
        self.tree = Tree(model)
        self.nq, self.nv = self.tree.nq, self.tree.nv
        self.gravity = self.tree.gravity  # [m/s^2]
        self.armature = self.tree.armature  # [kg m^2] or [kg]
        self.frame_names = self.tree.frame_names

    @property
    def bodies(self) -> list[Body]:
        """One body per joint, Pinocchio's joint order (the universe left out)."""
        return self.tree.bodies

    def frame_id(self, name: str) -> int:
        """Index of the frame ``name``; a ModelError lists the valid names."""
        return self.tree.frame_id(name)

    def support(self, k: int) -> list[int]:
        """Body indices from the root to body k, inclusive."""
        return self.tree.support(k)

    def dof_parents(self) -> list[int]:
        """Parent velocity index of each velocity index (-1 at a root), in Pinocchio's
        order; the tree the L^T diag L factorization follows."""
        return self.tree.dof_parents()

    def neutral(self) -> np.ndarray:
        """Pinocchio's neutral configuration (nq,)."""
        return self.tree.neutral()

    def kinematics(self, q: ca.SX, v: ca.SX | None = None, a: ca.SX | None = None) -> Kinematics:
        """One forward pass at q (nq,), v (nv,), a (nv,); a defaults to 0 when v is
        given (accelerations are then the velocity-product drift)."""
        return Kinematics(self.tree, q, v, a)

    # --------------------------------------------------------------- dynamics
    def mass_matrix(self, kin: Kinematics) -> ca.SX:
        """M(q) (nv, nv) with armature [kg m^2, kg], symmetric (``pin.crba``)."""
        return ca.cse(dynamics.mass_matrix(kin))

    def rnea(self, kin: Kinematics, gravity: bool = True) -> ca.SX:
        """tau (nv, 1) = M a + C v + g [N m, N] (``pin.rnea``); a = 0 gives the
        nonlinear effects, ``gravity=False`` leaves g(q) out."""
        return ca.cse(dynamics.rnea(kin, gravity))

    def gravity_vector(self, q: ca.SX) -> ca.SX:
        """g(q) (nv, 1): generalized gravity, the RNEA at v = a = 0."""
        return ca.cse(dynamics.rnea(self.kinematics(q, ca.SX.zeros(self.nv, 1))))

    def coriolis_matrix(self, kin: Kinematics) -> ca.SX:
        """Christoffel-consistent C(q, v) (nv, nv) (``pin.computeCoriolisMatrix``)."""
        return ca.cse(dynamics.coriolis_matrix(kin))

    def aba(self, kin: Kinematics, tau: ca.SX, gravity: bool = True) -> ca.SX:
        """Forward dynamics a (nv, 1) = M^-1 (tau - C v - g) (``pin.aba``)."""
        return ca.cse(aba(kin, tau, gravity))

    # ----------------------------------------------------------------- frames
    def frame_placement(self, kin: Kinematics, frame: str) -> tuple[ca.SX, ca.SX]:
        """World rotation (3, 3) and position (3, 1) [m] of a frame."""
        X = frames.frame_placement(kin, frame)
        R, p = ca.cse([X.matrix_R(), X.vector_p()])
        return R, p

    def frame_velocity(self, kin: Kinematics, frame: str, reference="LOCAL") -> ca.SX:
        """Spatial velocity (6, 1) [m/s; rad/s] of a frame in ``reference``."""
        return ca.cse(frames.frame_velocity(kin, frame, reference))

    def frame_acceleration(self, kin: Kinematics, frame: str, reference="LOCAL") -> ca.SX:
        """Spatial acceleration (6, 1) of a frame in ``reference``, gravity excluded."""
        return ca.cse(frames.frame_acceleration(kin, frame, reference))

    def frame_jacobian(self, kin: Kinematics, frame: str, reference="LOCAL_WORLD_ALIGNED") -> ca.SX:
        """Frame Jacobian (6, nv) in ``reference`` (default: [linear; angular]
        velocity of the frame origin in world axes)."""
        return ca.cse(frames.frame_jacobian(kin, frame, reference))

    def frame_classical_acceleration(
        self, kin: Kinematics, frame: str, reference="LOCAL_WORLD_ALIGNED"
    ) -> ca.SX:
        """Classical linear acceleration (3, 1) [m/s^2] of the frame origin; with
        ``kin`` at a = 0 the drift dJ/dt v of the linear frame Jacobian."""
        return ca.cse(frames.frame_classical_acceleration(kin, frame, reference))

    # ------------------------------------------------------------- centroidal
    def center_of_mass(self, kin: Kinematics) -> ca.SX:
        """World position (3, 1) [m] of the centre of mass."""
        return ca.cse(centroidal.center_of_mass(kin))

    def com_jacobian(self, kin: Kinematics) -> ca.SX:
        """Jacobian (3, nv) of the centre of mass (``pin.jacobianCenterOfMass``)."""
        return ca.cse(centroidal.com_jacobian(kin))

    def centroidal_map(self, kin: Kinematics) -> ca.SX:
        """Centroidal momentum matrix Ag (6, nv) (``pin.ccrba``)."""
        return ca.cse(centroidal.centroidal_map(kin))

    def centroidal_momentum(self, kin: Kinematics) -> ca.SX:
        """h_G (6, 1) = Ag v, linear and angular momentum about the COM, world axes."""
        return ca.cse(centroidal.centroidal_momentum(kin))

    def centroidal_map_time_variation(self, kin: Kinematics) -> ca.SX:
        """dAg (6, nv) with d/dt h_G = Ag a + dAg v (``pin.dccrba``)."""
        return ca.cse(centroidal.centroidal_map_time_variation(kin))

    # -------------------------------------------------------------- Lie group
    def integrate(self, q: ca.SX, v: ca.SX) -> ca.SX:
        """q (+) v (nq, 1): the configuration reached from q with velocity v in unit
        time (``pin.integrate``)."""
        q, v = sx_vector(q, self.nq, "q"), sx_vector(v, self.nv, "v")
        out = ca.SX(q)
        for b in self.bodies:
            out[b.iq] = b.joint.integrate(q[b.iq], v[b.iv])
        return out

    def difference(self, q0: ca.SX, q1: ca.SX) -> ca.SX:
        """q1 (-) q0 (nv, 1): the velocity that moves q0 to q1 in unit time
        (``pin.difference``)."""
        q0, q1 = sx_vector(q0, self.nq, "q0"), sx_vector(q1, self.nq, "q1")
        out = ca.SX(self.nv, 1)
        for b in self.bodies:
            out[b.iv] = b.joint.difference(q0[b.iq], q1[b.iq])
        return out

    # -------------------------------------------------------------- functions
    def function(self, name: str) -> ca.Function:
        """A casadi.Function of one quantity, by name: M(q), rnea(q, v, a), g(q),
        C(q, v), aba(q, v, tau), integrate(q, v), difference(q0, q1), com(q),
        Jcom(q), Ag(q), dAg(q, v)."""
        builders = self._builders()
        if name not in builders:
            raise ModelError(f"unknown function {name!r}; valid: {', '.join(builders)}")
        inputs, output = builders[name]()
        return ca.Function(name, [x for _, x in inputs], [output], [n for n, _ in inputs], [name])

    def _builders(self) -> dict[str, Callable]:
        nq, nv = self.nq, self.nv

        def sym(*names):
            return [(n, ca.SX.sym(n, nq if n.startswith("q") else nv)) for n in names]

        def with_kin(names, fun):
            def build():
                xs = sym(*names)
                kin = self.kinematics(*[x for n, x in xs if n in ("q", "v", "a")])
                return xs, fun(kin, dict(xs))

            return build

        return {
            "M": with_kin(("q",), lambda k, x: self.mass_matrix(k)),
            "rnea": with_kin(("q", "v", "a"), lambda k, x: self.rnea(k)),
            "g": with_kin(("q",), lambda k, x: self.gravity_vector(x["q"])),
            "C": with_kin(("q", "v"), lambda k, x: self.coriolis_matrix(k)),
            "aba": with_kin(("q", "v", "tau"), lambda k, x: self.aba(k, x["tau"])),
            "integrate": with_kin(("q", "v"), lambda k, x: self.integrate(x["q"], x["v"])),
            "difference": lambda: self._difference_inputs(),
            "com": with_kin(("q",), lambda k, x: self.center_of_mass(k)),
            "Jcom": with_kin(("q",), lambda k, x: self.com_jacobian(k)),
            "Ag": with_kin(("q",), lambda k, x: self.centroidal_map(k)),
            "dAg": with_kin(("q", "v"), lambda k, x: self.centroidal_map_time_variation(k)),
        }

    def _difference_inputs(self):
        q0, q1 = ca.SX.sym("q0", self.nq), ca.SX.sym("q1", self.nq)
        return [("q0", q0), ("q1", q1)], self.difference(q0, q1)
