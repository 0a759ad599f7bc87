"""The report's comparison of TT-NMPC with I/O linearization under saturated torques
(Section VII, Figs 13-14): on the library's gait at fractions of its peak torque and at
the study's absolute limits, and on the lower-torque gait at the study's limits."""

from __future__ import annotations

import numpy as np

from ... import limits
from ...gaits.library import GaitLibrary
from .. import figures as figs
from ..compare_io import STUDY_FRACTIONS, IOComparison, compare_io
from ..gait_variants import low_torque_library
from ..report import Section, columns, md_table, mm, num
from .context import Context
from .openings import open_section

__all__ = ["io", "io_low_torque"]

STUDY_LIMITS = (0.45, 0.35)
"""[N m] the study's two torque limits"""
HEAD = columns(
    "limit | setup | controller | ±u [N m] | joint err rms [rad] | joint err max "
    "[rad] | state bound viol | failed solves | saturated samples | touchdown err "
    "[mm] | failure"
)


def io(ctx: Context) -> Section:
    """The library's 0.05 m up gait at every torque limit of the plan."""
    peak = float(np.max(np.abs(ctx.library.get(0.05, "up").sample(limits.DT)[1])))
    sec = open_section("io", peak=peak)
    cases = [("fraction", f) for f in ctx.plan.io_fractions]
    cases += [("limit", u) for u in ctx.plan.io_absolute]
    cases += [("sweep", f) for f in ctx.plan.io_sweep]
    table = []
    for kind, value in cases:
        comps = _compare(ctx, sec, table, kind, value, f"{kind} {value:g}", ctx.library)
        if kind == "fraction" and value in ctx.plan.io_fractions[:2]:
            _fraction_figure(ctx, sec, value, comps)
    sec.blocks.insert(1, md_table(HEAD, table))
    sec.blocks.insert(2, _io_words(ctx, sec.rows))
    return sec


def _compare(
    ctx: Context,
    sec: Section,
    table: list,
    kind: str,
    value: float,
    case: str,
    library: GaitLibrary,
) -> dict[str, IOComparison]:
    """Both controllers on the 0.05 m up gait of ``library`` in every setup, the torques
    saturated at ``value`` (``kind`` "limit": [N m]; else a fraction of the gait's peak):
    a row each in ``sec`` (labelled ``case``) and in ``table``; {setup label: comparison}."""
    kw = {"torque_limit": value} if kind == "limit" else {"fraction": value}
    comps = {}
    for setup in ctx.setups:
        ctx.log(f"I/O comparison, {case}, {setup.name} setup")
        comp = compare_io(
            height=0.05,
            direction="up",
            base=setup.track,
            slack=setup.io_slack,
            library=library,
            **kw,
        )
        comps[f"{setup.name} setup"] = comp
        for r in comp.rows:
            sec.rows.append({"setup": setup.name, "case": case, **r})
            table.append(_io_cells(kind, value, setup.name, r))
    return comps


def _fraction_figure(ctx: Context, sec: Section, value: float, comps: dict) -> None:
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


def _who(r: dict) -> str:
    return "I/O" if r["controller"] == "io" else "TT-NMPC"


def _io_words(ctx: Context, rows: list[dict]) -> str:
    lines = [
        _fraction_line(f, [r for r in rows if r["case"] == f"fraction {f:g}"])
        for f in ctx.plan.io_fractions
    ]
    sweep = [r for r in rows if r["case"].startswith("sweep")]
    if sweep:
        parts = []
        for f in ctx.plan.io_sweep:
            cells = [
                ("I/O" if r["controller"] == "io" else f"TT-NMPC ({r['setup']})")
                + f" {r['failure'] or 'touchdown'}"
                + (f", {r['failed_solves']} failed solves" if r["failed_solves"] else "")
                for r in sweep
                if r["case"] == f"sweep {f:g}"
            ]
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


def _fraction_line(f: float, case: list[dict]) -> str:
    """The bullet of one fraction of the peak: each controller, the study's, a verdict."""
    parts = []
    for r in case:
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
            f"{_who(r)} ({r['setup']} setup) joint error RMS {num(r['joint_err_rms'], '.2e')}, "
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
    return (
        f"- **{100 * f:.0f} % of the peak.** The study: {study}. Here: "
        + "; ".join(parts)
        + f". {'Agrees' if agrees else 'Differs'}."
    )


def io_low_torque(ctx: Context) -> Section | None:
    """The lower-torque gait at the study's absolute limits (None without that gait)."""
    lib = low_torque_library()
    if lib is None:
        return None
    try:
        gait = lib.get(0.05, "up")
    except KeyError:
        return None
    peak = float(np.max(np.abs(gait.sample(limits.DT)[1])))
    first, second = (100 * u / peak for u in STUDY_LIMITS)
    sec = open_section(
        "io_low_torque", duration=gait.duration, peak=peak, first_share=first, second_share=second
    )
    table, comps_by_limit = [], {}
    for u in STUDY_LIMITS:
        case = f"low-torque gait, {u:g} N m"
        comps_by_limit[u] = _compare(ctx, sec, table, "limit", u, case, lib)
    sec.table(HEAD, table)
    sec.add(_low_torque_words(sec.rows))
    for u, comps in comps_by_limit.items():
        name = f"io_low_torque_{u:g}.png"
        figs.fig_io(
            ctx.figures / name, comps, f"lower-torque gait, torques saturated at ±{u:g} N m"
        )
        sec.figure(name, f"The lower-torque gait at ±{u:g} N m: joint errors and torques")
    return sec


def _low_torque_words(rows: list[dict]) -> str:
    parts = []
    for u in STUDY_LIMITS:
        cells = [
            f"{_who(r)} ({r['setup']}) {'lands' if r['failure'] is None else r['failure']}, "
            f"joint error RMS {num(r['joint_err_rms'], '.2e')}, "
            f"{r['failed_solves']} failed solves, state bounds "
            + (
                "kept"
                if r["state_bound_violation"] <= 0
                else f"left by {num(r['state_bound_violation'], '.2g')}"
            )
            for r in rows
            if r["case"] == f"low-torque gait, {u:g} N m"
        ]
        parts.append(f"- **±{u:g} N m**: " + "; ".join(cells) + ".")
    hard = [r for r in rows if r["controller"] == "nmpc" and not r["slack"]]
    reached = [r for r in rows if r["state_bound_violation"] > 0]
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
    return "\n".join(parts)
