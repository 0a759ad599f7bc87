"""What the commands share: the printed figures, the option types, the live view."""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time

from nmpc import BACKENDS

__all__ = [
    "run_settings",
    "print_metrics",
    "positive_int",
    "nonnegative_int",
    "finite_float",
    "add_solver_options",
    "add_output_options",
    "serve_until_interrupted",
]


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


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _int_at_least(text, 1)


def nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    return _int_at_least(text, 0)


def _int_at_least(text: str, lo: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= {lo}, got {text!r}") from None
    if value < lo:
        raise argparse.ArgumentTypeError(f"must be an integer >= {lo}, got {value}")
    return value


def finite_float(text: str) -> float:
    """argparse type: a finite number (no nan, no inf)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def run_settings(args: argparse.Namespace) -> dict:
    """The settings every closed-loop command shares: horizon, back end, generated C,
    torque noise and its seed, the plant's mass scale, the swing-foot weight."""
    return dict(
        N=getattr(args, "N", None),  # None: the command sets the horizon itself
        backend=args.solver,
        codegen=False if args.no_codegen else None,
        torque_noise=args.torque_noise,
        seed=args.seed,
        mass_scale=args.mass_scale,
        swing_foot_weight=args.swing_foot_weight,
    )


def add_solver_options(p: argparse.ArgumentParser) -> None:
    """--solver and --no-codegen."""
    p.add_argument(
        "--solver",
        choices=BACKENDS,
        default=None,
        help="NMPC back end (default: rti, Gauss-Newton RTI with HPIPM)",
    )
    p.add_argument("--no-codegen", action="store_true", help="solve in process, no C")


def add_output_options(p: argparse.ArgumentParser, plot: bool = True) -> None:
    """--quiet, --json and (optionally) --plot."""
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--json", help="write the metrics as JSON")
    if plot:
        p.add_argument("--plot", help="write a plot (PNG)")


def serve_until_interrupted(walker, t, q, stairs, host: str, loop: bool) -> int:
    """Play a run from a meshcat server on ``host`` until Ctrl-C, then stop the server;
    returns 130 (the shell's code for an interrupt)."""
    from ..viz.server import serve

    vis = serve(walker, t, q, stairs, host=host, loop=loop)
    # a SIGTERM ends this process through the finally below, which stops the server
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        print("Ctrl-C stops the server")
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        return 130
    finally:
        vis.close()
