"""The study's commands: ``track``, ``table2``-``table4``, ``regulate``, ``robustness``,
``noise``, ``compare-io`` and ``bench``."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import numpy as np

from .. import limits
from ..errors import ConfigError
from ..fileio import write_result
from .common import (
    add_output_options,
    add_solver_options,
    finite_float,
    nonnegative_int,
    positive_int,
    print_metrics,
    run_settings,
)

__all__ = ["register"]

MAX_SEEDS = 1000
"""most noise seeds of one study"""


def _track_config(args: argparse.Namespace, **overrides):
    from ..study.track import TrackConfig

    cfg = dict(
        height=getattr(args, "height", 0.05),
        direction=getattr(args, "direction", "up"),
        input_scale=args.input_scale,
        start_from=getattr(args, "start_from", None),
        torque_limit=args.torque_limit,
        slack=args.slack,
        contact_constraints=not args.no_contact_constraints,
        ground_friction=args.ground_friction,
        **{k: v for k, v in run_settings(args).items() if v is not None},
    )
    if getattr(args, "recover", False):
        from ..study.robustness import RECOVER_WEIGHTS

        cfg.update(
            recover=True, position_weight=RECOVER_WEIGHTS[0], velocity_weight=RECOVER_WEIGHTS[1]
        )
    cfg.update(overrides)
    return TrackConfig(**cfg)


def cmd_track(args: argparse.Namespace) -> int:
    from ..robot.model import default_walker
    from ..study.track import TRACK_KEYS, config_params, padded_reference, track
    from ..viz.figures import plot_track

    cfg = _track_config(args)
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
    if args.json:
        write_result(args.json, "track", config_params(cfg), m)
    return 0  # a fall is a result (reported above and in the JSON), not an error


def _run_table(args: argparse.Namespace, name: str) -> int:
    from ..study import tables
    from ..study.track import config_params

    base = _track_config(args)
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
        if cfg.preview_from is not None:
            row["old_height"] = cfg.preview_from
            row["swing_foot_weight"] = cfg.swing_foot_weight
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
            config_params(base),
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


def cmd_regulate(args: argparse.Namespace) -> int:
    from ..robot.model import default_walker
    from ..study.regulate import regulate

    res = regulate(
        height=args.height,
        direction=args.direction,
        N=args.N,
        duration=args.duration,
        perturbation=args.perturbation,
        backend=args.solver,
        codegen=False if args.no_codegen else None,
        terminal=args.terminal_cost,
        progress=not args.quiet,
    )
    m = res.metrics
    print_metrics(
        f"R-NMPC to a static pose of the {args.height:g} m {args.direction} gait "
        f"(t = {res.pose_time_s:.3f} s), N = {args.N}, terminal cost: {args.terminal_cost}",
        m,
        [
            "initial_error",
            "final_error",
            "hold_error_max",
            "settling_time_s",
            "max_bound_violation",
            "solve_ms_median",
            "solve_ms_p95",
            "failed_solves",
            "failure",
        ],
    )
    if args.plot:
        from ..viz.figures import plot_states_inputs

        plot_states_inputs(
            args.plot,
            res.sim.t,
            res.sim.x,
            res.sim.u,
            list(default_walker().state_names),
            list(default_walker().input_names),
            x_ref=np.repeat(res.x_set[:, None], res.sim.x.shape[1], axis=1),
            title="R-NMPC of the walker",
            reference_label="set point",
        )
        print(f"  plot: {args.plot}")
    if args.json:
        write_result(
            args.json,
            "regulate",
            {
                "height": args.height,
                "direction": args.direction,
                "N": args.N,
                "duration_s": args.duration,
                "perturbation_rad": args.perturbation,
                "terminal_cost": args.terminal_cost,
                "backend": args.solver or "rti",
                "codegen": not args.no_codegen,
                "x_set": res.x_set,
                "u_set": res.u_set,
            },
            m,
        )
    return 0


def cmd_robustness(args: argparse.Namespace) -> int:
    from ..study.robustness import convergence, robustness_configs
    from ..study.track import config_params, track

    rows = []
    for label, cfg in robustness_configs(_track_config(args)):
        result = track(cfg)
        row = {"case": label, **config_params(cfg), **result.metrics, **convergence(result)}
        rows.append(row)
        if not args.quiet:
            print(f"  {label}: done", file=sys.stderr)
    print(
        "| case | initial err | touchdown-state err | ratio | pos rms | vel rms | "
        "touchdown err [mm] | failure |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['case']} | {r['initial_error']:.4f} | {r['touchdown_state_error']:.4f} | "
            f"{r['error_ratio']:.3f} | {r['pos_err_rms']:.4f} | {r['vel_err_rms']:.4f} | "
            f"{1e3 * r['touchdown_error_m']:.2f} | {r['failure'] or '-'} |"
        )
    if args.json:
        write_result(
            args.json,
            "robustness",
            {"N": args.N},
            {"falls": sum(r["failure"] is not None for r in rows)},
            rows,
        )
    return 0


def cmd_noise(args: argparse.Namespace) -> int:
    from ..study.noise import noise_study

    if args.seeds > MAX_SEEDS:
        raise ConfigError(f"--seeds {args.seeds}: at most {MAX_SEEDS}")
    base = _track_config(args)
    for sigma in args.sigmas:  # every sigma checked before the first run
        replace(base, torque_noise=sigma).check()
    rows = noise_study(sigmas=args.sigmas, seeds=range(args.seeds), base=base)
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
    if args.json:
        write_result(
            args.json,
            "noise",
            {"sigmas": args.sigmas, "seeds": args.seeds},
            {"falls": sum(r["falls"] for r in rows)},
            rows,
        )
    return 0


def cmd_compare_io(args: argparse.Namespace) -> int:
    from ..study.compare_io import compare_io

    rows = compare_io(
        args.torque_limit,
        args.height,
        args.direction,
        base=_track_config(args, torque_limit=args.torque_limit),
    )
    print(f"torques saturated at ±{args.torque_limit:g} N m, {args.height:g} m {args.direction}")
    print(
        "| controller | joint err rms [rad] | joint err max [rad] | state bound violation | "
        "touchdown err [mm] | failure |"
    )
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['controller']} | {r['joint_err_rms']:.4f} | {r['joint_err_max']:.4f} | "
            f"{r['state_bound_violation']:.3g} | {1e3 * r['touchdown_error_m']:.2f} | "
            f"{r['failure'] or '-'} |"
        )
    if args.json:
        write_result(
            args.json,
            "compare-io",
            {"torque_limit": args.torque_limit, "height": args.height, "direction": args.direction},
            {},
            rows,
        )
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from ..study import bench

    params = {"quick": args.quick, "period_ms": 5.0}

    def keep(rows, metrics=None):  # every row written as it completes
        if args.json:
            write_result(args.json, "bench", params, metrics or {}, rows)

    rows, metrics = bench.run(quick=args.quick, on_row=keep)
    bench.print_tables(rows, metrics)
    return 0


def _add_track_options(
    p: argparse.ArgumentParser, single: bool, horizon: bool = True, swing: float = 0.0
) -> None:
    if single:
        p.add_argument("--height", type=finite_float, default=0.05, help="stair rise [m]")
        p.add_argument("--direction", choices=("up", "down"), default="up")
        p.add_argument(
            "--start-from",
            type=finite_float,
            default=None,
            help="start from the first state of the gait of this rise [m]",
        )
        p.add_argument(
            "--recover",
            action="store_true",
            help="with --start-from: track the transition step from that gait onto this "
            "one (Q weights 100 on positions, 30 on rates)",
        )
    if horizon:  # Table III sets the horizon itself
        p.add_argument("--N", type=positive_int, default=10, help="horizon (study: 10)")
    add_solver_options(p)
    p.add_argument("--mass-scale", type=finite_float, default=1.0, help="plant D scaled")
    p.add_argument("--input-scale", type=finite_float, default=1.0, help="plant B scaled")
    p.add_argument("--torque-noise", type=finite_float, default=0.0, help="sigma [N m]")
    p.add_argument("--seed", type=nonnegative_int, default=0)
    p.add_argument("--torque-limit", type=finite_float, default=None, help="±limit [N m]")
    p.add_argument(
        "--ground-friction",
        type=finite_float,
        default=limits.GROUND_FRICTION,
        help=f"the plant's friction coefficient ({limits.NO_SLIP:g}: the study's ground, no slip)",
    )
    p.add_argument("--slack", action="store_true", help="soft state bounds (L1 slacks)")
    p.add_argument(
        "--swing-foot-weight",
        type=finite_float,
        default=swing,
        help=f"weight of the swing-toe position cost (default {swing:g})",
    )
    p.add_argument(
        "--no-contact-constraints",
        action="store_true",
        help="the study's NMPC: no friction cone on the predicted stance force",
    )
    add_output_options(p)


def _add_regulate(sub) -> None:
    p = sub.add_parser("regulate", help="R-NMPC to a static pose of a gait")
    p.add_argument("--height", type=finite_float, default=0.05)
    p.add_argument("--direction", choices=("up", "down"), default="up")
    p.add_argument("--N", type=positive_int, default=40)
    p.add_argument("--duration", type=finite_float, default=5.0, help="[s]")
    p.add_argument(
        "--perturbation",
        type=finite_float,
        default=0.02,
        help="initial offset of every actuated joint [rad]",
    )
    p.add_argument(
        "--terminal-cost",
        choices=("lqr", "none"),
        default="lqr",
        help="terminal cost: the LQR cost-to-go (default) or none (the study's R-NMPC)",
    )
    add_solver_options(p)
    add_output_options(p)
    p.set_defaults(func=cmd_regulate)


def register(sub) -> None:
    """Add the study's commands to the command parsers."""
    p = sub.add_parser("track", help="one step of TT-NMPC on a stair (the study's setting)")
    _add_track_options(p, single=True)
    p.set_defaults(func=cmd_track)
    p = sub.add_parser("table2", help="Table II: every stair height, up and down")
    _add_track_options(p, single=False)
    p.set_defaults(func=cmd_table2)
    p = sub.add_parser("table3", help="Table III: N = 10, 30, 50, 100 on 0.05 m up")
    _add_track_options(p, single=False, horizon=False)
    p.set_defaults(func=cmd_table3)
    p = sub.add_parser("table4", help="Table IV: disturbance preview, stair height changes at t_d")
    _add_track_options(p, single=False, swing=100.0)  # the study's proposed fix
    p.set_defaults(func=cmd_table4)
    _add_regulate(sub)
    p = sub.add_parser("robustness", help="perturbed starts and model mismatch (VI-A, VI-B)")
    _add_track_options(p, single=False)
    p.set_defaults(func=cmd_robustness)
    p = sub.add_parser("noise", help="torque noise, several seeds (VI-C)")
    _add_track_options(p, single=False)
    p.add_argument("--sigmas", type=finite_float, nargs="+", default=[0.1, 0.5])
    p.add_argument("--seeds", type=positive_int, default=10, help=f"at most {MAX_SEEDS}")
    p.set_defaults(func=cmd_noise)
    p = sub.add_parser("compare-io", help="TT-NMPC vs input-output linearization (VII)")
    _add_track_options(p, single=False)
    p.set_defaults(torque_limit=0.45)
    p.add_argument("--height", type=finite_float, default=0.05)
    p.add_argument("--direction", choices=("up", "down"), default="up")
    p.set_defaults(func=cmd_compare_io)
    p = sub.add_parser("bench", help="solve and evaluation times, generated C vs in process")
    p.add_argument("--quick", action="store_true", help="N = 10 only, shorter runs")
    p.add_argument("--json", help="write every row as JSON")
    p.set_defaults(func=cmd_bench)
