"""The problems ``fivelink bench`` measures, in one run.

- Solve rows: the five-link TT-NMPC tracking the 0.05 m up gait (ΔT = 5 ms, the study's
  formulation: Q = Q_term = I, R = I, eq 14 bounds, no contact constraints) over one
  whole step against the true walker, for every back end in process and generated as
  C, N = 10, 30, 50, 100 (``--quick``: N = 10, generated: rti, ipopt, fatrop, sqp-gn); the
  default controller of the commands (Gauss-Newton RTI, generated, with the
  friction-cone constraints); the cart-pole R-NMPC of Table I (N = 200; every back end
  in process and generated; ``--quick``: generated rti only). The converged solvers
  (ipopt, fatrop, fatrop-gn: FATROP with the Gauss-Newton Hessian, sqp, sqp-gn:
  Gauss-Newton SQP with HPIPM) stop at KKT tolerance
  ``CONVERGED_TOL``. Per-step solve time (median, p95, max, from Python), iterations,
  the closed loop's tracking error (a faster but worse controller shows as such), C
  size and compile time, the time of one call of the generated solver measured by the
  C harness (no Python overhead),
  and where a converged solver's time goes (medians per step: function evaluations,
  the solver's own work, its linear algebra where it times it).
- Plan rows (:mod:`.plan_bench`): the step plans and late reveals of a real-time climb
  on fixed cases, their wall time against the climb's deadlines.
- Eval rows: one evaluation of f(x, u) (stance-constrained dynamics) and of its
  Jacobian: generated C (C harness), CasADi's virtual machine (mapped, so without the
  per-call Python overhead), and Pinocchio's numerical algorithms from Python
  (forward dynamics with the contact KKT solve; ABA and its analytical derivatives).
"""

from __future__ import annotations

import sys
import time
import warnings

import casadi as ca
import numpy as np
import pinocchio as pin

import nmpc
from codegen.bench import PERIOD_MS, format_rows, time_casadi_vm, time_generated, time_python
from codegen.harness import time_in_c

from ..gaits.library import default_library
from ..robot.model import default_walker
from . import cartpole as cps
from .plan_bench import PLAN_KEYS, plan_rows
from .track import TrackConfig, track

__all__ = ["run", "BACKEND_CASES"]

CONVERGED_TOL = 1e-6  # KKT tolerance of the converged rows (the definition of the targets)
GENERATED_QUICK = ("rti", "ipopt", "fatrop", "sqp-gn")  # back ends ``--quick`` also generates

# name in the rows -> (back end, solver options)
BACKEND_CASES = {
    "rti": ("rti", {}),
    "sqp-rti": ("sqp", {"rti": True}),
    "sqp": ("sqp", {"tol": CONVERGED_TOL}),
    # the exact Hessian, as the study
    "fatrop": ("fatrop", {"tol": CONVERGED_TOL}),
    # the same KKT points (exact gradient) with the least-squares cost's Hessian:
    # cheaper iterations, no curvature of the rows
    "fatrop-gn": ("fatrop", {"tol": CONVERGED_TOL, "hessian": "gauss-newton"}),
    "ipopt": ("ipopt", {"tol": CONVERGED_TOL}),
    # the same KKT points (exact gradient) by Gauss-Newton SQP, its convex QPs solved
    # by HPIPM over the stages
    "sqp-gn": ("sqp", {"tol": CONVERGED_TOL, "hessian": "gauss-newton"}),
}
SOLVE_KEYS = [
    "kind",
    "system",
    "N",
    "backend",
    "generated",
    "default",
    "solve_ms_median",
    "solve_ms_p95",
    "solve_ms_max",
    "c_harness_us_median",
    "iters_median",
    "hpipm_share",
    "hpipm_iters_median",
    "hpipm_iters_median_used",
    "eval_ms_median",
    "solver_ms_median",
    "linear_algebra_ms_median",
    "pos_err_rms",
    "failed_solves",
    "compile_s",
    "c_bytes",
    "period_ratio",
    "speedup_vs_ipopt",
]
_RUN_KEYS = (
    "solve_ms_median",
    "solve_ms_p95",
    "solve_ms_max",
    "iters_median",
    "pos_err_rms",
    "failed_solves",
)
"""the closed loop's figures every solve row carries"""
EVAL_KEYS = ["kind", "function", "backend", "eval_us_median", "eval_us_p95"]


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _compile_figures(ctl) -> dict:
    info = ctl.backend.compile_info
    if not info:
        return {"compile_s": None, "c_bytes": None}
    return {
        "compile_s": float(sum(c.compile_s for c in info)),
        "c_bytes": int(sum(c.source_bytes for c in info)),
    }


