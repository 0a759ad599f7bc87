"""The ``fivelink`` command: one parser, one function per command."""

from __future__ import annotations

import argparse
import sys

from codegen import CodegenError
from nmpc import NMPCError

from ..errors import FiveLinkError
from ..fileio import check_output
from . import climb, gaits, models, study

OUTPUTS = ("json", "html", "png", "run", "plot")
"""options that name a file a command writes: checked before the command runs"""

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """argparse with its errors on one line (what is wrong, and where the options are)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (`{self.prog} --help` lists the options)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="fivelink",
        description="Nonlinear MPC of the planar five-link walker (RABBIT) on stairs.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in (models, study, climb, gaits):
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        for name in OUTPUTS:
            if getattr(args, name, None):
                check_output(getattr(args, name), f"--{name}")
        return int(args.func(args) or 0)
    except (FiveLinkError, NMPCError, CodegenError, OSError) as err:
        print(f"fivelink {args.command}: error: {err}", file=sys.stderr)
        return 2
