"""Solver back ends for an :class:`~nmpc.ocp.OCP`, chosen by name.

- ``ipopt``: interior point with the exact Hessian of the Lagrangian (the study's
  solver), or limited memory (``hessian="limited-memory"``). Warm starts re-enter with
  the previous primal-dual point, a small initial barrier parameter and
  ``warm_start_init_point``; a solve with no previous solution (the first, and any
  after a failure) starts from the reference window with zero multipliers.
- ``fatrop``: stage-structured interior point (Riccati-based), exact Hessian, given
  the OCP's stage sizes. It takes a primal start only: warm starts give it the
  shifted solution and a small initial barrier parameter.
- ``sqp``: CasADi ``sqpmethod`` with the ``qrqp`` QP solver, exact Hessian; with
  ``rti=True`` one SQP iteration per sample (real-time iteration).

These three solve the per-stage NLP of :mod:`nmpc.stage_nlp` (its derivatives are
stage functions mapped over the horizon, so generated C does not grow with N), in
process and generated alike; a warm start's last state is predicted from the last
stage (``_complete_shift``). Generated, they are compiled for this machine's CPU.
- ``rti``: Gauss-Newton real-time iteration. The cost is least squares, so its Hessian is
  exact and constant; the constraint curvature is dropped. Each sample solves one QP
  by HPIPM's Riccati recursion (``iterations`` > 1 repeats the Gauss-Newton step). The
  whole step (linearization, QP, update) is one casadi.Function, so generated as C it
  is one call.

Every back end returns a :class:`RawSolution` with the solver's own status and
iteration count (a generated solver's from the record its code keeps, see
:mod:`codegen.solver_stats`), and for the converged solvers where the time went
(``info``: ``eval_s``, ``solver_s``, ``linear_algebra_s``). A solve stopped by an
iteration or time cap fails with a status that names the cap.
"""

from __future__ import annotations

import abc
import re
import time
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from codegen.fastcall import FastCall

from .errors import ConfigurationError
from .fatrop_bounds import StructureKeepingBounds
from .ocp import OCP
from .riccati import lq_solve

if TYPE_CHECKING:
    from .controller import ProblemData

__all__ = ["BACKENDS", "RawSolution", "make_backend"]

BACKENDS = ("ipopt", "fatrop", "sqp", "rti")
FEAS_TOL = 1e-6  # largest constraint violation accepted as "solved" where no status exists
HPIPM_STATUS = {
    0: "SUCCESS",
    1: "MAX_ITER",
    2: "MIN_STEP",
    3: "NAN_SOL",
    4: "INCONS_EQ",
}
"""HPIPM's return codes (enum hpipm_status)"""
LQ_TOL = 1e-9  # largest amount the LQ step may leave a QP row or bound by (see rti)


@dataclass
class RawSolution:
    """What a back end returns for one solve."""

    w: np.ndarray  # (n_w,) primal solution
    lam_g: np.ndarray  # (n_g,) row multipliers
    lam_x: np.ndarray  # (n_w,) bound multipliers
    status: str
    success: bool
    iterations: int  # -1 when the solver does not report it
    info: dict = field(default_factory=dict)
    violation: float | None = None  # largest row / bound violation, when computed


def _reason(message: str) -> str:
    """The reason in a CasADi error message (without its source locations, call chain
    and the dump of the function's inputs that follows)."""
    lines = []
    for line in message.strip().splitlines():
        if line.startswith("Input "):
            break
        lines.append(line)
    text = " ".join(lines)
    text = re.sub(r"Error in Function::\w+ for \S+ \[\w+\] at\s*", "", text)
    text = re.sub(r"\S+\.(?:cpp|hpp):\d+:\s*", "", text)
    return re.split(r"Function \w+ \(0x", text)[0].strip()[:300]


def _block(sp: ca.Sparsity, N: int) -> ca.Sparsity:
    """The sparsity of one of N equal blocks side by side in sp."""
    width = sp.size2() // N
    return ca.MX.sym("s", sp)[:, :width].sparsity()