def _time_split(results) -> dict:
    """Medians over the steps [ms] of where a converged solver's time went (the back
    end's ``eval_s``, ``solver_s``, ``linear_algebra_s``; None where not reported)."""
    out = {}
    for key in ("eval", "solver", "linear_algebra"):
        vals = [r.info.get(f"{key}_s") for r in results if r.info]
        vals = [v for v in vals if v is not None]
        out[f"{key}_ms_median"] = float(np.median(vals)) * 1e3 if vals else None
    return out


def _replayed_data(ctl, states: np.ndarray, k: int):
    """The problem data of sample k as the run saw it: the controller replayed from a
    cold start through the run's states up to k, so its warm start is the run's (not
    the last solution of the whole run)."""
    ctl.reset()
    for j in range(k):
        ctl.step(states[:, j], j)
    return ctl.problem_data(states[:, k], k)


def _harness_us(ctl, states: np.ndarray, k: int) -> float | None:
    """One call of the generated solver timed from C: at sample k of a run whose states
    are ``states`` (nx, T+1) with the run's own warm start, or at one state (nx,) with
    the controller's current warm start."""
    if not ctl.generated:
        return None
    states = np.asarray(states, float)
    if states.ndim == 1:
        data = ctl.problem_data(states, k)
    else:
        data = _replayed_data(ctl, states, k)
    compiled = ctl.backend.compile_info[0]
    args = [data.w0, data.p, data.lbx, data.ubx, data.lbg, data.ubg]
    if ctl.backend_name != "rti":  # a whole nlpsol: x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0
        zeros_x, zeros_g = np.zeros(ctl.ocp.n_w), np.zeros(ctl.ocp.n_g)
        args += [
            zeros_x if data.lam_x0 is None else data.lam_x0,
            zeros_g if data.lam_g0 is None else data.lam_g0,
        ]
        args = [np.where(np.isinf(a), np.sign(a) * 1e20, a) for a in args]
    timing = time_in_c(compiled, args, warmup=5, repeats=50)
    if timing["flag"] != 0:  # the generated code reported an error: no figure
        flag = timing["flag"]
        warnings.warn(f"the generated {ctl.backend_name} solver returned flag {flag}", stacklevel=2)
        return None
    return timing["us_median"]


def _walker_row(N: int, name: str, generated: bool, default: bool = False) -> dict:
    backend, options = BACKEND_CASES[name]
    cfg = TrackConfig(
        height=0.05,
        direction="up",
        N=N,
        backend=backend,
        codegen=generated,
        contact_constraints=default,
        solver_options=options,
    )
    t0 = time.perf_counter()
    result = track(cfg)
    ctl, m = result.controller, result.metrics
    row = {
        "kind": "solve",
        "system": "fivelink",
        "N": N,
        "backend": name,
        "generated": ctl.generated,
        "default": default,
        "formulation": "default" if default else "study",
        **{k: m[k] for k in (*_RUN_KEYS, "vel_err_rms", "touchdown_error_m")},
        **_compile_figures(ctl),
        **_time_split(result.sim.results),
        "wall_s": time.perf_counter() - t0,
    }
    row["hpipm_share"] = _hpipm_share(result.sim.results)
    row.update(_hpipm_iterations(result.sim.results))
    k_mid = result.u_ref.shape[1] // 2
    row["c_harness_us_median"] = _harness_us(ctl, result.sim.x, k_mid)
    return row


def _hpipm_iterations(results) -> dict:
    """HPIPM's iterations per step, median over every step (0 where the LQ step did)
    and over the steps that called it; None for the other back ends or when a
    library does not record them."""
    its = [r.info.get("qp_iterations") for r in results if r.info and "qp_solves" in r.info]
    if not its or any(n is None for n in its):
        return {"hpipm_iters_median": None, "hpipm_iters_median_used": None}
    used = [n for n in its if n > 0]
    return {
        "hpipm_iters_median": float(np.median(its)),
        "hpipm_iters_median_used": float(np.median(used)) if used else None,
    }


