"""``fivelink info`` and ``fivelink cartpole``: the models, and the cart-pole validation."""

from __future__ import annotations

import argparse

import numpy as np

from ..fileio import write_result
from .common import (
    add_output_options,
    add_solver_options,
    finite_float,
    positive_int,
    print_metrics,
)

__all__ = ["register"]

NOMINAL_Q = np.array([-0.4423, 0.6366, 0.1178, 2.1660, 0.5013, 3.0865, 0.7103])
"""A single-stance pose: the first state of the FROST 0.05 m gait, rounded."""

CARTPOLE_KEYS = [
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
]


def cmd_info(args: argparse.Namespace) -> int:
    from ..robot.model import CartPole, Walker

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
        metrics = {
            "masses_kg": walker.masses(),
            "total_mass_kg": walker.total_mass,
            "q_names": list(walker.q_names),
            "nominal_q": q,
            "stance_toe_m": p_st,
            "swing_toe_m": p_sw,
            "sx_instructions": counts,
        }
        write_result(args.json, "info", {"urdf": str(walker.urdf_path)}, metrics)
    return 0


def cmd_cartpole(args: argparse.Namespace) -> int:
    from ..study import cartpole as cps

    setting = cps.CartPoleSetting(
        example=args.example,
        duration=args.duration,
        backend=args.solver,
        codegen=False if args.no_codegen else None,
        integrator=args.integrator,
        N=args.N,
    )
    run = (cps.regulate if args.mode == "regulate" else cps.track)(setting, progress=not args.quiet)
    m = run.metrics
    m["generated"] = run.generated
    title = (
        f"cart-pole {args.mode}, example {args.example} "
        f"({args.solver or 'default'} back end, N = {args.N})"
    )
    print_metrics(title, m, CARTPOLE_KEYS)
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
        write_result(args.json, "cartpole", params, m)
    return 0


def register(sub) -> None:
    """Add ``info`` and ``cartpole`` to the command parsers."""
    p = sub.add_parser("info", help="print the walker and cart-pole models")
    p.add_argument("--urdf", help="a walker URDF other than the shipped one")
    p.add_argument("--json", help="write the summary as JSON to this path")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("cartpole", help="the cart-pole validation (Table I, Figs 2-3)")
    p.add_argument("--example", type=int, choices=(1, 2), default=1)
    p.add_argument("--mode", choices=("regulate", "track"), default="regulate")
    add_solver_options(p)
    p.add_argument("--integrator", choices=("euler", "rk4"), default="rk4")
    p.add_argument("--N", type=positive_int, default=200, help="horizon (Table I: 200)")
    p.add_argument("--duration", type=finite_float, default=10.0, help="simulated time [s]")
    add_output_options(p)
    p.set_defaults(func=cmd_cartpole)
