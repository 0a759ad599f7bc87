"""The report's gaits made with other settings: the lower-torque search (for Section VII)
and the natural swing (the swing toe bounded over the higher tread)."""

from __future__ import annotations

import json
from dataclasses import replace

from ...gaits.gait import Gait
from ...gaits.library import GaitLibrary
from ..gait_variants import (
    LOW_TORQUE_BOUND,
    LOW_TORQUE_DIR,
    LOW_TORQUE_VARIANTS,
    SwingBoundOptions,
    low_torque_library,
    swing_height,
    torque_ladder,
    variant_options,
)
from ..report import Section, columns, mm, num, span
from ..setups import OURS
from .context import Context
from .openings import open_section

__all__ = ["low_torque", "natural_swing"]

LOW_TORQUE_HEAD = columns(
    "gait | cost | peak [N m] | swing toe over tread [mm] | lowest bound met [N m] | "
    "cost there | infeasible at [N m] | fits ±0.45 at 94 % | solve s"
)
SWING_HEAD = columns(
    "rise [m] | swing before [mm] | swing after [mm] | cost | cost change | peak "
    "torque [N m] | knee max [rad] | pos rms (tracked) | touchdown err [mm] | failure"
)
TRACK_KEYS = ("pos_err_rms", "vel_err_rms", "touchdown_error_m", "failure", "failed_solves")
"""the figures of a gait tracked before and after the swing bound"""


def _rise(h: float) -> str:
    return "0 (flat)" if h == 0 else f"{h:+g}"


def low_torque(ctx: Context) -> Section:
    """Each variant of the plan down the torque ladder, then the shipped alternative set."""
    sec = open_section("low_torque")
    base = ctx.library.get(0.05, "up")
    options = SwingBoundOptions(**base.meta["options"])
    table = [_variant(ctx, sec, base, options, name) for name in ctx.plan.low_torque]
    sec.table(LOW_TORQUE_HEAD, table)
    if low_torque_library() is not None:
        _low_torque_set(sec)
    return sec


