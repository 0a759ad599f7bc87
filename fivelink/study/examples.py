"""What the scripts in ``examples/`` share: their command line. They are loaded by file
path (not as a package), so what they share lives here."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["example_parser"]


def example_parser(
    doc: str,
    script: str,
    horizon: bool = False,
    out: str = "out",
    out_help: str = "output folder (examples/out/)",
) -> argparse.ArgumentParser:
    """The parser of an example script: described by the first line of its docstring
    ``doc``, with ``--out`` (default: the folder ``out`` beside ``script``) and, with
    ``horizon``, ``--N`` (default the study's 10)."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    default = Path(script).resolve().parent / out
    parser.add_argument("--out", type=Path, default=default, help=out_help)
    if horizon:
        parser.add_argument("--N", type=int, default=10, help="horizon (study: 10)")
    return parser
