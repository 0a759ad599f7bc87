"""The ``fivelink`` command: one parser, one function per command."""

from __future__ import annotations

import argparse
import sys

from codegen import CodegenError
from nmpc import NMPCError

from ..errors import FiveLinkError
from ..fileio import check_output
from . import cache, campaign, climb, experiments, gaits, models, solo12, study

OUTPUTS = ("json", "html", "png", "run", "plot")
"""options that name a file a command writes: checked before the command runs"""
IMAGES = ("png", "plot")
"""of those, the ones that name a picture (their suffix names its format)"""


def _check_before_work(args: argparse.Namespace) -> None:
    """Every output path writable and every picture's format known, the server's
    address valid, the cache's size limit readable: before any long work."""
    from ..cache import default_limit

    default_limit()
    for name in OUTPUTS:
        value = getattr(args, name, None)
        if value:
            check_output(value, f"--{name}")
            if name in IMAGES:
                from ..viz.figures import check_image_format

                check_image_format(value, f"--{name}")
    if getattr(args, "host", None) is not None and _serves(args):
        from ..viz.server import check_host

        check_host(args.host)


def _serves(args: argparse.Namespace) -> bool:
    if args.command == "animate":
        return args.serve or not (args.html or args.png)
    return bool(getattr(args, "serve", False))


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
    for module in (models, study, experiments, climb, campaign, gaits, cache, solo12):
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        _check_before_work(args)
        code = int(args.func(args) or 0)
        if args.command != "cache":
            cache.keep_under_limit()
        return code
    except (FiveLinkError, NMPCError, CodegenError, OSError) as err:
        print(f"fivelink {args.command}: error: {err}", file=sys.stderr)
        return 2
