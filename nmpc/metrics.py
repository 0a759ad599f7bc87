"""Tracking metrics of a closed-loop run (keys as in the project's JSON format)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .closed_loop import SimulationResult

__all__ = ["TrackingMetrics", "tracking_metrics", "bound_violation", "error_stats"]


@dataclass
class TrackingMetrics:
    """Errors per state group, bound violations, solve times, failures.

    ``errors[group]`` holds ``rms``, ``max`` (of the per-sample 2-norm of the group's
    error, over the run) and ``spectral`` (largest singular value of the group's
    error matrix, rows = states, columns = samples: the study's kind of figure).
    """

    errors: dict = field(default_factory=dict)
    max_bound_violation: float = 0.0  # largest amount any state or input left its bounds
    solve_ms_median: float = float("nan")  # [ms]
    solve_ms_p95: float = float("nan")  # [ms]
    solve_ms_max: float = float("nan")  # [ms]
    iters_median: float = float("nan")
    failed_solves: int = 0
    final_error: float = float("nan")  # 2-norm of the last state's error
    final_state: list = field(default_factory=list)

    def as_dict(self) -> dict:
        """Flat dict: ``<group>_err_rms``, ``<group>_err_max``, ``<group>_err_spectral``."""
        out = {k: v for k, v in asdict(self).items() if k != "errors"}
        for group, stats in self.errors.items():
            for name, value in stats.items():
                out[f"{group}_err_{name}"] = value
        return out


def error_stats(err: np.ndarray) -> dict:
    """rms, max of the per-column 2-norm, and the spectral norm of err (n, T)."""
    if err.size == 0:
        return {"rms": float("nan"), "max": float("nan"), "spectral": float("nan")}
    norms = np.linalg.norm(err, axis=0)
    return {
        "rms": float(np.sqrt(np.mean(norms**2))),
        "max": float(np.max(norms)),
        "spectral": float(np.linalg.norm(err, 2)),
    }


def bound_violation(values: np.ndarray, lo, hi) -> float:
    """Largest amount by which any entry of values (n, T) leaves [lo, hi] (0 if none)."""
    if values.size == 0:
        return 0.0
    lo = np.asarray(lo, float).reshape(-1, 1)
    hi = np.asarray(hi, float).reshape(-1, 1)
    return float(max(np.max(lo - values, initial=0.0), np.max(values - hi, initial=0.0), 0.0))


def tracking_metrics(
    sim: SimulationResult,
    x_ref: np.ndarray,
    groups: dict[str, slice | list[int]],
    x_bounds=None,
    u_bounds=None,
) -> TrackingMetrics:
    """Metrics of ``sim`` against x_ref (nx, >= T+1 columns; the first T+1 are used).

    groups: name -> state indices (e.g. {"pos": slice(0, 7), "vel": slice(7, 14)}).
    x_bounds, u_bounds: (lo, hi) pairs; the violation is measured on the plant states
    and on the inputs that reached the plant.
    """
    n = sim.x.shape[1]
    ref = np.asarray(x_ref, float)[:, :n]
    err = sim.x - ref
    metrics = TrackingMetrics()
    metrics.errors = {name: error_stats(err[idx]) for name, idx in groups.items()}
    viol = 0.0
    if x_bounds is not None:
        viol = max(viol, bound_violation(sim.x, *x_bounds))
    if u_bounds is not None:
        viol = max(viol, bound_violation(sim.u, *u_bounds))
    metrics.max_bound_violation = viol
    times = np.array([r.solve_time for r in sim.results]) * 1e3
    if times.size:
        metrics.solve_ms_median = float(np.median(times))
        metrics.solve_ms_p95 = float(np.percentile(times, 95))
        metrics.solve_ms_max = float(np.max(times))
        iters = [r.iterations for r in sim.results if r.iterations >= 0]
        metrics.iters_median = float(np.median(iters)) if iters else float("nan")
    metrics.failed_solves = int(sum(not r.success for r in sim.results))
    metrics.final_error = float(np.linalg.norm(err[:, -1]))
    metrics.final_state = sim.x[:, -1].tolist()
    return metrics
