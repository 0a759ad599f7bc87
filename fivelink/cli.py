"""The ``fivelink`` command."""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from nmpc import BACKENDS, NMPCError

from .errors import FiveLinkError

__all__ = ["main", "write_json"]

# A nominal single-stance pose: the first state of the FROST 0.05 m gait, rounded.
NOMINAL_Q = np.array([-0.4423, 0.6366, 0.1178, 2.1660, 0.5013, 3.0865, 0.7103])


def write_json(path: str | Path, command: str, params: dict, metrics: dict, rows=None) -> None:
    """Write the stable JSON result object atomically (temporary name, then rename)."""
    doc = {"command": command, "params": params, "metrics": metrics, "rows": rows or []}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(doc, fh, indent=2, default=_json_default)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


# ------------------------------------------------------------------------- commands
def cmd_info(args: argparse.Namespace) -> int:
    from .robot.model import CartPole, Walker

    walker = Walker() if args.urdf is None else Walker.from_urdf(args.urdf)
    print(f"Walker: {walker.pin_model.name}  ({walker.urdf_path})")
    print("  link            mass [kg]")
    for link, mass in walker.masses().items():
        print(f"  {link:<15} {mass:8.2f}")
    print(f"  total mass      {walker.total_mass:8.2f}")
    print(f"  q  = [{', '.join(walker.q_names)}]   (nq = nv = {walker.nv})")
    print(f"  u  = [{', '.join(walker.input_names)}]   gear ratio {walker.gear_ratio[0]:g}")
    print(f"  reflected rotor inertia on each actuated joint: {walker.armature[3]:.3f} kg m^2")
    q = NOMINAL_Q
    p_st = np.array(walker.p_stance(q)).ravel()
    p_sw = np.array(walker.p_swing(q)).ravel()
    print(f"  nominal pose q = {np.array2string(q, precision=4)}")
    print(f"    stance toe ({walker.stance_frame}) at x = {p_st[0]:+.4f} m, z = {p_st[1]:+.4f} m")
    print(f"    swing toe  ({walker.swing_frame}) at x = {p_sw[0]:+.4f} m, z = {p_sw[1]:+.4f} m")
    counts = walker.node_counts()
    print("  SX instructions: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    cp = CartPole()
    print(f"CartPole: {cp.pin_model.name}  ({cp.urdf_path})")
    print("  " + ", ".join(f"{k} {v:g} kg" for k, v in cp.masses().items()))
    print(f"  pole length l = {cp.pole_length:g} m, theta = pi upright")
    print(f"  q = [{', '.join(cp.q_names)}], u = [{', '.join(cp.input_names)}]")
    if args.json:
        write_json(
            args.json,
            "info",
            {"urdf": str(walker.urdf_path)},
            {
                "masses_kg": walker.masses(),
                "total_mass_kg": walker.total_mass,
                "q_names": list(walker.q_names),
                "nominal_q": q,
                "stance_toe_m": p_st,
                "swing_toe_m": p_sw,
                "sx_instructions": counts,
            },
        )
    return 0


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)) and value and isinstance(value[0], float):
        return "[" + ", ".join(f"{v:.4g}" for v in value) + "]"
    return str(value)


def print_metrics(title: str, metrics: dict, keys=None) -> None:
    """A short two-column table of a run's figures."""
    print(title)
    for key in keys or metrics:
        if key in metrics:
            print(f"  {key:<22} {_fmt(metrics[key])}")


def cmd_cartpole(args: argparse.Namespace) -> int:
    from . import cartpole_study as cps

    codegen = False if args.no_codegen else None
    common = dict(
        duration=args.duration,
        backend=args.solver,
        codegen=codegen,
        integrator=args.integrator,
        N=args.N,
        progress=not args.quiet,
    )
    if args.mode == "regulate":
        run = cps.regulate(args.example, **common)
    else:
        run = cps.track(args.example, **common)
    m = run.metrics
    m["generated"] = run.generated
    print_metrics(
        f"cart-pole {args.mode}, example {args.example} "
        f"({args.solver or 'default'} back end, N = {args.N})",
        m,
        [
            "final_state",
            "final_error",
            "initial_error",
            "pos_err_rms",
            "vel_err_rms",
            "max_bound_violation",
            "saturated",
            "solve_ms_median",
            "solve_ms_p95",
            "failed_solves",
            "generated",
        ],
    )
    if args.plot:
        cps.plot_run(run, args.plot)
        print(f"  plot: {args.plot}")
    if args.json:
        params = {
            "example": args.example,
            "mode": args.mode,
            "N": args.N,
            "dt": cps.TABLE_I["dt"],
            "backend": args.solver or "default",
            "integrator": args.integrator,
            "duration_s": args.duration,
        }
        write_json(args.json, "cartpole", params, m)
    return 0


