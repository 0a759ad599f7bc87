"""NMPC on a Lie-group state: a rigid body's attitude (unit quaternion) and body rate.

x = (quaternion (x, y, z, w), body rate w (3,)), nx = 7, ndx = 6, u = body torque
with unit inertia: d/dt (attitude, w) = (w, u) in tangent coordinates, stepped on
SO(3) by forward Euler (q_{k+1} = q_k exp(dt w_k)). When the start and the set point
are rotations about one axis a, the body turns about a only (a rotation by pi about a
maps the problem onto itself and fixes exactly that subspace), and there the problem
is the scalar double integrator theta_{k+1} = theta_k + dt w_k, w_{k+1} = w_k + dt u_k
with the same weights: its optimum is a finite-horizon LQR, solved here by its
Riccati recursion. The NMPC must reproduce it from the quaternion state.

Tolerance 1e-7 on the inputs [N m] and angles [rad] (of order 1): the QP adds 1e-9 on
the diagonal of the Hessian (regularization), the Gauss-Newton iterations stop at a
relative step of 1e-12 and IPOPT, FATROP and sqpmethod at tolerance 1e-10, so the
solvers sit ~1e-9 from the exact optimum. A difference only first-order right (2 vec
of q0^-1 q1 for the logarithm) moves the inputs by 0.05 (measured), and a Euclidean
error sees the start stored as -q 2 away from its rotation.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import nmpc
from fivelink.robot.lie import exp3_quat, quat_multiply, so3_difference, so3_integrate
from nmpc.errors import ConfigurationError

DT, N = 0.1, 15
AXIS = np.array([1.0, -2.0, 2.0]) / 3.0
Q_THETA, Q_W, R_U, P_THETA, P_W = 2.0, 0.3, 0.05, 20.0, 3.0
TOL = 1e-7


def _quat(angle: float) -> np.ndarray:
    return np.array(ca.evalf(exp3_quat(ca.DM(angle * AXIS)))).ravel()


def _compose(a, b) -> np.ndarray:
    return np.array(ca.evalf(quat_multiply(ca.DM(a), ca.DM(b)))).ravel()


def _functions():
    x, x1, u = ca.SX.sym("x", 7), ca.SX.sym("x1", 7), ca.SX.sym("u", 3)
    dx = ca.SX.sym("dx", 6)
    f = ca.Function("f", [x, u], [ca.vertcat(x[4:], u)])
    diff = ca.Function("diff", [x, x1], [ca.vertcat(so3_difference(x[:4], x1[:4]), x1[4:] - x[4:])])
    integ = ca.Function(
        "integ", [x, dx], [ca.vertcat(so3_integrate(x[:4], dx[:3]), x[4:] + dx[3:])]
    )
    return f, diff, integ


def _scalar_optimum(theta0: float, w0: float):
    """(u (N,), theta (N+1,)) of the double integrator's finite-horizon LQR."""
    A = np.array([[1.0, DT], [0.0, 1.0]])
    B = np.array([[0.0], [DT]])
    S, gains = np.diag([P_THETA, P_W]), []
    for _ in range(N):
        K = np.linalg.solve(R_U + B.T @ S @ B, B.T @ S @ A)
        S = np.diag([Q_THETA, Q_W]) + A.T @ S @ (A - B @ K)
        gains.insert(0, K)
    s, us, thetas = np.array([theta0, w0]), [], [theta0]
    for K in gains:
        u = float(-(K @ s)[0])
        s = A @ s + B[:, 0] * u
        us.append(u)
        thetas.append(s[0])
    return np.array(us), np.array(thetas)


def _controller(backend: str, **kw):
    f, diff, integ = _functions()
    Q = np.diag([Q_THETA] * 3 + [Q_W] * 3)
    P = np.diag([P_THETA] * 3 + [P_W] * 3)
    x_set = np.concatenate([_quat(0.4), np.zeros(3)])
    solver = {"iterations": 30} if backend == "rti" else {"tol": 1e-10}
    args = (f, 7, 3, DT, N, Q, R_U * np.eye(3), x_set, np.zeros(3))
    lie = {"state_difference": diff, "state_integrate": integ}
    opts = {"backend": backend, "codegen": False, "solver_options": solver}
    return nmpc.RegulatorNMPC(*args, Q_term=P, **opts, **lie, **kw)


