"""The model-agnostic NMPC core on small systems: NLP facts, back ends, failures.

A double integrator (x = [position, velocity], u = acceleration) and a pendulum-free
cart keep these tests fast; the cart-pole study has its own tests.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from pendulum import pendulum, pendulum_regulator

import nmpc
from nmpc.errors import ConfigurationError, NMPCError
from nmpc.terminal import controllable_basis, lqr_terminal_cost


def double_integrator() -> ca.Function:
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u", 1)
    return ca.Function("f", [x, u], [ca.vertcat(x[1], u)])


def one_solve(ctl, x0, k=0):
    res = ctl.step(x0, k)
    return res


def test_preview_sets_the_dynamics_residual():
    """Eq 17: with w_k != 0 the solution's x_{k+1} - F(x_k, u_k) equals w_k (1e-8)."""
    N = 8
    ctl = nmpc.RegulatorNMPC(
        pendulum(),
        2,
        1,
        0.05,
        N,
        Q=1.0,
        R=0.1,
        x_set=[0, 0],
        u_set=[0],
        backend="ipopt",
        u_min=-5,
        u_max=5,
    )
    w = np.zeros((2, N))
    w[:, 3] = [0.02, -0.1]
    res = ctl.step([0.5, 0.0], 0, w_preview=w)
    assert res.success, res.status
    ocp = ctl.ocp
    wvec = ocp.pack(res.X, res.U)
    residual = ocp.dynamics_residual(wvec, None)
    np.testing.assert_allclose(residual, w, atol=1e-8)


def test_tracking_controller_preview_maps_absolute_samples():
    N, T = 6, 30
    x_ref = np.zeros((2, T + 1))
    u_ref = np.zeros((1, T))
    ctl = nmpc.TrackingNMPC(
        pendulum(), 2, 1, 0.05, N, 1.0, 0.1, x_ref, u_ref, backend="ipopt", u_min=-5, u_max=5
    )
    ctl.set_preview(12, [0.0, 0.3])
    W = ctl._preview_window(10)
    assert np.allclose(W[:, 2], [0.0, 0.3]) and np.count_nonzero(W) == 1
    res = ctl.step([0.2, 0.0], 10)
    residual = ctl.ocp.dynamics_residual(ctl.ocp.pack(res.X, res.U), None)
    np.testing.assert_allclose(residual[:, 2], [0.0, 0.3], atol=1e-8)
    np.testing.assert_allclose(np.delete(residual, 2, axis=1), 0.0, atol=1e-8)


def _infeasible_controller(soft: bool, backend: str = "ipopt"):
    # velocity 3 m/s, bound 1 m/s, |u| <= 1 m/s^2, dt = 0.1 s: the bound cannot be met
    return nmpc.RegulatorNMPC(
        double_integrator(),
        2,
        1,
        0.1,
        10,
        Q=[1.0, 1.0],
        R=0.01,
        x_set=[0, 0],
        u_set=[0],
        x_min=[-np.inf, -1.0],
        x_max=[np.inf, 1.0],
        u_min=-1.0,
        u_max=1.0,
        soft_bounds=soft,
        slack_weight=1e3,
        backend=backend,
    )


@pytest.mark.parametrize("backend", ["ipopt", "rti"])
def test_slacks_give_the_least_violating_solution(backend):
    x0 = [0.0, 3.0]
    hard = _infeasible_controller(False, backend).step(x0)
    assert not hard.success and hard.fallback
    ctl = _infeasible_controller(True, backend)
    soft = ctl.step(x0)
    if backend == "rti":  # one QP is exact here: linear dynamics, quadratic cost
        assert soft.success, soft.status
    assert soft.success and np.all(np.isfinite(soft.X))
    # least violation: full braking; the velocity excess at x_k is 2 - 0.1 k
    np.testing.assert_allclose(soft.U[0, :], -1.0, atol=1e-5)
    _, _, S = ctl.ocp.unpack(ctl.ocp.pack(soft.X, soft.U, None))
    excess = np.maximum(soft.X[1, 1:] - 1.0, 0.0)
    np.testing.assert_allclose(excess, 2.0 - 0.1 * np.arange(1, 11), atol=1e-5)
    assert soft.max_slack == pytest.approx(1.9, abs=1e-4)


def _same_problem(backend, **options):
    return pendulum_regulator(backend, N=15, solver_options=options).step([1.0, 0.0])


