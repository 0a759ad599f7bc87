"""Centre of mass and centroidal momentum as SX (``pin.centerOfMass``,
``pin.jacobianCenterOfMass``, ``pin.ccrba``, ``pin.computeCentroidalMapTimeVariation``).

The centroidal momentum h_G = Ag(q) v (6, 1) is [linear; angular] momentum about the
centre of mass, world axes. Column k of Ag is the subtree momentum Ic_k S_k of body k
(its composite inertia, its frame), moved to the world and shifted to the COM; its
rate dAg has the columns dIc_k S_k + Ic_k (v_k x S_k) likewise, plus the COM's own
motion (-v_G x the linear part), so that d/dt h_G = Ag a + dAg v.
"""

from __future__ import annotations

import casadi as ca

from ..errors import ModelError
from .dynamics import composite_inertias, composites
from .kinematics import Kinematics
from .spatial import cross, matvec, motion_cross

__all__ = [
    "center_of_mass",
    "com_jacobian",
    "centroidal_map",
    "centroidal_momentum",
    "centroidal_map_time_variation",
]


def _total_mass(kin: Kinematics) -> float:
    m = kin.tree.total_mass
    if m <= 0.0:
        raise ModelError(f"model {kin.tree.model.name!r} has no mass")
    return m


def _first_moments(kin: Kinematics) -> list[tuple[float, ca.SX]]:
    """(mass [kg], first moment m c (3, 1) [kg m]) of each subtree, its root's frame."""
    tree = kin.tree
    out = [(b.mass, b.inertia.h) for b in tree.bodies]
    for k in range(len(tree.bodies) - 1, -1, -1):
        par = tree.bodies[k].parent
        if par >= 0:
            m, h = out[k]
            h_up = _up_moment(kin, k, m, h)
            out[par] = (out[par][0] + m, out[par][1] + h_up)
    return out


def _up_moment(kin: Kinematics, k: int, m: float, h: ca.SX) -> ca.SX:
    """A first moment about body k's frame -> about its parent's frame."""
    for X in (kin.joint[k], kin.tree.bodies[k].placement):
        h = h if X.R is None else matvec(X.R, h)
        if X.p is not None:
            h = h + m * X.p
    return h


def center_of_mass(kin: Kinematics) -> ca.SX:
    """World position (3, 1) [m] of the centre of mass of the whole tree."""
    total = _total_mass(kin)
    moments = _first_moments(kin)
    h = ca.SX.zeros(3, 1)
    for k, b in enumerate(kin.tree.bodies):
        if b.parent < 0:
            h = h + _up_moment(kin, k, *moments[k])
    return h / total


def com_jacobian(kin: Kinematics) -> ca.SX:
    """Jacobian (3, nv) of the COM position: its world velocity is Jcom v."""
    total = _total_mass(kin)
    moments = _first_moments(kin)
    J = ca.SX(3, kin.tree.nv)
    for k, b in enumerate(kin.tree.bodies):
        m, h = moments[k]
        S = kin.S[k]
        lin = m * S[:3, :] + cross(S[3:, :], h)  # subtree linear momentum per joint rate
        J[:, b.iv] = matvec(kin.world(k).matrix_R(), lin) / total
    return J


def _to_com(kin: Kinematics, k: int, F: ca.SX, com: ca.SX) -> ca.SX:
    """Forces (6, n) in body k's frame -> world axes, moments about the COM."""
    oMk = kin.world(k)
    R = oMk.matrix_R()
    f = matvec(R, F[:3, :])
    n = matvec(R, F[3:, :]) + cross(oMk.vector_p() - com, f)
    return ca.vertcat(f, n)


def centroidal_map(kin: Kinematics) -> ca.SX:
    """Centroidal momentum matrix Ag (6, nv), h_G = Ag v (``pin.ccrba``)."""
    com = center_of_mass(kin)
    Ic = composite_inertias(kin)
    Ag = ca.SX(6, kin.tree.nv)
    for k, b in enumerate(kin.tree.bodies):
        Ag[:, b.iv] = _to_com(kin, k, Ic[k].apply(kin.S[k]), com)
    return Ag


def centroidal_momentum(kin: Kinematics) -> ca.SX:
    """h_G (6, 1) = [linear [kg m/s]; angular [kg m^2/s] about the COM], world axes."""
    kin._need_velocity("centroidal_momentum")
    return ca.mtimes(centroidal_map(kin), kin.v)


def centroidal_map_time_variation(kin: Kinematics) -> ca.SX:
    """dAg (6, nv), d/dt h_G = Ag a + dAg v (``pin.computeCentroidalMapTimeVariation``)."""
    kin._need_velocity("centroidal_map_time_variation")
    com = center_of_mass(kin)
    Ic, dIc, _ = composites(kin)
    tree = kin.tree
    dAg = ca.SX(6, tree.nv)
    lin = ca.SX(3, tree.nv)
    for k, b in enumerate(tree.bodies):
        S = kin.S[k]
        F = Ic[k].apply(S)
        G = dIc[k].apply(S) + Ic[k].apply(motion_cross(kin.vel[k], S))
        dAg[:, b.iv] = _to_com(kin, k, G, com)
        lin[:, b.iv] = matvec(kin.world(k).matrix_R(), F[:3, :])
    v_com = ca.mtimes(lin, kin.v) / _total_mass(kin)
    dAg[3:, :] = dAg[3:, :] - cross(v_com, lin)
    return dAg
