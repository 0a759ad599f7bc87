"""The report's tracked steps: Tables II-IV (Sections V and VIII) and the one-step
figures (Figs 7-8)."""

from __future__ import annotations

from .. import figures as figs
from ..report import Section, columns, mm, num, ratio_span, span, trend, trend_words
from ..setups import Setup
from ..tables import STUDY_TABLE_II, STUDY_TABLE_III, STUDY_TABLE_IV
from ..track import TrackResult
from .context import Context, end_cells, step_row
from .openings import open_section

__all__ = ["table2", "table3", "table4", "step_figures", "STEP_HEAD"]

STEP_HEAD = columns(
    "pos (spectral) | pos rms | vel (spectral) | vel rms | swing z at T [m] | "
    "touchdown err [mm] | failed solves | failure"
)
"""the columns of one tracked step in Tables II and III"""
TABLE4_HEAD = columns(
    "old h | correct h | setup | swing weight | swing z at T [m] | miss at T [mm] | "
    "touchdown err [mm] | pos (spectral) | vel (spectral) | failure"
)


def _track_rows(ctx: Context, setup: Setup, configs, what: str) -> list[TrackResult]:
    results = []
    for i, cfg in enumerate(configs):
        ctx.log(
            f"{what} {i + 1}/{len(configs)}: {cfg.height:g} m {cfg.direction}, N = {cfg.N}, "
            f"{setup.name} setup"
        )
        results.append(ctx.track(cfg))
    return results


def _step_cells(r: dict) -> list[str]:
    """The cells of :data:`STEP_HEAD` of one row."""
    errors = ("pos_err_spectral", "pos_err_rms", "vel_err_spectral", "vel_err_rms")
    return [*(num(r[k], ".4f") for k in errors), num(r["swing_z_at_T_m"], "+.4f"), *end_cells(r)]


def _study_cells(figures: tuple, swing: str, blanks: int) -> list[str]:
    """The study's (position, velocity) figures in the columns of :data:`STEP_HEAD`, its
    swing-foot height ``swing``, then ``blanks`` empty cells."""
    return [num(figures[0]), "-", num(figures[1]), "-", swing] + ["-"] * blanks


def _trend_line(figure: str, against: str, xs, study: list, ours: dict, spec: str = ".3g") -> str:
    """One bullet: the trend of ``figure`` against ``against`` (xs) in the study, then in
    each setup of ``ours`` ({setup: values}) and whether it agrees."""
    parts = [
        f"{name} setup {trend_words(xs, vals, spec)} "
        f"({'agrees' if trend(xs, vals) == trend(xs, study) else 'differs'})"
        for name, vals in ours.items()
    ]
    head = f"- **{figure}** with {against}: the study {trend_words(xs, study, spec)}; "
    return head + "; ".join(parts) + "."


def _study_miss(key: tuple) -> float:
    """How far the study's swing foot ends from the stair of ``key`` (height, direction)."""
    h, d = key
    return abs(STUDY_TABLE_II[key][2] - (h if d == "up" else -h))


def table2(ctx: Context) -> Section:
    """One step on every stair of the plan, up and down."""
    sec = open_section("table2")
    by_setup: dict[str, list[dict]] = {}
    for setup in ctx.setups:
        configs = [setup.tracked(height=h, direction=d) for h, d in ctx.plan.table2]
        results = _track_rows(ctx, setup, configs, "Table II")
        by_setup[setup.name] = [step_row(setup.name, r) for r in results]
        for r in results:
            if (r.config.height, r.config.direction) == (0.05, "up"):
                ctx.kept.setdefault("step", {})[setup.name] = r
    table = []
    for i, (h, d) in enumerate(ctx.plan.table2):
        s = STUDY_TABLE_II[(h, d)]
        swing = f"{s[2]:+.4f} (misses by {mm(_study_miss((h, d)), '.1f')} mm)"
        table.append([f"{h:g}", d, "**the study**", *_study_cells(s, swing, 3)])
        for name, rows in by_setup.items():
            table.append([f"{h:g}", d, name, *_step_cells(rows[i])])
    sec.table(["h [m]", "dir", "setup", *STEP_HEAD], table)
    for rows in by_setup.values():
        sec.rows += rows
    sec.add("\n".join(_table2_words(ctx.plan.table2, by_setup)))
    return sec


