"""What a generated nlpsol did in its last solve: iterations, status, timings.

CasADi's generated solvers keep their statistics in static memory that nothing
exports (and IPOPT's iteration count is not kept at all), so a generated solver
cannot say how many iterations it took or why it stopped. ``instrument`` adds to the
generated source a small record of the last solve, filled where the solver finishes
(IPOPT: an intermediate callback counts iterations and keeps the last residuals,
and the function evaluations in its callbacks are timed;
FATROP: its own statistics; sqpmethod: the exit branch of its main loop; a QP of
HPIPM inside a function: its status and iterations after each call, and the calls and
iterations counted since the library was loaded), and one exported function
``<name>_solver_stats(double* out)`` that copies it out. :class:`StatsReader` reads and
decodes it. Source that does not have the expected shape is left unchanged (then there
are no statistics, and nothing else changes).
"""

from __future__ import annotations

import ctypes
import re
from pathlib import Path

__all__ = ["instrument", "StatsReader", "decode", "IPOPT_STATUS", "STATS_SIZE"]

STATS_SIZE = 16
_RECORD = "static double fl_stats[16];\n"

IPOPT_STATUS = {
    0: "Solve_Succeeded",
    1: "Solved_To_Acceptable_Level",
    2: "Infeasible_Problem_Detected",
    3: "Search_Direction_Becomes_Too_Small",
    4: "Diverging_Iterates",
    5: "User_Requested_Stop",
    6: "Feasible_Point_Found",
    -1: "Maximum_Iterations_Exceeded",
    -2: "Restoration_Failed",
    -3: "Error_In_Step_Computation",
    -4: "Maximum_CpuTime_Exceeded",
    -5: "Maximum_WallTime_Exceeded",
    -10: "Not_Enough_Degrees_Of_Freedom",
    -11: "Invalid_Problem_Definition",
    -12: "Invalid_Option",
    -13: "Invalid_Number_Detected",
    -100: "Unrecoverable_Exception",
    -101: "NonIpopt_Exception_Thrown",
    -102: "Insufficient_Memory",
    -199: "Internal_Error",
}
_SQP_EXIT = {
    1: "Solve_Succeeded",
    2: "Maximum_Iterations_Exceeded",
    3: "Search_Direction_Becomes_Too_Small",
}
_FATROP_TIMES = (
    "time_total",
    "compute_sd_time",
    "eval_hess_time",
    "eval_jac_time",
    "eval_cv_time",
    "eval_grad_time",
    "eval_obj_time",
    "initialization_time",
    "duinf_time",
)

_IPOPT_CALLBACKS = ("f", "g", "grad_f", "jac_g", "hess_l")  # timed into fl_stats[8 + i]
_IPOPT_HELPERS = (
    _RECORD
    + r"""#include <time.h>
static double fl_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}
typedef int (*fl_eval_t)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
static int fl_timed(fl_eval_t f, const casadi_real** arg, casadi_real** res, casadi_int* iw,
    casadi_real* w, int slot) {
  double t0 = fl_now();
  int flag = f(arg, res, iw, w, 0);
  fl_stats[8 + slot] += fl_now() - t0;
  return flag;
}
static bool fl_ipopt_iterate(ipindex alg_mod, ipindex iter_count, ipnumber obj_value,
    ipnumber inf_pr, ipnumber inf_du, ipnumber mu, ipnumber d_norm, ipnumber reg_size,
    ipnumber alpha_du, ipnumber alpha_pr, ipindex ls_trials, UserDataPtr user_data) {
  fl_stats[1] = iter_count; fl_stats[4] = inf_pr; fl_stats[5] = inf_du; fl_stats[6] = mu;
  return 1;
}
static void fl_ipopt_start(void) {
  int i;
  for (i = 0; i < 16; ++i) fl_stats[i] = 0;
  fl_stats[1] = -1;
  fl_stats[7] = fl_now();
}
static void fl_ipopt_record(const struct casadi_ipopt_data* d) {
  fl_stats[0] = 1; fl_stats[2] = d->status; fl_stats[3] = d->success;
  fl_stats[7] = fl_now() - fl_stats[7];
}
"""
)
_FATROP_HELPERS = (
    _RECORD
    + "static void fl_fatrop_record(const struct casadi_fatrop_data* d) {\n"
    + "  fl_stats[0] = 2; fl_stats[1] = d->stats.iterations_count;\n"
    + "  fl_stats[2] = d->return_status; fl_stats[3] = d->success;\n"
    + "".join(f"  fl_stats[{4 + i}] = d->stats.{f};\n" for i, f in enumerate(_FATROP_TIMES))
    + "}\n"
)
_SQP_HELPERS = (
    _RECORD
    + "static void fl_sqp_record(casadi_int iter, int exit_kind) {\n"
    + "  fl_stats[0] = 3; fl_stats[1] = iter; fl_stats[2] = exit_kind;\n"
    + "  fl_stats[3] = exit_kind == 1;\n"
    + "}\n"
)

