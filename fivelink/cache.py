"""What the package's cache folder holds, and keeping it small.

The folder (:func:`fivelink.fileio.cache_dir`) holds what is derived from the model and
cheap enough to compute again: compiled controllers (one folder ``<name>-<hash>`` each,
its library and its recorded hash), the benchmark's C harness, and the steps computed
on demand (``gaits/``, ``transitions/``, ``reveals/``, one ``.npz`` each). Entries are
named by the hash of what they were made from, so removing any of them costs only the
time to make it again. Left behind by killed processes: ``.build-*``, ``.gen-*``,
``.trash-*`` and ``.harness-*`` folders of compiles and ``.*.tmp*`` files of atomic
writes; they are removed once they are older than :data:`STALE_AFTER_S` (younger ones
may belong to a run in progress).
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from .errors import ConfigError

__all__ = [
    "Entry",
    "entries",
    "leftovers",
    "summary",
    "prune",
    "clear",
    "parse_size",
    "default_limit",
    "touch",
    "DEFAULT_LIMIT_BYTES",
    "LIMIT_ENV",
    "STALE_AFTER_S",
]

DEFAULT_LIMIT_BYTES = 500 * 2**20
"""cache size kept by ``fivelink cache prune`` [bytes] (a climb adds about 0.4 MB: steps
computed on demand and, for new controller settings, a 0.3-2 MB library)"""
LIMIT_ENV = "FIVELINK_CACHE_LIMIT"
"""environment variable that sets that size (e.g. ``200M``, ``2G``, ``0`` for none)"""
STALE_AFTER_S = 3600.0
"""[s] age past which a temporary file or folder is a killed process's leftover"""
STEP_KINDS = ("gaits", "transitions", "reveals")
TEMPORARY_PREFIXES = (".build-", ".gen-", ".trash-", ".harness-")
UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


@dataclass(frozen=True)
class Entry:
    """One thing the cache holds: removed whole or not at all."""

    path: Path
    kind: str  # "library", "harness", "gaits", "transitions", "reveals"
    size: int  # [bytes]
    last_used: float  # [s since the epoch] the later of its modification and access


def entries(root: Path) -> list[Entry]:
    """Every entry under the cache folder root, least recently used first."""
    found = []
    for item in _listing(root):
        if item.name.startswith("."):
            continue
        if item.is_dir() and item.name in STEP_KINDS:
            found += [_entry(f, item.name) for f in _listing(item) if _is_step_file(f)]
        elif item.is_dir() and (item / "meta.json").is_file():
            found.append(_entry(item, "library"))
        elif item.is_file() and item.name.startswith("harness-"):
            found.append(_entry(item, "harness"))
    return sorted(found, key=lambda e: (e.last_used, str(e.path)))


def leftovers(root: Path, now: float | None = None) -> list[Path]:
    """Temporary folders and files of killed processes, older than STALE_AFTER_S."""
    now = time.time() if now is None else now
    candidates = [p for p in _listing(root) if p.name.startswith(TEMPORARY_PREFIXES)]
    for folder in [root, *(root / kind for kind in STEP_KINDS)]:
        candidates += [p for p in _listing(folder) if _is_temporary_file(p)]
    return [p for p in candidates if now - _mtime(p) > STALE_AFTER_S]


def summary(root: Path, limit: int | None = None) -> dict:
    """Counts and sizes [bytes] per kind, the total, the limit and the leftovers."""
    limit = default_limit() if limit is None else limit
    found = entries(root)
    kinds = {}
    for entry in found:
        count, size = kinds.get(entry.kind, (0, 0))
        kinds[entry.kind] = (count + 1, size + entry.size)
    stale = leftovers(root)
    return {
        "folder": str(root),
        "kinds": {k: {"entries": c, "bytes": s} for k, (c, s) in sorted(kinds.items())},
        "entries": len(found),
        "bytes": sum(e.size for e in found),
        "limit_bytes": limit,
        "leftovers": len(stale),
        "leftover_bytes": sum(_size(p) for p in stale),
    }


