"""Every experiment of the study, in the study's setup and in ours, written as one report.

:func:`run_study` runs the cart-pole validation (Table I, Figs 2-3), one tracked step
(Figs 7-8), Tables II-IV, the walker's R-NMPC, the perturbed starts (Figs 9-10), the
model mismatch (Fig 11), the torque noise (Fig 12), the I/O comparison at the study's
two torque limits relative to the gait's peak torque (Figs 13-14), the lower-torque
gaits and the natural-swing measurement; it writes ``study.md`` (each table with the
study's numbers beside ours, the setup of each row named, a sentence on what agrees and
what does not), ``study.json`` (every row) and one PNG per figure into a folder.
``quick``: a subset of every experiment that runs in a few minutes.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import limits
from ..fileio import json_default, write_text
from ..gaits.build import HEIGHTS
from ..gaits.library import GaitLibrary, default_library
from ..robot.model import default_walker
from . import cartpole as cps
from . import figures as figs
from .compare_io import STUDY_FRACTIONS, compare_io
from .gait_variants import (
    LADDER,
    LOW_TORQUE_BOUND,
    LOW_TORQUE_VARIANTS,
    SwingBoundOptions,
    swing_height,
    torque_ladder,
    variant_options,
)
from .noise import noise_study
from .regulate import regulate
from .report import Section, md_table, mm, num, ratio_span, span, trend, trend_words
from .robustness import convergence, robustness_configs
from .setups import OURS, Setup, setups
from .tables import STUDY_TABLE_II, STUDY_TABLE_III, STUDY_TABLE_IV, TABLE4_PAIRS
from .track import TrackResult, track

__all__ = ["Plan", "FULL", "QUICK", "StudyRun", "run_study", "SECTIONS", "LOW_TORQUE_DIR"]

FIGURES = "study_figures"
"""subfolder of the report's folder with its PNGs"""
LOW_TORQUE_DIR = Path(__file__).resolve().parents[1] / "data" / "gaits_low_torque"
"""the alternative gait set of Section VII (not the shipped library)"""


@dataclass(frozen=True)
class Plan:
    """What a run of the study covers."""

    name: str
    table2: tuple = tuple((h, d) for h in HEIGHTS for d in ("up", "down"))
    table3: tuple = (10, 30, 50, 100)
    table4: tuple = TABLE4_PAIRS
    regulate_s: float = 5.0
    robustness: tuple = (
        "start 0.04",
        "start 0.06",
        "start 0.04, transition",
        "start 0.06, transition",
        "D x 0.9",
        "D x 1.1",
        "B x 0.9",
        "B x 1.1",
    )
    sigmas: tuple = (0.1, 0.5)
    seeds: int = 10
    io_fractions: tuple = STUDY_FRACTIONS
    io_absolute: tuple = (0.45, 0.35)
    cartpole_examples: tuple = (1, 2)
    cartpole_s: float = 10.0
    low_torque: tuple = tuple(LOW_TORQUE_VARIANTS)
    swing_heights: tuple = (0.0,) + tuple(s * h for h in HEIGHTS for s in (1, -1))
    swing_bound_m: float = 0.20
    ladder: tuple = LADDER
    io_sweep: tuple = (0.6, 0.5, 0.4)
    swing_sweep: tuple = (0.30, 0.25, 0.20, 0.15)


FULL = Plan("full")
QUICK = Plan(
    "quick",
    table2=((0.05, "up"), (0.05, "down")),
    table3=(10, 30),
    table4=((0.04, 0.06),),
    regulate_s=5.0,
    robustness=("start 0.06", "start 0.06, transition", "D x 1.1"),
    sigmas=(0.5,),
    seeds=2,
    io_absolute=(),
    cartpole_examples=(1,),
    cartpole_s=2.0,
    low_torque=("step 1.5 s, pitch <= 1.2 rad",),
    swing_heights=(0.05,),
    ladder=(0.6, 0.48),
    io_sweep=(),
    swing_sweep=(0.30,),
)


@dataclass
class StudyRun:
    """A run of the study: its sections, in order."""

    setups: list[str]
    plan: str
    sections: list[Section] = field(default_factory=list)
    seconds: float = 0.0

    def markdown(self, command: str) -> str:
        return _header(self, command) + "\n" + "\n".join(s.markdown() for s in self.sections)

    def as_json(self) -> dict:
        return {
            "command": "study",
            "params": {"setups": self.setups, "plan": self.plan},
            "metrics": {
                "seconds": self.seconds,
                "section_seconds": {s.key: s.seconds for s in self.sections},
            },
            "rows": [{"section": s.key, **r} for s in self.sections for r in s.rows],
        }


@dataclass
class _Context:
    setups: list[Setup]
    plan: Plan
    out: Path
    log: Callable[[str], None]
    walker: object = None
    library: GaitLibrary = None
    kept: dict = field(default_factory=dict)
    """results other sections draw on (the tracked 0.05 m up step of each setup)"""

    @property
    def figures(self) -> Path:
        """the folder of the figures"""
        return self.out / FIGURES

    def names(self) -> list[str]:
        return [s.name for s in self.setups]


# ---------------------------------------------------------------------- sections
def _cartpole(ctx: _Context) -> Section:
    sec = Section("cartpole", "Cart-pole validation (Section III, Table I, Figs 2-3)")
    sec.add(
        "R-NMPC drives the cart-pole of Table I from x0 to its set point (Fig 2); TT-NMPC then "
        "tracks that closed loop from a start 10 cm and 0.05 rad off (Fig 3). The study: "
        "both examples stabilize, dx, dtheta and u saturate on the way, and the tracking "
        "follows the references."
    )
    runs = {"regulate": {}, "track": {}}
    head = [
        "example",
        "mode",
        "setup",
        "final err",
        "pos rms",
        "max bound viol",
        "saturated",
        "solve ms (med)",
        "failed",
    ]
    table = []
    for setup in ctx.setups:
        for example in ctx.plan.cartpole_examples:
            setting = cps.CartPoleSetting(
                example=example, duration=ctx.plan.cartpole_s, **setup.cartpole
            )
            ctx.log(f"cart-pole example {example}, {setup.name} setup")
            reg = cps.regulate(setting)
            trk = cps.track(setting, reference=reg)
            for mode, run in (("regulate", reg), ("track", trk)):
                runs[mode].setdefault(setup.name, {})[example] = run
                m = run.metrics
                row = {"setup": setup.name, "example": example, "mode": mode, **m}
                row.update(integrator=setting.integrator, backend=setting.backend or "rti")
                sec.rows.append(row)
                table.append(
                    [
                        example,
                        mode,
                        setup.name,
                        num(m["final_error"], ".2e"),
                        num(m["pos_err_rms"], ".3g"),
                        num(m["max_bound_violation"], ".1e"),
                        ", ".join(m["saturated"]) or "none",
                        num(m["solve_ms_median"], ".2f"),
                        m["failed_solves"],
                    ]
                )
    sec.table(head, table)
    words, all_ok = [], True
    for setup in ctx.names():
        mine = [r for r in sec.rows if r["setup"] == setup]
        regs = [r for r in mine if r["mode"] == "regulate"]
        ok = all(r["final_error"] < 1e-2 and r["failed_solves"] == 0 for r in regs)
        all_ok &= ok
        sat = sorted({s for r in regs for s in r["saturated"]})
        reg_end = span([r["final_error"] for r in regs], ".1e")
        track_end = span([r["final_error"] for r in mine if r["mode"] == "track"], ".1e")
        viol = max(r["max_bound_violation"] for r in mine)
        words.append(
            f"{setup} setup: the regulation {'reaches' if ok else 'does not reach'} the set "
            f"point{'s' if len(regs) > 1 else ''} within {ctx.plan.cartpole_s:g} s (final "
            f"error {reg_end}) with {', '.join(sat) or 'nothing'} saturated; the tracking ends "
            f"{track_end} from the reference's end; the bounds are left by at most {viol:.1e}"
        )
    verdict = "Agrees with" if all_ok else "Differs from"
    sec.add(
        f"{verdict} the study, which says both examples stabilize with dx, dtheta and u "
        f"saturating on the way: {'; '.join(words)}. With Euler predictions (the study's "
        "setup) the true plant leaves the velocity bounds by the amount in the bound "
        "column where the controller believes it rides on them; RK4 predictions (ours) "
        "keep them."
    )
    fig2, fig3 = "fig02_cartpole_regulation.png", "fig03_cartpole_tracking.png"
    figs.fig_cartpole(ctx.figures / fig2, runs["regulate"], "Fig 2: cart-pole R-NMPC (Table I)")
    figs.fig_cartpole(
        ctx.figures / fig3, runs["track"], "Fig 3: cart-pole TT-NMPC of the R-NMPC runs"
    )
    sec.figure(fig2, "Fig 2: R-NMPC of the cart-pole, every setup (set point dashed green)")
    sec.figure(fig3, "Fig 3: TT-NMPC of the R-NMPC closed loops from a perturbed start")
    return sec


