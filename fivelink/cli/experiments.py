"""The commands of the study's experiments: ``track``, ``table2``-``table4``,
``regulate``, ``robustness``, ``noise``, ``compare-io`` and ``bench``."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import numpy as np

from .. import limits
from ..errors import ConfigError
from ..fileio import check_output, write_result
from .common import (
    add_output_options,
    add_solver_options,
    finite_float,
    nonnegative_int,
    positive_int,
    print_metrics,
)
from .track_options import (
    add_contact_option,
    add_ground_option,
    add_track_options,
    shared_params,
    track_config,
)

__all__ = ["register"]

MAX_SEEDS = 1000
"""most noise seeds of one study"""


def _check_picture(path: str | None, option: str) -> None:
    """An extra picture a command writes: writable, a known format, before any work."""
    if path:
        from ..viz.figures import check_image_format

        check_output(path, option)
        check_image_format(path, option)


def cmd_track(args: argparse.Namespace) -> int:
    from ..robot.model import default_walker
    from ..study.track import TRACK_KEYS, config_params, padded_reference, track
    from ..viz.figures import plot_track

    _check_picture(args.filmstrip, "--filmstrip")
    cfg = track_config(args)
    result = track(cfg, progress=not args.quiet)
    m = result.metrics
    print_metrics(f"TT-NMPC, {cfg.height:g} m {cfg.direction}, N = {cfg.N}", m, TRACK_KEYS)
    if "reference_exceeds_torque_limit" in m:
        print(
            f"  note: the reference torque exceeds the limit by "
            f"{m['reference_exceeds_torque_limit']:.3f} N m"
        )
    if args.plot:
        n = result.pre_impact
        plot_track(
            args.plot,
            result.sim.t[:n],
            result.sim.x[:, :n],
            result.sim.u[:, : n - 1],
            padded_reference(result.x_ref, n),
            result.u_ref,
            default_walker(),
            result.plant.staircase.boxes(),
            title=f"{cfg.height:g} m {cfg.direction}, N = {cfg.N}",
        )
        print(f"  plot: {args.plot}")
    if args.filmstrip:
        from ..study.figures import fig_filmstrip

        title = f"Fig 7: the walker over the {cfg.height:g} m {cfg.direction} step"
        print(f"  filmstrip: {fig_filmstrip(args.filmstrip, result, default_walker(), title)}")
    if args.json:
        write_result(args.json, "track", config_params(cfg), m)
    return 0  # a fall is a result (reported above and in the JSON), not an error


def _run_table(args: argparse.Namespace, name: str) -> int:
    from ..study import tables

    base = track_config(args)
    if name == "table4":
        configs = tables.table4_configs(base, swing_foot_weight=base.swing_foot_weight)
    else:
        configs = {"table2": tables.table2_configs, "table3": tables.table3_configs}[name](base)
    for config in configs:  # every row checked before the first runs
        config.check()

    def progress(i, n, row):
        if not args.quiet:
            print(
                f"  {i}/{n}: {row['height']:g} m {row['direction']}, N = {row['N']}: "
                f"touchdown error {1e3 * row['touchdown_error_m']:.2f} mm, "
                f"{row['failure'] or 'ok'}",
                file=sys.stderr,
            )

    rows = tables.run_rows(configs, progress)
    for row, cfg in zip(rows, configs):
        row["swing_foot_weight"] = cfg.swing_foot_weight
        if cfg.preview_from is not None:
            row["old_height"] = cfg.preview_from
    print(tables.format_rows(rows, name))
    if args.plot:
        from ..viz.figures import plot_table

        plot_table(args.plot, rows, name)
        print(f"plot: {args.plot}")
    if args.json:
        worst = max(r["touchdown_error_m"] for r in rows)
        write_result(
            args.json,
            name,
            shared_params(configs),
            {
                "touchdown_error_m_max": worst,
                "failed_solves": sum(r["failed_solves"] for r in rows),
                "failures": sum(r["failure"] is not None for r in rows),
            },
            rows,
        )
    return 0


def cmd_table2(args):
    return _run_table(args, "table2")


def cmd_table3(args):
    return _run_table(args, "table3")


def cmd_table4(args):
    return _run_table(args, "table4")


REGULATE_KEYS = (
    "initial_error",
    "final_error",
    "hold_error_max",
    "settling_time_s",
    "max_bound_violation",
    "solve_ms_median",
    "solve_ms_p95",
    "failed_solves",
    "failure",
    "generated",
)
"""the figures regulate prints"""
REGULATE_PARAMS = {
    "duration": "duration_s",
    "perturbation": "perturbation_rad",
    "terminal": "terminal_cost",
}
"""regulate's keyword arguments under another name in the JSON params (the unit in it)"""