def _table2_words(plan: tuple, by_setup: dict) -> list[str]:
    lines = [
        f"- **Swing foot at T.** The study misses the stair by up to "
        f"{mm(max(_study_miss(k) for k in plan), '.1f')} mm at the reference's end; "
        + "; ".join(
            f"{name} setup: up to {mm(max(r['step_end_error_m'] for r in rows), '.1f')} mm at T, "
            f"touchdown within {mm(max(r['touchdown_error_m'] for r in rows), '.3f')} mm of the "
            f"stair, {sum(r['failure'] is not None for r in rows)} failures"
            for name, rows in by_setup.items()
        )
        + "."
    ]
    sizes = []
    for name, rows in by_setup.items():
        study_pos = [STUDY_TABLE_II[(r["height"], r["direction"])][0] for r in rows]
        study_vel = [STUDY_TABLE_II[(r["height"], r["direction"])][1] for r in rows]
        sizes.append(
            f"{name} setup: the study's position figures are "
            f"{ratio_span(study_pos, [r['pos_err_spectral'] for r in rows])} x our spectral "
            f"norms ({ratio_span(study_pos, [r['pos_err_rms'] for r in rows])} x our RMS), its "
            f"velocity figures {ratio_span(study_vel, [r['vel_err_spectral'] for r in rows])} x"
        )
    lines.append(
        "- **Size.** " + "; ".join(sizes) + " (the study's norms are not ours: see "
        "above; the ratios say how far apart, not who is right)."
    )
    return lines + _table2_trends(plan, by_setup) + _descent_words(plan, by_setup)


def _table2_trends(plan: tuple, by_setup: dict) -> list[str]:
    lines = []
    for d in ("up", "down"):
        keys = [k for k in plan if k[1] == d]
        if len(keys) < 3:
            continue
        hs = [k[0] for k in keys]
        for metric, idx, key in (
            ("velocity", 1, "vel_err_spectral"),
            ("position", 0, "pos_err_spectral"),
        ):
            ours = {
                name: [r[key] for r in rows if r["direction"] == d]
                for name, rows in by_setup.items()
            }
            study = [STUDY_TABLE_II[k][idx] for k in keys]
            figure = f"Trend, {metric} error going {d}"
            lines.append(_trend_line(figure, "the stair height", hs, study, ours))
    return lines


def _descent_words(plan: tuple, by_setup: dict) -> list[str]:
    both = [h for h in {k[0] for k in plan} if (h, "up") in plan and (h, "down") in plan]
    if not both:
        return []
    parts = []
    for name, rows in by_setup.items():
        val = {(r["height"], r["direction"]): r["vel_err_spectral"] for r in rows}
        n = sum(val[(h, "down")] > val[(h, "up")] for h in both)
        parts.append(f"{name} setup on {n} of {len(both)}")
    n_study = sum(STUDY_TABLE_II[(h, "down")][1] > STUDY_TABLE_II[(h, "up")][1] for h in both)
    return [
        f"- **Descent against ascent.** The descent's velocity error exceeds the ascent's "
        f"on {n_study} of {len(both)} stairs in the study; " + "; ".join(parts) + "."
    ]


def table3(ctx: Context) -> Section:
    """The 0.05 m up step at every horizon of the plan."""
    ns = list(ctx.plan.table3)
    sec = open_section("table3", horizons=", ".join(str(n) for n in ns))
    by_setup = {}
    for setup in ctx.setups:
        configs = [setup.tracked(height=0.05, direction="up", N=n) for n in ns]
        results = _track_rows(ctx, setup, configs, "Table III")
        by_setup[setup.name] = [step_row(setup.name, r) for r in results]
        sec.rows += by_setup[setup.name]
    table = []
    for i, n in enumerate(ns):
        s = STUDY_TABLE_III[n]
        table.append([n, "**the study**", *_study_cells(s, f"{s[2]:+.4f}", 4)])
        for name, rows in by_setup.items():
            cells = _step_cells(rows[i])
            table.append([n, name, *cells[:6], num(rows[i]["solve_ms_median"], ".2f"), *cells[6:]])
    sec.table(["N", "setup", *STEP_HEAD[:6], "solve ms (med)", *STEP_HEAD[6:]], table)
    lines = [
        _trend_line(
            label,
            "N",
            ns,
            [STUDY_TABLE_III[n][idx] for n in ns],
            {name: [r[key] for r in rows] for name, rows in by_setup.items()},
            ".4g",
        )
        for label, idx, key in (
            ("position error", 0, "pos_err_spectral"),
            ("velocity error", 1, "vel_err_spectral"),
            ("swing z at T", 2, "swing_z_at_T_m"),
        )
    ]
    if len(ns) < 3:
        lines.append("- (fewer than three horizons: no trend is called)")
    sec.add("\n".join(lines))
    return sec


