"""The ``fivelink`` command: one parser, one function per command."""

from __future__ import annotations

import argparse
import sys

from nmpc import NMPCError

from ..errors import FiveLinkError
from . import campaign, climb, gaits, models, study

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fivelink",
        description="Nonlinear MPC of the planar five-link walker (RABBIT) on stairs.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for module in (models, study, climb, campaign, gaits):
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (FiveLinkError, NMPCError) as err:
        print(f"fivelink {args.command}: error: {err}", file=sys.stderr)
        return 2