@pytest.mark.parametrize("backend", ["rti", "ipopt", "fatrop", "sqp"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_quaternion_regulator_reaches_the_known_optimum(backend, sign):
    """The optimum of the scalar LQR, from a start stored as q or as -q (the same
    rotation: a Euclidean error would see it 2 away from the set point)."""
    theta0, w0 = 0.9, -0.5
    ctl = _controller(backend)
    q0 = sign * _compose(_quat(0.4), _quat(theta0))
    res = ctl.step(np.concatenate([q0, w0 * AXIS]))
    assert res.success, res.status
    u_opt, theta_opt = _scalar_optimum(theta0, w0)
    np.testing.assert_allclose(res.U, np.outer(AXIS, u_opt), atol=TOL)
    _, diff, _ = _functions()
    for k in range(N + 1):
        err = np.array(diff(ctl.x_set, res.X[:, k])).ravel()
        np.testing.assert_allclose(err[:3], theta_opt[k] * AXIS, atol=TOL)
        assert abs(np.linalg.norm(res.X[:4, k]) - 1.0) < 1e-9  # on the group


def test_tangent_linearization_is_the_double_integrator():
    """'lqr' linearizes on the group: A = [[I, dt I], [0, I]], B = [[0], [dt I]] at
    rest, and P is the DARE solution of that pair (checked by its Riccati residual)."""
    ctl = _controller("rti", terminal_cost="lqr")
    u0 = np.zeros(3)
    A, B = ctl.ocp.space.linearize(ctl.ocp.F, ctl.x_set, u0)
    I3, Z3 = np.eye(3), np.zeros((3, 3))
    np.testing.assert_allclose(A, np.block([[I3, DT * I3], [Z3, I3]]), atol=1e-12)
    np.testing.assert_allclose(B, np.vstack([Z3, DT * I3]), atol=1e-12)
    P = ctl._terminal_matrix(0, ctl.x_set, u0)
    Q, R = ctl.ocp.Q_term, ctl.ocp.R
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    np.testing.assert_allclose(Q + A.T @ P @ (A - B @ K), P, rtol=1e-9, atol=1e-9)


def test_euclidean_functions_give_the_default_problem():
    """x1 - x0 and x + dx given as Functions solve the same problem as the default."""
    x, x1, dx, u = (ca.SX.sym(n, 2) for n in ("x", "x1", "dx", "u"))
    f = ca.Function("f", [x, u], [ca.vertcat(x[1], -x[0] + u[0])])
    diff = ca.Function("diff", [x, x1], [x1 - x])
    integ = ca.Function("integ", [x, dx], [x + dx])
    common = dict(integrator="rk4", codegen=False, u_min=-0.5, u_max=0.5)
    a = nmpc.RegulatorNMPC(f, 2, 2, 0.1, 10, 1.0, 0.1, np.zeros(2), np.zeros(2), **common)
    b = nmpc.RegulatorNMPC(
        f,
        2,
        2,
        0.1,
        10,
        1.0,
        0.1,
        np.zeros(2),
        np.zeros(2),
        state_difference=diff,
        state_integrate=integ,
        **common,
    )
    ra, rb = a.step([1.0, 0.0]), b.step([1.0, 0.0])
    np.testing.assert_allclose(rb.U, ra.U, atol=1e-12)
    np.testing.assert_allclose(rb.X, ra.X, atol=1e-12)


def test_bad_state_space_is_refused():
    f, diff, integ = _functions()
    with pytest.raises(ConfigurationError, match="state_difference is given alone"):
        nmpc.OCP(f, 7, 3, DT, N, np.eye(6), np.eye(3), state_difference=diff)
    with pytest.raises(ConfigurationError, match=r"dx/dt \(6,\)"):
        g = ca.Function("g", [ca.SX.sym("x", 7), ca.SX.sym("u", 3)], [ca.SX.zeros(7)])
        nmpc.OCP(g, 7, 3, DT, N, np.eye(6), np.eye(3), state_difference=diff, state_integrate=integ)
    with pytest.raises(ConfigurationError, match="state_integrate must map"):
        nmpc.OCP(f, 7, 3, DT, N, np.eye(6), np.eye(3), state_difference=diff, state_integrate=diff)
    with pytest.raises(ConfigurationError, match="'tvlqr'"):
        _controller("rti", terminal_cost="tvlqr")
    with pytest.raises(ConfigurationError, match=r"\(6, 6\) matrix"):
        _controller("rti", terminal_cost=np.eye(7))
