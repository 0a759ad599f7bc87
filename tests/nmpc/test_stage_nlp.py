"""The per-stage NLP of the converged back ends: the same function values and
derivatives as the flattened NLP, FATROP on the stage structure, iteration and time
caps that are reported, options that are refused."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from pendulum import pendulum, pendulum_regulator

import codegen
import nmpc
from nmpc.errors import ConfigurationError


def _rich_ocp() -> nmpc.OCP:
    """Every kind of row and cost term: RK4, soft bounds (slacks, x_N's rows on the
    prediction), nonlinear path rows, a nonlinear output cost."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    h = ca.Function("h", [x, u], [ca.vertcat(x[0] * u, ca.sin(x[1]))])
    y = ca.Function("y", [x], [ca.vertcat(ca.cos(x[0]), x[0] * x[1])])
    return nmpc.OCP(
        pendulum(),
        2,
        1,
        0.05,
        5,
        Q=[10.0, 1.0],
        R=0.1,
        integrator="rk4",
        soft_bounds=True,
        x_min=[-1, -2],
        x_max=[1, 2],
        path=h,
        path_min=[-1, -1],
        path_max=[1, 1],
        output=y,
        output_weight=[2.0, 3.0],
    )


def test_stage_functions_equal_the_flattened_nlp():
    """f, grad f, g, its Jacobian, grad and Hessian of the Lagrangian (full and upper
    triangle) from the stage functions equal CasADi's AD of the flattened NLP at a
    random point (1e-10: the same expressions, summed in another order)."""
    ocp = _rich_ocp()
    stage = ocp.stage_nlp
    rng = np.random.default_rng(0)
    w, p = rng.normal(size=ocp.n_w), rng.normal(size=ocp.n_p)
    lam, sigma = rng.normal(size=ocp.n_g), 0.7
    nlp = ocp.nlp()
    lf, lg = ca.SX.sym("lf"), ca.SX.sym("lg", ocp.n_g)
    H, gL = ca.hessian(lf * nlp["f"] + ca.dot(lg, nlp["g"]), nlp["x"])
    ref = ca.Function(
        "ref",
        [nlp["x"], nlp["p"], lf, lg],
        [
            nlp["f"],
            ca.gradient(nlp["f"], nlp["x"]),
            nlp["g"],
            ca.jacobian(nlp["g"], nlp["x"]),
            gL,
            H,
        ],
    )
    f0, gf0, g0, J0, gL0, H0 = (np.array(ca.densify(v)) for v in ref(w, p, sigma, lam))
    f1, gf1, g1, J1 = (np.array(ca.densify(v)) for v in stage.function("nlp_jac_fg")(w, p))
    gL1, H1 = (np.array(ca.densify(v)) for v in stage.function("nlp_hess_l")(w, p, sigma, lam))
    H_triu = np.array(ca.densify(stage.function("nlp_hess_l_triu")(w, p, sigma, lam)))
    grad = stage.function("nlp_grad")(w, p, sigma, lam)
    for a, b in [(f1, f0), (gf1, gf0), (g1, g0), (J1, J0), (gL1, gL0), (H1, H0)]:
        np.testing.assert_allclose(a, b, atol=1e-10)
    np.testing.assert_allclose(H_triu, np.triu(H0), atol=1e-10)
    np.testing.assert_allclose(np.array(grad[2]), gL0, atol=1e-10)
    p_sym = nlp["p"]
    grad_p = ca.Function(
        "gp", [nlp["x"], p_sym, lf, lg], [ca.gradient(lf * nlp["f"] + ca.dot(lg, nlp["g"]), p_sym)]
    )
    np.testing.assert_allclose(np.array(grad[3]), np.array(grad_p(w, p, sigma, lam)), atol=1e-10)


def _regulator(backend: str, **options) -> nmpc.RegulatorNMPC:
    return pendulum_regulator(backend, solver_options=options)


def test_fatrop_runs_on_the_stage_structure():
    """FATROP's own statistics: the N + 1 stages and their sizes are the OCP's, and its
    search direction (the stage-wise Riccati factorization) took time."""
    ctl = _regulator("fatrop")
    res = ctl.step([1.0, 0.0])
    assert res.success, res.status
    stats = ctl.backend.solver.stats()
    d = ctl.ocp.dims
    assert stats["N"] == ctl.ocp.N
    assert list(stats["nx"]) == d.nx and list(stats["nu"]) == d.nu and list(stats["ng"]) == d.ng
    assert res.info["compute_sd_time"] > 0 and res.iterations >= 1