def _track_rows(ctx: _Context, setup: Setup, configs, what: str) -> list[TrackResult]:
    results = []
    for i, cfg in enumerate(configs):
        ctx.log(
            f"{what} {i + 1}/{len(configs)}: {cfg.height:g} m {cfg.direction}, N = {cfg.N}, "
            f"{setup.name} setup"
        )
        results.append(track(cfg, walker=ctx.walker, library=ctx.library))
    return results


def _step_row(setup: str, result: TrackResult, **extra) -> dict:
    cfg = result.config
    row = {"setup": setup, "height": cfg.height, "direction": cfg.direction, "N": cfg.N, **extra}
    row.update(result.metrics)
    row.update(
        backend=cfg.backend or "rti",
        coordinates=cfg.coordinates,
        contact_constraints=cfg.contact_constraints,
        ground_friction=cfg.ground_friction,
        swing_foot_weight=cfg.swing_foot_weight,
    )
    return row


def _step_cells(r: dict) -> list[str]:
    return [
        num(r["pos_err_spectral"], ".4f"),
        num(r["pos_err_rms"], ".4f"),
        num(r["vel_err_spectral"], ".4f"),
        num(r["vel_err_rms"], ".4f"),
        num(r["swing_z_at_T_m"], "+.4f"),
        mm(r["touchdown_error_m"]),
        r["failed_solves"],
        r["failure"] or "-",
    ]


STEP_HEAD = [
    "pos (spectral)",
    "pos rms",
    "vel (spectral)",
    "vel rms",
    "swing z at T [m]",
    "touchdown err [mm]",
    "failed solves",
    "failure",
]


def _table2(ctx: _Context) -> Section:
    sec = Section("table2", "Table II: one step on every stair (Section V)")
    sec.add(
        "One step of TT-NMPC (N = 10, dt = 5 ms, Q = Q_term = I, R = I, the bounds of eq 14) "
        "from the gait's first state on a one-step staircase of its rise. Ours: the RMS "
        "over the step of the per-sample 2-norm of the position (velocity) error, and the "
        "spectral norm of the 7 x T error matrix (the closest to the study's matrix "
        "2-norm, whose slicing mixed rows and columns); *swing z at T*: the swing toe's "
        "height at the reference's end (the study's column); *touchdown err*: |toe z - "
        "stair height| at the touchdown, located in time. Rows *the study* give its figures."
    )
    by_setup: dict[str, list[dict]] = {}
    for setup in ctx.setups:
        configs = [setup.tracked(height=h, direction=d) for h, d in ctx.plan.table2]
        results = _track_rows(ctx, setup, configs, "Table II")
        by_setup[setup.name] = [_step_row(setup.name, r) for r in results]
        for r in results:
            if (r.config.height, r.config.direction) == (0.05, "up"):
                ctx.kept.setdefault("step", {})[setup.name] = r
    table = []
    for i, (h, d) in enumerate(ctx.plan.table2):
        s = STUDY_TABLE_II[(h, d)]
        miss = abs(s[2] - (h if d == "up" else -h))
        table.append(
            [
                f"{h:g}",
                d,
                "**the study**",
                num(s[0]),
                "-",
                num(s[1]),
                "-",
                f"{s[2]:+.4f} (misses by {mm(miss, '.1f')} mm)",
                "-",
                "-",
                "-",
            ]
        )
        for name, rows in by_setup.items():
            table.append([f"{h:g}", d, name, *_step_cells(rows[i])])
    sec.table(["h [m]", "dir", "setup", *STEP_HEAD], table)
    for rows in by_setup.values():
        sec.rows += rows
    sec.add(_table2_words(ctx, by_setup))
    return sec