def _hpipm_share(results) -> float | None:
    """Fraction of the steps whose real-time iteration needed HPIPM (the rest took the
    LQ step); None for the other back ends."""
    used = [r.info.get("qp_solves") for r in results if r.info and "qp_solves" in r.info]
    return float(np.mean([u > 0 for u in used])) if used else None


def _cartpole_row(name: str, generated: bool, steps: int) -> dict:
    backend, options = BACKEND_CASES[name]
    p = cps.TABLE_I
    ex_ = cps.EXAMPLES[1]
    t0 = time.perf_counter()
    setting = cps.CartPoleSetting(backend=backend, codegen=generated, solver_options=options)
    ctl = cps.regulator(setting)
    plant = cps.plant()
    sim = nmpc.simulate(ctl, plant, ex_["x0"], steps)
    ref = np.repeat(ex_["x_set"][:, None], sim.x.shape[1], axis=1)
    m = nmpc.tracking_metrics(sim, ref, {"pos": slice(0, 2)}).as_dict()
    row = {
        "kind": "solve",
        "system": "cartpole",
        "N": p["N"],
        "backend": name,
        "generated": ctl.generated,
        "default": name == "rti" and generated,
        **{k: m[k] for k in _RUN_KEYS},
        **_compile_figures(ctl),
        **_time_split(sim.results),
        "wall_s": time.perf_counter() - t0,
    }
    row["hpipm_share"] = _hpipm_share(sim.results)
    row.update(_hpipm_iterations(sim.results))
    row["c_harness_us_median"] = _harness_us(ctl, sim.x, min(200, steps - 1))
    return row


def eval_rows(walker) -> list[dict]:
    """One evaluation of f and of its Jacobian: generated C, CasADi VM, Pinocchio."""
    gait = default_library().get(0.05, "up")
    x, u = gait.x[:, 5], gait.u[:, 5]
    xs, us = ca.SX.sym("x", 14), ca.SX.sym("u", 4)
    f = ca.Function("f_eval", [xs, us], [walker.f(xs, us)])
    jac_f = ca.Function("jac_f_eval", [xs, us], [ca.jacobian(walker.f(xs, us), ca.vertcat(xs, us))])
    rows = []
    for name, fun in (("f", f), ("jac_f", jac_f)):
        gen, _ = time_generated(fun, [x, u], repeats=5000)
        vm = time_casadi_vm(fun, [x, u])
        rows.append(
            {
                "kind": "eval",
                "function": name,
                "backend": "generated",
                "eval_us_median": gen["us_median"],
                "eval_us_p95": gen["us_p95"],
            }
        )
        rows.append(
            {
                "kind": "eval",
                "function": name,
                "backend": "casadi",
                "eval_us_median": vm["us_median"],
                "eval_us_p95": vm["us_p95"],
            }
        )
    model, data = walker.pin_model, walker.pin_model.createData()
    q_pin, v_pin = np.zeros(7), np.zeros(7)
    q_pin[walker.perm], v_pin[walker.perm] = x[:7], x[7:]
    tau = np.zeros(7)
    tau[walker.perm] = walker.B @ u
    fid = model.getFrameId(walker.stance_frame)

    def constrained():
        pin.computeJointJacobians(model, data, q_pin)
        pin.forwardKinematics(model, data, q_pin, v_pin, np.zeros(7))
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
        drift = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear[
            [0, 2]
        ]
        return pin.forwardDynamics(model, data, q_pin, v_pin, tau, J, drift)

    for name, fn, fun_name in (
        ("pinocchio (contact KKT)", constrained, "f"),
        ("pinocchio (aba, no contact)", lambda: pin.aba(model, data, q_pin, v_pin, tau), "f"),
        (
            "pinocchio (aba derivatives, no contact)",
            lambda: pin.computeABADerivatives(model, data, q_pin, v_pin, tau),
            "jac_f",
        ),
    ):
        t = time_python(fn)
        rows.append(
            {
                "kind": "eval",
                "function": fun_name,
                "backend": name,
                "eval_us_median": t["us_median"],
                "eval_us_p95": t["us_p95"],
            }
        )
    return rows