def cmd_gaits_build(args: argparse.Namespace) -> int:
    from .library import GaitLibrary, build_library, build_transitions, shipped_gait_dir

    build_library(heights=args.heights, out_dir=args.out, progress=True)
    if not args.no_transitions:
        folder = shipped_gait_dir() if args.out is None else args.out
        build_transitions(GaitLibrary.load(folder), progress=True)
    return 0


def cmd_gaits_list(args: argparse.Namespace) -> int:
    from .library import GaitLibrary, format_table

    lib = GaitLibrary.load(args.dir)
    print(format_table(list(lib)))
    if args.json:
        rows = [{"height": g.height, "direction": g.direction, **g.meta} for g in lib]
        write_json(args.json, "gaits list", {"dir": args.dir}, {"count": len(rows)}, rows)
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from . import viz
    from .robot.model import Walker

    walker = Walker()
    run = viz.load_run(args.run)
    t, q, stairs = run.t, run.q, run.stairs
    if args.html:
        print(f"wrote {viz.write_html(walker, t, q, stairs, args.html, loop=args.loop)}")
    if args.png:
        print(f"wrote {viz.plot_filmstrip(walker, t, q, stairs, args.png)}")
    if args.serve or not (args.html or args.png):
        vis = viz.serve(walker, t, q, stairs, host=args.host, loop=args.loop)
        try:
            print("Ctrl-C stops the server")
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            return 130
        finally:
            vis.close()
    return 0


# --------------------------------------------------------------- walker experiments
TRACK_KEYS = [
    "touchdown",
    "touchdown_error_m",
    "touchdown_x_m",
    "swing_z_at_T_m",
    "step_end_error_m",
    "pos_err_rms",
    "pos_err_max",
    "vel_err_rms",
    "vel_err_max",
    "pos_err_spectral",
    "vel_err_spectral",
    "max_bound_violation",
    "min_normal_force_N",
    "max_friction_ratio",
    "solve_ms_median",
    "solve_ms_p95",
    "failed_solves",
    "failure",
    "generated",
]


def _track_config(args: argparse.Namespace, **overrides):
    from .experiments import TrackConfig

    cfg = dict(
        height=getattr(args, "height", 0.05),
        direction=getattr(args, "direction", "up"),
        N=args.N,
        backend=args.solver,
        codegen=False if args.no_codegen else None,
        mass_scale=args.mass_scale,
        input_scale=args.input_scale,
        torque_noise=args.torque_noise,
        seed=args.seed,
        start_from=getattr(args, "start_from", None),
        torque_limit=args.torque_limit,
        slack=args.slack,
        swing_foot_weight=args.swing_foot_weight,
        contact_constraints=not args.no_contact_constraints,
        ground_friction=args.ground_friction,
    )
    if getattr(args, "recover", False):
        from .experiments import RECOVER_WEIGHTS

        cfg.update(recover=True, position_weight=RECOVER_WEIGHTS[0], velocity_weight=RECOVER_WEIGHTS[1])
    cfg.update(overrides)
    return TrackConfig(**cfg)


def cmd_track(args: argparse.Namespace) -> int:
    from . import experiments as ex
    from .plots import plot_track

    cfg = _track_config(args)
    result = ex.track(cfg, progress=not args.quiet)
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
            _padded(result.x_ref, n),
            result.u_ref,
            ex._walker(),
            result.plant.staircase.boxes(),
            title=f"{cfg.height:g} m {cfg.direction}, N = {cfg.N}",
        )
        print(f"  plot: {args.plot}")
    if args.json:
        write_json(args.json, "track", ex.config_params(cfg), m)
    return 0  # a fall is a result (reported above and in the JSON), not an error


def _padded(x_ref, n):
    extra = max(0, n - x_ref.shape[1])
    return np.hstack([x_ref, np.repeat(x_ref[:, -1:], extra, axis=1)])