def _compile(fun: ca.Function, codegen_options: dict | None, companions=()):
    """The generated-C version of ``fun`` (and of ``companions``, in the same
    library), or None with a warning that says why."""
    from codegen import CodegenError, compile_solver

    try:
        return compile_solver(fun, companions=companions, **(codegen_options or {}))
    except CodegenError as err:
        warnings.warn(
            f"generated C for {fun.name()!r} is not available ({err}); using the in-process solver",
            RuntimeWarning,
            stacklevel=3,
        )
        return None


class _Backend(abc.ABC):
    name = ""

    def __init__(self, ocp: OCP):
        self.ocp = ocp
        self.generated = False
        self.compile_info: list = []

    @abc.abstractmethod
    def solve(self, data: ProblemData) -> RawSolution:
        """One solve from the initial guess of ``data`` (w0, multipliers) with its
        parameters, variable bounds and row bounds."""


class _NlpsolBackend(_Backend):
    """ipopt / fatrop / sqpmethod through ``casadi.nlpsol``."""

    def __init__(
        self,
        ocp: OCP,
        plugin: str,
        options: dict,
        codegen: bool,
        codegen_options: dict | None,
        name: str,
        gauss_newton: bool = False,
    ):
        super().__init__(ocp)
        self.name = name
        self.plugin = plugin
        # the per-stage NLP, in process and generated alike (see nmpc.stage_nlp)
        stage = ocp.stage_nlp
        approx = options.get(plugin, {}).get("hessian_approximation", "exact")
        exact = options.get("hessian_approximation", approx) == "exact"
        options = {**options, **stage.solver_options(plugin, exact, gauss_newton)}
        self.solver = ca.nlpsol(f"{name.replace('-', '_')}_N{ocp.N}", plugin, stage.nlp(), options)
        self._call = self._in_process  # (a buffer call would leave solver.stats() empty)
        if codegen:
            # built for this machine's CPU (FMA, AVX): the stage Hessian runs about a
            # third faster; the cache keeps one library per CPU type
            opts = {
                "opt_level": "-O2",
                "extra_flags": ("-march=native",),
                **(codegen_options or {}),
            }
            compiled = _compile(self.solver, opts)
            if compiled is not None:
                self.generated = True
                self.compile_info = [compiled]
                self._call = FastCall(compiled.function)
        self._zeros_w, self._zeros_g = np.zeros(ocp.n_w), np.zeros(ocp.n_g)
        self._step = FastCall(ocp.F)

    def _complete_shift(self, data: ProblemData) -> np.ndarray:
        """The shifted guess with its last state predicted, x_N = F(x_{N-1}, u_{N-1}) +
        w_{N-1}, instead of the old x_N repeated: the shift leaves every other
        dynamics row as consistent as the previous solution was, and this one too."""
        ocp = self.ocp
        w0 = np.array(data.w0, float)
        last = ocp.N - 1
        x_next = self._step(w0[ocp.x_index[last]], w0[ocp.u_index[last]])[0]
        w0[ocp.x_index[ocp.N]] = x_next + ocp.previews(data.p)[:, last]
        return w0

    def _bounds(self, data: ProblemData) -> tuple:
        """(lbx, ubx, lbg, ubg) handed to the solver."""
        return data.lbx, data.ubx, data.lbg, data.ubg

    def _in_process(self, *args) -> list[np.ndarray]:
        sol = self.solver.call(list(args))
        return [np.array(v, float).reshape(-1) for v in sol]

    def solve(self, data: ProblemData) -> RawSolution:
        cold = data.lam_g0 is None  # no previous solution: zero multipliers
        lam_x0 = self._zeros_w if cold else data.lam_x0
        lam_g0 = self._zeros_g if cold else data.lam_g0
        w0 = self._complete_shift(data) if data.warm else data.w0
        lbx, ubx, lbg, ubg = self._bounds(data)
        # nlpsol inputs (x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0), outputs (x, f, g,
        # lam_x, lam_g, lam_p)
        t0 = time.perf_counter()
        sol = self._call(w0, data.p, lbx, ubx, lbg, ubg, lam_x0, lam_g0)
        call_s = time.perf_counter() - t0
        w = sol[0]
        out = RawSolution(w=w, lam_g=sol[4], lam_x=sol[3], status="", success=False, iterations=-1)
        if self.generated:
            stats = self.compile_info[0].solver_stats()
            if stats is None:  # no record of the solver's own verdict: check the point
                viol = self.ocp.constraint_violation(
                    w, data.p, data.lbx, data.ubx, data.lbg, data.ubg
                )
                out.violation = viol
                out.success = bool(np.all(np.isfinite(w)) and viol <= FEAS_TOL)
                out.status = "solved (checked)" if out.success else f"infeasible point ({viol:.2e})"
                return out
            status, iterations, info = stats["return_status"], stats["iterations"], dict(stats)
        else:
            stats = self.solver.stats()
            status, iterations = stats.get("return_status", "unknown"), stats.get("iter_count", -1)
            info = dict(stats.get(self.plugin, {})) if self.plugin == "fatrop" else {}
            info["t_wall_QP"] = stats.get("t_wall_QP")
            info["eval_time"] = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp"))
        out.status = _status_name(self.plugin, status)
        out.success = bool(stats.get("success", False))
        out.iterations = int(iterations)
        out.info = {**_time_split(self.plugin, info, call_s), "cap": _cap_hit(out.status)}
        if out.info["cap"]:
            out.status = f"{out.status} ({out.info['cap']} cap hit)"
        return out


