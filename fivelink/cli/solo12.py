"""``fivelink solo12-balance``: solo12 on four feet recovering from a push of its base."""

from __future__ import annotations

import argparse

from ..fileio import write_result
from ..limits import SOLO12_DT
from .common import finite_float, positive_int, print_metrics

__all__ = ["register"]

KEYS = [
    "base_err_max_m",
    "base_err_1s_m",
    "recovery_time_s",
    "final_error",
    "orientation_err_max_rad",
    "min_normal_force_N",
    "max_friction_ratio",
    "lift_off_samples",
    "slip_samples",
    "foot_drift_max_m",
    "max_torque_Nm",
    "solve_ms_median",
    "solve_ms_p95",
    "step_ms_median",
    "qp_solves",
    "qp_iters_median",
    "qp_solve_ms_median",
    "failed_solves",
    "generated",
]


def cmd_solo12_balance(args: argparse.Namespace) -> int:
    from ..quadruped.balance import BalanceConfig, balance

    config = BalanceConfig(
        push=args.push,
        direction=args.direction,
        duration=args.duration,
        N=args.N,
        codegen=False if args.no_codegen else None,
    )
    run = balance(config)
    m = run.metrics
    title = (
        f"solo12 balance: push {config.push:g} m/s along {config.direction}, R-NMPC N = "
        f"{config.N} ({'generated C' if run.generated else 'in process'}), {config.duration:g} s"
    )
    print_metrics(title, m, KEYS)
    if args.json:
        params = {
            "push_mps": config.push,
            "direction": config.direction,
            "duration_s": config.duration,
            "N": config.N,
            "dt": SOLO12_DT,
            "backend": "rti",
            "model": "single rigid body on four fixed feet; plant: full rigid-body dynamics",
        }
        write_result(args.json, "solo12-balance", params, m)
    return 0


def register(sub) -> None:
    """Add ``solo12-balance`` to the command parsers."""
    p = sub.add_parser(
        "solo12-balance",
        help="solo12 on four feet recovering from a push (R-NMPC, generated C)",
    )
    p.add_argument("--push", type=finite_float, default=0.5, help="base speed at t = 0 [m/s]")
    p.add_argument("--direction", choices=("x", "y", "z"), default="x", help="world axis")
    p.add_argument("--duration", type=finite_float, default=2.0, help="simulated time [s]")
    p.add_argument("--N", type=positive_int, default=20, help="horizon (10 ms samples)")
    p.add_argument("--no-codegen", action="store_true", help="solve in process, no C")
    p.add_argument("--json", help="write the metrics as JSON")
    p.set_defaults(func=cmd_solo12_balance)