def test_every_back_end_finds_the_same_solution():
    """ipopt, fatrop (exact and Gauss-Newton Hessian), sqp and Gauss-Newton SQP (rti
    iterated) reach one KKT point: the Gauss-Newton Hessian changes the path, not the
    fixed point (1e-6)."""
    ref = _same_problem("ipopt", tol=1e-10)
    assert ref.success
    others = {
        "fatrop": _same_problem("fatrop", tol=1e-10),
        "fatrop gauss-newton": _same_problem("fatrop", tol=1e-10, hessian="gauss-newton"),
        "sqp": _same_problem("sqp", tol=1e-10),
        "rti x40": _same_problem("rti", iterations=40),
    }
    for name, res in others.items():
        assert res.success, (name, res.status)
        np.testing.assert_allclose(res.U, ref.U, atol=1e-6, err_msg=name)
        np.testing.assert_allclose(res.X, ref.X, atol=1e-6, err_msg=name)
    assert np.max(np.abs(ref.U)) >= 4.0 - 1e-6  # the input bound is active


def test_forced_failure_is_reported_and_the_loop_goes_on():
    f = pendulum()
    ctl = nmpc.RegulatorNMPC(
        f,
        2,
        1,
        0.05,
        10,
        Q=1.0,
        R=0.1,
        x_set=[0, 0],
        u_set=[0],
        u_min=-2,
        u_max=2,
        backend="ipopt",
        solver_options={"max_iter": 1, "warm_start": False},
    )
    plant = nmpc.Plant(f, 0.05, substeps=5)
    sim = nmpc.simulate(ctl, plant, [1.0, 0.0], 20)
    assert sim.steps == 20 and sim.stop_reason is None
    assert ctl.failed_solves == 20
    assert all(not r.success and r.fallback for r in sim.results)
    assert all("Maximum_Iterations_Exceeded" in r.status for r in sim.results)
    assert np.all(np.abs(sim.u) <= 2.0)  # the fallback respects the input bounds


def test_fallback_uses_the_previous_plan():
    f = pendulum()
    ctl = nmpc.RegulatorNMPC(
        f, 2, 1, 0.05, 10, Q=1.0, R=0.1, x_set=[0, 0], u_set=[0], u_min=-2, u_max=2, backend="ipopt"
    )
    good = ctl.step([1.0, 0.0])
    assert good.success
    # a NaN parameter makes the next solve fail inside the solver
    bad = ctl.step([1.0, 0.0], w_preview=np.full((2, 10), np.nan))
    assert not bad.success and bad.fallback
    np.testing.assert_allclose(bad.u0, good.U[:, 1])
    assert ctl.failed_solves == 1


def test_shrinking_horizon_ends_on_the_reference_end():
    T, N = 40, 10
    t = np.arange(T + 1) * 0.05
    x_ref = np.vstack([0.5 * np.sin(t), 0.5 * np.cos(t)])
    u_ref = np.zeros((1, T))
    ctl = nmpc.TrackingNMPC(
        pendulum(),
        2,
        1,
        0.05,
        N,
        1.0,
        0.1,
        x_ref,
        u_ref,
        backend="ipopt",
        u_min=-20,
        u_max=20,
        terminal_constraint="equality",
    )
    for k, live in [(0, N), (T - N, N), (T - 4, 4)]:
        res = ctl.step(x_ref[:, k] + [0.01, 0.0], k)
        assert res.success and res.horizon == live
        # the terminal (equality) stage is the window end, the reference end once shrunk
        np.testing.assert_allclose(res.X[:, live], x_ref[:, min(k + live, T)], atol=1e-6)
    # one sample before the end: one live stage, terminal weight on it, the rest ~0
    _, _, c, t_w, live, end = ctl._windows([T - 1])
    assert live[0] == 1 and end[0] == T and t_w[0, 1] == 1.0
    assert np.all(c[0, 1:] == ctl.dead_weight)


