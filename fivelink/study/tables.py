"""The study's Tables II-IV: every stair height, the horizon, the disturbance preview;
ours beside the study's figures."""

from __future__ import annotations

from dataclasses import replace

from ..gaits.build import HEIGHTS
from .track import STUDY_SETTING, TrackConfig, TrackResult, track

__all__ = [
    "STUDY_TABLE_II",
    "STUDY_TABLE_III",
    "STUDY_TABLE_IV",
    "TABLE4_PAIRS",
    "run_rows",
    "table2_configs",
    "table3_configs",
    "table4_configs",
    "study_figures",
    "format_rows",
]

# (height, direction) -> (pos err, vel err, swing foot z [m]) of the study's Table II
STUDY_TABLE_II = {
    (0.04, "up"): (0.0125, 0.157, 0.0449),
    (0.04, "down"): (0.0113, 0.218, -0.0318),
    (0.05, "up"): (0.0125, 0.159, 0.0544),
    (0.05, "down"): (0.0113, 0.248, -0.0403),
    (0.06, "up"): (0.0128, 0.162, 0.0641),
    (0.06, "down"): (0.0111, 0.2584, -0.0507),
    (0.075, "up"): (0.0131, 0.167, 0.0787),
    (0.075, "down"): (0.0115, 0.308, -0.0625),
    (0.10, "up"): (0.0134, 0.171, 0.104),
    (0.10, "down"): (0.0119, 0.301, -0.0888),
    (0.15, "up"): (0.0152, 0.205, 0.1512),
    (0.15, "down"): (0.0137, 0.377, -0.136),
    (0.20, "up"): (0.0179, 0.230, 0.202),
    (0.20, "down"): (0.0159, 0.412, -0.182),
}
STUDY_TABLE_III = {
    10: (0.0125, 0.159, 0.0544),
    30: (0.0127, 0.151, 0.0541),
    50: (0.0127, 0.148, 0.0541),
    100: (0.0129, 0.144, 0.0538),
}
# (old h, correct h) -> (end swing foot z, pos err, vel err)
STUDY_TABLE_IV = {
    (0.06, 0.04): (0.057, 0.128, 0.485),
    (0.20, 0.04): (0.1364, 0.018, 3.376),
    (0.04, 0.06): (0.0518, 0.012, 0.456),
    (0.04, 0.20): (0.105, 0.012, 3.435),
}


def _row(result: TrackResult, **extra) -> dict:
    cfg = result.config
    row = {"height": cfg.height, "direction": cfg.direction, "N": cfg.N, **extra}
    row.update(result.metrics)
    return row


def run_rows(configs, progress=None) -> list[dict]:
    """Track every config; one JSON row each. ``progress(i, n, row)`` after each."""
    rows = []
    for i, cfg in enumerate(configs):
        rows.append(_row(track(cfg)))
        if progress:
            progress(i + 1, len(configs), rows[-1])
    return rows


def table2_configs(base: TrackConfig = STUDY_SETTING) -> list[TrackConfig]:
    """Table II: every height, up and down, the study's settings."""
    return [replace(base, height=h, direction=d) for h in HEIGHTS for d in ("up", "down")]


def table3_configs(base: TrackConfig = STUDY_SETTING) -> list[TrackConfig]:
    """Table III: 0.05 m up, N = 10, 30, 50, 100."""
    return [replace(base, height=0.05, direction="up", N=n) for n in (10, 30, 50, 100)]


TABLE4_PAIRS = ((0.06, 0.04), (0.20, 0.04), (0.04, 0.06), (0.04, 0.20))


def table4_configs(base: TrackConfig = STUDY_SETTING, swing_foot_weight: float = 100.0):
    """Table IV: the old gait is tracked until t_d = 0.055 s, then the correct one,
    with the preview of eq 17 (and a swing-foot cost, the study's proposed fix)."""
    return [
        replace(
            base, height=new, direction="up", preview_from=old, swing_foot_weight=swing_foot_weight
        )
        for old, new in TABLE4_PAIRS
    ]


def study_figures(row: dict, table: str) -> dict:
    """The study's figures for the same row, where it has them."""
    if table == "table2":
        ref = STUDY_TABLE_II.get((round(row["height"], 3), row["direction"]))
        keys = ("study_pos_err", "study_vel_err", "study_swing_z_m")
    elif table == "table3":
        ref = STUDY_TABLE_III.get(row["N"])
        keys = ("study_pos_err", "study_vel_err", "study_swing_z_m")
    else:
        ref = STUDY_TABLE_IV.get((round(row["old_height"], 3), round(row["height"], 3)))
        keys = ("study_swing_z_m", "study_pos_err", "study_vel_err")
    return {} if ref is None else dict(zip(keys, ref))


def format_rows(rows: list[dict], table: str) -> str:
    """Markdown table: ours beside the study's (its error norms are not comparable
    one to one: see paper.md; ours are RMS over the step, the spectral norms of the
    7 x T error matrices beside them)."""
    head = ["h [m]", "dir"]
    if table == "table3":
        head.append("N")
    if table == "table4":
        head.append("old h [m]")
    head += [
        "touchdown err [mm]",
        "z at T [m]",
        "study z [m]",
        "pos rms",
        "pos spectral",
        "study pos",
        "vel rms",
        "vel spectral",
        "study vel",
        "bound viol",
        "min λz [N]",
        "solve ms (med/p95)",
        "failed",
        "failure",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        s = study_figures(r, table)
        cells = [f"{r['height']:.3f}", r["direction"]]
        if table == "table3":
            cells.append(str(r["N"]))
        if table == "table4":
            cells.append(f"{r['old_height']:.3f}")
        cells += [
            f"{1e3 * r['touchdown_error_m']:.2f}",
            f"{r['swing_z_at_T_m']:+.4f}",
            _num(s.get("study_swing_z_m")),
            f"{r['pos_err_rms']:.4f}",
            f"{r['pos_err_spectral']:.4f}",
            _num(s.get("study_pos_err")),
            f"{r['vel_err_rms']:.4f}",
            f"{r['vel_err_spectral']:.4f}",
            _num(s.get("study_vel_err")),
            f"{r['max_bound_violation']:.1e}",
            f"{r['min_normal_force_N']:.1f}" if r["min_normal_force_N"] is not None else "-",
            f"{r['solve_ms_median']:.2f}/{r['solve_ms_p95']:.2f}",
            str(r["failed_solves"]),
            r["failure"] or "-",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _num(value) -> str:
    return "-" if value is None else f"{value:.4g}"