_FATROP_EVALS = (
    "eval_hess_time",
    "eval_jac_time",
    "eval_grad_time",
    "eval_cv_time",
    "eval_obj_time",
)


def _time_split(plugin: str, info: dict, call_s: float) -> dict:
    """info plus where the solve's time went [s]: ``eval_s`` (function evaluations),
    ``solver_s`` (the rest: the solver's own work, and in process CasADi's interface
    around it), ``linear_algebra_s`` where the solver times it (FATROP's search
    direction, the Riccati factorization; sqpmethod's QP solves in process)."""
    out = dict(info)
    if plugin == "fatrop" and "time_total" in info:
        out["eval_s"] = float(sum(info.get(k, 0.0) for k in _FATROP_EVALS))
        out["solver_s"] = float(info["time_total"]) - out["eval_s"]
        out["linear_algebra_s"] = float(info["compute_sd_time"])
        return out
    if "eval_time" not in info:  # generated sqpmethod: no timers in its code
        return out
    out["eval_s"] = float(info["eval_time"])
    out["solver_s"] = float(info.get("time_total", call_s)) - out["eval_s"]
    if info.get("t_wall_QP") is not None:
        out["linear_algebra_s"] = float(info["t_wall_QP"])
    return out


# FATROP's return flags (fatrop::IpSolverReturnFlag, in order)
_FATROP_STATUS = (
    "Solve_Succeeded",
    "Maximum_Iterations_Exceeded",
    "Stop_At_Tiny_Step",
    "Solved_To_Acceptable_Level",
    "Infeasible_Problem_Detected",
    "Feasible_Point_Found",
    "Diverging_Iterates",
    "Error_In_Step_Computation",
    "Invalid_Option",
    "Internal_Error",
)


def _status_name(plugin: str, status) -> str:
    """IPOPT's and sqpmethod's status names; FATROP's flags under the same names."""
    if plugin == "fatrop":
        try:
            code = int(status)
        except (TypeError, ValueError):
            return str(status)
        return _FATROP_STATUS[code] if 0 <= code < len(_FATROP_STATUS) else f"fatrop flag {code}"
    return str(status)


def _cap_hit(status: str) -> str | None:
    """ "iteration" or "time" when the status says a cap stopped the solver."""
    if status.startswith("Maximum_Iterations_Exceeded"):
        return "iteration"
    if status.startswith(("Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded")):
        return "time"
    return None