def test_errors_name_the_bad_value():
    f = double_integrator()
    with pytest.raises(
        ConfigurationError,
        match=r"unknown solver back end 'osqp'; valid: "
        r"ipopt, fatrop, sqp, rti",
    ):
        nmpc.RegulatorNMPC(f, 2, 1, 0.1, 5, 1.0, 1.0, [0, 0], [0], backend="osqp")
    with pytest.raises(ConfigurationError, match="horizon N is 0; it must be an integer >= 1"):
        nmpc.OCP(f, 2, 1, 0.1, 0, 1.0, 1.0)
    with pytest.raises(ConfigurationError, match=r"x_min\[1\] = 2.0 exceeds x_max\[1\] = 1.0"):
        nmpc.OCP(f, 2, 1, 0.1, 5, 1.0, 1.0, x_min=[0, 2], x_max=[1, 1])
    with pytest.raises(ConfigurationError, match="unknown integrator 'rk45'"):
        nmpc.OCP(f, 2, 1, 0.1, 5, 1.0, 1.0, integrator="rk45")
    ctl = nmpc.RegulatorNMPC(f, 2, 1, 0.1, 5, 1.0, 1.0, [0, 0], [0], backend="ipopt")
    with pytest.raises(NMPCError, match=r"state entry 1 is nan"):
        ctl.step([0.0, np.nan])
    with pytest.raises(ConfigurationError, match="unknown option"):
        nmpc.RegulatorNMPC(
            f, 2, 1, 0.1, 5, 1.0, 1.0, [0, 0], [0], backend="ipopt", solver_options={"maxiter": 3}
        )


def test_nlp_can_be_inspected():
    ocp = nmpc.OCP(
        double_integrator(), 2, 1, 0.1, 5, 1.0, 1.0, soft_bounds=True, x_min=[-1, -1], x_max=[1, 1]
    )
    info = ocp.describe()
    # x_0..x_5 (12) + u_0..u_4 (5) + slacks of x_1..x_5 (10)
    assert info["n_w"] == 27
    # dynamics 10 rows, x_0 2 rows, slack rows 2 x 2 x 5
    assert info["n_g"] == 32
    assert info["stage_nu"] == [1, 3, 3, 3, 5, 0]
    assert info["jac_g_nnz"] > 0 and info["hess_lag_nnz"] > 0


def test_lqr_terminal_cost_with_uncontrollable_modes():
    # a controllable double integrator plus a decoupled integrator no input reaches
    dt = 0.1
    A = np.array([[1, dt, 0], [0, 1, 0], [0, 0, 1.0]])
    B = np.array([[0.0], [dt], [0.0]])
    T = controllable_basis(A, B)
    assert T.shape == (3, 2)
    np.testing.assert_allclose(T.T @ np.array([0, 0, 1.0]), 0.0, atol=1e-12)
    Q, R = np.eye(3), np.array([[0.1]])
    P = lqr_terminal_cost(A, B, Q, R)
    # on the controllable part P solves the Riccati equation of that part
    Ac, Bc, Pc = A[:2, :2], B[:2], P[:2, :2]
    K = np.linalg.solve(R + Bc.T @ Pc @ Bc, Bc.T @ Pc @ Ac)
    riccati = Ac.T @ Pc @ Ac - Ac.T @ Pc @ Bc @ K + np.eye(2) - Pc
    np.testing.assert_allclose(riccati, 0.0, atol=1e-9)
    assert P[2, 2] == pytest.approx(1.0) and abs(P[0, 2]) < 1e-12


def test_output_cost_same_point_for_exact_and_gauss_newton():
    """A nonlinear output term |y(x) - y_ref|_W^2 (here y = sin(angle)): IPOPT with the
    exact Hessian and iterated Gauss-Newton reach the same KKT point (1e-6), and the
    output weight pulls the trajectory towards the output reference."""
    xs = ca.SX.sym("x", 2)
    y = ca.Function("y", [xs], [ca.sin(xs[0])])

    def solve(backend, weight, **options):
        ctl = pendulum_regulator(
            backend,
            15,
            Q=(1.0, 0.1),
            solver_options=options,
            output=y,
            output_weight=weight,
            x_min=None,
            x_max=None,
        )
        return ctl.step([1.0, 0.0])

    exact = solve("ipopt", 50.0, tol=1e-10)
    gn = solve("rti", 50.0, iterations=60)
    assert exact.success and gn.success
    np.testing.assert_allclose(gn.X, exact.X, atol=1e-6)
    weak = solve("ipopt", 1e-6, tol=1e-10)
    assert np.sum(np.sin(exact.X[0]) ** 2) < np.sum(np.sin(weak.X[0]) ** 2)


