"""Solver back ends for an :class:`~nmpc.ocp.OCP`, chosen by name.

- ``ipopt``: interior point with the exact Hessian of the Lagrangian (the study's
  solver), or limited memory (``hessian="limited-memory"``). Warm starts re-enter with
  the previous primal-dual point, a small initial barrier parameter and
  ``warm_start_init_point``; a solve with no previous solution (the first, and any
  after a failure) starts from the reference window with zero multipliers.
- ``fatrop``: stage-structured interior point (Riccati-based), exact Hessian, given
  the OCP's stage sizes. It takes a primal start only: warm starts give it the
  shifted solution and a small initial barrier parameter.
- ``sqp``: CasADi ``sqpmethod``: exact Hessian with the ``qrqp`` QP solver, or the
  Gauss-Newton Hessian (``hessian="gauss-newton"``: the least-squares cost's, the
  gradient exact, so it converges to the same KKT points) with HPIPM's Riccati-based
  QP solver over the stages; with ``rti=True`` one SQP iteration per sample
  (real-time iteration).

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

import time
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from codegen.fastcall import FastCall

from .backend import FEAS_TOL, RawSolution, _Backend, _compile
from .errors import ConfigurationError
from .fatrop_bounds import StructureKeepingBounds
from .ocp import OCP
from .rti import _GaussNewtonRTI

if TYPE_CHECKING:
    from .controller import ProblemData

__all__ = ["BACKENDS", "RawSolution", "make_backend"]

BACKENDS = ("ipopt", "fatrop", "sqp", "rti")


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
    def __init__(self, ocp, options, codegen, codegen_options, rti: bool, gauss_newton: bool):
        self.rti = rti
        name = "sqp-rti" if rti else "sqp"
        super().__init__(ocp, "sqpmethod", options, codegen, codegen_options, name, gauss_newton)

    def solve(self, data: ProblemData) -> RawSolution:
        out = super().solve(data)
        if self.rti and np.all(np.isfinite(out.w)):
            # one iteration by design: stopping at the iteration cap is the normal outcome
            if out.status.startswith(("Maximum_Iterations_Exceeded", "Solve_Succeeded")):
                out.success, out.status = True, "rti"
                out.info["cap"] = None
        return out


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
      with ``rti``, which is one iteration), ``hessian`` ("exact": qrqp QPs |
      "gauss-newton": HPIPM QPs; refused as for fatrop);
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
    hessian = _hessian(opts, "fatrop")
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
    hessian = _hessian(opts, "sqp")
    _no_left(opts, "sqp")
    sqp = {
        **_BASE,
        **_sqp_qp(ocp, hessian),
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "max_iter": max_iter,
        "tol_pr": tol,
        "tol_du": tol,
        "error_on_fail": False,
    }
    return _SqpBackend(ocp, sqp, codegen, codegen_options, rti, hessian == "gauss-newton")


def _sqp_qp(ocp: OCP, hessian: str) -> dict:
    """sqpmethod's QP solver: with the exact Hessian qrqp (sparse, active set: the QPs
    need not be convex; HPIPM fails on 16 of 201 of the five-link's at N = 100), with
    the Gauss-Newton Hessian HPIPM given the stage sizes (the QPs are convex: a
    Riccati-based interior point over the stages)."""
    if hessian == "exact":
        qp = {"print_iter": False, "print_header": False, "error_on_fail": False}
        return {"qpsol": "qrqp", "qpsol_options": qp}
    d = ocp.dims
    qp = {
        "N": ocp.N,
        "nx": list(d.nx),
        "nu": list(d.nu),
        "ng": list(d.ng),
        "print_problem": False,
        "error_on_fail": False,
        # robust: the mode that solved every QP of the bench (speed failed 4 of the
        # cart-pole's 2,000 solves, speed_abs all)
        "hpipm": {"mode": "robust", "iter_max": 100},
    }
    return {"qpsol": "hpipm", "qpsol_options": qp}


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


def _hessian(opts: dict, backend: str) -> str:
    """The ``hessian`` option of fatrop and sqp, taken from opts and checked."""
    hessian = opts.pop("hessian", "exact")
    if hessian not in ("exact", "gauss-newton"):
        raise ConfigurationError(
            f"{backend} hessian must be 'exact' or 'gauss-newton', got {hessian!r}"
        )
    return hessian


def _no_left(opts: dict, backend: str) -> None:
    if opts:
        raise ConfigurationError(
            f"unknown option(s) for back end {backend!r}: {', '.join(sorted(opts))}"
        )
