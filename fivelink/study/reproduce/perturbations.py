"""The report's perturbations (Section VI): perturbed starts (Figs 9-10), model mismatch
(Fig 11) and torque noise (Fig 12)."""

from __future__ import annotations

from ... import limits
from .. import figures as figs
from ..noise import noise_study
from ..report import Section, columns, mm, num, span
from ..robustness import convergence, robustness_configs
from .context import Context, end_cells, step_row
from .openings import open_section

__all__ = ["robustness", "noise"]

STARTS_HEAD = columns(
    "start | setup | initial err | touchdown-state err | ratio | pos rms | touchdown "
    "err [mm] | failure"
)
MISMATCH_HEAD = columns(
    "plant | setup | pos rms | vel rms | pos (spectral) | vel (spectral) | touchdown "
    "err [mm] | failed solves | failure"
)
NOISE_HEAD = columns(
    "setup | ground | sigma [N m] | falls / seeds | pos rms | vel rms | touchdown err "
    "[mm] | friction needed"
)


def robustness(ctx: Context) -> tuple[Section, Section]:
    """The perturbed starts and the model mismatch of the plan, as two sections."""
    starts = open_section("perturbed")
    mismatch = open_section("mismatch")
    curves = _run_cases(ctx, starts, mismatch)
    if starts.rows:
        _report_starts(ctx, starts, curves)
    if mismatch.rows:
        _report_mismatch(ctx, mismatch, curves)
    return starts, mismatch


def _run_cases(ctx: Context, starts: Section, mismatch: Section) -> dict:
    """Every case of the plan tracked, its row in ``starts`` or ``mismatch``; returns
    {(setup, case): (t, |q - q_gait|, |dq - dq_gait|)}."""
    curves = {}
    x_gait = ctx.library.get(0.05, "up").sample(limits.DT)[0]
    for setup in ctx.setups:
        for label, cfg in robustness_configs(setup.track):
            if label not in ctx.plan.robustness:
                continue
            if "transition" in label and setup.name == "study":
                continue  # the study tracked the gait itself
            ctx.log(f"perturbation '{label}', {setup.name} setup")
            result = ctx.track(cfg)
            row = {
                "case": label,
                **step_row(setup.name, result),
                **convergence(result, ctx.library),
            }
            row.update(
                mass_scale=cfg.mass_scale,
                input_scale=cfg.input_scale,
                start_from=cfg.start_from,
                recover=cfg.recover,
            )
            curves[(setup.name, label)] = result.error_norms(x_gait)
            (starts if label.startswith("start") else mismatch).rows.append(row)
    return curves


def _ratio(row: dict) -> str:
    if row["error_ratio"] is None:
        return "- (no initial error)"
    return num(row["error_ratio"], ".3f")


def _curve_style(setup: str, transition: bool) -> dict:
    st = dict(figs.SETUP_STYLE.get(setup, {}))
    if transition:
        st.update(color="tab:green", ls="--")
    return st


def _start_cells(r: dict) -> list:
    return [
        r["case"],
        r["setup"],
        num(r["initial_error"], ".4f"),
        num(r["touchdown_state_error"], ".4f"),
        _ratio(r),
        num(r["pos_err_rms"], ".4f"),
        mm(r["touchdown_error_m"]),
        r["failure"] or "-",
    ]


def _mismatch_cells(r: dict) -> list:
    errors = ("pos_err_rms", "vel_err_rms", "pos_err_spectral", "vel_err_spectral")
    return [r["case"], r["setup"], *(num(r[k], ".4f") for k in errors), *end_cells(r)]


def _report_starts(ctx: Context, sec: Section, curves: dict) -> None:
    sec.table(STARTS_HEAD, [_start_cells(r) for r in sec.rows])
    plain = [r for r in sec.rows if not r["recover"]]
    trans = [r for r in sec.rows if r["recover"]]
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
    sec.add(text)
    _start_figures(ctx, sec, curves)


def _start_figures(ctx: Context, sec: Section, curves: dict) -> None:
    """Figs 9-10: the error norms from each start gait, every setup's cases."""
    for start, fig in ((0.04, 9), (0.06, 10)):
        chosen = [(k, v) for k, v in curves.items() if k[1].startswith(f"start {start:g}")]
        if not chosen:
            continue
        name = f"fig{fig:02d}_perturbed_start_{start:g}.png"
        figs.fig_error_norms(
            ctx.figures / name,
            [(f"{s}: {lbl}", *v, _curve_style(s, "transition" in lbl)) for (s, lbl), v in chosen],
            f"Fig {fig}: start from the {start:g} m gait's first state, 0.05 m stair",
            reference="gait",
        )
        sec.figure(
            name,
            f"Fig {fig}: error norms to the 0.05 m gait, start from the "
            f"{start:g} m gait's first state",
        )


def _report_mismatch(ctx: Context, sec: Section, curves: dict) -> None:
    sec.table(MISMATCH_HEAD, [_mismatch_cells(r) for r in sec.rows])
    parts = []
    for name in ctx.names():
        rows = [r for r in sec.rows if r["setup"] == name]
        fails = [r["case"] for r in rows if r["failure"] is not None]
        parts.append(
            f"{name} setup: {len(rows) - len(fails)} of {len(rows)} finish the "
            f"step{' (' + ', '.join(fails) + ' fail)' if fails else ''}, position "
            f"RMS {span([r['pos_err_rms'] for r in rows], '.3g')}"
        )
    sec.add("; ".join(parts) + ". The study shows this experiment in a figure only.")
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
    sec.figure(name, "Fig 11: error norms with the plant's D or B scaled")


def noise(ctx: Context) -> Section:
    """Every sigma and seed of the plan on each setup's grounds."""
    sigmas = ", ".join(f"{s:g}" for s in ctx.plan.sigmas)
    sec = open_section("noise", sigmas=sigmas, last_seed=ctx.plan.seeds - 1)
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
    sec.table(NOISE_HEAD, [_noise_cells(r) for r in sec.rows])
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


def _noise_cells(r: dict) -> list:
    return [
        r["setup"],
        _ground(r["ground_friction"]),
        f"{r['torque_noise']:g}",
        f"{r['falls']} / {r['seeds']}",
        f"{r['pos_err_rms_mean']:.4f} ± {r['pos_err_rms_std']:.4f}",
        f"{r['vel_err_rms_mean']:.4f} ± {r['vel_err_rms_std']:.4f}",
        f"{1e3 * r['touchdown_error_m_mean']:.2f} ± {1e3 * r['touchdown_error_m_std']:.2f}",
        f"{r['max_friction_ratio_mean']:.2f} ± {r['max_friction_ratio_std']:.2f}",
    ]


def _ground(mu: float) -> str:
    return "no slip" if mu >= limits.NO_SLIP else f"mu {mu:g}"