def test_path_constraints_hold_and_back_ends_agree():
    """A path constraint h(x, u) = u + 0.5 rate <= 1.5 at every stage: active in the
    solution, satisfied (1e-7), the same point for IPOPT and iterated Gauss-Newton."""
    xs, us = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    h = ca.Function("h", [xs, us], [us + 0.5 * xs[1]])

    def solve(backend, **options):
        ctl = pendulum_regulator(
            backend, 15, solver_options=options, path=h, path_max=[1.5], x_min=None, x_max=None
        )
        return ctl, ctl.step([-1.0, 0.0])

    ctl, exact = solve("ipopt", tol=1e-10)
    _, gn = solve("rti", iterations=60)
    assert exact.success and gn.success
    values = ctl.ocp.path_values(exact.X, exact.U)
    # IPOPT relaxes bounds by bound_relax_factor (1e-8, relative) before it solves
    assert np.max(values) <= 1.5 + 1e-7 and np.max(values) > 1.5 - 1e-6  # active
    np.testing.assert_allclose(gn.U, exact.U, atol=1e-6)


def _window_alone(ctl, k):
    """A sample's window, weights and terminal stage from the shrinking-horizon rule
    (module docstring of nmpc.controller), computed on their own."""
    N, T = ctl.N, ctl.T
    live = N if T - k >= N else max(T - k, 1)
    x_ref = ctl.x_ref[:, np.minimum(k + np.arange(N + 1), T)]
    u_ref = ctl.u_ref[:, np.minimum(k + np.arange(N), T - 1)]
    c = np.where(np.arange(N) < live, 1.0, ctl.dead_weight)
    t = (np.arange(N + 1) == live).astype(float)
    return x_ref, u_ref, c, t, live


def test_each_sample_gets_its_own_window_preview_and_terminal_matrix():
    """The samples built together (SAMPLES_PER_BUILD at a time) hold what each one
    built alone by OCP.parameters holds: its window, shrinking weights, the previews
    that fall in it, the LQR terminal matrix at its window end, the disturbance."""
    N, T = 5, 23
    rng = np.random.default_rng(3)
    x_ref = 0.3 * rng.standard_normal((2, T + 1))
    u_ref = 0.3 * rng.standard_normal((1, T))
    ctl = nmpc.TrackingNMPC(
        pendulum(), 2, 1, 0.05, N, 1.0, 0.1, x_ref, u_ref, backend="ipopt", terminal_cost="lqr"
    )
    previews = {3: [0.0, 0.2], 20: [0.1, -0.1]}
    for k_abs, w in previews.items():
        ctl.set_preview(k_abs, w)
    d = np.array([0.01, -0.02])
    ctl.set_disturbance(d)
    x = np.array([0.1, -0.2])
    for k in [0, 1, 2, 3, T - N, T - 3, T - 1, T, T + 4, 40]:
        xr, ur, c, t, live = _window_alone(ctl, k)
        W = np.zeros((2, N))
        for j in range(N):
            W[:, j] = previews.get(k + j, [0.0, 0.0])
        A, B = nmpc.terminal.linearize(ctl.ocp.F, xr[:, live], ur[:, live - 1])
        P = lqr_terminal_cost(A, B, ctl.ocp.Q_term, ctl.ocp.R)
        expected = ctl.ocp.parameters(x, xr, ur, W + d[:, None], c, t, P)
        data = ctl.problem_data(x, k)
        np.testing.assert_allclose(data.p, expected, rtol=1e-12, atol=1e-14)
        assert data.live == live


def test_a_disturbance_estimate_moves_every_dynamics_row():
    """Offset-free prediction: x_{k+1} = F(x_k, u_k) + d on every stage, also after the
    estimate changes between solves (the kept samples do not hold it)."""
    N, T = 6, 30
    ctl = nmpc.TrackingNMPC(
        pendulum(),
        2,
        1,
        0.05,
        N,
        1.0,
        0.1,
        np.zeros((2, T + 1)),
        np.zeros((1, T)),
        backend="ipopt",
        u_min=-5,
        u_max=5,
    )
    for d in ([0.0, 0.05], [0.02, -0.04], None):
        ctl.set_disturbance(d)
        res = ctl.step([0.2, 0.0], 4)
        residual = ctl.ocp.dynamics_residual(ctl.ocp.pack(res.X, res.U), None)
        expected = np.zeros(2) if d is None else np.array(d)
        np.testing.assert_allclose(residual, np.repeat(expected[:, None], N, axis=1), atol=1e-8)