class _FatropBackend(_NlpsolBackend):
    """FATROP with the released bounds that keep its structure (see
    :mod:`nmpc.fatrop_bounds`): no solver re-created inside a solve."""

    def __init__(self, ocp, options, codegen, codegen_options, gauss_newton: bool):
        super().__init__(ocp, "fatrop", options, codegen, codegen_options, "fatrop", gauss_newton)
        self._structure = StructureKeepingBounds(ocp)

    def _bounds(self, data: ProblemData) -> tuple:
        return self._structure.apply(data.lbx, data.ubx, data.lbg, data.ubg)


class _SqpBackend(_NlpsolBackend):
    def __init__(self, ocp, options, codegen, codegen_options, rti: bool):
        self.rti = rti
        super().__init__(
            ocp, "sqpmethod", options, codegen, codegen_options, "sqp-rti" if rti else "sqp"
        )

    def solve(self, data: ProblemData) -> RawSolution:
        out = super().solve(data)
        if self.rti and np.all(np.isfinite(out.w)):
            # one iteration by design: stopping at the iteration cap is the normal outcome
            if out.status.startswith(("Maximum_Iterations_Exceeded", "Solve_Succeeded")):
                out.success, out.status = True, "rti"
                out.info["cap"] = None
        return out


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
        while done < self.iterations:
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
            ok = bool(np.isfinite(viol) and viol <= FEAS_TOL and np.all(np.isfinite(w)))
            if not ok or step <= self.step_tol * max(1.0, float(np.max(np.abs(w)))):
                break
        return RawSolution(
            w=w,
            lam_g=out[1].copy(),
            lam_x=out[2].copy(),
            status="rti" if ok else f"qp failed (violation {viol:.2e})",
            success=ok,
            iterations=done,
            violation=float(out[5][0]),
            info={"qp_solves": qp_solves, "qp_iterations": qp_iterations},
        )


def make_backend(
    ocp: OCP,
    backend: str = "rti",
    codegen: bool = False,
    options: dict | None = None,
    codegen_options: dict | None = None,
) -> _Backend:
    """Build the named back end for ``ocp``.

    options (per back end):

    - ipopt: ``hessian`` ("exact" | "limited-memory"), ``tol`` (1e-8), ``max_iter``
      (200), ``max_wall_time`` [s] (none), ``warm_start`` (True), ``ipopt`` (raw IPOPT
      options, applied last);
    - fatrop: ``tol`` (1e-8), ``max_iter`` (200), ``warm_start`` (True: mu_init 1e-5,
      FATROP takes the shifted primal point only), ``hessian`` ("exact" |
      "gauss-newton": the least-squares cost's Hessian, no curvature of the rows;
      refused for a Lie-group state or a tracked output), ``fatrop`` (raw options);
    - sqp: ``rti`` (False), ``tol`` (primal and dual, 1e-8), ``max_iter`` (50; refused
      with ``rti``, which is one iteration);
    - rti: ``iterations``, ``qp_solver`` ("hpipm" | "qrqp" | ...), ``qp_options``,
      ``regularization``.

    A cap that stops a converged solver (``max_iter``, ``max_wall_time``) makes the
    solve fail with a status that says so (the controller then falls back); FATROP
    and sqpmethod have no time cap, so ``max_wall_time`` is refused for them.
    """
    opts = dict(options or {})
    if backend not in BACKENDS:
        raise ConfigurationError(
            f"unknown solver back end {backend!r}; valid: {', '.join(BACKENDS)}"
        )
    if backend != "ipopt" and "max_wall_time" in opts:
        raise ConfigurationError(
            f"back end {backend!r} has no time cap (max_wall_time is IPOPT's); cap its "
            f"iterations with max_iter"
        )
    build = {"ipopt": _ipopt, "fatrop": _fatrop, "sqp": _sqp, "rti": _rti}[backend]
    return build(ocp, opts, codegen, codegen_options)


