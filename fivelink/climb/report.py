"""A climb's figures: one row per completed step, the run's metrics, the printed table."""

from __future__ import annotations

import numpy as np

from .. import limits

__all__ = ["step_row", "climb_metrics", "plan_metrics", "state_violation", "format_table"]


def step_row(step: int, rise: float, event, ref, states: np.ndarray, k_refs, solve_ms) -> dict:
    """The figures of a completed step. ``states`` (14, n): the step's pre-impact plant
    states; ``k_refs``: the reference sample tracked at each; tracking errors are the
    2-norm of the 7 positions against those samples (a sample past the end of the
    step's last reference, tracked on a longer one before a late reveal shortened the
    step, against that reference's end)."""
    k = np.minimum(np.asarray(k_refs), ref.x_ref.shape[1] - 1)
    err = np.linalg.norm(states[:7] - ref.x_ref[:7, k], axis=0)
    return {
        "step": step,
        "rise_m": rise,
        "start_state_error": float(np.linalg.norm(states[:, 0] - ref.x_ref[:, 0])),
        "time_s": float(event.time),
        "touchdown_x_m": float(event.toe[0]),
        "touchdown_z_m": float(event.toe[1]),
        "touchdown_error_m": float(event.touchdown_error_m),
        "landing_offset_m": float(event.landing_offset_m),
        "pos_err_max": float(np.max(err)),
        "pos_err_rms": float(np.sqrt(np.mean(err**2))),
        "min_normal_force_N": float(event.min_normal_force_N),
        "max_friction_ratio": float(event.max_friction_ratio),
        "plan_start_s": ref.plan_start_s,
        "plan_reveal_s": ref.plan_reveal_s,
        "plan_ipopt_s": ref.gait.meta.get("solve_s") if ref.gait is not None else None,
        "solve_ms_median": float(np.median(solve_ms)),
        "solve_ms_p95": float(np.percentile(solve_ms, 95)),
    }


def state_violation(x: np.ndarray, u: np.ndarray) -> float:
    """Largest amount by which a state (base x excluded) or input left eq 14's bounds."""
    x = x[1:]
    lo, hi = -limits.X_MAX[1:, None], limits.X_MAX[1:, None]
    v = max(float(np.max(lo - x, initial=0.0)), float(np.max(x - hi, initial=0.0)), 0.0)
    if u.size:
        v = max(v, float(np.max(np.abs(u) - limits.U_MAX, initial=0.0)))
    return v


def climb_metrics(result, plant, failure: str | None, wall_s: float) -> dict:
    """The run's figures (keys of the JSON output)."""
    rows = result.rows
    pm = plant.metrics()
    return {
        "steps_completed": len(rows),
        "steps_planned": len(result.config.rises),
        "failure": failure,
        "failure_time_s": pm["failure_time_s"] if failure == pm["failure"] else None,
        "failure_detail": pm["failure_detail"] if failure == pm["failure"] else None,
        "touchdown_error_m_max": max((r["touchdown_error_m"] for r in rows), default=None),
        "min_normal_force_N": pm["min_normal_force_N"],
        "max_friction_ratio": pm["max_friction_ratio"],
        "max_bound_violation": state_violation(result.x, result.u),
        "solve_ms_median": float(np.median([r["solve_ms_median"] for r in rows])) if rows else None,
        "wall_s": wall_s,
    }


def plan_metrics(clock) -> dict:
    """The plans' figures: how many, how many late, how long they took, the pause."""
    out = {
        "planning": "realtime" if clock.realtime else "offline",
        "plant_paused_s": clock.paused_s,
        "plans": len(clock.records),
        "plans_late": clock.late,
        "plan_log": [r.as_row() for r in clock.records],  # the last step's too
    }
    for kind in ("step", "reveal", "candidates"):
        wall = [r.wall_s for r in clock.records if r.kind == kind]
        out[f"plan_{kind}_s_median"] = float(np.median(wall)) if wall else None
        out[f"plan_{kind}_s_max"] = float(np.max(wall)) if wall else None
    return out


def format_table(rows: list[dict], metrics: dict) -> str:
    """The printed table: one line per step (its plans' longest wall time, * when one
    was late), then the outcome."""
    lines = [
        "| step | rise [m] | touchdown err [mm] | landing offset [mm] | max track err [m, rad] "
        "| min λz [N] | max |λx|/λz | solve ms | plan ms |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['step'] + 1} | {r['rise_m']:+.3f} | {1e3 * r['touchdown_error_m']:.2f} | "
            f"{1e3 * r['landing_offset_m']:+.1f} | {r['pos_err_max']:.4f} | "
            f"{r['min_normal_force_N']:.1f} | {r['max_friction_ratio']:.3f} | "
            f"{r['solve_ms_median']:.2f} | {_plan_cell(r.get('plans', []))} |"
        )
    late = metrics.get("plans_late", 0)
    lines.append(
        f"steps completed: {metrics['steps_completed']}/{metrics['steps_planned']}, "
        f"failure: {metrics['failure'] or 'none'}, plans late: {late}/{metrics.get('plans', 0)}, "
        f"plant held {metrics.get('plant_paused_s', 0.0):.1f} s, wall {metrics['wall_s']:.1f} s"
    )
    return "\n".join(lines)


def _plan_cell(plans: list[dict]) -> str:
    if not plans:
        return "-"
    longest = max(p["wall_s"] for p in plans)
    return f"{1e3 * longest:.0f}" + ("*" if any(not p["on_time"] for p in plans) else "")
