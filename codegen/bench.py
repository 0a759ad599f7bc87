"""Benchmark machinery: timing loops, per-evaluation times without Python overhead,
JSON rows and their table. The problems to measure come from the caller."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np

from .compile import CompiledFunction, compile_solver
from .harness import time_in_c

__all__ = ["time_python", "time_casadi_vm", "time_generated", "format_rows", "PERIOD_MS"]

PERIOD_MS = 5.0  # [ms] the control period every solve time is compared with


def time_python(fn: Callable[[], object], repeats: int = 2000, warmup: int = 50) -> dict:
    """Median / p95 wall time [us] of fn() called from Python (call overhead included)."""
    for _ in range(warmup):
        fn()
    t = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        fn()
        t[i] = time.perf_counter() - t0
    t *= 1e6
    return {"us_median": float(np.median(t)), "us_p95": float(np.percentile(t, 95))}


def time_casadi_vm(fun: ca.Function, args: Sequence, batch: int = 2000, repeats: int = 15) -> dict:
    """Per-evaluation time [us] of fun in CasADi's virtual machine, Python overhead
    removed: ``fun.map(batch)`` is called once per repeat and the time divided."""
    mapped = fun.map(batch)
    batched = [np.repeat(np.asarray(a, float).reshape(-1, 1), batch, axis=1) for a in args]
    mapped(*batched)
    t = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        mapped(*batched)
        t[i] = (time.perf_counter() - t0) / batch
    t *= 1e6
    return {"us_median": float(np.median(t)), "us_p95": float(np.percentile(t, 95))}


def time_generated(
    fun: ca.Function, args: Sequence, repeats: int = 2000, opt_level: str = "-O2"
) -> tuple[dict, CompiledFunction]:
    """Per-call time [us] of fun as generated C, from the C harness."""
    compiled = compile_solver(fun, opt_level=opt_level)
    return time_in_c(compiled, args, repeats=repeats), compiled


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def format_rows(rows: Sequence[dict], keys: Sequence[str]) -> str:
    """Markdown table of the rows' values under ``keys``."""
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for row in rows:
        lines.append("| " + " | ".join(_cell(row.get(k)) for k in keys) + " |")
    return "\n".join(lines)