_BASE = {"print_time": False}


def _ipopt(ocp: OCP, opts: dict, codegen: bool, codegen_options) -> _Backend:
    ipopt = {
        "print_level": 0,
        "sb": "yes",
        "tol": float(opts.pop("tol", 1e-8)),
        "max_iter": int(opts.pop("max_iter", 200)),
        "hessian_approximation": opts.pop("hessian", "exact"),
    }
    if "max_wall_time" in opts:
        ipopt["max_wall_time"] = float(opts.pop("max_wall_time"))
    if opts.pop("warm_start", True):
        ipopt.update(
            warm_start_init_point="yes",
            mu_init=1e-5,
            warm_start_bound_push=1e-6,
            warm_start_mult_bound_push=1e-6,
        )
    ipopt.update(opts.pop("ipopt", {}))
    _no_left(opts, "ipopt")
    return _NlpsolBackend(
        ocp, "ipopt", {**_BASE, "ipopt": ipopt}, codegen, codegen_options, "ipopt"
    )


def _fatrop(ocp: OCP, opts: dict, codegen: bool, codegen_options) -> _Backend:
    fatrop = {
        "print_level": 0,
        "tol": float(opts.pop("tol", 1e-8)),
        "max_iter": int(opts.pop("max_iter", 200)),
    }
    if opts.pop("warm_start", True):
        fatrop["mu_init"] = 1e-5
    hessian = opts.pop("hessian", "exact")
    if hessian not in ("exact", "gauss-newton"):
        raise ConfigurationError(
            f"fatrop hessian must be 'exact' or 'gauss-newton', got {hessian!r}"
        )
    fatrop.update(opts.pop("fatrop", {}))
    _no_left(opts, "fatrop")
    d = ocp.dims
    options = {
        **_BASE,
        # the stage sizes of the layout, given (not detected): FATROP's Riccati
        # linear algebra runs over exactly these N + 1 stages
        "structure_detection": "manual",
        "N": ocp.N,
        "nx": d.nx,
        "nu": d.nu,
        "ng": d.ng,
        "equality": [bool(lo == hi) for lo, hi in zip(ocp.lbg, ocp.ubg)],
        "fatrop": fatrop,
        "debug": False,
    }
    return _FatropBackend(ocp, options, codegen, codegen_options, hessian == "gauss-newton")


def _sqp(ocp: OCP, opts: dict, codegen: bool, codegen_options) -> _Backend:
    rti = bool(opts.pop("rti", False))
    if rti and "max_iter" in opts:
        raise ConfigurationError("sqp with rti=True runs one iteration: max_iter is refused")
    tol = float(opts.pop("tol", 1e-8))
    max_iter = 1 if rti else int(opts.pop("max_iter", 50))
    _no_left(opts, "sqp")
    sqp = {
        **_BASE,
        "qpsol": "qrqp",
        "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "max_iter": max_iter,
        "tol_pr": tol,
        "tol_du": tol,
        "error_on_fail": False,
    }
    return _SqpBackend(ocp, sqp, codegen, codegen_options, rti)


def _rti(ocp: OCP, opts: dict, codegen: bool, codegen_options) -> _Backend:
    iterations = int(opts.pop("iterations", 1))
    qp_solver = opts.pop("qp_solver", "hpipm")
    qp_options = opts.pop("qp_options", {})
    reg = float(opts.pop("regularization", 1e-9))
    eliminate = bool(opts.pop("eliminate_initial_state", True))
    lq_first = bool(opts.pop("lq_first", True))
    _no_left(opts, "rti")
    return _GaussNewtonRTI(
        ocp, iterations, qp_solver, qp_options, codegen, codegen_options, reg, eliminate, lq_first
    )


def _no_left(opts: dict, backend: str) -> None:
    if opts:
        raise ConfigurationError(
            f"unknown option(s) for back end {backend!r}: {', '.join(sorted(opts))}"
        )
