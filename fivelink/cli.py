"""The ``fivelink`` command."""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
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
    from .model import CartPole, Walker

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
    from .library import build_library

    build_library(heights=args.heights, out_dir=args.out, progress=True)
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
    import time

    from . import viz
    from .model import Walker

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

    p = sub.add_parser("gaits", help="the stair gait library")
    gsub = p.add_subparsers(dest="gaits_command", required=True)
    g = gsub.add_parser("build", help="optimize the gaits (direct collocation, IPOPT)")
    g.add_argument("--heights", type=float, nargs="+", help="rises [m] (default: the study's)")
    g.add_argument("--out", help="output folder (default: the package's gait folder)")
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
