"""Frame kinematics as SX: placement, velocity, acceleration, classical acceleration and
Jacobian of a Pinocchio frame, in Pinocchio's three reference frames.

- ``LOCAL``: the frame's own axes, about its origin;
- ``WORLD``: world axes, about the world origin (spatial velocity);
- ``LOCAL_WORLD_ALIGNED``: world axes, about the frame's origin (the usual choice for
  contact points: its linear part is the origin's velocity in the world).
"""

from __future__ import annotations

import casadi as ca
import pinocchio as pin

from ..errors import ModelError
from .kinematics import Kinematics
from .spatial import Transform, cross, matTvec, matvec

__all__ = [
    "REFERENCES",
    "reference_name",
    "frame_placement",
    "frame_velocity",
    "frame_acceleration",
    "frame_classical_acceleration",
    "frame_jacobian",
]

REFERENCES = ("LOCAL", "WORLD", "LOCAL_WORLD_ALIGNED")


def reference_name(reference) -> str:
    """A reference frame given as a name or as a ``pin.ReferenceFrame``, as its name."""
    if isinstance(reference, pin.ReferenceFrame):
        reference = str(reference).split(".")[-1]
    if reference not in REFERENCES:
        raise ModelError(f"unknown reference frame {reference!r}; valid: {', '.join(REFERENCES)}")
    return reference


def frame_placement(kin: Kinematics, frame: str) -> Transform:
    """World placement of a frame: R (3, 3), p (3, 1) [m] (``data.oMf``)."""
    k, placement = kin.tree.frame(frame)
    return kin.world(k).compose(placement)


def _express(kin: Kinematics, frame: str, local_fun, reference) -> ca.SX:
    """A spatial quantity of a frame, given as local_fun(body) in its parent body's
    frame, expressed in the reference frame."""
    ref = reference_name(reference)
    k, placement = kin.tree.frame(frame)
    if k < 0:
        return ca.SX.zeros(6, 1)
    m_body = local_fun(k)
    if ref == "WORLD":
        return kin.world(k).act_motion(m_body)
    m_frame = placement.inv_act_motion(m_body)
    if ref == "LOCAL":
        return m_frame
    R = frame_placement(kin, frame).R
    if R is None:
        return m_frame
    return ca.vertcat(matvec(R, m_frame[:3]), matvec(R, m_frame[3:]))


def frame_velocity(kin: Kinematics, frame: str, reference="LOCAL") -> ca.SX:
    """Spatial velocity (6, 1) [linear; angular] of a frame (``getFrameVelocity``)."""
    kin._need_velocity("frame_velocity")
    return _express(kin, frame, lambda k: kin.vel[k], reference)


def frame_acceleration(kin: Kinematics, frame: str, reference="LOCAL") -> ca.SX:
    """Spatial acceleration (6, 1) of a frame, gravity excluded
    (``getFrameAcceleration``)."""
    kin._need_velocity("frame_acceleration")
    return _express(kin, frame, lambda k: kin.acc[k], reference)


def frame_classical_acceleration(
    kin: Kinematics, frame: str, reference="LOCAL_WORLD_ALIGNED"
) -> ca.SX:
    """Classical linear acceleration (3, 1) [m/s^2] of the frame origin
    (``getFrameClassicalAcceleration``, linear part): a_lin + w x v_lin.

    With ``kin`` built at a = 0 it is the drift dJ/dt v of the frame's linear Jacobian.
    """
    vel = frame_velocity(kin, frame, reference)
    acc = frame_acceleration(kin, frame, reference)
    return acc[:3] + cross(vel[3:], vel[:3])


def frame_jacobian(kin: Kinematics, frame: str, reference="LOCAL_WORLD_ALIGNED") -> ca.SX:
    """Frame Jacobian (6, nv): frame_velocity = J v in the reference frame
    (``getFrameJacobian``)."""
    ref = reference_name(reference)
    tree = kin.tree
    k, _ = tree.frame(frame)
    J = ca.SX(6, tree.nv)
    if k < 0:
        return J
    oMf = frame_placement(kin, frame)
    p_f = oMf.vector_p()
    for j in tree.support(k):
        b = tree.bodies[j]
        oMj = kin.world(j)
        S = kin.S[j]
        R = oMj.matrix_R()
        ang = matvec(R, S[3:, :])
        lin = matvec(R, S[:3, :])
        if ref == "WORLD":
            if oMj.p is not None:
                lin = lin + cross(oMj.p, ang)
        else:
            lin = lin + cross(ang, p_f - oMj.vector_p())
            if ref == "LOCAL" and oMf.R is not None:
                lin, ang = matTvec(oMf.R, lin), matTvec(oMf.R, ang)
        J[:, b.iv] = ca.vertcat(lin, ang)
    return J