@pytest.mark.parametrize("backend", ["ipopt", "fatrop", "sqp"])
def test_iteration_cap_is_reported_and_the_loop_goes_on(backend):
    ctl = _regulator(backend, max_iter=1)
    res = ctl.step([1.0, 0.0])
    assert not res.success and res.fallback
    assert "iteration cap hit" in res.status, res.status
    assert ctl.failed_solves == 1


def test_time_cap_is_reported():
    ctl = _regulator("ipopt", max_wall_time=1e-7)
    res = ctl.step([1.0, 0.0])
    assert not res.success and res.fallback
    assert "time cap hit" in res.status, res.status


def test_warm_start_needs_fewer_iterations():
    """IPOPT re-entered at the shifted primal-dual solution with a small barrier
    parameter: the second sample converges in fewer iterations than the first."""
    ctl = _regulator("ipopt")
    first = ctl.step([1.0, 0.0], 0)
    second = ctl.step(first.X[:, 1], 1)
    assert first.success and second.success
    assert second.iterations < first.iterations


def test_options_that_cannot_be_honoured_are_refused():
    with pytest.raises(ConfigurationError, match="no time cap"):
        _regulator("fatrop", max_wall_time=0.01)
    with pytest.raises(ConfigurationError, match="no time cap"):
        _regulator("sqp", max_wall_time=0.01)
    with pytest.raises(ConfigurationError, match="max_iter is refused"):
        _regulator("sqp", rti=True, max_iter=3)
    with pytest.raises(ConfigurationError, match="hessian must be"):
        _regulator("fatrop", hessian="limited-memory")
    with pytest.raises(ConfigurationError, match="linear in"):  # a nonlinear output cost
        _rich_ocp().stage_nlp.solver_options("fatrop", gauss_newton=True)
    with pytest.raises(ConfigurationError, match="FATROP's and sqpmethod's, not ipopt's"):
        _rich_ocp().stage_nlp.solver_options("ipopt", gauss_newton=True)
    with pytest.raises(ConfigurationError, match="hessian must be"):
        _regulator("sqp", hessian="limited-memory")


def test_gauss_newton_hessian_is_the_costs_with_the_exact_gradient():
    """nlp_hess_l_gn: the Hessian of sigma f alone (no curvature of the rows) and the
    exact gradient of the Lagrangian (1e-10: the same expressions)."""
    ocp = _rich_ocp()
    rng = np.random.default_rng(1)
    w, p = rng.normal(size=ocp.n_w), rng.normal(size=ocp.n_p)
    lam, sigma = rng.normal(size=ocp.n_g), 0.7
    nlp = ocp.nlp()
    lf = ca.SX.sym("lf")
    ref = ca.Function("ref", [nlp["x"], nlp["p"], lf], [ca.hessian(lf * nlp["f"], nlp["x"])[0]])
    gL, H = (
        np.array(ca.densify(v)) for v in ocp.stage_nlp.function("nlp_hess_l")(w, p, sigma, lam)
    )
    gL_gn, H_gn = (
        np.array(ca.densify(v)) for v in ocp.stage_nlp.function("nlp_hess_l_gn")(w, p, sigma, lam)
    )
    H_full_gn = ocp.stage_nlp.function("nlp_hess_l_full_gn")(w, p, sigma, lam)
    np.testing.assert_allclose(H_gn, np.array(ca.densify(ref(w, p, sigma))), atol=1e-10)
    np.testing.assert_allclose(np.array(ca.densify(H_full_gn)), H_gn, atol=1e-10)
    np.testing.assert_allclose(gL_gn, gL, atol=1e-10)
    assert np.max(np.abs(H - H_gn)) > 1e-3  # the rows' curvature is left out


