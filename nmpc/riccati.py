"""The Gauss-Newton QP without its inequality rows, solved by a Riccati recursion.

With x_0 fixed (dx_0 given), a block-diagonal Hessian (Hx_k, Hu_k) and the dynamics
rows dx_{k+1} = A_k dx_k + B_k du_k + b_k as its only constraints, the QP is an LQ
problem: one backward Riccati sweep and one forward sweep solve it exactly. When its
solution satisfies every inequality row and bound of the full QP, it is the full QP's
solution (a convex QP: the KKT conditions hold with zero multipliers on the
inequalities), so the real-time iteration needs no interior-point solve at all; when it
does not, the back end solves the full QP with HPIPM (:mod:`nmpc.solvers`).

Both sweeps are one SX stage function folded over the stages (``mapaccum``): generated
C holds one backward and one forward stage, run in a loop, whatever the horizon.
Multipliers follow CasADi's sign convention (H dz + g + J^T lam = 0, dynamics rows
x_{k+1} - F(x_k, u_k) - w_k): lam_k = -(P_{k+1} dx_{k+1} + p_{k+1}).
"""

from __future__ import annotations

import casadi as ca

__all__ = ["backward_stage", "forward_stage", "lq_solve"]


def _chol_solve(M: ca.SX, rhs: ca.SX) -> ca.SX:
    """M^{-1} rhs for a symmetric positive definite SX matrix M (n, n), by Cholesky."""
    n = M.shape[0]
    L = [[None] * n for _ in range(n)]
    inv_diag = [None] * n
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        d = ca.sqrt(s)
        inv_diag[j] = 1 / d
        L[j][j] = d
        for i in range(j + 1, n):
            t = M[i, j]
            for k in range(j):
                t = t - L[i][k] * L[j][k]
            L[i][j] = t * inv_diag[j]
    cols = []
    for c in range(rhs.shape[1]):
        y = [None] * n
        for i in range(n):  # L y = rhs
            t = rhs[i, c]
            for k in range(i):
                t = t - L[i][k] * y[k]
            y[i] = t * inv_diag[i]
        x = [None] * n
        for i in reversed(range(n)):  # L^T x = y
            t = y[i]
            for k in range(i + 1, n):
                t = t - L[k][i] * x[k]
            x[i] = t * inv_diag[i]
        cols.append(ca.vertcat(*x))
    return ca.horzcat(*cols)


def _symmetric(M: ca.SX) -> ca.SX:
    """M's lower triangle mirrored (M symmetric in exact arithmetic)."""
    n = M.shape[0]
    out = ca.SX(n, n)
    for j in range(n):
        for i in range(j, n):
            out[i, j] = M[i, j]
            out[j, i] = M[i, j]
    return out


def _stage_symbols(nx: int, nu: int, A_sp, B_sp) -> tuple[ca.SX, ...]:
    """P_{k+1}, p_{k+1} (the cost-to-go) and A_k, B_k, b_k (the linearized dynamics)."""
    P = ca.SX.sym("P", nx, nx)
    p = ca.SX.sym("p", nx)
    A = ca.SX.sym("A", ca.Sparsity.dense(nx, nx) if A_sp is None else A_sp)
    B = ca.SX.sym("B", ca.Sparsity.dense(nx, nu) if B_sp is None else B_sp)
    b = ca.SX.sym("b", nx)
    return P, p, A, B, b


def backward_stage(nx: int, nu: int, A_sp=None, B_sp=None) -> ca.Function:
    """One backward Riccati step: (P_{k+1}, p_{k+1}, A_k, B_k, b_k, Hx_k, gx_k, Hu_k, gu_k)
    -> (P_k, p_k, K_k, kff_k), with du_k = K_k dx_k + kff_k. A_sp, B_sp: the sparsity of
    A_k and B_k (dense if None; the structural zeros of a stage Jacobian cost nothing)."""
    P, p, A, B, b = _stage_symbols(nx, nu, A_sp, B_sp)
    Hx = ca.SX.sym("Hx", nx, nx)
    gx = ca.SX.sym("gx", nx)
    Hu = ca.SX.sym("Hu", nu, nu)
    gu = ca.SX.sym("gu", nu)
    Ps = _symmetric(P)
    PA = ca.mtimes(Ps, A)
    PB = ca.mtimes(Ps, B)
    Pb = ca.mtimes(Ps, b) + p
    Huu = _symmetric(Hu + ca.mtimes(B.T, PB))
    Hux = ca.mtimes(PB.T, A)
    hu = gu + ca.mtimes(B.T, Pb)
    Kk = -_chol_solve(Huu, ca.horzcat(Hux, hu))
    K, kff = Kk[:, :nx], Kk[:, nx]
    P_new = _symmetric(Hx + ca.mtimes(A.T, PA) + ca.mtimes(Hux.T, K))
    p_new = gx + ca.mtimes(A.T, Pb) + ca.mtimes(Hux.T, kff)
    return ca.Function(
        "riccati_backward",
        [P, p, A, B, b, Hx, gx, Hu, gu],
        [P_new, p_new, K, kff],
        ["P_next", "p_next", "A", "B", "b", "Hx", "gx", "Hu", "gu"],
        ["P", "p", "K", "kff"],
    )