def _attempt(rows: list, what: dict, make, on_row) -> None:
    """Append the row ``make()`` builds, or, if it raises, a row with ``what`` and the
    reason (the other rows go on); then hand the rows so far to ``on_row``."""
    try:
        made = make()
        rows.extend(made if isinstance(made, list) else [made])
    except Exception as err:  # a failed row must not lose the others
        reason = (
            f"{type(err).__name__}: {str(err).strip().splitlines()[0] if str(err).strip() else ''}"
        )
        _log(f"  failed: {reason}")
        rows.append({**what, "failure": reason[:300]})
    if on_row is not None:
        on_row(rows)


def run(quick: bool = False, on_row=None) -> tuple[list[dict], dict]:
    """All rows, and the headline figures. ``on_row(rows)`` is called after every row
    (the command writes its JSON there, so an interrupted run keeps what it did); a row
    that fails is kept with its ``failure`` and the run goes on."""
    walker = default_walker()
    rows = []
    horizons = (10,) if quick else (10, 30, 50, 100)
    for N in horizons:
        for name in BACKEND_CASES:
            for generated in (False, True):
                if generated and quick and name not in GENERATED_QUICK:
                    continue
                _log(f"five-link N = {N}: {name}{' (generated C)' if generated else ''}")
                what = {
                    "kind": "solve",
                    "system": "fivelink",
                    "N": N,
                    "backend": name,
                    "generated": generated,
                    "default": False,
                }
                _attempt(
                    rows, what, lambda N=N, name=name, g=generated: _walker_row(N, name, g), on_row
                )
    _log("five-link N = 10: the default controller")
    what = {
        "kind": "solve",
        "system": "fivelink",
        "N": 10,
        "backend": "rti",
        "generated": None,
        "default": True,
    }
    _attempt(rows, what, lambda: _walker_row(10, "rti", None, default=True), on_row)
    steps = 400 if quick else 2000
    for name in BACKEND_CASES:
        for generated in (False, True):
            if generated and quick and name != "rti":
                continue
            _log(f"cart-pole N = 200: {name}{' (generated C)' if generated else ''}")
            what = {
                "kind": "solve",
                "system": "cartpole",
                "N": 200,
                "backend": name,
                "generated": generated,
                "default": name == "rti" and generated,
            }
            _attempt(
                rows, what, lambda name=name, g=generated: _cartpole_row(name, g, steps), on_row
            )
    _log("evaluations of f and its Jacobian")
    _attempt(rows, {"kind": "eval", "function": "all"}, lambda: eval_rows(walker), on_row)
    _log("the plans of a real-time climb")
    _attempt(rows, {"kind": "plan", "plan": "all"}, plan_rows, on_row)
    _log("the same plans, their NLPs from generated C (compiled once into the cache)")
    what = {"kind": "plan", "plan": "all", "generated": True}
    _attempt(rows, what, lambda: plan_rows(generated=True), on_row)
    done = [r for r in rows if "failure" not in r]
    metrics = _metrics(done)
    if on_row is not None:
        on_row(rows, metrics)
    return rows, metrics


def _metrics(rows: list[dict]) -> dict:
    """period ratios and speed-ups on the rows, and the headline and target figures
    (those the rows that completed allow)."""
    base = {
        (r["system"], r["N"]): r["solve_ms_median"]
        for r in rows
        if r["kind"] == "solve" and r["backend"] == "ipopt" and not r["generated"]
    }
    for r in rows:
        if r["kind"] == "solve":
            r["period_ratio"] = r["solve_ms_median"] / PERIOD_MS
            b = base.get((r["system"], r["N"]))
            r["speedup_vs_ipopt"] = b / r["solve_ms_median"] if b else None
    try:
        headline = _headline(rows)
    except (StopIteration, KeyError, ValueError):  # a row it needs failed
        headline = {}
    return {**headline, **_targets(rows)}


