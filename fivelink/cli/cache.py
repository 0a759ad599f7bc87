"""``fivelink cache info|prune|clear``: the package's cache folder."""

from __future__ import annotations

import argparse

from ..fileio import write_result

__all__ = ["register", "keep_under_limit"]


def _mb(size: int) -> str:
    return f"{size / 2**20:.1f} MB"


def cmd_cache_info(args: argparse.Namespace) -> int:
    from ..cache import summary
    from ..fileio import cache_dir

    info = summary(cache_dir())
    limit = info["limit_bytes"]
    print(f"cache folder {info['folder']}")
    for kind, row in info["kinds"].items():
        print(f"  {kind:<12} {row['entries']:6d} entries  {_mb(row['bytes']):>10}")
    print(f"  {'total':<12} {info['entries']:6d} entries  {_mb(info['bytes']):>10}")
    print(f"  limit        {_mb(limit) if limit else 'none':>25}  (fivelink cache prune)")
    if info["leftovers"]:
        print(f"  leftovers of killed runs: {info['leftovers']} ({_mb(info['leftover_bytes'])})")
    if args.json:
        write_result(args.json, "cache info", {}, info)
    return 0


def cmd_cache_prune(args: argparse.Namespace) -> int:
    from ..cache import default_limit, parse_size, prune
    from ..fileio import cache_dir

    limit = default_limit() if args.max_size is None else parse_size(args.max_size, "--max-size")
    removed, freed = prune(cache_dir(), limit)
    print(f"removed {len(removed)} entries ({_mb(freed)}); limit {_mb(limit) if limit else 'none'}")
    return 0


def cmd_cache_clear(args: argparse.Namespace) -> int:
    from ..cache import clear
    from ..fileio import cache_dir

    removed, freed = clear(cache_dir())
    print(f"removed {len(removed)} entries ({_mb(freed)}) from {cache_dir()}")
    return 0


def keep_under_limit() -> None:
    """After a command: prune the cache when it has grown past its limit (one line on
    stderr says what went). Silent when the cache cannot be read: it is not needed."""
    import sys

    from codegen import CodegenError

    from ..cache import default_limit, prune
    from ..errors import ConfigError
    from ..fileio import cache_dir

    try:
        removed, freed = prune(cache_dir(), default_limit())
    except (CodegenError, ConfigError, OSError):
        return
    if removed:
        print(
            f"fivelink: cache pruned: {len(removed)} least recently used entries "
            f"({_mb(freed)}) removed to keep it under {_mb(default_limit())}",
            file=sys.stderr,
        )


def register(sub) -> None:
    """Add ``cache info``, ``cache prune`` and ``cache clear`` to the command parsers."""
    p = sub.add_parser("cache", help="the cache folder (compiled controllers, computed steps)")
    csub = p.add_subparsers(dest="cache_command", required=True)
    c = csub.add_parser("info", help="what the cache holds, by kind, and its size limit")
    c.add_argument("--json", help="write the figures as JSON")
    c.set_defaults(func=cmd_cache_info)
    c = csub.add_parser(
        "prune",
        help="remove leftovers of killed runs, then the least recently used entries "
        "until the cache fits its limit",
    )
    c.add_argument(
        "--max-size",
        help="size to keep, e.g. 200M or 2G (default: $FIVELINK_CACHE_LIMIT, else 500M; "
        "0: no limit)",
    )
    c.set_defaults(func=cmd_cache_prune)
    c = csub.add_parser("clear", help="remove every entry (all are made again when needed)")
    c.set_defaults(func=cmd_cache_clear)
