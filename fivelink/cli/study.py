"""The ``study`` command: every experiment of the study, its numbers beside ours, as
one report."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import ConfigError
from ..fileio import check_output, write_result

__all__ = ["register"]


def cmd_study(args: argparse.Namespace) -> int:
    from ..study.reproduce import run_study, stderr_log, write_study

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out '{out}' is a file; give a folder for the report")
    check_output(out / "study.md", "--out")
    run = run_study(out, args.setup, args.quick, log=None if args.quiet else stderr_log)
    command = "fivelink study --out DIR --setup " + args.setup + (" --quick" if args.quick else "")
    md, js = write_study(run, out, command)
    print(f"report: {md}")
    print(f"rows: {js}")
    for sec in run.sections:
        print(f"  {sec.title}: {sec.seconds:.0f} s, figures: {', '.join(sec.figures) or '-'}")
    if args.json:
        doc = run.as_json()
        write_result(args.json, "study", doc["params"], doc["metrics"], doc["rows"])
    return 0


def _add_study(sub) -> None:
    p = sub.add_parser(
        "study", help="every experiment of the study, its numbers beside ours, as a report"
    )
    p.add_argument(
        "--out",
        required=True,
        help="folder for study.md, study.json and the PNGs (in study_figures/)",
    )
    p.add_argument(
        "--setup",
        choices=("study", "ours", "both"),
        default="both",
        help="the study's choices (IPOPT, 14 states, no friction rows, no-slip ground, "
        "no swing-foot or terminal cost), our defaults, or both (default)",
    )
    p.add_argument(
        "--quick", action="store_true", help="a subset of every experiment (a few minutes)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--json", help="write every row as JSON (also in DIR/study.json)")
    p.set_defaults(func=cmd_study)


def register(sub) -> None:
    """Add ``study`` to the command parsers."""
    _add_study(sub)
