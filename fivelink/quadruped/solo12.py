"""solo12 standing on its four feet: the model, the standing pose, the contacts.

The robot is example-robot-data's solo12 (URDF and SRDF) with a free-flyer base:
nq = 19 (base position, base quaternion (x, y, z, w), 12 joint angles), nv = 18 (base
twist in the base frame, 12 joint rates). Its standing pose is the SRDF's
``standing`` state; the feet are point contacts at the ``*_FOOT`` frames (the centres
of the foot spheres), anchored where they are in that pose. example-robot-data is the
test extra (``pip install '.[test]'``): it puts its files under the cmeel prefix and
ships no loader that works with pin 4, so the folder is looked up on ``sys.path``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from .. import limits
from ..errors import ModelError
from ..robot.contact import PointContacts
from ..robot.symbolic import SymbolicModel

__all__ = ["FEET", "PUSH_DIRECTIONS", "Solo12", "robot_file"]

URDF = "solo_description/robots/solo12.urdf"
SRDF = "solo_description/srdf/solo.srdf"
FEET = ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")
"""the contact frames, in the order of the contact forces (x, y, z each)"""
POSE = "standing"
PUSH_DIRECTIONS = ("x", "y", "z")
_PREFIX = ("cmeel.prefix", "share", "example-robot-data", "robots")
INSTALL_HINT = "pip install example-robot-data (or pip install '.[test]' in a checkout)"


def robot_file(relative: str) -> Path:
    """A file of example-robot-data (e.g. ``solo_description/robots/solo12.urdf``);
    ModelError, with how to install it, when the package or the file is missing."""
    roots = [Path(entry).joinpath(*_PREFIX) for entry in sys.path]
    found = next((root for root in roots if root.is_dir()), None)
    if found is None:
        raise ModelError(f"example-robot-data is not installed; {INSTALL_HINT}")
    if not (found / relative).is_file():
        raise ModelError(f"example-robot-data at '{found}' has no '{relative}'; {INSTALL_HINT}")
    return found / relative


class Solo12:
    """solo12 standing: the Pinocchio model, its symbolic model and the foot contacts
    (held at their standing positions with the Baumgarte gains of ``limits``)."""

    def __init__(self):
        urdf, srdf = robot_file(URDF), robot_file(SRDF)
        self.model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
        pin.loadReferenceConfigurations(self.model, str(srdf), False)
        if POSE not in self.model.referenceConfigurations:
            raise ModelError(f"'{srdf}' has no {POSE!r} state")
        self.q_standing = np.array(self.model.referenceConfigurations[POSE], float)
        self.sym = SymbolicModel(self.model)
        self.nq, self.nv, self.nu = self.model.nq, self.model.nv, self.model.nv - 6
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self.q_standing)
        self.anchors = np.column_stack(
            [data.oMf[self.model.getFrameId(f)].translation for f in FEET]
        )
        """(3, 4) [m] world positions of the feet in the standing pose"""
        self.contacts = PointContacts(
            self.sym, FEET, self.anchors, limits.SOLO12_CONTACT_KP, limits.SOLO12_CONTACT_KD
        )
        self.mass = float(sum(inertia.mass for inertia in self.model.inertias))
        """[kg] total mass"""

    def foot_jacobian(self, q) -> np.ndarray:
        """(12, 18) stacked linear Jacobians of the feet, world axes, at q (19,)."""
        model, data = self.model, self.model.createData()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        lwa = pin.LOCAL_WORLD_ALIGNED
        return np.vstack(
            [pin.getFrameJacobian(model, data, model.getFrameId(f), lwa)[:3] for f in FEET]
        )

    def push_velocity(self, speed: float, direction: str = "x", q=None) -> np.ndarray:
        """(18,) the velocity of the robot at q (default: standing) whose base moves at
        ``speed`` [m/s] along world ``direction`` with its feet still: the base twist
        (linear part, in the base frame) and the joint rates that keep J_c v = 0."""
        if direction not in PUSH_DIRECTIONS:
            raise ModelError(f"push direction {direction!r}; valid: {', '.join(PUSH_DIRECTIONS)}")
        q = self.q_standing if q is None else np.asarray(q, float)
        R = pin.Quaternion(q[3:7]).toRotationMatrix()  # base orientation, world axes
        J = self.foot_jacobian(q)
        v = np.zeros(self.nv)
        v[:3] = R.T @ (speed * np.eye(3)[PUSH_DIRECTIONS.index(direction)])
        v[6:] = np.linalg.solve(J[:, 6:], -J[:, :6] @ v[:6])
        return v
