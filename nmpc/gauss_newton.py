"""The Gauss-Newton QP of the OCP (for the real-time iteration back end).

The cost is least squares, so the Hessian of the cost is exact and depends on the
weights only; the Jacobian stacks the stage Jacobians A_k, B_k. Stage blocks are put
in place by index tables (:mod:`nmpc.assembly`), so generated code holds one stage
function and the tables.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .assembly import apply_linear_map as _apply_linear_map
from .assembly import linear_map as _linear_map

__all__ = ["GaussNewtonQP"]


class GaussNewtonQP:
    """Mixin of :class:`nmpc.ocp.OCP`: the QP assembly maps and ``gauss_newton_qp``."""

    # ----------------------------------------------------- Gauss-Newton QP data
    def _build_qp_assembly(self) -> None:
        """Stage functions of the least-squares cost and index maps that place stage
        blocks into the QP's sparse matrices (for :meth:`gauss_newton_qp`)."""
        nx, nu, N = self.nx, self.nu, self.N
        Q, R = ca.DM(self.Q), ca.DM(self.R)
        x, xr = ca.SX.sym("x", nx), ca.SX.sym("xr", nx)
        u, ur = ca.SX.sym("u", nu), ca.SX.sym("ur", nu)
        c, t, P = ca.SX.sym("c"), ca.SX.sym("t"), ca.SX.sym("P", self.ndx, self.ndx)
        reg = ca.SX.sym("reg")
        yr = ca.SX.sym("yr", self.ny)
        if self.space.euclidean:
            Hxx = 2 * (c * Q + t * P)
            gx = ca.mtimes(Hxx, x - xr)
        else:  # Gauss-Newton on the residual x (-) xr, through its Jacobian D (ndx, nx)
            e = self.space.error(xr, x)
            D = ca.jacobian(e, x)
            WD = ca.mtimes(2 * (c * Q + t * P), D)
            Hxx = ca.mtimes(D.T, WD)
            gx = ca.mtimes(WD.T, e)
        if self.output is not None:  # Gauss-Newton on the output residual
            y = self.output(x)
            Jy = ca.jacobian(y, x)
            JW = ca.mtimes(Jy.T, ca.DM(self.W))
            Hxx = Hxx + 2 * (c + t) * ca.mtimes(JW, Jy)
            gx = gx + 2 * (c + t) * ca.mtimes(JW, y - yr)
        self._cost_x = ca.Function(
            "cost_x", [x, xr, c, t, P, reg, yr], [Hxx + reg * ca.DM.eye(nx), gx]
        )
        Huu = 2 * c * R + reg * ca.DM.eye(nu)
        self._cost_u = ca.Function(
            "cost_u", [u, ur, c, reg], [Huu, ca.mtimes(Huu - reg * ca.DM.eye(nu), u - ur)]
        )
        n_s = nx * len(self.s_index)
        s_slices = list(self.s_index.items())
        self._s_sel = (
            np.concatenate([idx for _, idx in s_slices]) if s_slices else np.zeros(0, dtype=int)
        )
        self._x_all_sel = np.concatenate(self.x_index)

        # placeholders for the stage blocks, then the matrices they fill
        Hx_ph = ca.SX.sym("Hx", nx, nx * (N + 1))
        Hu_ph = ca.SX.sym("Hu", nu, nu * N)
        Hs_ph = ca.SX.sym("Hs", n_s)
        H = ca.SX(self.n_w, self.n_w)
        gx_ph = ca.SX.sym("gx", nx, N + 1)
        gu_ph = ca.SX.sym("gu", nu, N)
        gs_ph = ca.SX.sym("gs", n_s)
        grad = ca.SX(self.n_w, 1)
        for k in range(N + 1):
            xi = self.x_index[k]
            H[xi, xi] = Hx_ph[:, k * nx : (k + 1) * nx]
            grad[xi] = gx_ph[:, k]
            if k < N:
                ui = self.u_index[k]
                H[ui, ui] = Hu_ph[:, k * nu : (k + 1) * nu]
                grad[ui] = gu_ph[:, k]
        if n_s:
            H[self._s_sel, self._s_sel] = ca.diag(Hs_ph)
            grad[self._s_sel] = gs_ph
        A_ph = ca.SX.sym("A", nx + self.nh, nx * N)
        B_ph = ca.SX.sym("B", nx + self.nh, nu * N)
        J = self.jacobian_template(A_ph, B_ph)
        self._H_map = _linear_map(H, [Hx_ph, Hu_ph, Hs_ph])
        self._grad_map = _linear_map(grad, [gx_ph, gu_ph, gs_ph])
        self._J_map = _linear_map(J, [A_ph, B_ph])

    def gauss_newton_qp(self, w, p, regularization: float = 1e-9):
        """(H, grad, J, g) of the Gauss-Newton QP at w, for MX w and p.

        H is the exact Hessian of the least-squares cost (it depends on the weights in
        p only) plus ``regularization`` on the diagonal; J stacks the stage Jacobians
        A_k, B_k, evaluated by one mapped call of the stage function.
        """
        st = self.gauss_newton_stages(w, p, regularization)
        H, grad, J = self.assemble_qp(w, st, regularization)
        return H, grad, J, st["g"]

    def gauss_newton_stages(self, w, p, regularization: float = 1e-9) -> dict:
        """The Gauss-Newton QP at w (MX w, p) as the stage blocks it is made of:
        ``Hx`` (nx, nx (N+1)), ``gx`` (nx, N+1), ``Hu`` (nu, nu N), ``gu`` (nu, N), ``A``
        and ``B`` (the Jacobians of [F; h] per stage, (nx + nh, nx N) and
        (nx + nh, nu N), sparse), and the rows ``g`` (n_g,) at w."""
        nx, nu, N = self.nx, self.nu, self.N
        _, x_ref, u_ref, _, c, t, P, y_ref = self.split_parameters(p)
        X = ca.reshape(w[self._x_all_sel], nx, N + 1)
        U = ca.reshape(w[self._u_sel], nu, N)
        F, A, B = self.stage_values(w)
        c_all = ca.vertcat(c, 0)  # stage N has no running cost
        Hx, gx = self._cost_x.map(N + 1)(X, x_ref, c_all.T, t.T, P, regularization, y_ref)
        Hu, gu = self._cost_u.map(N)(U, u_ref, c.T, regularization)
        return {
            "Hx": Hx,
            "gx": gx,
            "Hu": Hu,
            "gu": gu,
            "A": A,
            "B": B,
            "g": self.g_template(w, p, F),
        }

    def assemble_qp(self, w, stages: dict, regularization: float = 1e-9):
        """(H, grad, J): the QP's sparse matrices filled from the stage blocks (and the
        slacks of w)."""
        s = w[self._s_sel]
        Hs = (2 * self.slack_quadratic + regularization) * ca.MX.ones(s.numel())
        gs = self.slack_weight + 2 * self.slack_quadratic * s
        return (
            _apply_linear_map(self._H_map, [stages["Hx"], stages["Hu"], Hs]),
            _apply_linear_map(self._grad_map, [stages["gx"], stages["gu"], gs]),
            _apply_linear_map(self._J_map, [stages["A"], stages["B"]]),
        )
