"""The Gauss-Newton real-time iteration back end (``rti``) of :mod:`nmpc.solvers`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from codegen.fastcall import FastCall

from .backend import FEAS_TOL, RawSolution, _Backend, _block, _compile, _reason, all_finite
from .errors import ConfigurationError
from .ocp import OCP
from .riccati import lq_solve

if TYPE_CHECKING:
    from .controller import ProblemData

HPIPM_STATUS = {
    0: "SUCCESS",
    1: "MAX_ITER",
    2: "MIN_STEP",
    3: "NAN_SOL",
    4: "INCONS_EQ",
}
"""HPIPM's return codes (enum hpipm_status)"""
LQ_TOL = 1e-9  # largest amount the LQ step may leave a QP row or bound by (see rti)


class _GaussNewtonRTI(_Backend):
    """Gauss-Newton real-time iteration with a structure-exploiting QP (HPIPM).

    The QP's variables are the steps of every variable but x_0: the initial-state rows
    fix dx_0 = x_init - x_0 (zero for a warm start, whose x_0 is the measured state),
    so it is moved into the right-hand sides and the QP has N + 1 stages of which the
    first holds the inputs only (``eliminate_initial_state``; without it, the QP keeps
    dx_0 and its nx equality rows, which HPIPM treats as two-sided inequalities).
    """

    name = "rti"

    def __init__(
        self,
        ocp: OCP,
        iterations: int,
        qp_solver: str,
        qp_options: dict,
        codegen: bool,
        codegen_options: dict | None,
        regularization: float,
        eliminate_initial_state: bool = True,
        lq_first: bool = True,
    ):
        super().__init__(ocp)
        if iterations < 1:
            raise ConfigurationError(f"rti iterations must be >= 1, got {iterations}")
        self.iterations = iterations
        self.step_tol = 1e-12  # relative step size at which repeated iterations stop
        # Gauss-Newton Hessian: the Hessian of the least-squares cost, independent of
        # w, plus a small regularization that keeps weight-free stages strictly convex.
        self.regularization = regularization
        self.eliminate = bool(eliminate_initial_state)
        # the LQ step first where every stage has the same inputs (no slacks)
        self.lq_first = bool(lq_first) and self.eliminate and not ocp.soft_bounds
        nx = ocp.nx
        n_w, n_g = ocp.n_w, ocp.n_g
        init = np.asarray(ocp.initial_rows)
        if self.eliminate and not (
            np.array_equal(ocp.x_index[0], np.arange(nx))
            and np.array_equal(init, np.arange(nx, 2 * nx))
        ):
            raise AssertionError("x_0 and its rows are expected first in the layout")
        # the QP's variables and rows: every one, or all but dx_0 and the x_0 rows
        self._z = np.arange(nx, n_w) if self.eliminate else np.arange(n_w)
        self._rows = (
            np.concatenate([np.arange(nx), np.arange(2 * nx, n_g)])
            if self.eliminate
            else np.arange(n_g)
        )
        H_sparsity = self._sub_sparsity(ocp._H_map[0], self._z, self._z)
        J_sparsity = self._sub_sparsity(ocp._J_map[0], self._rows, self._z)
        qp_opts = {"error_on_fail": False, "print_time": False}
        if qp_solver == "hpipm":
            d = ocp.dims
            nxs, ngs = list(d.nx), list(d.ng)
            if self.eliminate:
                nxs[0], ngs[0] = 0, ngs[0] - nx
            qp_opts.update(
                N=ocp.N,
                nx=nxs,
                nu=d.nu,
                ng=ngs,
                print_problem=False,
                hpipm={"mode": "speed_abs", "iter_max": 100, "stat_max": 100},
            )
        qp_opts.update(qp_options)
        qp = ca.conic("qp", qp_solver, {"h": H_sparsity, "a": J_sparsity}, qp_opts)
        self.qp = qp
        self.step_fun = self._step_function(qp)
        self._call = FastCall(self.step_fun)
        if codegen:
            # built for this machine's CPU (FMA): the stage Jacobians and the Riccati
            # stages are straight-line floating-point code
            opts = {"opt_level": "-O2", "extra_flags": ("-march=native",)}
            compiled = _compile(self.step_fun, {**opts, **(codegen_options or {})})
            if compiled is not None:
                self.generated = True
                self.compile_info = [compiled]
                self._call = FastCall(compiled.function)

    @staticmethod
    def _sub_sparsity(sp: ca.Sparsity, rows, cols) -> ca.Sparsity:
        return ca.MX.sym("m", sp)[rows.tolist(), cols.tolist()].sparsity()

    _STAGE_KEYS = ("Hx", "gx", "Hu", "gu", "A", "B", "g")

    def _step_function(self, qp: ca.Function) -> ca.Function:
        """One Gauss-Newton step: linearize at w0, solve the QP, return w0 + dw.

        With ``lq_first`` the QP's matrices are assembled (and HPIPM called) only in the
        branch that needs them. (Two calls of one HPIPM conic inside one function crash
        CasADi 3.8, in process and generated, so repeated iterations loop over this
        function instead.)
        """
        ocp = self.ocp
        w = ca.MX.sym("w0", ocp.n_w)
        p = ca.MX.sym("p", ocp.n_p)
        lbx = ca.MX.sym("lbx", ocp.n_w)
        ubx = ca.MX.sym("ubx", ocp.n_w)
        lbg = ca.MX.sym("lbg", ocp.n_g)
        ubg = ca.MX.sym("ubg", ocp.n_g)
        st = ocp.gauss_newton_stages(w, p, self.regularization)
        ins = [w, p, lbx, ubx, lbg, ubg, *(st[k] for k in self._STAGE_KEYS)]
        qp_step = self._qp_step(qp, ins)
        if self.lq_first:
            lq = self._lq_step(ins)
            syms = [ca.MX.sym(f"i{i}", v.sparsity()) for i, v in enumerate([*ins, *lq])]
            n = len(ins)
            keep = ca.Function(
                "lq_step", syms, [syms[n], syms[n + 1], ca.MX.zeros(ocp.n_w), syms[n + 2]]
            )
            full = ca.Function("qp_full", syms, qp_step(*syms[:n]))
            used = lq[2] > LQ_TOL
            dw, lam_g, lam_x, viol = ca.Function.if_else("qp_if_needed", full, keep)(
                used, *ins, *lq
            )
        else:
            dw, lam_g, lam_x, viol = qp_step(*ins)
            used = ca.MX(1.0)
        # violation of the nonlinear rows at the new point (what RTI leaves unsolved)
        w_new = w + dw
        g_new = ocp.rows(w_new, p)
        nlp_viol = ca.mmax(ca.vertcat(lbg - g_new, g_new - ubg, lbx - w_new, w_new - ubx, ca.MX(0)))
        return ca.Function(
            f"rti_N{ocp.N}",
            [w, p, lbx, ubx, lbg, ubg],
            [w_new, lam_g, lam_x, viol, ca.norm_inf(dw), nlp_viol, used],
            ["w0", "p", "lbx", "ubx", "lbg", "ubg"],
            ["w", "lam_g", "lam_x", "qp_violation", "step_inf", "violation", "qp_solved"],
        )

    def _qp_step(self, qp: ca.Function, ins: list) -> ca.Function:
        """(w, p, bounds, stage blocks) -> (dw, lam_g, lam_x, QP violation): the QP's
        matrices assembled from the stage blocks and solved by the conic (HPIPM)."""
        ocp = self.ocp
        nx = ocp.nx
        syms = [ca.MX.sym(f"q{i}", v.sparsity()) for i, v in enumerate(ins)]
        w, p, lbx, ubx, lbg, ubg = syms[:6]
        st = dict(zip(self._STAGE_KEYS, syms[6:]))
        H, grad, J = ocp.assemble_qp(w, st, self.regularization)
        lba, uba = lbg - st["g"], ubg - st["g"]
        if self.eliminate:
            # dx_0 is fixed by the initial-state rows; its columns move to the bounds
            z, rows, x0 = self._z.tolist(), self._rows.tolist(), list(range(nx))
            dx0 = ocp.split_parameters(p)[0] - w[:nx]
            J0 = J[rows, x0]
            shift = ca.mtimes(J0, dx0)
            sol = qp(
                h=H[z, z],
                g=grad[z] + ca.mtimes(H[z, x0], dx0),
                a=J[rows, z],
                lba=lba[rows] - shift,
                uba=uba[rows] - shift,
                lbx=(lbx - w)[z],
                ubx=(ubx - w)[z],
            )
            dw = ca.vertcat(dx0, sol["x"])
            lam_g = ca.MX.zeros(ocp.n_g)
            lam_g[rows] = sol["lam_a"]
            # the x_0 rows' multipliers from stationarity in dx_0 (H is block diagonal;
            # CasADi 3.8's HPIPM returns zero multipliers on the dynamics rows)
            r0 = ca.mtimes(st["Hx"][:, :nx], dx0) + st["gx"][:, 0]
            lam_g[ocp.initial_rows.tolist()] = -(r0 + ca.mtimes(J0.T, sol["lam_a"]))
            lam_x = ca.vertcat(ca.MX.zeros(nx), sol["lam_x"])
        else:
            sol = qp(h=H, g=grad, a=J, lba=lba, uba=uba, lbx=lbx - w, ubx=ubx - w)
            dw, lam_g, lam_x = sol["x"], sol["lam_a"], sol["lam_x"]
        # a QP that failed returns a point that violates its own constraints
        Adw = ca.mtimes(J, dw)
        viol = ca.mmax(ca.vertcat(lba - Adw, Adw - uba, lbx - w - dw, dw - (ubx - w), ca.MX(0)))
        return ca.Function("qp_step", syms, [dw, lam_g, lam_x, viol])

    def _lq_step(self, ins: list) -> list:
        """[dw, lam_g, largest amount it leaves a QP row or bound by]: the LQ step
        (:mod:`nmpc.riccati`) from the stage blocks, checked against the bounds and the
        linearized path rows (the dynamics and initial-state rows hold by construction)."""
        ocp = self.ocp
        nx, N = ocp.nx, ocp.N
        w, p, lbx, ubx, lbg, ubg = ins[:6]
        st = dict(zip(self._STAGE_KEYS, ins[6:]))
        dyn = np.concatenate(ocp.dynamics_rows)
        dx0 = ocp.split_parameters(p)[0] - w[:nx]
        A, B = st["A"][:nx, :], st["B"][:nx, :]
        b = -ca.reshape(st["g"][dyn.tolist()], nx, N)
        dX, dU, lam = lq_solve(st["Hx"], st["gx"], st["Hu"], st["gu"], A, B, b, dx0)
        # the step in the layout of w (no slacks: every variable is an x_k or u_k)
        src = ca.vertcat(ca.vec(dX), ca.vec(dU))
        where = np.concatenate([*ocp.x_index, *ocp.u_index])
        take = np.empty(ocp.n_w, dtype=int)
        take[where] = np.arange(where.size)
        dw = src[take.tolist()]
        # multipliers: the dynamics rows', the x_0 rows' from stationarity in dx_0
        lam_init = (
            ca.mtimes(A[:, :nx].T, lam[:, 0]) - ca.mtimes(st["Hx"][:, :nx], dx0) - st["gx"][:, 0]
        )
        lam_src = ca.vertcat(ca.vec(lam), lam_init, ca.MX(0.0))
        pick = np.full(ocp.n_g, nx * N + nx, dtype=int)
        pick[dyn] = np.arange(dyn.size)
        pick[ocp.initial_rows] = nx * N + np.arange(nx)
        lam_g = lam_src[pick.tolist()]
        w_new = w + dw
        parts = [lbx - w_new, w_new - ubx, ca.MX(0)]
        if ocp.nh:
            path = np.concatenate([ocp.path_rows[k] for k in range(N)])
            C, D = st["A"][nx:, :], st["B"][nx:, :]
            lin = st["g"][path.tolist()] + ca.vec(self._path_step(C, D).map(N)(C, D, dX[:, :N], dU))
            parts += [lbg[path.tolist()] - lin, lin - ubg[path.tolist()]]
        return [dw, lam_g, ca.mmax(ca.vertcat(*parts))]

    def _path_step(self, C, D) -> ca.Function:
        """(C_k, D_k, dx_k, du_k) -> C_k dx_k + D_k du_k, with the stage's sparsity."""
        ocp = self.ocp
        N = ocp.N
        Cs = ca.SX.sym("C", _block(C.sparsity(), N))
        Ds = ca.SX.sym("D", _block(D.sparsity(), N))
        dx, du = ca.SX.sym("dx", ocp.nx), ca.SX.sym("du", ocp.nu)
        return ca.Function("path_step", [Cs, Ds, dx, du], [ca.mtimes(Cs, dx) + ca.mtimes(Ds, du)])

    def _qp_status(self, w, data: ProblemData) -> str:
        """Why the QP failed (a generated call returns only a flag): HPIPM's status and
        iteration count from the library's record of the call, or, in a library without
        it, the same step's error in process."""
        if not self.generated:
            return ""
        record = self._qp_record()
        if record is not None:
            status = HPIPM_STATUS.get(record["return_status"], record["return_status"])
            return f"; the QP (HPIPM): status {status}, {record['iterations']} iterations"
        try:
            self.step_fun(w, data.p, data.lbx, data.ubx, data.lbg, data.ubg)
        except RuntimeError as err:
            return f"; in process: {_reason(str(err))}"
        return ""

    def _qp_record(self) -> dict | None:
        """The generated library's record of its last HPIPM call (None in process: a
        QP inside a function keeps no statistics CasADi can return)."""
        if not self.generated:
            return None
        stats = self.compile_info[0].solver_stats()
        return stats if stats and stats["solver"] == "hpipm" else None

    def _qp_iterations(self) -> int:
        """HPIPM's iterations in the call just made, which called it (-1: unknown)."""
        record = self._qp_record()
        return -1 if record is None else record["iterations"]

    def solve(self, data: ProblemData) -> RawSolution:
        w = data.w0
        bounds = (data.lbx, data.ubx, data.lbg, data.ubg)
        done, ok, qp_solves, qp_iterations = 0, True, 0, 0
        while True:
            done += 1
            # views of the call's output buffers: copied below before the next call
            try:
                out = self._call.views(w, data.p, *bounds)
            except RuntimeError as err:
                raise RuntimeError(f"{err}{self._qp_status(w, data)}") from None
            w = out[0].copy()
            viol, step, qp_used = float(out[3][0]), float(out[4][0]), out[6][0] > 0.5
            qp_solves += int(qp_used)
            if qp_used:  # None once one call's count is unknown
                n = self._qp_iterations()
                qp_iterations = None if n < 0 or qp_iterations is None else qp_iterations + n
            ok = viol <= FEAS_TOL and all_finite(w)  # False for a NaN violation too
            if not ok or done >= self.iterations:
                break
            if step <= self.step_tol * max(1.0, float(np.max(np.abs(w)))):
                break
        # no multipliers: an iteration starts from the primal point alone (a warm
        # start's shifted multipliers would go unread)
        return RawSolution(
            w=w,
            lam_g=None,
            lam_x=None,
            status="rti" if ok else f"qp failed (violation {viol:.2e})",
            success=ok,
            iterations=done,
            violation=float(out[5][0]),
            info={"qp_solves": qp_solves, "qp_iterations": qp_iterations},
        )