def test_gauss_newton_sqp_reaches_the_exact_sqps_solution_by_hpipm():
    """sqp with the Gauss-Newton Hessian solves its QPs by HPIPM over the OCP's stages
    and stops at the same KKT point as the exact-Hessian sqp (qrqp): both at tol 1e-8,
    on a problem with active input bounds; the points agree to 1e-6 (two points that
    meet the tolerance lie that close here, see tests/codegen)."""
    exact, gn = _regulator("sqp"), _regulator("sqp", hessian="gauss-newton")
    # the QP solver each runs, named by its generated code (not compiled)
    gn_source, _ = codegen.generate_source(gn.backend.solver)
    exact_source, _ = codegen.generate_source(exact.backend.solver)
    assert "d_ocp_qp_ipm_solve" in gn_source and "casadi_qrqp_" not in gn_source
    assert "casadi_qrqp_" in exact_source and "d_ocp_qp_ipm_solve" not in exact_source
    x = np.array([1.0, 0.0])
    for k in range(5):
        a, b = exact.step(x, k), gn.step(x, k)
        assert a.success and b.success, (a.status, b.status)
        np.testing.assert_allclose(b.X, a.X, atol=1e-6)
        np.testing.assert_allclose(b.U, a.U, atol=1e-6)
        x = a.X[:, 1]
    assert np.max(np.abs(a.U)) > 1.0  # the bounds |u| <= 4 shape the plan


def test_sqp_rti_stops_at_its_one_iteration_by_design():
    ctl = _regulator("sqp", rti=True)
    res = ctl.step([1.0, 0.0])
    assert res.success and res.status == "rti" and res.iterations == 1


def test_warm_start_predicts_the_last_state():
    """The shifted guess repeats x_N; the converged back ends replace it with
    F(x_{N-1}, u_{N-1}) + w_{N-1}, so the last dynamics row holds at the start."""
    ctl = _regulator("ipopt")
    first = ctl.step([1.0, 0.0], 0)
    data = ctl.problem_data(first.X[:, 1], 1)
    assert data.warm
    w0 = ctl.backend._complete_shift(data)
    residual = ctl.ocp.dynamics_residual(w0, data.p)
    np.testing.assert_allclose(residual[:, -1], ctl.ocp.previews(data.p)[:, -1], atol=1e-12)


def _inequality_pattern(lb, ub) -> tuple:
    """Per entry: equality (0), inequality (1) or free (2), as CasADi's FATROP
    interface classifies it (a free entry is left out of FATROP's stages)."""
    free = np.isneginf(lb) & np.isposinf(ub)
    return tuple(np.where(lb == ub, 0, np.where(free, 2, 1)))


def test_fatrop_keeps_its_structure_through_the_shrinking_horizon():
    """The state bounds released past the reference end reach FATROP as far finite
    bounds: every sample hands it one pattern of inequalities (so its solver is not
    created again), and the solution is IPOPT's with the bounds released (1e-6, both
    at tol 1e-10; the far bound is never near)."""
    T, N = 30, 10
    t = np.arange(T + 1) * 0.05
    x_ref = np.vstack([0.5 * np.sin(t), 0.5 * np.cos(t)])
    u_ref = np.zeros((1, T))

    def controller(backend):
        return nmpc.TrackingNMPC(
            pendulum(), 2, 1, 0.05, N, 1.0, 0.1, x_ref, u_ref, backend=backend,
            u_min=-20, u_max=20, x_min=[-np.inf, -3.0], x_max=[np.inf, 3.0],
            codegen=False, solver_options={"tol": 1e-10},
        )  # fmt: skip

    fatrop, ipopt = controller("fatrop"), controller("ipopt")
    patterns = set()
    for k in (0, T - N, T - 6, T - 2):
        x = x_ref[:, k] + [0.01, 0.0]
        data = fatrop.problem_data(x, k)
        nominal = np.isposinf(fatrop.ocp.variable_bounds()[1]).sum()
        released = np.isposinf(data.ubx).sum() - nominal
        assert (released > 0) == (data.live < N)  # the shrunk samples release bounds
        lbx, ubx, lbg, ubg = fatrop.backend._bounds(data)
        patterns.add(_inequality_pattern(lbx, ubx) + _inequality_pattern(lbg, ubg))
        a, b = fatrop.step(x, k), ipopt.step(x, k)
        assert a.success and b.success, (a.status, b.status)
        np.testing.assert_allclose(a.U, b.U, atol=1e-6)
        np.testing.assert_allclose(a.X, b.X, atol=1e-6)
    assert len(patterns) == 1
