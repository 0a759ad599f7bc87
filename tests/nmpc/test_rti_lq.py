"""The real-time iteration's LQ step (the QP without its inequality rows, by a Riccati
recursion) and its fall-back to HPIPM: the LQ solution equals the dense KKT solution,
the back end's step equals HPIPM's on the full QP wherever no inequality is active,
and HPIPM takes over (and keeps the bounds) where one is."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from pendulum import pendulum_regulator

from codegen.fastcall import FastCall
from nmpc.riccati import lq_solve


def _spd(rng, n):
    M = rng.standard_normal((n, n))
    return M @ M.T + n * np.eye(n)


def test_lq_solve_equals_the_dense_kkt_solution():
    """Random stage data (nx 3, nu 2, N 5): states, inputs and the dynamics rows'
    multipliers of the Riccati sweeps against a dense KKT solve (1e-10: both are direct
    solves of a well-conditioned system)."""
    rng = np.random.default_rng(3)
    nx, nu, N = 3, 2, 5
    Hx = np.hstack([_spd(rng, nx) for _ in range(N + 1)])
    gx = rng.standard_normal((nx, N + 1))
    Hu = np.hstack([_spd(rng, nu) for _ in range(N)])
    gu = rng.standard_normal((nu, N))
    A = rng.standard_normal((nx, nx * N))
    B = rng.standard_normal((nx, nu * N))
    b = rng.standard_normal((nx, N))
    dx0 = rng.standard_normal(nx)
    values = [Hx, gx, Hu, gu, A, B, b]
    syms = [ca.MX.sym(f"m{i}", *np.shape(v)) for i, v in enumerate(values)]
    d0 = ca.MX.sym("d0", nx)
    fun = ca.Function("lq", [*syms, d0], list(lq_solve(*syms, d0)))
    dX, dU, lam = (np.array(v) for v in fun(*values, dx0))
    # dense KKT in z = [x_1 .. x_N, u_0 .. u_{N-1}], rows x_{k+1} - A x_k - B u_k = b
    nz = nx * N + nu * N
    H, g = np.zeros((nz, nz)), np.zeros(nz)

    def xi(k):
        return slice((k - 1) * nx, k * nx)

    def ui(k):
        return slice(nx * N + k * nu, nx * N + (k + 1) * nu)

    for k in range(1, N + 1):
        H[xi(k), xi(k)], g[xi(k)] = Hx[:, k * nx : (k + 1) * nx], gx[:, k]
    for k in range(N):
        H[ui(k), ui(k)], g[ui(k)] = Hu[:, k * nu : (k + 1) * nu], gu[:, k]
    C, d = np.zeros((nx * N, nz)), np.zeros(nx * N)
    for k in range(N):
        r, Ak, Bk = (
            slice(k * nx, (k + 1) * nx),
            A[:, k * nx : (k + 1) * nx],
            B[:, k * nu : (k + 1) * nu],
        )
        C[r, xi(k + 1)], C[r, ui(k)] = np.eye(nx), -Bk
        if k:
            C[r, xi(k)], d[r] = -Ak, b[:, k]
        else:
            d[r] = b[:, k] + Ak @ dx0
    K = np.block([[H, C.T], [C, np.zeros((nx * N, nx * N))]])
    sol = np.linalg.solve(K, np.concatenate([-g, d]))
    np.testing.assert_allclose(dX[:, 0], dx0, atol=1e-12)
    np.testing.assert_allclose(dX[:, 1:].T.ravel(), sol[: nx * N], atol=1e-10)
    np.testing.assert_allclose(dU.T.ravel(), sol[nx * N : nz], atol=1e-10)
    np.testing.assert_allclose(lam.T.ravel(), sol[nz:], atol=1e-10)


def _step_outputs(ctl, x0):
    data = ctl.problem_data(np.asarray(x0, float), 0)
    call = FastCall(ctl.backend.step_fun)
    return call(data.w0, data.p, data.lbx, data.ubx, data.lbg, data.ubg)


@pytest.mark.parametrize(
    "x0, active",
    [([0.3, 0.0], False), ([2.5, 0.0], True)],
    ids=["inside the bounds", "torque bound active"],
)
def test_lq_step_agrees_with_hpipm_and_hands_over_when_a_bound_is_active(x0, active):
    """One real-time iteration from a cold start: with the LQ step first and with HPIPM
    alone the new point agrees to 1e-6 (HPIPM's interior point stops at a complementarity
    of 1e-8); the LQ step is taken only when it keeps every bound, else HPIPM runs and
    its point keeps |u| <= 4 (to its tolerance)."""
    lq = pendulum_regulator("rti")
    qp = pendulum_regulator("rti", solver_options={"lq_first": False})
    out_lq, out_qp = _step_outputs(lq, x0), _step_outputs(qp, x0)
    assert float(out_lq[6][0]) == (1.0 if active else 0.0)  # qp_solved
    assert float(out_qp[6][0]) == 1.0
    np.testing.assert_allclose(out_lq[0], out_qp[0], atol=1e-6)
    _, U, _ = lq.ocp.unpack(out_lq[0])
    assert np.max(np.abs(U)) <= 4.0 + 1e-6
    if active:
        assert np.max(np.abs(U)) > 4.0 - 1e-3  # the bound is reached


def test_closed_loop_matches_hpipm_alone():
    """A whole regulated swing from 1 rad (the torque bound active at first): the LQ-
    first back end's trajectory equals HPIPM's to 1e-6 and it calls HPIPM only on some
    of the steps."""
    runs = {}
    for name, opts in (("lq", None), ("qp", {"lq_first": False})):
        ctl = pendulum_regulator("rti", solver_options=opts)
        x = np.array([1.0, 0.0])
        xs, used = [], 0
        for k in range(60):
            res = ctl.step(x, k)
            assert res.success
            used += res.info["qp_solves"]
            x = np.array(ctl.ocp.F(x, res.u0)).reshape(-1)
            xs.append(x)
        runs[name] = (np.array(xs), used)
    np.testing.assert_allclose(runs["lq"][0], runs["qp"][0], atol=1e-6)
    assert 0 < runs["lq"][1] < 60 and runs["qp"][1] == 60


def test_fastcall_failure_names_the_input_with_a_nan():
    """A call whose function reports failure (as generated code does on an evaluation
    error): the error names the first input holding a NaN and its entry, or says none
    does."""
    x, y = ca.MX.sym("x", 3), ca.MX.sym("y", 2)
    fun = ca.Function("f", [x, y], [ca.sum1(x) + ca.sum1(y)], ["state", "bounds"], ["o"])
    call = FastCall(fun)
    assert call(np.ones(3), np.ones(2))[0][0] == 5.0

    class Failed:  # the buffer of a call that returned 1 (the real one kept alive)
        def __init__(self, real):
            self.real = real

        def ret(self):
            return 1

    call._buffer = Failed(call._buffer)
    with pytest.raises(RuntimeError, match=r"input 'state' has NaN at entry 1 \(and 1 more\)"):
        call(np.array([0.0, np.nan, np.nan]), np.array([np.inf, 1.0]))
    with pytest.raises(RuntimeError, match="no input holds a NaN"):
        call(np.ones(3), np.array([np.inf, -np.inf]))


def test_hpipm_iterations_are_counted_where_it_runs(tmp_path, monkeypatch):
    """Generated: a step whose LQ step keeps every bound calls no QP (0 HPIPM
    iterations); a step that breaks the torque bound counts HPIPM's own iterations from
    the library's record of the call, several (>= 2: an interior point from a cold
    start) and at most its cap; in process the count is unknown (None: a QP inside a
    function keeps no statistics)."""
    monkeypatch.setenv("CASADI_CODEGEN_CACHE", str(tmp_path))
    inside = pendulum_regulator("rti", codegen=True).step(np.array([0.3, 0.0]), 0)
    active_ctl = pendulum_regulator("rti", codegen=True)
    assert active_ctl.backend.generated
    active = active_ctl.step(np.array([1.0, 0.0]), 0)
    assert inside.info == {"qp_solves": 0, "qp_iterations": 0}
    assert active.info["qp_solves"] == 1 and 2 <= active.info["qp_iterations"] <= 100
    in_process = pendulum_regulator("rti").step(np.array([1.0, 0.0]), 0)
    assert in_process.success and in_process.info["qp_iterations"] is None