def _targets(rows: list[dict]) -> dict:
    """The figures the converged solvers are held to, from this run: generated solve
    time [ms] and speed-up over the same solver in process (five-link N = 10, 100;
    cart-pole N = 200), the largest generated nlpsol C [bytes] and compile time [s] at
    N <= 100, and per back end the ratio of its C at N = 100 to N = 10."""
    solve = {
        (r["system"], r["N"], r["backend"], r["generated"]): r
        for r in rows
        if r["kind"] == "solve" and not r["default"]
    }
    out = {}
    for system, N in (("fivelink", 10), ("fivelink", 100), ("cartpole", 200)):
        for name in ("fatrop", "fatrop-gn", "ipopt", "sqp", "sqp-gn"):
            gen, inp = solve.get((system, N, name, True)), solve.get((system, N, name, False))
            if gen is None:
                continue
            out[f"{system}_N{N}_{name}_C_ms"] = gen["solve_ms_median"]
            if inp is not None:
                out[f"{system}_N{N}_{name}_speedup"] = (
                    inp["solve_ms_median"] / gen["solve_ms_median"]
                )
    nlpsol = [
        r
        for (system, N, name, gen), r in solve.items()
        if gen and system == "fivelink" and name != "rti" and N <= 100 and r["c_bytes"]
    ]
    if nlpsol:
        out["nlpsol_c_bytes_max"] = max(r["c_bytes"] for r in nlpsol)
        out["nlpsol_compile_s_max"] = max(r["compile_s"] for r in nlpsol)
    for name in BACKEND_CASES:
        a, b = solve.get(("fivelink", 10, name, True)), solve.get(("fivelink", 100, name, True))
        if a and b and a["c_bytes"] and b["c_bytes"]:
            out[f"c_bytes_ratio_N100_N10_{name}"] = b["c_bytes"] / a["c_bytes"]
    return out


def _headline(rows: list[dict]) -> dict:
    walker = [r for r in rows if r["kind"] == "solve" and r["system"] == "fivelink"]
    default = next(r for r in walker if r["default"])
    n10 = [r for r in walker if r["N"] == 10 and not r["default"]]
    fastest = min(n10, key=lambda r: r["solve_ms_median"])
    out = {
        "default_solve_ms_median": default["solve_ms_median"],
        "default_c_harness_us_median": default["c_harness_us_median"],
        "fastest_backend_N10": f"{fastest['backend']}{' (C)' if fastest['generated'] else ''}",
        "fastest_solve_ms_median_N10": fastest["solve_ms_median"],
    }
    n100 = [r for r in walker if r["N"] == 100]
    if n100:
        best = min(n100, key=lambda r: r["solve_ms_median"])
        out["best_solve_ms_median_N100"] = best["solve_ms_median"]
        out["best_backend_N100"] = best["backend"]
    evals = {
        (r["function"], r["backend"]): r["eval_us_median"] for r in rows if r["kind"] == "eval"
    }
    for fn in ("f", "jac_f"):
        out[f"{fn}_generated_vs_casadi"] = evals[(fn, "casadi")] / evals[(fn, "generated")]
    out["f_generated_vs_pinocchio_kkt"] = (
        evals[("f", "generated")] / evals[("f", "pinocchio (contact KKT)")]
    )
    out["jac_f_generated_vs_pinocchio_aba_derivatives"] = (
        evals[("jac_f", "generated")] / evals[("jac_f", "pinocchio (aba derivatives, no contact)")]
    )
    return out


def print_tables(rows: list[dict], metrics: dict) -> None:
    failed = [r for r in rows if "failure" in r]
    rows = [r for r in rows if "failure" not in r]
    print(format_rows([r for r in rows if r["kind"] == "solve"], SOLVE_KEYS))
    print()
    print(format_rows([r for r in rows if r["kind"] == "eval"], EVAL_KEYS))
    print()
    print(format_rows([r for r in rows if r["kind"] == "plan"], PLAN_KEYS))
    print()
    for k, v in metrics.items():
        print(f"{k}: {v:.4g}" if isinstance(v, float) else f"{k}: {v}")
    for r in failed:
        keys = ("system", "N", "backend", "generated", "plan")
        what = ", ".join(f"{k} {r[k]}" for k in keys if k in r)
        print(f"failed row ({what}): {r['failure']}")
