"""The NLP of the converged back ends (ipopt, fatrop, sqpmethod) from per-stage functions.

What CasADi derives by itself from an NLP expression grows with the horizon: its
Jacobian and Hessian of the flattened graph have one instruction per entry, and AD
through a mapped stage call makes derivative functions with one copy of the stage per
seed direction. Here every function a solver calls is assembled from small SX
functions of one stage, each called through one ``map`` over the stages:

- the stage values V_k = [F(x_k, u_k); h(x_k, u_k)] and their Jacobians A_k, B_k
  (the OCP's ``stage_value`` and ``stage``),
- the stage cost l_k(x_k, u_k) (eq 1) and the terminal cost l_N(x_N), with gradients,
- the gradient and exact Hessian in z_k = (x_k, u_k) of the stage Lagrangian
  sigma l_k(z_k) + nu_k' V_k(z_k), where nu = M_V' lam_g are the multipliers that reach
  the stage values (the rows are affine in (w, p, V): g = M_w w + M_p p + M_V vec(V),
  with constant sparse matrices M_w, M_p, M_V).

The rest is index tables: gathers of stage blocks into the sparse Jacobian and Hessian
and the constant products with M_w, M_p, M_V. Generated C therefore holds each stage
function once; only the tables grow with N.

Every function takes w (n_w,) and p (n_p,); the Hessians also sigma (the cost's factor,
1,) and lam_g (n_g,). L = sigma f + lam_g' g.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .assembly import apply_linear_map, scatter_map
from .errors import ConfigurationError

if TYPE_CHECKING:
    from .ocp import OCP

__all__ = ["StageNLP", "PLUGINS"]

PLUGINS = ("ipopt", "fatrop", "sqpmethod")


_HESSIANS = (
    "nlp_hess_l",
    "nlp_hess_l_triu",
    "nlp_hess_l_full",
    "nlp_hess_l_gn",
    "nlp_hess_l_full_gn",
)
"""the Hessian functions :meth:`StageNLP.function` builds"""


def _constant(expr: ca.SX) -> ca.DM:
    """The value of an SX expression that depends on no symbol (raises otherwise)."""
    return ca.sparsify(ca.evalf(expr))


class StageNLP:
    """The per-stage form of an :class:`~nmpc.ocp.OCP`'s NLP (same w, p, rows, cost).

    ``nlp()`` is the NLP dict for ``casadi.nlpsol`` (an MX graph over mapped stage
    calls); ``solver_options(plugin)`` the derivative functions that plugin calls,
    under the names and signatures it expects.
    """

    def __init__(self, ocp: OCP):
        self.ocp = ocp
        self._row_matrices()
        self._stage_functions()
        self._index_maps()
        self.w = ca.MX.sym("w", ocp.n_w)
        self.p = ca.MX.sym("p", ocp.n_p)
        self.sigma = ca.MX.sym("lam_f")
        self.lam = ca.MX.sym("lam_g", ocp.n_g)
        self._cache: dict = {}

    # ---------------------------------------------------------------- pieces
    def _row_matrices(self) -> None:
        """M_w (n_g, n_w), M_p (n_g, n_p), M_V (n_g, nv N) of g = M_w w + M_p p + M_V V."""
        ocp = self.ocp
        nv = ocp.nx + ocp.nh
        w, p = ca.SX.sym("w", ocp.n_w), ca.SX.sym("p", ocp.n_p)
        V = ca.SX.sym("V", nv, ocp.N)
        g = ocp.g_template(w, p, V)
        zero = ca.substitute(
            g, ca.vertcat(w, p, ca.vec(V)), ca.DM.zeros(w.numel() + p.numel() + V.numel())
        )
        if float(ca.norm_inf(_constant(zero))) != 0.0:
            raise AssertionError("the row template has a constant term")
        self.M_w = _constant(ca.jacobian(g, w))
        self.M_p = _constant(ca.jacobian(g, p))
        self.M_V = _constant(ca.jacobian(g, ca.vec(V)))

    def _stage_functions(self) -> None:
        """SX functions of one stage: cost, its gradient, and the stage Lagrangian's
        gradient and Hessian (nonzeros of the (nx+nu)^2 block); the terminal ones."""
        ocp = self.ocp
        nx, nu, ny = ocp.nx, ocp.nu, ocp.ny
        x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
        xr, ur, yr = ca.SX.sym("xr", nx), ca.SX.sym("ur", nu), ca.SX.sym("yr", ny)
        c, t, P = ca.SX.sym("c"), ca.SX.sym("t"), ca.SX.sym("P", ocp.ndx, ocp.ndx)
        sigma, nu_k = ca.SX.sym("sigma"), ca.SX.sym("nu", nx + ocp.nh)
        Q, R = ca.DM(ocp.Q), ca.DM(ocp.R)
        dx, du = ocp.space.error(xr, x), u - ur
        out_term = 0
        if ocp.output is not None:
            dy = ocp.output(x) - yr
            out_term = ca.bilin(ca.DM(ocp.W), dy, dy)
        # the same terms as OCP._build's cost, stage k < N and stage N
        l_k = t * ca.bilin(P, dx, dx) + (t + c) * out_term
        l_k = l_k + c * (ca.bilin(Q, dx, dx) + ca.bilin(R, du, du))
        l_N = t * ca.bilin(P, dx, dx) + t * out_term
        z = ca.vertcat(x, u)
        par = [xr, ur, yr, c, t, P]
        self.cost_stage = ca.Function("cost_stage", [x, u, *par], [l_k])
        self.cost_stage_grad = ca.Function(
            "cost_stage_grad", [x, u, *par], [l_k, ca.gradient(l_k, x), ca.gradient(l_k, u)]
        )
        term_par = [xr, yr, t, P]
        self.cost_term = ca.Function("cost_term", [x, *term_par], [l_N])
        self.cost_term_grad = ca.Function(
            "cost_term_grad", [x, *term_par], [l_N, ca.gradient(l_N, x)]
        )
        V = ocp.stage_value(x, u)
        L = sigma * l_k + ca.dot(nu_k, V)
        H, gz = ca.hessian(L, z)
        # common subexpressions merged: fewer instructions and less C for the largest
        # functions of the NLP (the same operations on the same values)
        cse = {"cse": True}
        self.lag_stage_grad = ca.Function("lag_stage_grad", [x, u, nu_k, sigma, *par], [gz], cse)
        self.hess_sparsity = H.sparsity()
        self.lag_stage = ca.Function(
            "lag_stage", [x, u, nu_k, sigma, *par], [gz, ca.vertcat(*H.nonzeros())], cse
        )
        # Gauss-Newton: the cost's Hessian alone (exact for these least-squares terms
        # when the residuals are linear in z; no curvature of the rows), on the exact
        # Hessian's pattern so the same index tables place it
        H_gn = ca.hessian(sigma * l_k, z)[0]
        if not H_gn.sparsity().is_subset(H.sparsity()):
            raise AssertionError("the cost Hessian's pattern is not within the Lagrangian's")
        H_gn = ca.project(H_gn, H.sparsity())
        self.lag_stage_gn = ca.Function(
            "lag_stage_gn", [x, u, nu_k, sigma, *par], [gz, ca.vertcat(*H_gn.nonzeros())], cse
        )
        HN, gN = ca.hessian(sigma * l_N, x)
        self.lag_term_grad = ca.Function("lag_term_grad", [x, sigma, *term_par], [gN])
        self.hess_term_sparsity = HN.sparsity()
        self.lag_term = ca.Function(
            "lag_term", [x, sigma, *term_par], [gN, ca.vertcat(*HN.nonzeros())]
        )

    def _index_maps(self) -> None:
        """Where stage gradients and Hessian nonzeros go in w and in the Hessian."""
        ocp = self.ocp
        N = ocp.N
        x_idx, u_idx = ocp.x_index, ocp.u_index
        s_idx = ocp._s_sel
        # gradient: [vec(G_z) (nz, N), g_N (nx,), g_s] -> w
        z_idx = [np.concatenate([x_idx[k], u_idx[k]]) for k in range(N)]
        target = np.concatenate(z_idx + [x_idx[N], s_idx]).astype(int)
        if sorted(target.tolist()) != list(range(ocp.n_w)):
            raise AssertionError("stage blocks do not cover every variable once")
        self._grad_order = np.argsort(target)
        # Hessian: [vec(H_z) (nnz_z, N), H_N (nnz_N,), h_s] -> entries (row, col)
        sp, spN = self.hess_sparsity, self.hess_term_sparsity
        r_loc, c_loc = np.array(sp.get_triplet()[0]), np.array(sp.get_triplet()[1])
        rN, cN = np.array(spN.get_triplet()[0]), np.array(spN.get_triplet()[1])
        rows = [z[r_loc] for z in z_idx] + [x_idx[N][rN], s_idx]
        cols = [z[c_loc] for z in z_idx] + [x_idx[N][cN], s_idx]
        self._hess_rows = np.concatenate(rows).astype(int)
        self._hess_cols = np.concatenate(cols).astype(int)
        self._n_hess_src = self._hess_rows.size

    def _hessian_map(self, triu: bool) -> tuple:
        r, c = self._hess_rows, self._hess_cols
        keep = r <= c if triu else np.ones(r.size, dtype=bool)
        n_w = self.ocp.n_w
        return scatter_map((n_w, n_w), r[keep], c[keep], np.flatnonzero(keep), self._n_hess_src)

    # ----------------------------------------------------------- MX graphs
    def _split(self, w, p):
        ocp = self.ocp
        N = ocp.N
        _, xr, ur, _, c, t, P, yr = ocp.split_parameters(p)
        X = ca.reshape(w[ocp._x_all_sel], ocp.nx, N + 1)
        U = ca.reshape(w[ocp._u_sel], ocp.nu, N)
        S = w[ocp._s_sel]
        stage_par = [xr[:, :N], ur, yr[:, :N], c.T, t[:N].T, P]
        term_par = [xr[:, N], yr[:, N], t[N], P]
        return X, U, S, stage_par, term_par

    def _cost(self, w, p):
        ocp = self.ocp
        X, U, S, stage_par, term_par = self._split(w, p)
        f = ca.sum2(self.cost_stage.map(ocp.N)(X[:, : ocp.N], U, *stage_par))
        f = f + self.cost_term(X[:, ocp.N], *term_par)
        if S.numel():
            f = f + ocp.slack_weight * ca.sum1(S) + ocp.slack_quadratic * ca.sumsqr(S)
        return f

    def _cost_gradient(self, w, p):
        ocp = self.ocp
        X, U, S, stage_par, term_par = self._split(w, p)
        costs, gx, gu = self.cost_stage_grad.map(ocp.N)(X[:, : ocp.N], U, *stage_par)
        cost_N, gN = self.cost_term_grad(X[:, ocp.N], *term_par)
        f = ca.sum2(costs) + cost_N
        gs = ocp.slack_weight + 2 * ocp.slack_quadratic * S
        if S.numel():
            f = f + ocp.slack_weight * ca.sum1(S) + ocp.slack_quadratic * ca.sumsqr(S)
        gz = ca.vertcat(gx, gu)
        grad = ca.vertcat(ca.vec(gz), gN, gs)[self._grad_order.tolist()]
        return f, grad

    def _values(self, w):
        """V (nx+nh, N): the stage values alone (no Jacobians)."""
        ocp = self.ocp
        X = ca.reshape(w[ocp._x_sel], ocp.nx, ocp.N)
        U = ca.reshape(w[ocp._u_sel], ocp.nu, ocp.N)
        return ocp.stage_value.map(ocp.N)(X, U)

    def _rows(self, w, p, V):
        return ca.mtimes(self.M_w, w) + ca.mtimes(self.M_p, p) + ca.mtimes(self.M_V, ca.vec(V))

    def _rows_and_jacobian(self, w, p):
        V, A, B = self.ocp.stage_values(w)
        return self._rows(w, p, V), apply_linear_map(self.ocp._J_map, [A, B], signed_gather=True)

    def _lagrangian_gradient(self, w, p, sigma, lam):
        """dL/dw (n_w,) without the Hessian."""
        ocp = self.ocp
        N, nv = ocp.N, ocp.nx + ocp.nh
        X, U, S, stage_par, term_par = self._split(w, p)
        nu = ca.reshape(ca.mtimes(self.M_V.T, lam), nv, N)
        gz = self.lag_stage_grad.map(N)(X[:, :N], U, nu, sigma, *stage_par)
        gN = self.lag_term_grad(X[:, N], sigma, *term_par)
        gs = sigma * (ocp.slack_weight + 2 * ocp.slack_quadratic * S)
        grad = ca.vertcat(ca.vec(gz), gN, gs)[self._grad_order.tolist()]
        return grad + ca.mtimes(self.M_w.T, lam)

    def _lagrangian(self, w, p, sigma, lam, triu: bool, gauss_newton: bool = False):
        """(dL/dw (n_w,), d2L/dw2 (n_w, n_w), upper triangle if ``triu``); with
        ``gauss_newton`` the Hessian is the cost's alone (the gradient stays exact)."""
        ocp = self.ocp
        N, nv = ocp.N, ocp.nx + ocp.nh
        X, U, S, stage_par, term_par = self._split(w, p)
        nu = ca.reshape(ca.mtimes(self.M_V.T, lam), nv, N)
        stage = self.lag_stage_gn if gauss_newton else self.lag_stage
        gz, hz = stage.map(N)(X[:, :N], U, nu, sigma, *stage_par)
        gN, hN = self.lag_term(X[:, N], sigma, *term_par)
        gs = sigma * (ocp.slack_weight + 2 * ocp.slack_quadratic * S)
        hs = 2 * ocp.slack_quadratic * sigma * ca.MX.ones(S.numel())
        grad = ca.vertcat(ca.vec(gz), gN, gs)[self._grad_order.tolist()]
        grad = grad + ca.mtimes(self.M_w.T, lam)
        H = apply_linear_map(self._hessian_map(triu), [hz, hN, hs], signed_gather=True)
        return grad, H

    # ---------------------------------------------------------- interfaces
    def nlp(self) -> dict:
        """{x, p, f, g} for ``casadi.nlpsol`` (MX)."""
        w, p = self.w, self.p
        return {"x": w, "p": p, "f": self._cost(w, p), "g": self._rows(w, p, self._values(w))}

    def function(self, name: str) -> ca.Function:
        """One of the NLP's functions by the name nlpsol gives it:

        - ``nlp_grad_f``: (w, p) -> (f, grad f); ``nlp_grad_f_only``: -> grad f
        - ``nlp_jac_g``: (w, p) -> (g, jac g (n_g, n_w))
        - ``nlp_jac_fg``: (w, p) -> (f, grad f, g, jac g)
        - ``nlp_grad``: (w, p, sigma, lam_g) -> (f, g, grad_w L, grad_p L)
        - ``nlp_hess_l``: (w, p, sigma, lam_g) -> (grad L, hess L (n_w, n_w))
        - ``nlp_hess_l_triu`` / ``nlp_hess_l_full``: -> hess L (upper triangle / full)
        - ``nlp_hess_l_gn``, ``nlp_hess_l_full_gn``: as ``nlp_hess_l`` and
          ``nlp_hess_l_full`` with the Gauss-Newton Hessian (the cost's; see
          :meth:`solver_options`)
        """
        if name in self._cache:
            return self._cache[name]
        w, p, sigma, lam = self.w, self.p, self.sigma, self.lam
        wp = [w, p]
        if name in ("nlp_grad_f", "nlp_grad_f_only"):
            f, grad = self._cost_gradient(w, p)
            out = [f, grad] if name == "nlp_grad_f" else [grad]
            fun = ca.Function("nlp_grad_f", wp, out)
        elif name == "nlp_jac_g":
            fun = ca.Function(name, wp, list(self._rows_and_jacobian(w, p)))
        elif name == "nlp_jac_fg":
            f, grad = self._cost_gradient(w, p)
            g, J = self._rows_and_jacobian(w, p)
            fun = ca.Function(name, wp, [f, grad, g, J])
        elif name == "nlp_grad":
            # p enters the cost (references, weights) and the rows linearly (M_p)
            f = self._cost(w, p)
            grad_p = ca.gradient(sigma * f, p) + ca.mtimes(self.M_p.T, lam)
            g = self._rows(w, p, self._values(w))
            grad_x = self._lagrangian_gradient(w, p, sigma, lam)
            fun = ca.Function(name, [w, p, sigma, lam], [f, g, grad_x, grad_p])
        elif name in _HESSIANS:
            gn = name.endswith("_gn")
            grad, H = self._lagrangian(w, p, sigma, lam, name.endswith("triu"), gn)
            out = [grad, H] if name in ("nlp_hess_l", "nlp_hess_l_gn") else [H]
            fun = ca.Function("nlp_hess_l", [w, p, sigma, lam], out)
        else:
            raise KeyError(name)
        self._cache[name] = fun
        return fun

    def solver_options(
        self, plugin: str, exact_hessian: bool = True, gauss_newton: bool = False
    ) -> dict:
        """The nlpsol options that hand ``plugin`` ("ipopt", "fatrop", "sqpmethod")
        these functions instead of letting it differentiate the NLP: IPOPT and
        sqpmethod take them as options, FATROP from the solver's function cache (under
        the names it looks up). ``exact_hessian`` False leaves the Hessian out (for a
        quasi-Newton solver). ``gauss_newton`` (FATROP, sqpmethod) hands it the cost's
        Hessian instead of the Lagrangian's: the Gauss-Newton Hessian of the least
        squares, refused unless its residuals are linear (a vector space, no output).
        The graph is not expanded to SX (that would flatten it) and lam_p is not
        computed."""
        if gauss_newton and plugin not in ("fatrop", "sqpmethod"):
            raise ConfigurationError(
                f"the Gauss-Newton Hessian is FATROP's and sqpmethod's, not {plugin}'s"
            )
        if gauss_newton and not (self.ocp.space.euclidean and self.ocp.output is None):
            raise ConfigurationError(
                "the Gauss-Newton Hessian needs residuals linear in (x, u): a vector-space "
                "state and no tracked output"
            )
        # nlp_grad (f, g and the Lagrangian's gradients at the solution) goes to the
        # cache of every plugin: derived by AD, it would differentiate the whole graph
        cache = {"nlp_grad": self.function("nlp_grad")}
        if plugin == "ipopt":
            opts = {"grad_f": self.function("nlp_grad_f"), "jac_g": self.function("nlp_jac_g")}
            if exact_hessian:
                opts["hess_lag"] = self.function("nlp_hess_l_triu")
        elif plugin == "sqpmethod":
            opts = {"jac_fg": self.function("nlp_jac_fg")}
            if exact_hessian:
                opts["hess_lag"] = self.function(
                    "nlp_hess_l_full_gn" if gauss_newton else "nlp_hess_l_full"
                )
        elif plugin == "fatrop":
            cache["nlp_grad_f"] = self.function("nlp_grad_f_only")
            cache["nlp_jac_g"] = self.function("nlp_jac_g")
            if exact_hessian:
                cache["nlp_hess_l"] = self.function(
                    "nlp_hess_l_gn" if gauss_newton else "nlp_hess_l"
                )
            opts = {}
        else:
            raise KeyError(f"unknown plugin {plugin!r}; valid: {', '.join(PLUGINS)}")
        return {**opts, "cache": cache, "expand": False, "calc_lam_p": False}