def _table2_words(ctx: _Context, by_setup: dict) -> str:
    plan = ctx.plan.table2
    study_miss = [abs(STUDY_TABLE_II[k][2] - (k[0] if k[1] == "up" else -k[0])) for k in plan]
    lines = [
        f"- **Swing foot at T.** The study misses the stair by up to {mm(max(study_miss), '.1f')} "
        f"mm at the reference's end; "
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
    for d in ("up", "down"):
        keys = [k for k in plan if k[1] == d]
        if len(keys) < 3:
            continue
        hs = [k[0] for k in keys]
        for metric, idx, ours_key in (
            ("velocity", 1, "vel_err_spectral"),
            ("position", 0, "pos_err_spectral"),
        ):
            study_t = trend_words(hs, [STUDY_TABLE_II[k][idx] for k in keys])
            parts = []
            for name, rows in by_setup.items():
                vals = [r[ours_key] for r in rows if r["direction"] == d]
                agree = trend(hs, vals) == trend(hs, [STUDY_TABLE_II[k][idx] for k in keys])
                parts.append(
                    f"{name} setup {trend_words(hs, vals)} ({'agrees' if agree else 'differs'})"
                )
            lines.append(
                f"- **Trend, {metric} error going {d}** with the stair height: the study "
                f"{study_t}; " + "; ".join(parts) + "."
            )
    both = [h for h in {k[0] for k in plan} if (h, "up") in plan and (h, "down") in plan]
    if both:
        parts = []
        for name, rows in by_setup.items():
            val = {(r["height"], r["direction"]): r["vel_err_spectral"] for r in rows}
            n = sum(val[(h, "down")] > val[(h, "up")] for h in both)
            parts.append(f"{name} setup on {n} of {len(both)}")
        n_study = sum(STUDY_TABLE_II[(h, "down")][1] > STUDY_TABLE_II[(h, "up")][1] for h in both)
        lines.append(
            f"- **Descent against ascent.** The descent's velocity error exceeds the ascent's "
            f"on {n_study} of {len(both)} stairs in the study; " + "; ".join(parts) + "."
        )
    return "\n".join(lines)


def _table3(ctx: _Context) -> Section:
    sec = Section("table3", "Table III: the horizon (0.05 m up)")
    sec.add(
        "The step of Table II on 0.05 m up with N = "
        + ", ".join(str(n) for n in ctx.plan.table3)
        + "."
    )
    by_setup = {}
    for setup in ctx.setups:
        configs = [setup.tracked(height=0.05, direction="up", N=n) for n in ctx.plan.table3]
        results = _track_rows(ctx, setup, configs, "Table III")
        by_setup[setup.name] = [_step_row(setup.name, r) for r in results]
        sec.rows += by_setup[setup.name]
    table = []
    for i, n in enumerate(ctx.plan.table3):
        s = STUDY_TABLE_III[n]
        table.append(
            [n, "**the study**", num(s[0]), "-", num(s[1]), "-", f"{s[2]:+.4f}", "-", "-", "-", "-"]
        )
        for name, rows in by_setup.items():
            r = rows[i]
            table.append(
                [
                    n,
                    name,
                    *_step_cells(r)[:6],
                    num(r["solve_ms_median"], ".2f"),
                    *_step_cells(r)[6:],
                ]
            )
    head = ["N", "setup", *STEP_HEAD[:6], "solve ms (med)", *STEP_HEAD[6:]]
    sec.table(head, table)
    ns = list(ctx.plan.table3)
    lines = []
    for label, idx, key in (
        ("position error", 0, "pos_err_spectral"),
        ("velocity error", 1, "vel_err_spectral"),
        ("swing z at T", 2, "swing_z_at_T_m"),
    ):
        study_vals = [STUDY_TABLE_III[n][idx] for n in ns]
        parts = []
        for name, rows in by_setup.items():
            vals = [r[key] for r in rows]
            agree = trend(ns, vals) == trend(ns, study_vals)
            parts.append(
                f"{name} setup {trend_words(ns, vals, '.4g')} ({'agrees' if agree else 'differs'})"
            )
        lines.append(
            f"- **{label}** with N: the study {trend_words(ns, study_vals, '.4g')}; "
            + "; ".join(parts)
            + "."
        )
    if len(ns) < 3:
        lines.append("- (fewer than three horizons: no trend is called)")
    sec.add("\n".join(lines))
    return sec


def _table4(ctx: _Context) -> Section:
    sec = Section("table4", "Table IV: disturbance preview (Section VIII)")
    sec.add(
        "The old gait is tracked until t_d = 0.055 s, then the correct one, with the "
        "preview of eq 17 on the dynamics row at t_d. The study's setup has no swing-foot "
        "cost (its failure: the foot misses the stair by 3-95 mm); ours adds the "
        "swing-foot cost (the study's proposed fix) with the weight in the table. The "
        "errors are against the switched reference, which jumps at t_d by the difference "
        "of the two gaits: the walker cannot be on it at once, hence their size."
    )
    results = {}
    table = []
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
            sec.rows.append(_step_row(setup.name, r, old_height=c.preview_from))
    for old, new in ctx.plan.table4:
        s = STUDY_TABLE_IV[(old, new)]
        table.append(
            [
                f"{old:g}",
                f"{new:g}",
                "**the study**",
                "-",
                f"{s[0]:+.4f}",
                mm(abs(s[0] - new), ".1f"),
                "-",
                num(s[1]),
                num(s[2]),
                "-",
            ]
        )
        for setup in ctx.setups:
            r = next(
                x
                for x in sec.rows
                if x["setup"] == setup.name and (x["old_height"], x["height"]) == (old, new)
            )
            table.append(
                [
                    f"{old:g}",
                    f"{new:g}",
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
    sec.table(
        [
            "old h",
            "correct h",
            "setup",
            "swing weight",
            "swing z at T [m]",
            "miss at T [mm]",
            "touchdown err [mm]",
            "pos (spectral)",
            "vel (spectral)",
            "failure",
        ],
        table,
    )
    study_miss = [abs(STUDY_TABLE_IV[p][0] - p[1]) for p in ctx.plan.table4]
    parts = []
    for setup in ctx.setups:
        rows = [r for r in sec.rows if r["setup"] == setup.name]
        landed = sum(r["failure"] is None and r["touchdown_error_m"] < 5e-3 for r in rows)
        parts.append(
            f"{setup.name} setup (swing weight {setup.table4_swing_weight:g}): misses the "
            f"correct stair by {span([r['step_end_error_m'] for r in rows], '.3g', 1e3)} mm at "
            f"T, lands within 5 mm of it on {landed} of {len(rows)} pairs"
        )
    sec.add(
        f"The study's foot misses the correct stair by {span(study_miss, '.3g', 1e3)} mm at T. "
        + "; ".join(parts)
        + "."
    )
    name = "table4_preview.png"
    figs.fig_preview(
        ctx.figures / name,
        results,
        ctx.walker,
        "Table IV: swing toe height, reference switched at t_d = 0.055 s",
    )
    sec.figure(name, "Table IV: the swing toe's height against time for each pair")
    return sec


def _regulate(ctx: _Context) -> Section:
    sec = Section("regulate", "R-NMPC of the walker (Section V-C)")
    sec.add(
        "R-NMPC (eq 3) to a static pose of the 0.05 m up gait (the pose nearest mid-stance "
        "moved onto a static equilibrium), every actuated joint 0.02 rad off at the start, "
        f"{ctx.plan.regulate_s:g} s. The study: it failed to reach and hold the set point. "
        "Each setup runs with and without the LQR terminal cost, to show which choice "
        "decides."
    )
    runs = {}
    for setup in ctx.setups:
        for terminal in ("none", "lqr"):
            kw = {**setup.regulate, "terminal": terminal}
            label = f"{setup.name} setup, N = {kw['N']}, terminal cost {terminal}"
            ctx.log(f"R-NMPC: {label}")
            res = regulate(height=0.05, direction="up", duration=ctx.plan.regulate_s, **kw)
            runs[label] = res
            m = res.metrics
            held = (
                m["failure"] is None
                and m["final_error"] < 0.1 * m["initial_error"]
                and m["hold_error_max"] < 0.2 * m["initial_error"]
            )
            sec.rows.append(
                {
                    "setup": setup.name,
                    "label": label,
                    "held": held,
                    **m,
                    **{k: v for k, v in kw.items() if k != "terminal"},
                    "terminal_cost": terminal,
                }
            )
    table = [
        [
            r["label"],
            num(r["initial_error"], ".3g"),
            num(r["final_error"], ".3g"),
            num(r["hold_error_max"], ".3g"),
            num(r["settling_time_s"], ".2f"),
            num(r["solve_ms_median"], ".2f"),
            r["failed_solves"],
            "yes" if r["held"] else "no",
            r["failure"] or "-",
        ]
        for r in sec.rows
    ]
    sec.table(
        [
            "run",
            "initial err",
            "final err",
            "hold err (last 0.5 s)",
            "settling [s]",
            "solve ms (med)",
            "failed",
            "reaches and holds",
            "failure",
        ],
        table,
    )
    parts = [
        f"{r['label']}: {'reaches and holds it' if r['held'] else 'fails'}"
        f"{'' if r['failure'] is None else ' (' + r['failure'] + ')'}"
        for r in sec.rows
    ]
    study_rows = [r for r in sec.rows if r["setup"] == "study" and r["terminal_cost"] == "none"]
    verdict = ""
    if study_rows:
        verdict = (
            " The study's failure comes back in its setup."
            if not study_rows[0]["held"]
            else " The study's failure does not come back in its setup."
        )
    sec.add(
        "; ".join(parts) + "." + verdict + " Held means: no failure, final error below "
        "10 % and the error over the last 0.5 s below 20 % of the initial one (the "
        "regulation test's criteria)."
    )
    name = "regulate_walker.png"
    figs.fig_regulate(ctx.figures / name, runs, "R-NMPC of the walker: distance to the set point")
    sec.figure(name, "The walker's R-NMPC: distance to the set point, every run")
    return sec


def _robustness(ctx: _Context) -> tuple[Section, Section]:
    starts = Section("perturbed", "Perturbed initial condition (Section VI-A, Figs 9-10)")
    starts.add(
        "The 0.05 m up step started from the first state of the 0.04 m and of the 0.06 m "
        "gait. The study tracked the 0.05 m gait and found the error bounded but not "
        "converging. *ratio*: the error to the gait's touchdown state at the located "
        "touchdown over the initial error (2-norm of the 14 states). The rows "
        "*transition* (ours) track the transition step from the start gait onto the "
        "0.05 m gait instead, with Q = diag(100 I, 30 I)."
    )
    mismatch = Section("mismatch", "Model mismatch (Section VI-B, Fig 11)")
    mismatch.add(
        "The plant's mass matrix D or input matrix B scaled by 0.9 or 1.1; the controller "
        "keeps the nominal model. The paper reports no numbers for this experiment."
    )
    curves = {}
    gait = ctx.library.get(0.05, "up")
    x_gait = gait.sample(limits.DT)[0]
    for setup in ctx.setups:
        for label, cfg in robustness_configs(setup.track):
            if label not in ctx.plan.robustness:
                continue
            if "transition" in label and setup.name == "study":
                continue  # the study tracked the gait itself
            ctx.log(f"perturbation '{label}', {setup.name} setup")
            result = track(cfg, walker=ctx.walker, library=ctx.library)
            row = {
                "case": label,
                **_step_row(setup.name, result),
                **convergence(result, ctx.library),
            }
            row.update(
                mass_scale=cfg.mass_scale,
                input_scale=cfg.input_scale,
                start_from=cfg.start_from,
                recover=cfg.recover,
            )
            t, pos, vel = result.error_norms(x_gait)
            curves[(setup.name, label)] = (t, pos, vel)
            (starts if label.startswith("start") else mismatch).rows.append(row)
    if starts.rows:
        starts.table(
            [
                "start",
                "setup",
                "initial err",
                "touchdown-state err",
                "ratio",
                "pos rms",
                "touchdown err [mm]",
                "failure",
            ],
            [
                [
                    r["case"],
                    r["setup"],
                    num(r["initial_error"], ".4f"),
                    num(r["touchdown_state_error"], ".4f"),
                    _ratio(r),
                    num(r["pos_err_rms"], ".4f"),
                    mm(r["touchdown_error_m"]),
                    r["failure"] or "-",
                ]
                for r in starts.rows
            ],
        )
        plain = [r for r in starts.rows if not r["recover"]]
        trans = [r for r in starts.rows if r["recover"]]
        text = (
            "Tracking the gait itself the touchdown state ends "
            f"{span([r['error_ratio'] for r in plain], '.3g')} x the initial error away from "
            "the gait's (bounded, not converging: agrees with the study"
            + (
                " in every setup"
                if all(r["failure"] is None for r in plain)
                else "; failures in the table"
            )
            + ")."
        )
        if trans:
            ratios = span([r["error_ratio"] for r in trans], ".3g")
            text += (
                f" Tracking the transition step (ours) it ends {ratios} x the initial error "
                "away: the error converges within the step."
            )
        starts.add(text)
        for start, fig in ((0.04, 9), (0.06, 10)):
            chosen = [(k, v) for k, v in curves.items() if k[1].startswith(f"start {start:g}")]
            if not chosen:
                continue
            name = f"fig{fig:02d}_perturbed_start_{start:g}.png"
            figs.fig_error_norms(
                ctx.figures / name,
                [
                    (f"{s}: {lbl}", *v, _curve_style(s, "transition" in lbl))
                    for (s, lbl), v in chosen
                ],
                f"Fig {fig}: start from the {start:g} m gait's first state, 0.05 m stair",
                reference="gait",
            )
            starts.figure(
                name,
                f"Fig {fig}: error norms to the 0.05 m gait, start from the "
                f"{start:g} m gait's first state",
            )
    if mismatch.rows:
        mismatch.table(
            [
                "plant",
                "setup",
                "pos rms",
                "vel rms",
                "pos (spectral)",
                "vel (spectral)",
                "touchdown err [mm]",
                "failed solves",
                "failure",
            ],
            [
                [
                    r["case"],
                    r["setup"],
                    num(r["pos_err_rms"], ".4f"),
                    num(r["vel_err_rms"], ".4f"),
                    num(r["pos_err_spectral"], ".4f"),
                    num(r["vel_err_spectral"], ".4f"),
                    mm(r["touchdown_error_m"]),
                    r["failed_solves"],
                    r["failure"] or "-",
                ]
                for r in mismatch.rows
            ],
        )
        parts = []
        for name in ctx.names():
            rows = [r for r in mismatch.rows if r["setup"] == name]
            fails = [r["case"] for r in rows if r["failure"] is not None]
            parts.append(
                f"{name} setup: {len(rows) - len(fails)} of {len(rows)} finish the "
                f"step{' (' + ', '.join(fails) + ' fail)' if fails else ''}, position "
                f"RMS {span([r['pos_err_rms'] for r in rows], '.3g')}"
            )
        mismatch.add("; ".join(parts) + ". The study shows this experiment in a figure only.")
        name = "fig11_model_mismatch.png"
        chosen = [(k, v) for k, v in curves.items() if k[1][0] in "DB"]
        figs.fig_error_norms(
            ctx.figures / name,
            [
                (f"{s}: {lbl}", *v, {"color": f"C{i}", "ls": "-" if s == "ours" else "--"})
                for i, ((s, lbl), v) in enumerate(chosen)
            ],
            "Fig 11: model mismatch (plant D or B scaled), nominal controller",
        )
        mismatch.figure(name, "Fig 11: error norms with the plant's D or B scaled")
    return starts, mismatch


def _ratio(row: dict) -> str:
    if row["error_ratio"] is None:
        return "- (no initial error)"
    return num(row["error_ratio"], ".3f")


def _curve_style(setup: str, transition: bool) -> dict:
    st = dict(figs.SETUP_STYLE.get(setup, {}))
    if transition:
        st.update(color="tab:green", ls="--")
    return st


def _noise(ctx: _Context) -> Section:
    sec = Section("noise", "Torque noise (Section VI-C, Fig 12)")
    sec.add(
        f"White noise N(0, sigma^2) on every applied torque, sigma = "
        f"{', '.join(f'{s:g}' for s in ctx.plan.sigmas)} N m, seeds 0-{ctx.plan.seeds - 1}, "
        "on the setup's grounds (no slip: the study's; mu 0.6: ours). *friction needed*: "
        "max |lam_x| / lam_z of the stance force. The paper reports no numbers."
    )
    series = {}
    for setup in ctx.setups:
        ctx.log(
            f"torque noise, {setup.name} setup ({len(ctx.plan.sigmas)} sigmas x "
            f"{ctx.plan.seeds} seeds x {len(setup.noise_grounds)} grounds)"
        )
        kept = []
        rows = noise_study(
            ctx.plan.sigmas,
            range(ctx.plan.seeds),
            setup.track,
            grounds=setup.noise_grounds,
            series=kept,
        )
        series[setup.name] = kept
        sec.rows += [{"setup": setup.name, **r} for r in rows]
    sec.table(
        [
            "setup",
            "ground",
            "sigma [N m]",
            "falls / seeds",
            "pos rms",
            "vel rms",
            "touchdown err [mm]",
            "friction needed",
        ],
        [
            [
                r["setup"],
                _ground(r["ground_friction"]),
                f"{r['torque_noise']:g}",
                f"{r['falls']} / {r['seeds']}",
                f"{r['pos_err_rms_mean']:.4f} ± {r['pos_err_rms_std']:.4f}",
                f"{r['vel_err_rms_mean']:.4f} ± {r['vel_err_rms_std']:.4f}",
                f"{1e3 * r['touchdown_error_m_mean']:.2f} ± {1e3 * r['touchdown_error_m_std']:.2f}",
                f"{r['max_friction_ratio_mean']:.2f} ± {r['max_friction_ratio_std']:.2f}",
            ]
            for r in sec.rows
        ],
    )
    parts = [
        f"{r['setup']} setup, {_ground(r['ground_friction'])}, sigma {r['torque_noise']:g}: "
        f"{r['falls']} of {r['seeds']} fall"
        for r in sec.rows
    ]
    sec.add(
        "; ".join(parts) + ". On the no-slip ground (the study's) strong noise is "
        "tracked through; on mu 0.6 the noise itself, within the sample before any "
        "feedback, can ask for more friction than the ground has."
    )
    name = "fig12_torque_noise.png"
    figs.fig_noise(ctx.figures / name, series, "Fig 12: torque noise, mean ± std over the seeds")
    sec.figure(name, "Fig 12: error norms under torque noise (mean and one std over seeds)")
    return sec


def _ground(mu: float) -> str:
    return "no slip" if mu >= limits.NO_SLIP else f"mu {mu:g}"


def _io(ctx: _Context) -> Section:
    sec = Section(
        "io", "TT-NMPC against I/O linearization, torques saturated (Section VII, Figs 13-14)"
    )
    peak = float(np.max(np.abs(ctx.library.get(0.05, "up").sample(limits.DT)[1])))
    sec.add(
        "Both controllers track the 0.05 m up gait with the torques saturated. The study "
        "saturated at ±0.45 and ±0.35 N m, 94 % and 72 % of its gaits' peak (0.47-0.49 N "
        f"m); our gait's reference peaks at {peak:.3f} N m, so the study's regime is the "
        "same fractions of it (`fivelink compare-io --torque-limit-fraction F`); the "
        "study's absolute limits follow (`--torque-limit`). The I/O controller: outputs "
        "the four actuated joints, Kp = 100, Kd = 20. The study's setup runs the NMPC with "
        "hard state bounds (as the study did), ours with soft ones (its proposed slack "
        "variables). *failed solves*: solves that returned no solution (the controller "
        "then applies its last plan); *state bound viol*: largest excursion of the states "
        "beyond eq 14's bounds. The study: at 94 % both track (errors ~1e-3); at 72 % the "
        "TT-NMPC finds no solution that respects the state bounds and the I/O controller "
        "violates them."
    )
    cases = [("fraction", f) for f in ctx.plan.io_fractions]
    cases += [("limit", u) for u in ctx.plan.io_absolute]
    cases += [("sweep", f) for f in ctx.plan.io_sweep]
    table = []
    for kind, value in cases:
        comps = {}
        for setup in ctx.setups:
            ctx.log(f"I/O comparison, {kind} {value:g}, {setup.name} setup")
            kw = {"torque_limit": value} if kind == "limit" else {"fraction": value}
            comp = compare_io(
                height=0.05,
                direction="up",
                base=setup.track,
                slack=setup.io_slack,
                library=ctx.library,
                **kw,
            )
            comps[f"{setup.name} setup"] = comp
            for r in comp.rows:
                sec.rows.append({"setup": setup.name, "case": f"{kind} {value:g}", **r})
                table.append(_io_cells(kind, value, setup.name, r))
        if kind == "fraction" and value in ctx.plan.io_fractions[:2]:
            fig = 13 if value == ctx.plan.io_fractions[0] else 14
            name = f"fig{fig}_io_{value:g}.png"
            comp = next(iter(comps.values()))
            figs.fig_io(
                ctx.figures / name,
                comps,
                f"Fig {fig}: torques saturated at ±{comp.torque_limit:.3f} N m "
                f"({100 * value:.0f} % of the reference's peak {comp.reference_peak:.3f} N m)",
            )
            sec.figure(
                name,
                f"Fig {fig}: {100 * value:.0f} % of the peak torque: joint errors "
                "and torques of each controller",
            )
    sec.blocks.insert(
        1,
        md_table(
            [
                "limit",
                "setup",
                "controller",
                "±u [N m]",
                "joint err rms [rad]",
                "joint err max [rad]",
                "state bound viol",
                "failed solves",
                "saturated samples",
                "touchdown err [mm]",
                "failure",
            ],
            table,
        ),
    )
    sec.blocks.insert(2, _io_words(ctx, sec.rows))
    return sec


def _io_cells(kind: str, value: float, setup: str, r: dict) -> list:
    limit = f"{value:g} N m" if kind == "limit" else f"{100 * value:.0f} % of peak"
    ctl = "TT-NMPC" + (" (soft bounds)" if r.get("slack") else " (hard bounds)")
    if r["controller"] == "io":
        ctl = "I/O linearization"
    failed = str(r["failed_solves"])
    if r["failed_statuses"]:
        failed += " (" + ", ".join(f"{k}: {v}" for k, v in r["failed_statuses"].items()) + ")"
    return [
        limit,
        setup,
        ctl,
        f"{r['torque_limit']:.3f}",
        num(r["joint_err_rms"], ".2e"),
        num(r["joint_err_max"], ".2e"),
        num(r["state_bound_violation"], ".2g"),
        failed,
        f"{100 * r['saturated_fraction']:.0f} %",
        mm(r["touchdown_error_m"]),
        r["failure"] or "-",
    ]


def _io_words(ctx: _Context, rows: list[dict]) -> str:
    lines = []
    for f in ctx.plan.io_fractions:
        case = [r for r in rows if r["case"] == f"fraction {f:g}"]
        parts = []
        for r in case:
            who = "I/O" if r["controller"] == "io" else "TT-NMPC"
            feas = ""
            if r["controller"] == "nmpc":
                feas = (
                    f", {r['failed_solves']} failed solves"
                    if r["failed_solves"]
                    else ", every solve found a solution"
                )
            viol = r["state_bound_violation"]
            kept = "kept" if viol <= 1e-9 else "left by " + num(viol, ".2g")
            parts.append(
                f"{who} ({r['setup']} setup) joint error RMS {num(r['joint_err_rms'], '.2e')}, "
                f"state bounds {kept}{feas}, "
                f"{'touchdown' if r['failure'] is None else r['failure']}"
            )
        first = f == STUDY_FRACTIONS[0]
        study = (
            "both track with errors ~1e-3"
            if first
            else "the TT-NMPC is infeasible and the I/O controller leaves the state bounds"
        )
        if first:
            agrees = all(r["failure"] is None and r["joint_err_rms"] < 1e-2 for r in case)
        else:
            hard = [r for r in case if r["controller"] == "nmpc" and not r["slack"]]
            io = [r for r in case if r["controller"] == "io"]
            agrees = bool(hard and io) and all(r["failed_solves"] > 0 for r in hard)
            agrees = agrees and all(r["state_bound_violation"] > 0 for r in io)
        lines.append(
            f"- **{100 * f:.0f} % of the peak.** The study: {study}. Here: "
            + "; ".join(parts)
            + f". {'Agrees' if agrees else 'Differs'}."
        )
    sweep = [r for r in rows if r["case"].startswith("sweep")]
    if sweep:
        parts = []
        for f in ctx.plan.io_sweep:
            case = [r for r in sweep if r["case"] == f"sweep {f:g}"]
            cells = []
            for r in case:
                who = "I/O" if r["controller"] == "io" else f"TT-NMPC ({r['setup']})"
                end = r["failure"] or "touchdown"
                extra = f", {r['failed_solves']} failed solves" if r["failed_solves"] else ""
                cells.append(f"{who} {end}{extra}")
            parts.append(f"{100 * f:.0f} %: " + ", ".join(cells))
        lines.append("- **Lower limits**, to find where each breaks: " + "; ".join(parts) + ".")
    for u in ctx.plan.io_absolute:
        case = [r for r in rows if r["case"] == f"limit {u:g}"]
        if case:
            ends = sorted({f"{r['duration_s']:.2f}" for r in case})
            lines.append(
                f"- **±{u:g} N m** ({100 * u / case[0]['reference_peak_torque']:.0f} % of our "
                f"gait's peak): {sum(r['failure'] is not None for r in case)} of {len(case)} "
                f"runs fail (stopping at {', '.join(ends)} s): far below what our gaits need, "
                "which is why the fractions above are the study's regime."
            )
    return "\n".join(lines)


def _low_torque(ctx: _Context) -> Section:
    sec = Section("low_torque", "Lower-torque gaits (for Section VII)")
    sec.add(
        "Our 0.05 m up gait peaks at 1.34 N m where the study's FROST gaits peak at 0.47 "
        "(they leave out the Coriolis terms and use a reset map that is not "
        "impact-consistent, so they are not gaits of our model). Each row solves the 0.05 m "
        "up gait with other settings, from the library's gait: the free optimum's cost "
        "(integral of ||u||^2 [N^2 m^2 s]) and peak torque, then the gait under each "
        "torque bound of the ladder (1.2 ... 0.40 N m, each from the previous solution) "
        "until IPOPT reports it infeasible: the lowest bound met and the cost there. A "
        "gait fits the study's regime when its peak is at most 0.48 N m (0.45 N m is then "
        "94 % of it)."
    )
    base = ctx.library.get(0.05, "up")
    options = SwingBoundOptions(**base.meta["options"])
    table = []
    for name in ctx.plan.low_torque:
        ctx.log(f"lower-torque gait: {name}")
        opts = variant_options(options, LOW_TORQUE_VARIANTS[name])
        try:
            res = torque_ladder(ctx.walker, base, opts, ladder=ctx.plan.ladder)
        except Exception as err:  # a variant whose free optimum fails is a result
            sec.rows.append({"variant": name, "error": str(err)})
            table.append([name, "-", "-", "-", "-", "-", "-", f"free optimum failed: {err}", "-"])
            continue
        res.pop("gait")
        sec.rows.append({"variant": name, **res})
        ctx.kept.setdefault("low_torque", {})[name] = res
        fits = res["best_peak_Nm"] <= LOW_TORQUE_BOUND * (1 + 1e-6)
        stop = next((t["bound_Nm"] for t in res["tried"] if t["cost"] is None), None)
        table.append(
            [
                name,
                num(res["free_cost"], ".3f"),
                num(res["free_peak_Nm"], ".3f"),
                mm(res["swing_height_m"], ".0f"),
                num(res["lowest_bound_Nm"], "g"),
                num(res["lowest_cost"], ".3f"),
                num(stop, "g"),
                "yes" if fits else "no",
                f"{res['seconds']:.0f}",
            ]
        )
    sec.table(
        [
            "gait",
            "cost",
            "peak [N m]",
            "swing toe over tread [mm]",
            "lowest bound met [N m]",
            "cost there",
            "infeasible at [N m]",
            "fits ±0.45 at 94 %",
            "solve s",
        ],
        table,
    )
    lib = _low_torque_library()
    if lib is not None:
        idx = json.loads((LOW_TORQUE_DIR / "index.json").read_text())
        rows = [
            [_rise(g["height"]), num(g["cost"], ".3f"), num(g["max_abs_u"], ".3f")]
            for g in idx["gaits"]
        ]
        left = ", ".join(idx.get("left_out", {})) or "none"
        where = LOW_TORQUE_DIR.relative_to(LOW_TORQUE_DIR.parents[2])
        sec.add(
            f"The alternative gait set in `{where}` "
            "(not the shipped library; `fivelink compare-io --gait-library DIR` tracks it) "
            "holds every rise whose gait met the bound 0.48 N m with "
            + ", ".join(f"{k} = {v}" for k, v in idx.get("variant", {}).items())
            + f" (`examples/11_low_torque_gaits.py` builds it; left out: {left} m, whose "
            "ladders stopped above the bound):"
        )
        sec.table(["rise [m]", "cost", "peak [N m]"], rows)
    return sec


def _rise(h: float) -> str:
    return "0 (flat)" if h == 0 else f"{h:+g}"


def _low_torque_library() -> GaitLibrary | None:
    if not (LOW_TORQUE_DIR / "index.json").is_file():
        return None
    return GaitLibrary.load(LOW_TORQUE_DIR)


def _io_low_torque(ctx: _Context) -> Section | None:
    lib = _low_torque_library()
    if lib is None:
        return None
    try:
        gait = lib.get(0.05, "up")
    except KeyError:
        return None
    sec = Section("io_low_torque", "Section VII at the study's absolute limits, lower-torque gait")
    peak = float(np.max(np.abs(gait.sample(limits.DT)[1])))
    sec.add(
        f"The 0.05 m up gait of the alternative set ({gait.duration:g} s step, reference "
        f"peak {peak:.3f} N m) with the study's own limits ±0.45 and ±0.35 N m "
        f"({100 * 0.45 / peak:.0f} % and {100 * 0.35 / peak:.0f} % of its peak)."
    )
    table = []
    comps_by_limit = {}
    for u in (0.45, 0.35):
        comps = {}
        for setup in ctx.setups:
            ctx.log(f"I/O comparison on the lower-torque gait, ±{u:g} N m, {setup.name} setup")
            comp = compare_io(u, 0.05, "up", setup.track, slack=setup.io_slack, library=lib)
            comps[f"{setup.name} setup"] = comp
            for r in comp.rows:
                sec.rows.append({"setup": setup.name, "case": f"low-torque gait, {u:g} N m", **r})
                table.append(_io_cells("limit", u, setup.name, r))
        comps_by_limit[u] = comps
    sec.table(
        [
            "limit",
            "setup",
            "controller",
            "±u [N m]",
            "joint err rms [rad]",
            "joint err max [rad]",
            "state bound viol",
            "failed solves",
            "saturated samples",
            "touchdown err [mm]",
            "failure",
        ],
        table,
    )
    parts = []
    for u in comps_by_limit:
        case = [r for r in sec.rows if r["case"] == f"low-torque gait, {u:g} N m"]
        cells = []
        for r in case:
            who = "I/O" if r["controller"] == "io" else "TT-NMPC"
            end = "lands" if r["failure"] is None else r["failure"]
            cells.append(
                f"{who} ({r['setup']}) {end}, joint error RMS {num(r['joint_err_rms'], '.2e')}, "
                f"{r['failed_solves']} failed solves, state bounds "
                + (
                    "kept"
                    if r["state_bound_violation"] <= 0
                    else f"left by {num(r['state_bound_violation'], '.2g')}"
                )
            )
        parts.append(f"- **±{u:g} N m**: " + "; ".join(cells) + ".")
    hard = [r for r in sec.rows if r["controller"] == "nmpc" and not r["slack"]]
    reached = [r for r in sec.rows if r["state_bound_violation"] > 0]
    note = (
        "- The study: comparable errors at ±0.45; at ±0.35 the TT-NMPC infeasible and the "
        "I/O controller beyond the state bounds. Eq 14's state bounds are wide (pitch "
        "1.3 rad, knees 2.3 rad, rates 20 rad/s)"
    )
    if hard and not reached and all(r["failed_solves"] == 0 for r in hard):
        note += (
            ": no run here reaches them, and no hard-bounded solve failed; a limit that "
            "is too low shows as a fall instead (differs)."
        )
    else:
        note += f": {len(reached)} runs here leave them; see the table."
    parts.append(note)
    sec.add("\n".join(parts))
    for u, comps in comps_by_limit.items():
        name = f"io_low_torque_{u:g}.png"
        figs.fig_io(
            ctx.figures / name, comps, f"lower-torque gait, torques saturated at ±{u:g} N m"
        )
        sec.figure(name, f"The lower-torque gait at ±{u:g} N m: joint errors and torques")
    return sec


def _natural_swing(ctx: _Context) -> Section:
    bound = ctx.plan.swing_bound_m
    sec = Section(
        "natural_swing", f"Natural swing: the swing toe at most {bound:g} m over the higher tread"
    )
    sec.add(
        "A measurement, not adopted: each library gait solved again (from itself) with the "
        f"swing toe at most {bound:g} m above the highest tread at every node and midpoint "
        "(`fivelink.study.gait_variants.SwingBoundProblem`), then tracked in our setup "
        "(N = 10). Before: the shipped gait; after: the bounded one. Cost: integral of "
        "||u||^2 [N^2 m^2 s]; swing: the toe's largest height over the highest tread."
    )
    table = []
    for h in ctx.plan.swing_heights:
        gait = ctx.library.get(h)
        options = SwingBoundOptions(**gait.meta["options"], swing_height_max=bound)
        ctx.log(f"natural swing: {h:+g} m")
        row = {
            "height": h,
            "swing_bound_m": bound,
            "swing_before_m": swing_height(ctx.walker, gait),
            "cost_before": gait.meta["cost"],
            "peak_before_Nm": gait.meta["max_abs_u"],
            "knee_max_before": gait.meta["knee_range_rad"][1],
        }
        try:
            new = torque_ladder(ctx.walker, gait, options, ladder=())["gait"]
        except Exception as err:
            row["error"] = str(err)
            sec.rows.append(row)
            table.append(
                [
                    _rise(h),
                    mm(row["swing_before_m"], ".0f"),
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                    f"infeasible: {err}",
                ]
            )
            continue
        row.update(
            swing_after_m=swing_height(ctx.walker, new),
            cost_after=new.meta["cost"],
            peak_after_Nm=new.meta["max_abs_u"],
            knee_max_after=new.meta["knee_range_rad"][1],
        )
        for tag, g in (("before", gait), ("after", new)):
            cfg = replace(OURS.track, height=abs(h), direction="up" if h >= 0 else "down")
            m = track(cfg, walker=ctx.walker, library=GaitLibrary([g])).metrics
            row[f"track_{tag}"] = {
                k: m[k]
                for k in (
                    "pos_err_rms",
                    "vel_err_rms",
                    "touchdown_error_m",
                    "failure",
                    "failed_solves",
                )
            }
        sec.rows.append(row)
        tb, ta = row.get("track_before", {}), row.get("track_after", {})
        table.append(
            [
                _rise(h),
                mm(row["swing_before_m"], ".0f"),
                mm(row["swing_after_m"], ".0f"),
                f"{row['cost_before']:.3f} -> {row['cost_after']:.3f}",
                f"{100 * (row['cost_after'] / row['cost_before'] - 1):+.1f} %",
                f"{row['peak_before_Nm']:.3f} -> {row['peak_after_Nm']:.3f}",
                f"{row['knee_max_before']:.2f} -> {row['knee_max_after']:.2f}",
                f"{num(tb.get('pos_err_rms'), '.4f')} -> {num(ta.get('pos_err_rms'), '.4f')}",
                f"{mm(tb.get('touchdown_error_m'), '.3f')} -> "
                f"{mm(ta.get('touchdown_error_m'), '.3f')}",
                f"{tb.get('failure') or '-'} -> {ta.get('failure') or '-'}" if tb else "-",
            ]
        )
    sec.table(
        [
            "rise [m]",
            "swing before [mm]",
            "swing after [mm]",
            "cost",
            "cost change",
            "peak torque [N m]",
            "knee max [rad]",
            "pos rms (tracked)",
            "touchdown err [mm]",
            "failure",
        ],
        table,
    )
    done = [r for r in sec.rows if "cost_after" in r]
    if done:
        changes = [r["cost_after"] / r["cost_before"] - 1 for r in done]
        total = sum(r["cost_after"] for r in done) / sum(r["cost_before"] for r in done) - 1
        worst = max(done, key=lambda r: r["cost_after"] / r["cost_before"])
        idle = [r for r in done if r["swing_before_m"] < bound - 1e-3]
        moved = [r for r in idle if abs(r["cost_after"] / r["cost_before"] - 1) > 5e-3]
        drift = ""
        if moved:
            drift = (
                f"Where the bound is inactive ({len(idle)} rises, whose toes stay below it) "
                f"the re-solve still moves {len(moved)} gaits, by "
                f"{span([r['cost_after'] / r['cost_before'] - 1 for r in moved], '.2g', 100)} "
                "% in cost: IPOPT, restarted from the stored optimum with new rows, settles "
                "on a nearby local optimum; those changes are the NLP's, not the bound's. "
            )
        sec.add(
            f"Cost change {span(changes, '.3g', 100)} % per gait ({100 * total:+.1f} % summed "
            f"over the {len(done)} gaits; worst {worst['height']:+g} m), peak torque "
            f"{span([r['peak_after_Nm'] / r['peak_before_Nm'] - 1 for r in done], '.3g', 100)} %; "
            f"{len(sec.rows) - len(done)} of {len(sec.rows)} rises infeasible with the bound. "
            + drift
            + "Adopting it would mean rebuilding the shipped "
            "library and its 210 transition steps, which changes every other figure in "
            "this report."
        )
    base = ctx.library.get(0.05, "up")
    sweep = []
    for b in ctx.plan.swing_sweep:
        ctx.log(f"natural swing: bound {b:g} m on 0.05 m up")
        options = SwingBoundOptions(**base.meta["options"], swing_height_max=b)
        try:
            g = torque_ladder(ctx.walker, base, options, ladder=())["gait"]
        except Exception as err:
            sweep.append([f"{b:g}", "-", "-", "-", "-", f"infeasible: {err}"])
            sec.rows.append({"height": 0.05, "swing_bound_m": b, "error": str(err)})
            continue
        m = g.meta
        sec.rows.append(
            {
                "height": 0.05,
                "swing_bound_m": b,
                "cost_after": m["cost"],
                "peak_after_Nm": m["max_abs_u"],
                "swing_after_m": swing_height(ctx.walker, g),
            }
        )
        sweep.append(
            [
                f"{b:g}",
                f"{m['cost']:.3f} ({100 * (m['cost'] / base.meta['cost'] - 1):+.1f} %)",
                f"{m['max_abs_u']:.3f} "
                f"({100 * (m['max_abs_u'] / base.meta['max_abs_u'] - 1):+.1f} %)",
                f"{m['knee_range_rad'][1]:.2f}",
                mm(swing_height(ctx.walker, g), ".0f"),
                "-",
            ]
        )
    if sweep:
        sec.add(
            f"The bound's price on 0.05 m up (library: cost {base.meta['cost']:.3f}, peak "
            f"{base.meta['max_abs_u']:.3f} N m, each solved from the library gait):"
        )
        sec.table(
            ["bound [m]", "cost", "peak [N m]", "knee max [rad]", "swing [mm]", "note"], sweep
        )
    knee, lib = (ctx.kept.get("low_torque", {}).get(k) for k in ("knee <= 1.2 rad", "library"))
    if knee and lib:
        sec.add(
            f"A knee bound instead (0.05 m up, knees <= 1.2 rad, from the lower-torque table): "
            f"cost {lib['free_cost']:.3f} -> {knee['free_cost']:.3f} "
            f"({100 * (knee['free_cost'] / lib['free_cost'] - 1):+.1f} %), peak "
            f"{lib['free_peak_Nm']:.3f} -> {knee['free_peak_Nm']:.3f} N m, and the toe still "
            f"rises {mm(knee['swing_height_m'], '.0f')} mm over the tread."
        )
    return sec


def _step_figures(ctx: _Context) -> Section:
    sec = Section("step", "One tracked step (Figs 7-8)")
    steps = ctx.kept.get("step") or {}
    if not steps:
        for setup in ctx.setups:
            steps[setup.name] = track(
                setup.tracked(height=0.05, direction="up"), walker=ctx.walker, library=ctx.library
            )
    first_name, first = next(iter(steps.items()))
    fig7, fig8 = "fig07_stick_figure.png", "fig08_tracked_step.png"
    figs.fig_filmstrip(
        ctx.figures / fig7,
        first,
        ctx.walker,
        f"Fig 7: the walker over the 0.05 m up step ({first_name} setup)",
    )
    figs.fig_track(ctx.figures / fig8, steps, ctx.walker, "Fig 8: one step of TT-NMPC, 0.05 m up")
    sec.add("The 0.05 m up step of Table II (`fivelink track --filmstrip PNG --plot PNG`).")
    sec.figure(fig7, f"Fig 7: stick figure of the walker over the step, {first_name} setup")
    sec.figure(
        fig8,
        "Fig 8: joint angles against the reference, swing toe path, error norms, "
        "torques; every setup",
    )
    return sec


SECTIONS = (
    "cartpole",
    "table2",
    "step",
    "table3",
    "table4",
    "regulate",
    "robustness",
    "noise",
    "io",
    "low_torque",
    "io_low_torque",
    "natural_swing",
)
"""the report's sections, in order"""


def run_study(
    out: str | Path,
    which: str = "both",
    quick: bool = False,
    log: Callable[[str], None] | None = None,
    only: tuple | None = None,
) -> StudyRun:
    """Run every experiment of the study in the setups of ``which`` ("study", "ours",
    "both") and write the report, its JSON and its figures into the folder ``out``.
    ``only``: a subset of :data:`SECTIONS` (for tests)."""
    chosen = setups(which)
    plan = QUICK if quick else FULL
    out = Path(out)
    (out / FIGURES).mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()

    def say(text: str) -> None:
        if log:
            log(f"[{time.perf_counter() - t_start:6.0f} s] {text}")

    ctx = _Context(chosen, plan, out, say, default_walker(), default_library())
    run = StudyRun([s.name for s in chosen], plan.name)
    builders = {
        "cartpole": _cartpole,
        "table2": _table2,
        "step": _step_figures,
        "table3": _table3,
        "table4": _table4,
        "regulate": _regulate,
        "robustness": _robustness,
        "noise": _noise,
        "io": _io,
        "low_torque": _low_torque,
        "io_low_torque": _io_low_torque,
        "natural_swing": _natural_swing,
    }
    for key in SECTIONS:
        if only is not None and key not in only:
            continue
        t0 = time.perf_counter()
        made = builders[key](ctx)
        made = made if isinstance(made, tuple) else (made,)
        for sec in made:
            if sec is None:
                continue
            sec.seconds = time.perf_counter() - t0
            run.sections.append(sec)
        say(f"{key} done in {time.perf_counter() - t0:.0f} s")
    run.seconds = time.perf_counter() - t_start
    return run


def write_study(run: StudyRun, out: str | Path, command: str) -> tuple[Path, Path]:
    """study.md and study.json of a run, in ``out``."""
    out = Path(out)
    md = write_text(out / "study.md", run.markdown(command))
    js = write_text(out / "study.json", json.dumps(run.as_json(), indent=1, default=json_default))
    return md, js


def _header(run: StudyRun, command: str) -> str:
    from .setups import SETUPS

    lines = [
        "# The study, reproduced",
        "",
        'Every experiment of "Trajectory Tracking Nonlinear Model Predictive Control for '
        'Stair Climbing of a Planar Five Link Walker" (the study; its parameters in '
        "`paper.md` of the reference material), run by",
        "",
        f"    {command}",
        "",
        f"({run.plan} run, {run.seconds / 60:.1f} min on this machine). Each row names its setup:",
        "",
    ]
    for name in run.setups:
        lines.append(f"- **{name}**: {SETUPS[name].description}.")
    lines += [
        "",
        "What neither setup reproduces: the study's gaits (FROST, made without Coriolis "
        "terms and with a reset map that is not impact-consistent; both setups track "
        "our collocation gaits of the full model), its model without Coriolis terms, and "
        "its error norms (matrix 2-norms of a mis-sliced error matrix: we print the "
        "spectral norm of the 7 x T error matrix beside our RMS). The plant is the hybrid "
        "walker of the full model in every row (RK4, 10 substeps, touchdowns located).",
        "",
        "The study's setup from the single commands: `fivelink track|table2|table3|table4|"
        "robustness|noise --solver ipopt --coordinates full --no-contact-constraints "
        "--ground-friction 1e6 --swing-foot-weight 0` (`noise`: `--grounds 1e6` for the "
        "ground), `fivelink regulate --terminal-cost "
        "none --N 10 --solver ipopt --no-contact-constraints --ground-friction 1e6`, "
        "`fivelink compare-io --torque-limit-fraction 0.72 --hard-state-bounds` (with the "
        "same controller flags), `fivelink cartpole --solver ipopt --integrator euler`.",
        "",
        "Figure numbers are the study's: Figs 2-3 cart-pole, 7 stick figure, 8 one step, "
        "9-10 perturbed starts, 11 model mismatch, 12 torque noise, 13-14 the I/O "
        "comparison at the two torque limits.",
        "",
        "| section | wall time [s] |",
        "|---|---|",
    ]
    lines += [f"| {s.title} | {s.seconds:.0f} |" for s in run.sections]
    return "\n".join(lines) + "\n"


def stderr_log(text: str) -> None:
    """Progress lines on stderr."""
    print(text, file=sys.stderr, flush=True)
