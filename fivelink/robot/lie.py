"""Lie-group maps on CasADi SX, as Pinocchio's ``integrate`` and ``difference`` use them.

Quaternions are (x, y, z, w), Pinocchio's (and Eigen's) storage order. The formulas
and the switch points to Taylor expansions are Pinocchio's (``exp3``, ``log3``,
``exp6``, ``log6``, the SE(2) exponential and logarithm), so the results agree with
``pin.integrate`` / ``pin.difference`` to round-off. SX evaluates both branches of an
``if_else``; every branch here is finite at the other branch's points (Pinocchio adds
eps^2 under the square roots for that), so the unused branch never injects a NaN.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .spatial import cross, dot, matvec

__all__ = [
    "quat_to_rotation",
    "quat_multiply",
    "quat_conjugate",
    "first_order_normalize",
    "exp3_quat",
    "log3_quat",
    "exp6",
    "log6_quat",
    "so2_integrate",
    "so2_difference",
    "se2_integrate",
    "se2_difference",
    "so3_integrate",
    "so3_difference",
    "se3_integrate",
    "se3_difference",
]

_EPS = float(np.finfo(float).eps)
_TS2 = _EPS ** (1.0 / 3.0)  # Pinocchio's TaylorSeriesExpansion precision<2>
_TS3 = _EPS ** (1.0 / 4.0)  # precision<3>
_SE2_TAYLOR = 1e-4  # |theta| below which SE(2) maps use their Taylor series


def quat_to_rotation(q: ca.SX) -> ca.SX:
    """Rotation matrix (3, 3) of a unit quaternion q = (x, y, z, w), Eigen's formula."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    tx, ty, tz = 2 * x, 2 * y, 2 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    return ca.vertcat(
        ca.horzcat(1 - (tyy + tzz), txy - twz, txz + twy),
        ca.horzcat(txy + twz, 1 - (txx + tzz), tyz - twx),
        ca.horzcat(txz - twy, tyz + twx, 1 - (txx + tyy)),
    )


def quat_multiply(a: ca.SX, b: ca.SX) -> ca.SX:
    """Hamilton product a b of quaternions (x, y, z, w)."""
    va, vb = a[:3], b[:3]
    w = a[3] * b[3] - dot(va, vb)
    v = a[3] * vb + b[3] * va + cross(va, vb)
    return ca.vertcat(v, w)


def quat_conjugate(q: ca.SX) -> ca.SX:
    return ca.vertcat(-q[:3], q[3])


def first_order_normalize(q: ca.SX) -> ca.SX:
    """q (3 - |q|^2) / 2: Pinocchio's first-order renormalization of a near-unit q."""
    return q * ((3 - dot(q, q)) / 2)


def exp3_quat(v: ca.SX) -> ca.SX:
    """Unit quaternion of the rotation vector v (3,) [rad] (``quaternion::exp3``)."""
    t2 = dot(v, v)
    t = ca.sqrt(t2 + _EPS**2)
    exact = ca.vertcat(ca.sin(t / 2) / t * v, ca.cos(t / 2))
    t2_2 = t2 / 4
    taylor = ca.vertcat(
        0.5 * (1 - t2_2 / 6 + t2_2 * t2_2 / 120) * v, 1 - t2_2 / 2 + t2_2 * t2_2 / 24
    )
    return ca.if_else(t2 > _TS3, exact, taylor)