def table4(ctx: Context) -> Section:
    """The old gait tracked until t_d, then the correct one with the preview of eq 17."""
    sec = open_section("table4")
    results = {}
    for setup in ctx.setups:
        configs = [
            setup.tracked(
                height=new,
                direction="up",
                preview_from=old,
                swing_foot_weight=setup.table4_swing_weight,
            )
            for old, new in ctx.plan.table4
        ]
        res = _track_rows(ctx, setup, configs, "Table IV")
        results[setup.name] = {(c.preview_from, c.height): r for c, r in zip(configs, res)}
        for c, r in zip(configs, res):
            sec.rows.append(step_row(setup.name, r, old_height=c.preview_from))
    sec.table(TABLE4_HEAD, _table4_cells(ctx, sec.rows))
    sec.add(_table4_words(ctx, sec.rows))
    name = "table4_preview.png"
    figs.fig_preview(
        ctx.figures / name,
        results,
        ctx.walker,
        "Table IV: swing toe height, reference switched at t_d = 0.055 s",
    )
    sec.figure(name, "Table IV: the swing toe's height against time for each pair")
    return sec


def _table4_cells(ctx: Context, rows: list[dict]) -> list[list]:
    """Per pair of the plan: the study's row, then each setup's."""
    table = []
    for old, new in ctx.plan.table4:
        s = STUDY_TABLE_IV[(old, new)]
        pair = [f"{old:g}", f"{new:g}"]
        miss = mm(abs(s[0] - new), ".1f")
        table.append(
            [*pair, "**the study**", "-", f"{s[0]:+.4f}", miss, "-", num(s[1]), num(s[2]), "-"]
        )
        for setup in ctx.setups:
            r = next(
                x
                for x in rows
                if x["setup"] == setup.name and (x["old_height"], x["height"]) == (old, new)
            )
            table.append(
                [
                    *pair,
                    setup.name,
                    num(r["swing_foot_weight"], "g"),
                    f"{r['swing_z_at_T_m']:+.4f}",
                    mm(r["step_end_error_m"], ".1f"),
                    mm(r["touchdown_error_m"], ".2f"),
                    num(r["pos_err_spectral"], ".4f"),
                    num(r["vel_err_spectral"], ".4f"),
                    r["failure"] or "-",
                ]
            )
    return table


def _table4_words(ctx: Context, rows: list[dict]) -> str:
    study_miss = [abs(STUDY_TABLE_IV[p][0] - p[1]) for p in ctx.plan.table4]
    parts = []
    for setup in ctx.setups:
        mine = [r for r in rows if r["setup"] == setup.name]
        landed = sum(r["failure"] is None and r["touchdown_error_m"] < 5e-3 for r in mine)
        parts.append(
            f"{setup.name} setup (swing weight {setup.table4_swing_weight:g}): misses the "
            f"correct stair by {span([r['step_end_error_m'] for r in mine], '.3g', 1e3)} mm at "
            f"T, lands within 5 mm of it on {landed} of {len(mine)} pairs"
        )
    return (
        f"The study's foot misses the correct stair by {span(study_miss, '.3g', 1e3)} mm at T. "
        + "; ".join(parts)
        + "."
    )


def step_figures(ctx: Context) -> Section:
    """Figs 7-8 of the 0.05 m up step of Table II (tracked here when Table II did not run)."""
    sec = open_section("step")
    steps = ctx.kept.get("step") or {}
    if not steps:
        for setup in ctx.setups:
            steps[setup.name] = ctx.track(setup.tracked(height=0.05, direction="up"))
    first_name, first = next(iter(steps.items()))
    fig7, fig8 = "fig07_stick_figure.png", "fig08_tracked_step.png"
    figs.fig_filmstrip(
        ctx.figures / fig7,
        first,
        ctx.walker,
        f"Fig 7: the walker over the 0.05 m up step ({first_name} setup)",
    )
    figs.fig_track(ctx.figures / fig8, steps, ctx.walker, "Fig 8: one step of TT-NMPC, 0.05 m up")
    sec.figure(fig7, f"Fig 7: stick figure of the walker over the step, {first_name} setup")
    sec.figure(
        fig8,
        "Fig 8: joint angles against the reference, swing toe path, error norms, "
        "torques; every setup",
    )
    return sec