def _regulate_settings(args: argparse.Namespace) -> dict:
    """The keyword arguments of :func:`fivelink.study.regulate.regulate` the options give,
    in the order of the JSON params."""
    return {
        "height": args.height,
        "direction": args.direction,
        "N": args.N,
        "duration": args.duration,
        "perturbation": args.perturbation,
        "terminal": args.terminal_cost,
        "backend": args.solver,
        "codegen": False if args.no_codegen else None,  # None: where it pays
        "contact_constraints": not args.no_contact_constraints,
        "ground_friction": args.ground_friction,
    }


def cmd_regulate(args: argparse.Namespace) -> int:
    from ..study.regulate import regulate

    settings = _regulate_settings(args)
    res = regulate(**settings, progress=not args.quiet)
    print_metrics(
        f"R-NMPC to a static pose of the {args.height:g} m {args.direction} gait "
        f"(t = {res.pose_time_s:.3f} s), N = {args.N}, terminal cost: {args.terminal_cost}",
        res.metrics,
        REGULATE_KEYS,
    )
    if args.plot:
        _plot_regulation(args.plot, res)
        print(f"  plot: {args.plot}")
    if args.json:
        params = {REGULATE_PARAMS.get(k, k): v for k, v in settings.items()}
        params.update(backend=args.solver or "rti", x_set=res.x_set, u_set=res.u_set)
        write_result(args.json, "regulate", params, res.metrics)
    return 0


def _plot_regulation(path: str, res) -> None:
    """The walker's states and torques against the set point."""
    from ..robot.model import default_walker
    from ..viz.figures import plot_states_inputs

    plot_states_inputs(
        path,
        res.sim.t,
        res.sim.x,
        res.sim.u,
        list(default_walker().state_names),
        list(default_walker().input_names),
        x_ref=np.repeat(res.x_set[:, None], res.sim.x.shape[1], axis=1),
        title="R-NMPC of the walker",
        reference_label="set point",
    )


