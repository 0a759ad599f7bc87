"""``fivelink gaits build`` and ``fivelink gaits list``: the gait library."""

from __future__ import annotations

import argparse

from ..fileio import write_result
from .common import finite_float

__all__ = ["register"]


def cmd_gaits_build(args: argparse.Namespace) -> int:
    from ..gaits.build import build_library, build_transitions
    from ..gaits.library import GaitLibrary
    from ..gaits.storage import shipped_gait_dir

    from ..gaits.build import check_out_dir

    check_out_dir(args.out, "--out")
    build_library(heights=args.heights, out_dir=args.out, progress=True)
    if not args.no_transitions:
        folder = shipped_gait_dir() if args.out is None else args.out
        build_transitions(GaitLibrary.load(folder), progress=True)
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
    g.set_defaults(func=cmd_gaits_build)
    g = gsub.add_parser("list", help="print the gaits of a library")
    g.add_argument("--dir", help="library folder (default: the shipped one)")
    g.add_argument("--json", help="write the table as JSON")
    g.set_defaults(func=cmd_gaits_list)
