"""A campaign's summary: success rates by model mismatch and noise, by preview and by any
other swept setting; failure causes; the distributions of the landing offset and the
friction ratio over every completed step; a printed table, the JSON rows, a heatmap."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .. import limits

__all__ = ["succeeded", "run_row", "summarize", "format_summary", "plot_summary"]

GRID = ("mass_scale", "torque_noise")
"""the heatmap's axes: the plant's mass-matrix scale (rows), torque noise [N m] (columns)"""
PREVIEW = "preview_s"
_NOT_GROUPED = {"seed", *GRID, PREVIEW}  # seeds are the repetitions, not a setting
_QUANTILES = {"min": 0, "p05": 5, "median": 50, "p95": 95, "max": 100}


def succeeded(record: dict) -> bool:
    """A run that climbed every step of its staircase."""
    m = record.get("metrics") or {}
    return record.get("failure") is None and m.get("steps_completed") == m.get("steps_planned")


def run_row(record: dict) -> dict:
    """The JSON row of one run: its sweep point, outcome and worst figures."""
    m = record.get("metrics") or {}
    offsets = [abs(r["landing_offset_m"]) for r in record.get("rows", [])]
    return {
        **record["point"],
        "key": record["key"],
        "success": succeeded(record),
        "failure": record.get("failure"),
        "failure_detail": m.get("failure_detail"),
        "steps_completed": m.get("steps_completed", 0),
        "steps_planned": m.get("steps_planned", len(record["config"]["rises"])),
        "landing_offset_m_max": max(offsets, default=None),
        "max_friction_ratio": m.get("max_friction_ratio"),
        "min_normal_force_N": m.get("min_normal_force_N"),
        "touchdown_error_m_max": m.get("touchdown_error_m_max"),
        "climb_wall_s": m.get("wall_s"),
        "wall_s": record.get("wall_s"),
        "cpu_s": record.get("cpu_s"),
        "worker": record.get("worker"),
    }


def _value(record: dict, key: str):
    """A setting of a run: its sweep point's value, else its climb config's."""
    value = record["point"].get(key, record["config"].get(key))
    return tuple(value) if isinstance(value, list) else value


def _rates(records: list[dict], keys: tuple[str, ...]) -> list[dict]:
    groups: dict[tuple, list[bool]] = {}
    for r in records:
        groups.setdefault(tuple(_value(r, k) for k in keys), []).append(succeeded(r))
    out = []
    for values in sorted(groups, key=lambda v: tuple((x is not None, x) for x in v)):
        ok = groups[values]
        out.append(
            {**dict(zip(keys, values)), "runs": len(ok), "succeeded": sum(ok),
             "success_rate": sum(ok) / len(ok)}
        )  # fmt: skip
    return out


def _distribution(values: Iterable[float]) -> dict:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if not v.size:
        return {"n": 0}
    out = {"n": int(v.size)}
    out.update({name: float(np.percentile(v, q)) for name, q in _QUANTILES.items()})
    out["abs_max"] = float(np.max(np.abs(v)))
    return out


def summarize(records: Iterable[dict], sweep: dict, planned: int) -> dict:
    """The summary metrics of the finished runs (`records`) of a sweep of `planned`
    runs whose axes are `sweep` (key -> values)."""
    records = list(records)
    steps = [row for r in records for row in r.get("rows", [])]
    ok = sum(succeeded(r) for r in records)
    others = [k for k, v in sweep.items() if k not in _NOT_GROUPED and len(v) > 1]
    return {
        "runs_planned": planned,
        "runs_recorded": len(records),
        "runs_missing": planned - len(records),
        "succeeded": ok,
        "success_rate": ok / len(records) if records else None,
        "by_mass_scale_torque_noise": _rates(records, GRID),
        "by_preview": _rates(records, (PREVIEW,)),
        **{f"by_{k}": _rates(records, (k,)) for k in others},
        "failure_causes": dict(
            Counter(r["failure"] for r in records if not succeeded(r)).most_common()
        ),
        "steps_recorded": len(steps),
        "landing_offset_m": _distribution(s["landing_offset_m"] for s in steps),
        "max_friction_ratio": _distribution(s["max_friction_ratio"] for s in steps),
        "run_wall_s_sum": float(sum(r.get("wall_s") or 0.0 for r in records)),
        "run_cpu_s_sum": float(sum(r.get("cpu_s") or 0.0 for r in records)),
        "workers_seen": sorted({str(r.get("worker")) for r in records}),
    }


def _cell(group: dict) -> str:
    return f"{group['succeeded']}/{group['runs']} ({100 * group['success_rate']:.0f} %)"


def _preview_label(value) -> str:
    return "always known" if value is None else f"{value:g}"


def format_summary(summary: dict) -> str:
    """The printed tables: the grid, preview, other settings, causes, distributions."""
    grid = summary["by_mass_scale_torque_noise"]
    masses = sorted({g["mass_scale"] for g in grid})
    noises = sorted({g["torque_noise"] for g in grid})
    cells = {(g["mass_scale"], g["torque_noise"]): _cell(g) for g in grid}
    rate = summary["success_rate"]
    lines = [
        f"runs: {summary['runs_recorded']}/{summary['runs_planned']} recorded, "
        f"{summary['succeeded']} climbed every step"
        + (f" ({100 * rate:.1f} %)" if rate is not None else ""),
        "",
        "| mass scale \\ torque noise [N m] | " + " | ".join(f"{n:g}" for n in noises) + " |",
        "|---|" + "---|" * len(noises),
    ]
    for m in masses:
        lines.append(f"| {m:g} | " + " | ".join(cells.get((m, n), "–") for n in noises) + " |")
    lines += ["", "| preview [s] | climbed |", "|---|---|"]
    lines += [f"| {_preview_label(g[PREVIEW])} | {_cell(g)} |" for g in summary["by_preview"]]
    for key, groups in summary.items():
        if key.startswith("by_") and key not in ("by_mass_scale_torque_noise", "by_preview"):
            name = key[3:]
            lines += ["", f"| {name} | climbed |", "|---|---|"]
            lines += [f"| {g[name]} | {_cell(g)} |" for g in groups]
    lines += ["", "| failure cause | runs |", "|---|---|"]
    causes = summary["failure_causes"] or {"none": 0}
    lines += [f"| {cause} | {n} |" for cause, n in causes.items()]
    lines += ["", _dist_line("landing offset [mm]", summary["landing_offset_m"], 1e3)]
    lines.append(_dist_line("max |λx|/λz per step", summary["max_friction_ratio"], 1.0))
    return "\n".join(lines)


def _dist_line(name: str, d: dict, scale: float) -> str:
    if not d.get("n"):
        return f"{name}: no steps"
    q = {k: scale * d[k] for k in (*_QUANTILES, "abs_max")}
    return (
        f"{name} over {d['n']} steps: median {q['median']:+.3g}, 5-95 % "
        f"[{q['p05']:+.3g}, {q['p95']:+.3g}], range [{q['min']:+.3g}, {q['max']:+.3g}]"
    )


def plot_summary(path: str | Path, summary: dict, records: Iterable[dict]) -> Path:
    """The PNG: success rate over mass scale x torque noise (heatmap), the landing
    offsets and friction ratios of every step (histograms); written atomically."""
    from ..viz.figures import new_figure, save_figure

    fig, axes = new_figure(1, 3, size=(14.0, 4.2))
    _heatmap(axes[0, 0], summary["by_mass_scale_torque_noise"], fig)
    steps = [row for r in records for row in r.get("rows", [])]
    ax = axes[0, 1]
    ax.hist([1e3 * s["landing_offset_m"] for s in steps], bins=40, color="tab:blue")
    ax.set_xlabel("landing offset [mm]")
    ax.set_ylabel("steps")
    ax = axes[0, 2]
    ax.hist([s["max_friction_ratio"] for s in steps], bins=40, color="tab:green")
    cones = ((limits.MU_PLAN, "plans"), (limits.MU_CONTROL, "controller"))
    for mu, label in (*cones, (limits.GROUND_FRICTION, "ground")):
        ax.axvline(mu, color="tab:red", ls="--", lw=1.0)
        ax.annotate(label, (mu, 0.95), xycoords=("data", "axes fraction"), fontsize=8)
    ax.set_xlabel("max |λx|/λz of a step")
    n = summary["runs_recorded"]
    return save_figure(fig, path, title=f"campaign: {summary['succeeded']}/{n} runs climbed")


def _heatmap(ax, grid: list[dict], fig) -> None:
    masses = sorted({g["mass_scale"] for g in grid})
    noises = sorted({g["torque_noise"] for g in grid})
    rate = np.full((len(masses), len(noises)), np.nan)
    for g in grid:
        i, j = masses.index(g["mass_scale"]), noises.index(g["torque_noise"])
        rate[i, j] = g["success_rate"]
        ax.text(j, i, f"{g['succeeded']}/{g['runs']}", ha="center", va="center", fontsize=9)
    image = ax.imshow(rate, cmap="RdYlGn", vmin=0.0, vmax=1.0, origin="lower", aspect="auto")
    ax.set_xticks(range(len(noises)), [f"{n:g}" for n in noises])
    ax.set_yticks(range(len(masses)), [f"{m:g}" for m in masses])
    ax.set_xlabel("torque noise σ [N m]")
    ax.set_ylabel("plant mass-matrix scale")
    ax.set_title("success rate")
    fig.colorbar(image, ax=ax, fraction=0.05)