def _run_table(args: argparse.Namespace, name: str) -> int:
    from . import experiments as ex

    base = _track_config(args)
    configs = {
        "table2": ex.table2_configs,
        "table3": ex.table3_configs,
        "table4": ex.table4_configs,
    }[name](base)

    def progress(i, n, row):
        if not args.quiet:
            print(
                f"  {i}/{n}: {row['height']:g} m {row['direction']}, N = {row['N']}: "
                f"touchdown error {1e3 * row['touchdown_error_m']:.2f} mm, "
                f"{row['failure'] or 'ok'}",
                file=sys.stderr,
            )

    rows = ex.run_rows(configs, progress)
    for row, cfg in zip(rows, configs):
        if cfg.preview_from is not None:
            row["old_height"] = cfg.preview_from
            row["swing_foot_weight"] = cfg.swing_foot_weight
    print(ex.format_rows(rows, name))
    if args.plot:
        from .plots import plot_table

        plot_table(args.plot, rows, name)
        print(f"plot: {args.plot}")
    if args.json:
        worst = max(r["touchdown_error_m"] for r in rows)
        write_json(
            args.json,
            name,
            ex.config_params(base),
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
    from . import experiments as ex

    res = ex.regulate(
        height=args.height,
        direction=args.direction,
        N=args.N,
        duration=args.duration,
        perturbation=args.perturbation,
        backend=args.solver,
        codegen=False if args.no_codegen else None,
        progress=not args.quiet,
    )
    m = res.metrics
    print_metrics(
        f"R-NMPC to a static pose of the {args.height:g} m {args.direction} gait "
        f"(t = {res.pose_time_s:.3f} s), N = {args.N}, LQR terminal cost",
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
        from .plots import plot_states_inputs

        plot_states_inputs(
            args.plot,
            res.sim.t,
            res.sim.x,
            res.sim.u,
            list(ex._walker().state_names),
            list(ex._walker().input_names),
            x_ref=np.repeat(res.x_set[:, None], res.sim.x.shape[1], axis=1),
            title="R-NMPC of the walker",
            reference_label="set point",
        )
        print(f"  plot: {args.plot}")
    if args.json:
        write_json(
            args.json,
            "regulate",
            {
                "height": args.height,
                "direction": args.direction,
                "N": args.N,
                "duration_s": args.duration,
                "perturbation_rad": args.perturbation,
                "x_set": res.x_set,
                "u_set": res.u_set,
            },
            m,
        )
    return 0


def cmd_robustness(args: argparse.Namespace) -> int:
    from . import experiments as ex

    rows = []
    for label, cfg in ex.robustness_configs(_track_config(args)):
        result = ex.track(cfg)
        row = {"case": label, **ex.config_params(cfg), **result.metrics, **ex.convergence(result)}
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
        write_json(
            args.json,
            "robustness",
            {"N": args.N},
            {"falls": sum(r["failure"] is not None for r in rows)},
            rows,
        )
    return 0


def cmd_noise(args: argparse.Namespace) -> int:
    from . import experiments as ex

    rows = ex.noise_study(sigmas=args.sigmas, seeds=range(args.seeds), base=_track_config(args))
    print(
        "| ground mu | sigma [N m] | seeds | falls | pos rms | vel rms | touchdown err [mm] | "
        "friction needed |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        ground = "no slip" if r["ground_friction"] >= ex.NO_SLIP else f"{r['ground_friction']:g}"
        print(
            f"| {ground} | {r['torque_noise']:g} | {r['seeds']} | {r['falls']} | "
            f"{r['pos_err_rms_mean']:.4f} ± {r['pos_err_rms_std']:.4f} | "
            f"{r['vel_err_rms_mean']:.4f} ± {r['vel_err_rms_std']:.4f} | "
            f"{1e3 * r['touchdown_error_m_mean']:.2f} ± {1e3 * r['touchdown_error_m_std']:.2f} | "
            f"{r['max_friction_ratio_mean']:.2f} ± {r['max_friction_ratio_std']:.2f} |"
        )
    if args.json:
        write_json(
            args.json,
            "noise",
            {"sigmas": args.sigmas, "seeds": args.seeds},
            {"falls": sum(r["falls"] for r in rows)},
            rows,
        )
    return 0


def cmd_compare_io(args: argparse.Namespace) -> int:
    from . import experiments as ex

    rows = ex.compare_io(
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
        write_json(
            args.json,
            "compare-io",
            {"torque_limit": args.torque_limit, "height": args.height, "direction": args.direction},
            {},
            rows,
        )
    return 0


def _staircase_rises(args: argparse.Namespace) -> tuple[float, ...]:
    from .climb import DEFAULT_RISES

    if args.random is not None:
        rng = np.random.default_rng(args.seed)
        return tuple(float(r) for r in rng.uniform(-args.rise_max, args.rise_max, args.random))
    if args.staircase:
        try:
            rises = [float(v) for v in args.staircase.split(",") if v.strip()]
        except ValueError:
            raise FiveLinkError(
                f"--staircase {args.staircase!r}: expected rises in m separated by commas, "
                f"e.g. '0.1,0.1,0,-0.05'"
            ) from None
    else:
        rises = list(DEFAULT_RISES)
    if args.steps is not None:
        rises = [rises[i % len(rises)] for i in range(args.steps)]
    return tuple(rises)


def cmd_climb(args: argparse.Namespace) -> int:
    from . import climb as cl
    from . import viz
    from .plots import plot_climb

    config = cl.ClimbConfig(
        rises=_staircase_rises(args),
        N=args.N,
        backend=args.solver,
        codegen=False if args.no_codegen else None,
        preview_s=args.preview,
        torque_noise=args.torque_noise,
        seed=args.seed,
        mass_scale=args.mass_scale,
        transition_gaits=not args.no_transition_gaits,
        swing_foot_weight=args.swing_foot_weight,
        replan=args.replan,
        model_error_gain=args.model_error_gain,
    )
    walker = cl.Walker()
    print(
        f"climbing {len(config.rises)} steps, rises [m]: "
        + ", ".join(f"{r:+.3f}" for r in config.rises),
        flush=True,
    )
    result = cl.climb(config, walker=walker, progress=not args.quiet)
    print(
        "| step | rise [m] | touchdown err [mm] | landing offset [mm] | max track err [m, rad] | "
        "min λz [N] | max |λx|/λz | solve ms |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in result.rows:
        print(
            f"| {r['step'] + 1} | {r['rise_m']:+.3f} | {1e3 * r['touchdown_error_m']:.2f} | "
            f"{1e3 * r['landing_offset_m']:+.1f} | {r['pos_err_max']:.4f} | "
            f"{r['min_normal_force_N']:.1f} | {r['max_friction_ratio']:.3f} | "
            f"{r['solve_ms_median']:.2f} |"
        )
    m = result.metrics
    print(
        f"steps completed: {m['steps_completed']}/{m['steps_planned']}, "
        f"failure: {m['failure'] or 'none'}, wall {m['wall_s']:.1f} s"
    )
    stairs = result.staircase.boxes()
    if args.html:
        print(
            f"animation: {viz.write_html(walker, result.t, result.q_physical, stairs, args.html)}"
        )
    if args.png:
        print(f"plot: {plot_climb(args.png, result, walker)}")
    if args.run:
        print(f"run: {viz.save_run(args.run, result.t, result.q_physical, stairs)}")
    if args.json:
        write_json(args.json, "climb", cl.config_params(config), m, result.rows)
    if args.serve:
        vis = viz.serve(walker, result.t, result.q_physical, stairs, host=args.host, loop=args.loop)
        try:
            print("Ctrl-C stops the server")
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            pass
        finally:
            vis.close()
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from . import bench

    rows, metrics = bench.run(quick=args.quick)
    bench.print_tables(rows, metrics)
    if args.json:
        write_json(args.json, "bench", {"quick": args.quick, "period_ms": 5.0}, metrics, rows)
    return 0


def _add_track_options(p: argparse.ArgumentParser, single: bool) -> None:
    if single:
        p.add_argument("--height", type=float, default=0.05, help="stair rise [m]")
        p.add_argument("--direction", choices=("up", "down"), default="up")
        p.add_argument(
            "--start-from",
            type=float,
            default=None,
            help="start from the first state of the gait of this rise [m]",
        )
        p.add_argument(
            "--recover",
            action="store_true",
            help="with --start-from: track the transition step from that gait onto this "
            "one (Q weights 100 on positions, 30 on rates)",
        )
    p.add_argument("--N", type=_positive_int, default=10, help="horizon (study: 10)")
    p.add_argument(
        "--solver",
        choices=BACKENDS,
        default=None,
        help="NMPC back end (default: rti, Gauss-Newton RTI with HPIPM)",
    )
    p.add_argument("--no-codegen", action="store_true", help="solve in process, no C")
    p.add_argument("--mass-scale", type=float, default=1.0, help="plant D scaled")
    p.add_argument("--input-scale", type=float, default=1.0, help="plant B scaled")
    p.add_argument("--torque-noise", type=float, default=0.0, help="sigma [N m]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--torque-limit", type=float, default=None, help="±limit [N m]")
    p.add_argument(
        "--ground-friction",
        type=float,
        default=0.6,
        help="the plant's friction coefficient (1e6: the study's ground, no slip)",
    )
    p.add_argument("--slack", action="store_true", help="soft state bounds (L1 slacks)")
    p.add_argument(
        "--swing-foot-weight", type=float, default=0.0, help="weight of the swing-toe position cost"
    )
    p.add_argument(
        "--no-contact-constraints",
        action="store_true",
        help="the study's NMPC: no friction cone on the predicted stance force",
    )
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--json", help="write the metrics as JSON")
    p.add_argument("--plot", help="write a plot (PNG)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fivelink",
        description="Nonlinear MPC of the planar five-link walker (RABBIT) on stairs.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="print the walker and cart-pole models")
    p.add_argument("--urdf", help="a walker URDF other than the shipped one")
    p.add_argument("--json", help="write the summary as JSON to this path")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("cartpole", help="the cart-pole validation (Table I, Figs 2-3)")
    p.add_argument("--example", type=int, choices=(1, 2), default=1)
    p.add_argument("--mode", choices=("regulate", "track"), default="regulate")
    p.add_argument(
        "--solver",
        choices=BACKENDS,
        default=None,
        help="NMPC back end (default: rti, Gauss-Newton RTI with HPIPM)",
    )
    p.add_argument("--no-codegen", action="store_true", help="solve in process, no C")
    p.add_argument("--integrator", choices=("euler", "rk4"), default="rk4")
    p.add_argument("--N", type=_positive_int, default=200, help="horizon (Table I: 200)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--json", help="write the metrics as JSON")
    p.add_argument("--plot", help="write the states and input plot (PNG)")
    p.set_defaults(func=cmd_cartpole)

    p = sub.add_parser("track", help="one step of TT-NMPC on a stair (the study's setting)")
    _add_track_options(p, single=True)
    p.set_defaults(func=cmd_track)
    for name, helptext, func in [
        ("table2", "Table II: every stair height, up and down", cmd_table2),
        ("table3", "Table III: N = 10, 30, 50, 100 on 0.05 m up", cmd_table3),
        ("table4", "Table IV: disturbance preview, stair height changes at t_d", cmd_table4),
    ]:
        p = sub.add_parser(name, help=helptext)
        _add_track_options(p, single=False)
        p.set_defaults(func=func)
    p = sub.add_parser("regulate", help="R-NMPC to a static pose of a gait")
    p.add_argument("--height", type=float, default=0.05)
    p.add_argument("--direction", choices=("up", "down"), default="up")
    p.add_argument("--N", type=_positive_int, default=40)
    p.add_argument("--duration", type=float, default=5.0, help="[s]")
    p.add_argument(
        "--perturbation",
        type=float,
        default=0.02,
        help="initial offset of every actuated joint [rad]",
    )
    p.add_argument("--solver", choices=BACKENDS, default=None)
    p.add_argument("--no-codegen", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--json")
    p.add_argument("--plot")
    p.set_defaults(func=cmd_regulate)
    p = sub.add_parser("robustness", help="perturbed starts and model mismatch (VI-A, VI-B)")
    _add_track_options(p, single=False)
    p.set_defaults(func=cmd_robustness)
    p = sub.add_parser("noise", help="torque noise, several seeds (VI-C)")
    _add_track_options(p, single=False)
    p.add_argument("--sigmas", type=float, nargs="+", default=[0.1, 0.5])
    p.add_argument("--seeds", type=_positive_int, default=10)
    p.set_defaults(func=cmd_noise)
    p = sub.add_parser("compare-io", help="TT-NMPC vs input-output linearization (VII)")
    _add_track_options(p, single=False)
    p.set_defaults(torque_limit=0.45)
    p.add_argument("--height", type=float, default=0.05)
    p.add_argument("--direction", choices=("up", "down"), default="up")
    p.set_defaults(func=cmd_compare_io)

    p = sub.add_parser("climb", help="walk up and down a staircase (the main job)")
    p.add_argument(
        "--staircase",
        help="rises [m], one per step, e.g. '0.1,0.1,0,-0.05' "
        "(default: 6 x 0.10 up, a landing, 4 x 0.05 down)",
    )
    p.add_argument("--steps", type=_positive_int, help="number of steps (the rises repeat)")
    p.add_argument(
        "--random",
        type=_positive_int,
        metavar="N",
        help="N steps of random rises in [-rise-max, rise-max] (seeded)",
    )
    p.add_argument("--rise-max", type=float, default=0.15, help="[m] for --random")
    p.add_argument(
        "--preview",
        type=float,
        default=None,
        help="[s] a step's rise becomes known this long before its touchdown",
    )
    p.add_argument("--N", type=_positive_int, default=20, help="horizon (20 samples, 0.1 s)")
    p.add_argument("--solver", choices=BACKENDS, default=None)
    p.add_argument("--no-codegen", action="store_true")
    p.add_argument("--torque-noise", type=float, default=0.0, help="sigma [N m]")
    p.add_argument("--mass-scale", type=float, default=1.0, help="plant D scaled")
    p.add_argument(
        "--swing-foot-weight",
        type=float,
        default=30.0,
        help="weight of the swing toe's position against its reference path",
    )
    p.add_argument(
        "--no-transition-gaits",
        action="store_true",
        help="at a change of rise, blend the two periodic gaits instead of tracking the "
        "optimized transition step",
    )
    p.add_argument(
        "--replan",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="plan each step (IPOPT, about 1 s) from the walker's own state after the "
        "impact, landing on the planned point (default: with --preview)",
    )
    p.add_argument(
        "--model-error-gain",
        type=float,
        default=0.0,
        help="per-sample gain of the controller's model-error estimate (offset-free "
        "NMPC; 0: off)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--html", default="climb.html", help="animation file ('' for none)")
    p.add_argument("--png", default="climb.png", help="plot file ('' for none)")
    p.add_argument("--run", help="write the run file for 'fivelink animate'")
    p.add_argument("--serve", action="store_true", help="play it in the browser (meshcat)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--loop", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--json")
    p.set_defaults(func=cmd_climb)

    p = sub.add_parser("bench", help="solve and evaluation times, generated C vs in process")
    p.add_argument("--quick", action="store_true", help="N = 10 only, shorter runs")
    p.add_argument("--json", help="write every row as JSON")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("gaits", help="the stair gait library")
    gsub = p.add_subparsers(dest="gaits_command", required=True)
    g = gsub.add_parser("build", help="optimize the gaits (direct collocation, IPOPT)")
    g.add_argument("--heights", type=float, nargs="+", help="rises [m] (default: the study's)")
    g.add_argument("--out", help="output folder (default: the package's gait folder)")
    g.add_argument(
        "--no-transitions",
        action="store_true",
        help="skip the transition steps between every pair of gaits (210, a few minutes)",
    )
    g.set_defaults(func=cmd_gaits_build)
    g = gsub.add_parser("list", help="print the gaits of a library")
    g.add_argument("--dir", help="library folder (default: the shipped one)")
    g.add_argument("--json", help="write the table as JSON")
    g.set_defaults(func=cmd_gaits_list)

    p = sub.add_parser("animate", help="play a run in the browser or export it")
    p.add_argument("run", help="a run file (JSON with t, q, stairs)")
    p.add_argument("--html", help="write a self-contained HTML animation")
    p.add_argument("--png", help="write a filmstrip picture")
    p.add_argument("--serve", action="store_true", help="start the meshcat server")
    p.add_argument("--host", default="127.0.0.1", help="server address (default 127.0.0.1)")
    p.add_argument("--loop", action="store_true", help="play in a loop")
    p.set_defaults(func=cmd_animate)
    return parser


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (FiveLinkError, NMPCError) as err:
        print(f"fivelink {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