_HPIPM_CALL = "  casadi_hpipm_solve(&d, arg, res, iw, w);\n"
_HPIPM_RECORD = (
    "  fl_stats[0] = 4; fl_stats[1] = d.iter_count; fl_stats[2] = d.return_status;\n"
    "  fl_stats[3] = d.return_status == 0; fl_stats[4] += 1; fl_stats[5] += d.iter_count;\n"
)


def _export(name: str) -> str:
    return (
        f"\nCASADI_SYMBOL_EXPORT int {name}_solver_stats(double* out) {{\n"
        "  int i;\n  for (i = 0; i < 16; ++i) out[i] = fl_stats[i];\n  return 16;\n}\n"
    )


def _once(source: str, old: str, new: str) -> str | None:
    return source.replace(old, new) if source.count(old) >= 1 else None


_CALL = re.compile(r"if \((casadi_f\d+)\(d->arg, d->res, d->iw, d->w, 0\)\) return false;")


def _ipopt(source: str) -> str | None:
    anchor = "int casadi_ipopt_init_mem("
    if source.count(anchor) != 1 or source.count("  casadi_ipopt_presolve(d);\n") != 1:
        return None
    out = source.replace(anchor, _IPOPT_HELPERS + anchor)
    out = out.replace(
        "  casadi_ipopt_presolve(d);\n",
        "  fl_ipopt_start();\n  casadi_ipopt_presolve(d);\n"
        "  SetIntermediateCallback(d->ipopt, fl_ipopt_iterate);\n",
    )
    # time the evaluations in IPOPT's callbacks (one function call each)
    for slot, name in enumerate(_IPOPT_CALLBACKS):
        head = f"bool casadi_nlp_{name}0("
        if name == "hess_l" and head not in out:
            continue  # limited-memory Hessian: no Hessian callback
        start = out.find(head)
        if start < 0 or out.count(head) != 1:
            return None
        end = out.index("\n}\n", start)
        body, n = _CALL.subn(
            lambda m, slot=slot: (
                f"if (fl_timed({m.group(1)}, d->arg, d->res, d->iw, d->w, {slot})) return false;"
            ),
            out[start:end],
        )
        if n != 1:
            return None
        out = out[:start] + body + out[end:]
    return _once(
        out, "  casadi_ipopt_solve(d);\n", "  casadi_ipopt_solve(d);\n  fl_ipopt_record(d);\n"
    )


def _fatrop(source: str) -> str | None:
    anchor = "int casadi_fatrop_init_mem("
    if source.count(anchor) != 1:
        return None
    out = source.replace(anchor, _FATROP_HELPERS + anchor)
    return _once(
        out,
        "  casadi_fatrop_solve(d);\n",
        "  fl_stats[0] = 0;\n  casadi_fatrop_solve(d);\n  fl_fatrop_record(d);\n",
    )


_SQP_BREAKS = (
    (re.compile(r"if \((iter_count >= \d+ && pr_inf < [^;]*?)\) break;"), 1),
    (re.compile(r"if \((iter_count >= \d+)\) break;"), 2),
    (
        re.compile(
            r"if \((iter_count >= \d+ && iter_count >= \d+ && dx_norminf <= [^;]*?)\) break;"
        ),
        3,
    ),
)