def log3_quat(q: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Rotation vector (3,) [rad] and angle theta in [0, pi] of a unit quaternion,
    the shortest of q and -q (``quaternion::log3``)."""
    vec = q[:3]
    n2 = dot(vec, vec)
    norm = ca.sqrt(n2 + _EPS**2)
    sign = ca.if_else(q[3] >= 0, 1, -1)
    w = sign * q[3]
    theta_2 = ca.atan2(norm, w)
    y_x = norm / w
    y_x_sq = n2 / (w * w)
    small = n2 < _TS2
    theta = ca.if_else(small, 2 * (1 - y_x_sq / 3) * y_x, 2 * theta_2)
    th2_2 = theta * theta / 4
    inv_sinc = ca.if_else(
        small, 2 * (1 + th2_2 / 6 + 7.0 / 360.0 * th2_2 * th2_2), theta / ca.sin(theta_2)
    )
    return inv_sinc * sign * vec, theta


def exp6(nu: ca.SX) -> tuple[ca.SX, ca.SX]:
    """SE(3) exponential of a twist nu = (v, w) (6,): translation (3,) and quaternion."""
    v, w = nu[:3], nu[3:]
    t2 = dot(w, w) + _EPS**2
    t = ca.sqrt(t2)
    ct, st = ca.cos(t), ca.sin(t)
    small = t < _TS3
    a_wxv = ca.if_else(small, 0.5 - t2 / 24, (1 - ct) / t2)
    a_w2 = ca.if_else(small, 1.0 / 6.0 - t2 / 120, (t - st) / t2 / t)
    wxv = cross(w, v)
    trans = v + a_wxv * wxv + a_w2 * cross(w, wxv)
    return trans, exp3_quat(w)


def log6_quat(q: ca.SX, p: ca.SX) -> ca.SX:
    """SE(3) logarithm (6,) = (linear, angular) of (q, p), q a unit quaternion."""
    sign = ca.if_else(q[3] >= 0, 1, -1)
    w, theta = log3_quat(q)
    t2 = dot(w, w)
    ct_2 = sign * q[3]
    st_2 = ca.sqrt(dot(q[:3], q[:3]) + _EPS**2)
    cot_th_2 = ct_2 / st_2
    beta_alt = (1.0 / 3.0 - t2 / 4 / 45) / 4
    beta = ca.if_else(theta <= _TS3, beta_alt, 1 / t2 - cot_th_2 * 0.5 / theta)
    wxp = cross(w, p)
    lin = p - 0.5 * wxp + beta * cross(w, wxp)
    return ca.vertcat(lin, w)


# ------------------------------------------------------------------ joint groups
def so2_integrate(q: ca.SX, v: ca.SX) -> ca.SX:
    """(cos, sin) of the angle advanced by v, renormalized to first order."""
    c, s = q[0], q[1]
    cv, sv = ca.cos(v[0]), ca.sin(v[0])
    out = ca.vertcat(cv * c - sv * s, sv * c + cv * s)
    return first_order_normalize(out)


def so2_difference(q0: ca.SX, q1: ca.SX) -> ca.SX:
    """Angle [rad] in (-pi, pi] from (cos, sin) q0 to q1."""
    cd = q0[0] * q1[0] + q0[1] * q1[1]
    sd = q0[0] * q1[1] - q0[1] * q1[0]
    return ca.atan2(sd, cd)


def _se2_vmat(theta: ca.SX) -> tuple[ca.SX, ca.SX]:
    """sin(theta)/theta and (1 - cos(theta))/theta, Taylor series near 0."""
    t2 = theta * theta
    small = t2 < _SE2_TAYLOR**2
    safe = ca.if_else(small, 1, theta)
    a = ca.if_else(small, 1 - t2 / 6 + t2 * t2 / 120, ca.sin(theta) / safe)
    b = ca.if_else(small, theta / 2 * (1 - t2 / 12 + t2 * t2 / 360), (1 - ca.cos(theta)) / safe)
    return a, b


def se2_integrate(q: ca.SX, v: ca.SX) -> ca.SX:
    """Planar joint (x, y, cos, sin) moved by the body twist v = (vx, vy, omega)."""
    c0, s0 = q[2], q[3]
    a, b = _se2_vmat(v[2])
    tx = a * v[0] - b * v[1]
    ty = b * v[0] + a * v[1]
    cv, sv = ca.cos(v[2]), ca.sin(v[2])
    return ca.vertcat(
        c0 * tx - s0 * ty + q[0],
        s0 * tx + c0 * ty + q[1],
        c0 * cv - s0 * sv,
        s0 * cv + c0 * sv,
    )


def se2_difference(q0: ca.SX, q1: ca.SX) -> ca.SX:
    """Body twist (vx, vy, omega) that moves planar configuration q0 to q1 in unit time."""
    c0, s0 = q0[2], q0[3]
    dx, dy = q1[0] - q0[0], q1[1] - q0[1]
    px = c0 * dx + s0 * dy  # R0^T (t1 - t0)
    py = -s0 * dx + c0 * dy
    theta = so2_difference(q0[2:], q1[2:])
    t2 = theta * theta
    small = t2 < _SE2_TAYLOR**2
    safe = ca.if_else(small, 1, 1 - ca.cos(theta))
    alpha = ca.if_else(small, 1 - t2 / 12 - t2 * t2 / 720, theta * ca.sin(theta) / (2 * safe))
    return ca.vertcat(alpha * px + theta / 2 * py, alpha * py - theta / 2 * px, theta)


def so3_integrate(q: ca.SX, v: ca.SX) -> ca.SX:
    """Quaternion q moved by the body angular velocity v (3,) in unit time."""
    return first_order_normalize(quat_multiply(q, exp3_quat(v)))


def so3_difference(q0: ca.SX, q1: ca.SX) -> ca.SX:
    """Body rotation vector (3,) from quaternion q0 to q1."""
    w, _ = log3_quat(quat_multiply(quat_conjugate(q0), q1))
    return w


def se3_integrate(q: ca.SX, v: ca.SX) -> ca.SX:
    """Free-flyer configuration (p, quat) (7,) moved by the body twist v (6,)."""
    p, quat = q[:3], q[3:]
    trans, dquat = exp6(v)
    p_out = matvec(quat_to_rotation(quat), trans) + p
    res = quat_multiply(quat, dquat)
    res = res * ca.if_else(dot(res, quat) < 0, -1, 1)
    return ca.vertcat(p_out, first_order_normalize(res))


def se3_difference(q0: ca.SX, q1: ca.SX) -> ca.SX:
    """Body twist (6,) = (linear, angular) from free-flyer configuration q0 to q1."""
    quat0 = q0[3:]
    dp = q1[:3] - q0[:3]
    R0 = quat_to_rotation(quat0)
    dv = ca.vertcat(*[dot(R0[:, i], dp) for i in range(3)])  # R0^T dp
    return log6_quat(quat_multiply(quat_conjugate(quat0), q1[3:]), dv)
