"""The report's cart-pole validation (Section III, Table I, Figs 2-3)."""

from __future__ import annotations

from .. import cartpole as cps
from .. import figures as figs
from ..report import Section, columns, num, span
from .context import Context
from .openings import open_section

__all__ = ["cartpole"]

HEAD = columns(
    "example | mode | setup | final err | pos rms | max bound viol | saturated | "
    "solve ms (med) | failed"
)


def cartpole(ctx: Context) -> Section:
    """R-NMPC of each example to its set point, then TT-NMPC of that closed loop."""
    sec = open_section("cartpole")
    runs = _runs(ctx, sec)
    sec.table(HEAD, [_cells(r) for r in sec.rows])
    sec.add(_words(ctx, sec.rows))
    fig2, fig3 = "fig02_cartpole_regulation.png", "fig03_cartpole_tracking.png"
    figs.fig_cartpole(ctx.figures / fig2, runs["regulate"], "Fig 2: cart-pole R-NMPC (Table I)")
    figs.fig_cartpole(
        ctx.figures / fig3, runs["track"], "Fig 3: cart-pole TT-NMPC of the R-NMPC runs"
    )
    sec.figure(fig2, "Fig 2: R-NMPC of the cart-pole, every setup (set point dashed green)")
    sec.figure(fig3, "Fig 3: TT-NMPC of the R-NMPC closed loops from a perturbed start")
    return sec


def _runs(ctx: Context, sec: Section) -> dict:
    """{mode: {setup: {example: CartPoleRun}}}; one row per run in ``sec``."""
    runs = {"regulate": {}, "track": {}}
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
                row = {"setup": setup.name, "example": example, "mode": mode, **run.metrics}
                row.update(integrator=setting.integrator, backend=setting.backend or "rti")
                sec.rows.append(row)
    return runs


def _cells(r: dict) -> list:
    return [
        r["example"],
        r["mode"],
        r["setup"],
        num(r["final_error"], ".2e"),
        num(r["pos_err_rms"], ".3g"),
        num(r["max_bound_violation"], ".1e"),
        ", ".join(r["saturated"]) or "none",
        num(r["solve_ms_median"], ".2f"),
        r["failed_solves"],
    ]


def _words(ctx: Context, rows: list[dict]) -> str:
    words, all_ok = [], True
    for setup in ctx.names():
        mine = [r for r in rows if r["setup"] == setup]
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
    return (
        f"{verdict} the study, which says both examples stabilize with dx, dtheta and u "
        f"saturating on the way: {'; '.join(words)}. With Euler predictions (the study's "
        "setup) the true plant leaves the velocity bounds by the amount in the bound "
        "column where the controller believes it rides on them; RK4 predictions (ours) "
        "keep them."
    )