def cmd_robustness(args: argparse.Namespace) -> int:
    from ..study.robustness import convergence, robustness_configs
    from ..study.track import config_params, reference, track

    base = track_config(args)
    cases = robustness_configs(base)
    x_gait = reference(replace(cases[0][1], start_from=None, recover=False))[0]
    rows, curves = [], []
    for _, cfg in cases:
        cfg.check()  # every case checked before the first runs
    for label, cfg in cases:
        result = track(cfg)
        row = {"case": label, **config_params(cfg), **result.metrics, **convergence(result)}
        rows.append(row)
        curves.append((label, *result.error_norms(x_gait)))
        if not args.quiet:
            print(f"  {label}: done", file=sys.stderr)
    print(
        "| case | initial err | touchdown-state err | ratio | pos rms | vel rms | "
        "touchdown err [mm] | failure |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        ratio = "- (no initial error)" if r["error_ratio"] is None else f"{r['error_ratio']:.3f}"
        print(
            f"| {r['case']} | {r['initial_error']:.4f} | {r['touchdown_state_error']:.4f} | "
            f"{ratio} | {r['pos_err_rms']:.4f} | {r['vel_err_rms']:.4f} | "
            f"{1e3 * r['touchdown_error_m']:.2f} | {r['failure'] or '-'} |"
        )
    if args.plot:
        from ..study.figures import fig_error_norms

        styles = [{"color": f"C{i}"} for i in range(len(curves))]
        fig_error_norms(
            args.plot,
            [(label, t, p, v, st) for (label, t, p, v), st in zip(curves, styles)],
            "Figs 9-11: perturbed starts and model mismatch, 0.05 m up",
            reference="gait",
        )
        print(f"plot: {args.plot}")
    if args.json:
        write_result(
            args.json,
            "robustness",
            shared_params([cfg for _, cfg in cases]),
            {
                "falls": sum(r["failure"] is not None for r in rows),
                "cases": len(rows),
                "touchdown_error_m_max": max(r["touchdown_error_m"] for r in rows),
                "failed_solves": sum(r["failed_solves"] for r in rows),
            },
            rows,
        )
    return 0


def cmd_noise(args: argparse.Namespace) -> int:
    from ..study.noise import noise_study

    if args.seeds > MAX_SEEDS:
        raise ConfigError(f"--seeds {args.seeds}: at most {MAX_SEEDS}")
    base = track_config(args)
    for sigma in args.sigmas:  # every sigma checked before the first run
        replace(base, torque_noise=sigma).check()
    seeds = range(args.seed, args.seed + args.seeds)
    for mu in args.grounds:
        replace(base, ground_friction=mu).check()
    series = []

    def progress(sigma, seed, m):
        if not args.quiet:
            print(f"  sigma {sigma:g}, seed {seed}: {m['failure'] or 'ok'}", file=sys.stderr)

    rows = noise_study(
        sigmas=args.sigmas,
        seeds=seeds,
        base=base,
        progress=progress,
        grounds=tuple(args.grounds),
        series=series,
    )
    print(
        "| ground mu | sigma [N m] | seeds | falls | pos rms | vel rms | touchdown err [mm] | "
        "friction needed |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        mu = r["ground_friction"]
        ground = "no slip" if mu >= limits.NO_SLIP else f"{mu:g}"
        print(
            f"| {ground} | {r['torque_noise']:g} | {r['seeds']} | {r['falls']} | "
            f"{r['pos_err_rms_mean']:.4f} ± {r['pos_err_rms_std']:.4f} | "
            f"{r['vel_err_rms_mean']:.4f} ± {r['vel_err_rms_std']:.4f} | "
            f"{1e3 * r['touchdown_error_m_mean']:.2f} ± {1e3 * r['touchdown_error_m_std']:.2f} | "
            f"{r['max_friction_ratio_mean']:.2f} ± {r['max_friction_ratio_std']:.2f} |"
        )
    if args.plot:
        from ..study.figures import fig_noise

        fig_noise(args.plot, {"": series}, "Fig 12: torque noise, mean ± std over the seeds")
        print(f"plot: {args.plot}")
    if args.json:
        params = shared_params(
            [
                replace(base, torque_noise=sigma, seed=seed, ground_friction=mu)
                for sigma in args.sigmas
                for seed in seeds
                for mu in args.grounds
            ]
        )
        params.update(sigmas=args.sigmas, seeds=list(seeds), grounds=args.grounds)
        write_result(
            args.json,
            "noise",
            params,
            {"falls": sum(r["falls"] for r in rows), "runs": sum(r["seeds"] for r in rows)},
            rows,
        )
    return 0


def cmd_compare_io(args: argparse.Namespace) -> int:
    from ..gaits.library import GaitLibrary
    from ..study.compare_io import compare_io

    if args.torque_limit is not None and args.torque_limit_fraction is not None:
        raise ConfigError(
            f"--torque-limit {args.torque_limit:g} and --torque-limit-fraction "
            f"{args.torque_limit_fraction:g} both set the limit; give one"
        )
    absolute = args.torque_limit
    if absolute is None and args.torque_limit_fraction is None:
        absolute = DEFAULT_IO_LIMIT
    library = None if args.gait_library is None else GaitLibrary.load(args.gait_library)
    base = track_config(args, torque_limit=None)
    comp = compare_io(
        absolute,
        args.height,
        args.direction,
        base=base,
        fraction=args.torque_limit_fraction,
        slack=not args.hard_state_bounds,
        library=library,
        progress=not args.quiet,
    )
    print(
        f"torques saturated at ±{comp.torque_limit:.3f} N m "
        f"({100 * comp.torque_limit / comp.reference_peak:.0f} % of the reference's peak "
        f"{comp.reference_peak:.3f} N m), {args.height:g} m {args.direction}"
    )
    print(
        "| controller | joint err rms [rad] | joint err max [rad] | state bound violation | "
        "failed solves | touchdown err [mm] | failure |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in comp.rows:
        print(
            f"| {r['controller']} | {r['joint_err_rms']:.4f} | {r['joint_err_max']:.4f} | "
            f"{r['state_bound_violation']:.3g} | {r['failed_solves']} | "
            f"{1e3 * r['touchdown_error_m']:.2f} | {r['failure'] or '-'} |"
        )
    if args.plot:
        from ..study.figures import fig_io

        title = (
            f"Figs 13-14: torques saturated at ±{comp.torque_limit:.3f} N m "
            f"({100 * comp.torque_limit / comp.reference_peak:.0f} % of the peak)"
        )
        bounds = "hard state bounds" if args.hard_state_bounds else "soft state bounds"
        fig_io(args.plot, {bounds: comp}, title)
        print(f"plot: {args.plot}")
    if args.json:
        params = shared_params([comp.nmpc.config])
        params.update(
            torque_limit=comp.torque_limit,
            torque_limit_fraction=args.torque_limit_fraction,
            slack=not args.hard_state_bounds,
            gait_library=args.gait_library,
        )
        write_result(args.json, "compare-io", params, comp.metrics(), comp.rows)
    return 0


DEFAULT_IO_LIMIT = 0.45
"""[N m] compare-io's torque limit when neither --torque-limit nor its fraction is given
(the study's first case)"""


def cmd_bench(args: argparse.Namespace) -> int:
    from ..study import bench

    params = {"quick": args.quick, "period_ms": 5.0}

    def keep(rows, metrics=None):  # every row written as it completes
        if args.json:
            write_result(args.json, "bench", params, metrics or {}, rows)

    rows, metrics = bench.run(quick=args.quick, on_row=keep)
    bench.print_tables(rows, metrics)
    return 0


PERTURBATION_HELP = "initial offset of every actuated joint [rad]"


def _add_regulate(sub) -> None:
    p = sub.add_parser("regulate", help="R-NMPC to a static pose of a gait")
    p.add_argument("--height", type=finite_float, default=0.05)
    p.add_argument("--direction", choices=("up", "down"), default="up")
    p.add_argument("--N", type=positive_int, default=40)
    p.add_argument("--duration", type=finite_float, default=5.0, help="[s]")
    p.add_argument("--perturbation", type=finite_float, default=0.02, help=PERTURBATION_HELP)
    p.add_argument(
        "--terminal-cost",
        choices=("lqr", "none"),
        default="lqr",
        help="terminal cost: the LQR cost-to-go (default) or none (the study's R-NMPC)",
    )
    add_contact_option(p)
    add_ground_option(p)
    add_solver_options(p)
    add_output_options(p)
    p.set_defaults(func=cmd_regulate)


def _add_compare_io(sub) -> None:
    p = sub.add_parser("compare-io", help="TT-NMPC vs input-output linearization (VII)")
    add_track_options(p, single=False, slack=False)
    p.add_argument(
        "--torque-limit-fraction",
        type=finite_float,
        default=None,
        help="the limit as a fraction of the reference's peak torque (the study's cases: "
        "0.94 and 0.72); instead of --torque-limit (default: --torque-limit "
        f"{DEFAULT_IO_LIMIT:g})",
    )
    p.add_argument(
        "--hard-state-bounds",
        action="store_true",
        help="hard state bounds in the NMPC, as the study ran it (default: soft, L1 slacks)",
    )
    p.add_argument("--gait-library", help="a gait library folder (default: the shipped one)")
    p.add_argument("--height", type=finite_float, default=0.05)
    p.add_argument("--direction", choices=("up", "down"), default="up")
    p.set_defaults(func=cmd_compare_io)


def register(sub) -> None:
    """Add the experiments' commands to the command parsers."""
    p = sub.add_parser("track", help="one step of TT-NMPC on a stair (the study's setting)")
    add_track_options(p, single=True)
    p.add_argument("--filmstrip", help="write the walker's stick figure over the step (Fig 7)")
    p.set_defaults(func=cmd_track)
    p = sub.add_parser("table2", help="Table II: every stair height, up and down")
    add_track_options(p, single=False)
    p.set_defaults(func=cmd_table2)
    p = sub.add_parser("table3", help="Table III: N = 10, 30, 50, 100 on 0.05 m up")
    add_track_options(p, single=False, horizon=False)
    p.set_defaults(func=cmd_table3)
    p = sub.add_parser("table4", help="Table IV: disturbance preview, stair height changes at t_d")
    add_track_options(p, single=False, swing=100.0)  # the study's proposed fix
    p.set_defaults(func=cmd_table4)
    _add_regulate(sub)
    p = sub.add_parser("robustness", help="perturbed starts and model mismatch (VI-A, VI-B)")
    add_track_options(p, single=False, scales=False)  # the cases set D and B themselves
    p.set_defaults(func=cmd_robustness)
    p = sub.add_parser("noise", help="torque noise, several seeds (VI-C)")
    add_track_options(p, single=False, noise=False, ground=False)  # its own sigmas, grounds
    p.add_argument("--sigmas", type=finite_float, nargs="+", default=[0.1, 0.5])
    p.add_argument("--seeds", type=positive_int, default=10, help=f"at most {MAX_SEEDS}")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="the first seed")
    p.add_argument(
        "--grounds",
        type=finite_float,
        nargs="+",
        default=[limits.GROUND_FRICTION, limits.NO_SLIP],
        help=f"the plant's friction coefficients, one row each (default: "
        f"{limits.GROUND_FRICTION:g}, ours, and {limits.NO_SLIP:g}, the study's no-slip ground)",
    )
    p.set_defaults(func=cmd_noise)
    _add_compare_io(sub)
    p = sub.add_parser("bench", help="solve and evaluation times, generated C vs in process")
    p.add_argument("--quick", action="store_true", help="N = 10 only, shorter runs")
    p.add_argument("--json", help="write every row as JSON")
    p.set_defaults(func=cmd_bench)
