"""The report's R-NMPC of the walker (Section V-C)."""

from __future__ import annotations

from .. import figures as figs
from ..regulate import regulate
from ..report import Section, columns, num
from .context import Context
from .openings import open_section

__all__ = ["regulation"]

HEAD = columns(
    "run | initial err | final err | hold err (last 0.5 s) | settling [s] | solve ms "
    "(med) | failed | reaches and holds | failure"
)


def regulation(ctx: Context) -> Section:
    """Each setup with and without the LQR terminal cost, from the same perturbed pose."""
    sec = open_section("regulate", seconds=ctx.plan.regulate_s)
    runs = {}
    for setup in ctx.setups:
        for terminal in ("none", "lqr"):
            kw = {**setup.regulate, "terminal": terminal}
            label = f"{setup.name} setup, N = {kw['N']}, terminal cost {terminal}"
            ctx.log(f"R-NMPC: {label}")
            runs[label] = regulate(height=0.05, direction="up", duration=ctx.plan.regulate_s, **kw)
            sec.rows.append(_row(setup.name, label, runs[label].metrics, kw))
    sec.table(HEAD, [_cells(r) for r in sec.rows])
    sec.add(_words(sec.rows))
    name = "regulate_walker.png"
    figs.fig_regulate(ctx.figures / name, runs, "R-NMPC of the walker: distance to the set point")
    sec.figure(name, "The walker's R-NMPC: distance to the set point, every run")
    return sec


def _row(setup: str, label: str, m: dict, kw: dict) -> dict:
    """One run's JSON row; held: no failure, final error below 10 % and the error over
    the last 0.5 s below 20 % of the initial one."""
    held = (
        m["failure"] is None
        and m["final_error"] < 0.1 * m["initial_error"]
        and m["hold_error_max"] < 0.2 * m["initial_error"]
    )
    return {
        "setup": setup,
        "label": label,
        "held": held,
        **m,
        **{k: v for k, v in kw.items() if k != "terminal"},
        "terminal_cost": kw["terminal"],
    }


def _cells(r: dict) -> list:
    return [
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


def _words(rows: list[dict]) -> str:
    parts = [
        f"{r['label']}: {'reaches and holds it' if r['held'] else 'fails'}"
        f"{'' if r['failure'] is None else ' (' + r['failure'] + ')'}"
        for r in rows
    ]
    study_rows = [r for r in rows if r["setup"] == "study" and r["terminal_cost"] == "none"]
    verdict = ""
    if study_rows:
        verdict = (
            " The study's failure comes back in its setup."
            if not study_rows[0]["held"]
            else " The study's failure does not come back in its setup."
        )
    return (
        "; ".join(parts) + "." + verdict + " Held means: no failure, final error below "
        "10 % and the error over the last 0.5 s below 20 % of the initial one (the "
        "regulation test's criteria)."
    )