def prune(root: Path, limit: int | None = None) -> tuple[list[Path], int]:
    """Remove the leftovers, then the least recently used entries until the rest take
    at most ``limit`` bytes (None: :func:`default_limit`; 0: no limit). Returns the
    removed paths and the bytes freed."""
    limit = default_limit() if limit is None else limit
    removed, freed = [], 0
    for path in leftovers(root):
        freed += _size(path)
        _remove(path)
        removed.append(path)
    found = entries(root)
    total = sum(e.size for e in found)
    for entry in found:
        if not limit or total <= limit:
            break
        _remove(entry.path)
        removed.append(entry.path)
        total -= entry.size
        freed += entry.size
    return removed, freed


def clear(root: Path) -> tuple[list[Path], int]:
    """Remove every entry and leftover (temporary files younger than STALE_AFTER_S are
    kept: they may belong to a run in progress). Returns the removed paths and bytes."""
    doomed = [e.path for e in entries(root)] + leftovers(root)
    freed = sum(_size(p) for p in doomed)
    for path in doomed:
        _remove(path)
    return doomed, freed


def touch(path: Path) -> None:
    """Record a use of a cache entry (its modification time: access times are not kept
    by every file system), so that pruning removes what has not been used longest."""
    try:
        os.utime(path)
    except OSError:
        pass  # a read-only cache: it is not pruned either


def parse_size(text: str, name: str = "size") -> int:
    """Bytes of a size like ``500M``, ``2G``, ``1.5G``, ``800K`` or ``0`` (powers of 1024);
    ConfigError naming the text otherwise."""
    raw = str(text).strip().upper().removesuffix("B").removesuffix("I")
    number, unit = (raw[:-1], raw[-1]) if raw[-1:] in UNITS and raw[-1:] else (raw, "")
    try:
        value = float(number) * UNITS[unit]
    except ValueError:
        value = -1.0
    if not (value >= 0 and value < 2**63):
        raise ConfigError(
            f"{name} is {text!r}; give bytes or a number with K, M, G or T (e.g. 500M), "
            f">= 0 (0: no limit)"
        )
    return int(value)


def default_limit() -> int:
    """$FIVELINK_CACHE_LIMIT in bytes when set, else DEFAULT_LIMIT_BYTES."""
    text = os.environ.get(LIMIT_ENV)
    return DEFAULT_LIMIT_BYTES if not text else parse_size(text, f"${LIMIT_ENV}")


def _listing(folder: Path) -> list[Path]:
    try:
        return sorted(folder.iterdir())
    except (FileNotFoundError, NotADirectoryError):
        return []


def _is_step_file(path: Path) -> bool:
    return path.is_file() and path.suffix == ".npz" and not path.name.startswith(".")


def _is_temporary_file(path: Path) -> bool:
    return path.is_file() and path.name.startswith(".") and ".tmp" in path.name


def _entry(path: Path, kind: str) -> Entry:
    files = [path] if path.is_file() else [f for f in path.rglob("*") if f.is_file()]
    stats = [_stat(f) for f in files]
    size = sum(s.st_size for s in stats if s)
    used = max([max(s.st_mtime, s.st_atime) for s in stats if s] or [_mtime(path)])
    return Entry(path, kind, size, used)


def _stat(path: Path):
    try:
        return path.stat()
    except OSError:
        return None


def _mtime(path: Path) -> float:
    info = _stat(path)
    return info.st_mtime if info else 0.0


def _size(path: Path) -> int:
    if path.is_file():
        info = _stat(path)
        return info.st_size if info else 0
    return sum((_stat(f).st_size if _stat(f) else 0) for f in path.rglob("*") if f.is_file())


def _remove(path: Path) -> None:
    """Remove a file or folder; one already gone (another process pruning) is fine."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)