def _sqp(source: str) -> str | None:
    anchor = "struct casadi_sqpmethod_data* d=&"
    if anchor not in source:
        return None
    out = source
    for pattern, kind in _SQP_BREAKS:
        out, n = pattern.subn(
            lambda m, kind=kind: (
                f"if ({m.group(1)}) {{ fl_sqp_record(iter_count, {kind}); break; }}"
            ),
            out,
        )
        if n == 0:
            return None
    start = re.compile(r"^(  struct casadi_sqpmethod_data\* d=&casadi_f\d+_mem\[mem\];\n)", re.M)
    out, n = start.subn(lambda m: m.group(1) + "  fl_stats[0] = 0;\n", out)
    first = re.search(r"^static int casadi_f\d+\(", out, re.MULTILINE)
    if first is None or n == 0:
        return None
    return out[: first.start()] + _SQP_HELPERS + out[first.start() :]


def _hpipm(source: str) -> str | None:
    """The record after every HPIPM call (before the failure check that returns)."""
    first = re.search(r"^static int casadi_f\d+\(", source, re.MULTILINE)
    if first is None:
        return None
    out = source.replace(_HPIPM_CALL, _HPIPM_CALL + _HPIPM_RECORD)
    return out[: first.start()] + _RECORD + out[first.start() :]


def instrument(source: str, name: str) -> tuple[str, str | None]:
    """(source with the statistics record and ``<name>_solver_stats``, solver kind),
    or (source unchanged, None) when it holds no solver this knows."""
    patches = (("ipopt", _ipopt), ("fatrop", _fatrop), ("sqpmethod", _sqp), ("hpipm", _hpipm))
    for kind, patch in patches:
        marker = {
            "ipopt": "casadi_ipopt_solve(",
            "fatrop": "casadi_fatrop_solve(",
            "sqpmethod": "casadi_sqpmethod_data",
            "hpipm": _HPIPM_CALL,
        }[kind]
        if marker in source:
            out = patch(source)
            if out is not None:
                return out + _export(name), kind
            return source, None
    return source, None


class StatsReader:
    """Reads the last solve's statistics of an instrumented library (loaded once).

    A call returns None when nothing is recorded (no solve yet, or the last one ended
    before its solver did). Keys: ``solver``, ``iterations``, ``return_status``
    (IPOPT's and sqpmethod's names, FATROP's number), ``success``; IPOPT also
    ``inf_pr``, ``inf_du``, ``mu`` of the last iterate, ``time_total`` [s] of the
    solve and ``eval_time`` [s] of the function evaluations in it (``eval_<name>_time``
    per callback: f, g, grad_f, jac_g, hess_l); FATROP its own timings [s]
    (``time_total``, ``compute_sd_time`` (the search direction: its Riccati linear
    algebra), ``eval_hess_time``, ...); HPIPM (a QP inside a function, called or not
    on each evaluation) the last call's and ``calls``, ``total_iterations`` since the
    library was loaded.
    """

    def __init__(self, library: Path, name: str):
        self._fn = getattr(ctypes.CDLL(str(library)), f"{name}_solver_stats")
        self._fn.restype = ctypes.c_int
        self._buf = (ctypes.c_double * STATS_SIZE)()

    def __call__(self) -> dict | None:
        self._fn(self._buf)
        return decode(list(self._buf))


def decode(v: list) -> dict | None:
    """The statistics dict of a raw record (see :class:`StatsReader`)."""
    kind = {1: "ipopt", 2: "fatrop", 3: "sqpmethod", 4: "hpipm"}.get(int(v[0]))
    if kind is None:
        return None  # no solve yet
    out = {"solver": kind, "iterations": int(v[1]), "success": bool(v[3])}
    if kind == "ipopt":
        out["return_status"] = IPOPT_STATUS.get(int(v[2]), f"status {int(v[2])}")
        out.update(inf_pr=v[4], inf_du=v[5], mu=v[6], time_total=v[7])
        out.update({f"eval_{name}_time": v[8 + i] for i, name in enumerate(_IPOPT_CALLBACKS)})
        out["eval_time"] = float(sum(v[8 : 8 + len(_IPOPT_CALLBACKS)]))
    elif kind == "hpipm":  # the last call's figures, and the counts since loading
        out.update(return_status=int(v[2]), calls=int(v[4]), total_iterations=int(v[5]))
    elif kind == "fatrop":
        out["return_status"] = int(v[2])
        out.update({f: v[4 + i] for i, f in enumerate(_FATROP_TIMES)})
    else:
        out["return_status"] = _SQP_EXIT.get(int(v[2]), "unknown")
    return out