def forward_stage(nx: int, nu: int, A_sp=None, B_sp=None) -> ca.Function:
    """One forward step: (dx_k, K_k, kff_k, A_k, B_k, b_k, P_{k+1}, p_{k+1}) ->
    (dx_{k+1}, du_k, lam_k) with lam_k the multiplier of the dynamics rows of stage k."""
    dx = ca.SX.sym("dx", nx)
    K = ca.SX.sym("K", nu, nx)
    kff = ca.SX.sym("kff", nu)
    P, p, A, B, b = _stage_symbols(nx, nu, A_sp, B_sp)
    du = ca.mtimes(K, dx) + kff
    dx_next = ca.mtimes(A, dx) + ca.mtimes(B, du) + b
    lam = -(ca.mtimes(_symmetric(P), dx_next) + p)
    return ca.Function(
        "riccati_forward",
        [dx, K, kff, A, B, b, P, p],
        [dx_next, du, lam],
        ["dx", "K", "kff", "A", "B", "b", "P_next", "p_next"],
        ["dx_next", "du", "lam"],
    )


def _first_block(sp: ca.Sparsity, N: int) -> ca.Sparsity:
    """The sparsity of the first of N equal blocks side by side in sp (every stage's
    Jacobian has the same pattern)."""
    return ca.MX.sym("s", sp)[:, : sp.size2() // N].sparsity()


def lq_solve(Hx, gx, Hu, gu, A, B, b, dx0):
    """The LQ problem's solution for MX stage data.

    Hx (nx, nx (N+1)), gx (nx, N+1), Hu (nu, nu N), gu (nu, N), A (nx, nx N),
    B (nx, nu N), b (nx, N): stage blocks side by side; dx0 (nx,). Returns (dX (nx, N+1),
    dU (nu, N), lam (nx, N) the dynamics rows' multipliers).
    """
    nx, nu = A.shape[0], B.shape[1] // max(b.shape[1], 1)
    N = b.shape[1]

    def cols(M, width, stages):  # the blocks of M in the order of stages (one gather)
        return M[:, [k * width + i for k in stages for i in range(width)]]

    back = list(reversed(range(N)))  # the backward sweep visits stage N-1 first
    A_sp, B_sp = _first_block(A.sparsity(), N), _first_block(B.sparsity(), N)
    sweep = backward_stage(nx, nu, A_sp, B_sp).mapaccum("riccati_backward_sweep", N, 2)
    P_all, p_all, K_rev, kff_rev = sweep(
        Hx[:, N * nx :],
        gx[:, N],
        cols(A, nx, back),
        cols(B, nu, back),
        cols(b, 1, back),
        cols(Hx, nx, back),
        cols(gx, 1, back),
        cols(Hu, nu, back),
        cols(gu, 1, back),
    )
    # block j of P_all is P of stage N-1-j; the forward step of stage k needs P_{k+1}
    # (P_N: the terminal block itself)
    P_next = cols(
        ca.horzcat(P_all, Hx[:, N * nx :]), nx, [N - 2 - k if k < N - 1 else N for k in range(N)]
    )
    p_next = cols(ca.horzcat(p_all, gx[:, N]), 1, [N - 2 - k if k < N - 1 else N for k in range(N)])
    fwd = forward_stage(nx, nu, A_sp, B_sp).mapaccum("riccati_forward_sweep", N, 1)
    dX_next, dU, lam = fwd(
        dx0, cols(K_rev, nx, back), cols(kff_rev, 1, back), A, B, b, P_next, p_next
    )
    return ca.horzcat(dx0, dX_next), dU, lam