def _variant(ctx: Context, sec: Section, base: Gait, options, name: str) -> list:
    """One variant's row in ``sec`` (kept for the natural swing) and its cells."""
    ctx.log(f"lower-torque gait: {name}")
    opts = variant_options(options, LOW_TORQUE_VARIANTS[name])
    try:
        res = torque_ladder(ctx.walker, base, opts, ladder=ctx.plan.ladder)
    except Exception as err:  # a variant whose free optimum fails is a result
        sec.rows.append({"variant": name, "error": str(err)})
        return [name, "-", "-", "-", "-", "-", "-", f"free optimum failed: {err}", "-"]
    res.pop("gait")
    sec.rows.append({"variant": name, **res})
    ctx.kept.setdefault("low_torque", {})[name] = res
    fits = res["best_peak_Nm"] <= LOW_TORQUE_BOUND * (1 + 1e-6)
    stop = next((t["bound_Nm"] for t in res["tried"] if t["cost"] is None), None)
    return [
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


def _low_torque_set(sec: Section) -> None:
    """The shipped alternative set: its rises, costs and peaks."""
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


def _bounded(ctx: Context, gait: Gait, bound: float) -> tuple[Gait | None, str | None]:
    """``gait`` solved again from itself with the swing toe at most ``bound`` [m] over
    the highest tread: (that gait, None), or (None, why) when the solve fails."""
    options = SwingBoundOptions(**gait.meta["options"], swing_height_max=bound)
    try:
        return torque_ladder(ctx.walker, gait, options, ladder=())["gait"], None
    except Exception as err:  # an infeasible bound is a result
        return None, str(err)


def natural_swing(ctx: Context) -> Section:
    """Every rise of the plan under the swing bound, tracked before and after; the
    bound's price on 0.05 m up; the knee bound of the lower-torque table beside it."""
    bound = ctx.plan.swing_bound_m
    sec = open_section("natural_swing", bound=bound)
    sec.rows += [_swing_row(ctx, h, bound) for h in ctx.plan.swing_heights]
    sec.table(SWING_HEAD, [_swing_cells(r) for r in sec.rows])
    done = [r for r in sec.rows if "cost_after" in r]
    if done:
        sec.add(_swing_words(done, len(sec.rows), bound))
    _bound_sweep(ctx, sec)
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


def _swing_row(ctx: Context, h: float, bound: float) -> dict:
    """The library gait of rise ``h`` before and after the bound, each tracked."""
    gait = ctx.library.get(h)
    ctx.log(f"natural swing: {h:+g} m")
    row = {
        "height": h,
        "swing_bound_m": bound,
        "swing_before_m": swing_height(ctx.walker, gait),
        "cost_before": gait.meta["cost"],
        "peak_before_Nm": gait.meta["max_abs_u"],
        "knee_max_before": gait.meta["knee_range_rad"][1],
    }
    new, error = _bounded(ctx, gait, bound)
    if new is None:
        row["error"] = error
        return row
    row.update(
        swing_after_m=swing_height(ctx.walker, new),
        cost_after=new.meta["cost"],
        peak_after_Nm=new.meta["max_abs_u"],
        knee_max_after=new.meta["knee_range_rad"][1],
    )
    for tag, g in (("before", gait), ("after", new)):
        cfg = replace(OURS.track, height=abs(h), direction="up" if h >= 0 else "down")
        m = ctx.track(cfg, library=GaitLibrary([g])).metrics
        row[f"track_{tag}"] = {k: m[k] for k in TRACK_KEYS}
    return row


def _swing_cells(row: dict) -> list:
    if "error" in row:
        before = mm(row["swing_before_m"], ".0f")
        return [_rise(row["height"]), before, *["-"] * 7, f"infeasible: {row['error']}"]
    tb, ta = row.get("track_before", {}), row.get("track_after", {})
    return [
        _rise(row["height"]),
        mm(row["swing_before_m"], ".0f"),
        mm(row["swing_after_m"], ".0f"),
        f"{row['cost_before']:.3f} -> {row['cost_after']:.3f}",
        f"{100 * (row['cost_after'] / row['cost_before'] - 1):+.1f} %",
        f"{row['peak_before_Nm']:.3f} -> {row['peak_after_Nm']:.3f}",
        f"{row['knee_max_before']:.2f} -> {row['knee_max_after']:.2f}",
        f"{num(tb.get('pos_err_rms'), '.4f')} -> {num(ta.get('pos_err_rms'), '.4f')}",
        f"{mm(tb.get('touchdown_error_m'), '.3f')} -> {mm(ta.get('touchdown_error_m'), '.3f')}",
        f"{tb.get('failure') or '-'} -> {ta.get('failure') or '-'}" if tb else "-",
    ]


def _swing_words(done: list[dict], rises: int, bound: float) -> str:
    """What the bound costs over the ``done`` rises (of ``rises``)."""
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
    return (
        f"Cost change {span(changes, '.3g', 100)} % per gait ({100 * total:+.1f} % summed "
        f"over the {len(done)} gaits; worst {worst['height']:+g} m), peak torque "
        f"{span([r['peak_after_Nm'] / r['peak_before_Nm'] - 1 for r in done], '.3g', 100)} %; "
        f"{rises - len(done)} of {rises} rises infeasible with the bound. "
        + drift
        + "Adopting it would mean rebuilding the shipped "
        "library and its 210 transition steps, which changes every other figure in "
        "this report."
    )


def _bound_sweep(ctx: Context, sec: Section) -> None:
    """The 0.05 m up gait under every bound of the plan's sweep: rows and a table."""
    base = ctx.library.get(0.05, "up")
    sweep = []
    for b in ctx.plan.swing_sweep:
        ctx.log(f"natural swing: bound {b:g} m on 0.05 m up")
        g, error = _bounded(ctx, base, b)
        if g is None:
            sweep.append([f"{b:g}", "-", "-", "-", "-", f"infeasible: {error}"])
            sec.rows.append({"height": 0.05, "swing_bound_m": b, "error": error})
            continue
        m, swing = g.meta, swing_height(ctx.walker, g)
        sec.rows.append(
            {
                "height": 0.05,
                "swing_bound_m": b,
                "cost_after": m["cost"],
                "peak_after_Nm": m["max_abs_u"],
                "swing_after_m": swing,
            }
        )
        sweep.append(
            [
                f"{b:g}",
                f"{m['cost']:.3f} ({100 * (m['cost'] / base.meta['cost'] - 1):+.1f} %)",
                f"{m['max_abs_u']:.3f} "
                f"({100 * (m['max_abs_u'] / base.meta['max_abs_u'] - 1):+.1f} %)",
                f"{m['knee_range_rad'][1]:.2f}",
                mm(swing, ".0f"),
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
