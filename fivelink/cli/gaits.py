"""``fivelink gaits build`` and ``fivelink gaits list``: the gait library."""

from __future__ import annotations

import argparse
from contextlib import contextmanager, nullcontext

from ..fileio import write_result
from .campaign import add_engine_options
from .common import finite_float

__all__ = ["register"]


@contextmanager
def _executor(args: argparse.Namespace):
    """A Dask client's executor for --workers / --scheduler."""
    from ..campaign.engine import dask_client

    with dask_client(args.workers, args.scheduler, args.connect_timeout) as client:
        yield client.get_executor()


def cmd_gaits_build(args: argparse.Namespace) -> int:
    import time

    from ..gaits.build import build_library, build_transitions, check_out_dir
    from ..gaits.library import GaitLibrary
    from ..gaits.storage import shipped_gait_dir

    check_out_dir(args.out, "--out")
    on_dask = args.workers is not None or args.scheduler is not None
    t_start = time.perf_counter()
    with _executor(args) if on_dask else nullcontext() as executor:
        build_library(heights=args.heights, out_dir=args.out, progress=True, executor=executor)
        if not args.no_transitions:
            folder = shipped_gait_dir() if args.out is None else args.out
            build_transitions(GaitLibrary.load(folder), progress=True, executor=executor)
    where = "in this process" if executor is None else "on Dask"
    print(f"library built {where} in {time.perf_counter() - t_start:.1f} s")
    return 0


def cmd_gaits_list(args: argparse.Namespace) -> int:
    from ..gaits.build import format_table
    from ..gaits.library import GaitLibrary

    lib = GaitLibrary.load(args.dir)
    print(format_table(list(lib)))
    if args.json:
        rows = [{"height": g.height, "direction": g.direction, **g.meta} for g in lib]
        write_result(args.json, "gaits list", {"dir": args.dir}, {"count": len(rows)}, rows)
    return 0


def register(sub) -> None:
    """Add ``gaits build`` and ``gaits list`` to the command parsers."""
    p = sub.add_parser("gaits", help="the stair gait library")
    gsub = p.add_subparsers(dest="gaits_command", required=True)
    g = gsub.add_parser("build", help="optimize the gaits (direct collocation, IPOPT)")
    g.add_argument(
        "--heights", type=finite_float, nargs="+", help="rises [m] (default: the study's)"
    )
    g.add_argument("--out", help="output folder (default: the package's gait folder)")
    g.add_argument(
        "--no-transitions",
        action="store_true",
        help="skip the transition steps between every pair of gaits (210, a few minutes)",
    )
    add_engine_options(
        g, "build on an embedded Dask cluster of N worker processes (default: serial, here)"
    )
    g.set_defaults(func=cmd_gaits_build)
    g = gsub.add_parser("list", help="print the gaits of a library")
    g.add_argument("--dir", help="library folder (default: the shipped one)")
    g.add_argument("--json", help="write the table as JSON")
    g.set_defaults(func=cmd_gaits_list)
