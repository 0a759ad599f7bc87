"""Files the package writes: atomically (a temporary name in the target folder, then a
rename), so that an interrupted write never leaves a truncated file under the real name;
and the stable JSON result object of every command."""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Callable
from pathlib import Path

import numpy as np

__all__ = [
    "atomic_write",
    "write_bytes",
    "write_text",
    "json_default",
    "write_result",
    "check_output",
    "cache_dir",
    "codegen_options",
    "CACHE_ENV",
]

APP = "fivelink"
CACHE_ENV = "FIVELINK_CACHE"
"""environment variable that names the package's cache folder"""


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a new file in path's folder, then rename it over path.

    The temporary file is created with mode 0666 less the umask, as any new file (it
    keeps path's suffix, so writers that read the format from it still can); on any
    error it is removed and the error propagates. Returns path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp{path.suffix}")
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def check_output(path: str | Path, what: str = "output") -> Path:
    """The path of a file to be written later, checked now (before any long work): not
    a folder, its folder created if missing, and a file can be created there. Raises
    ConfigError naming the path and the reason."""
    from .errors import ConfigError

    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{what} '{path}' is a folder; give a file name")
    existing = path.parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(
            f"{what} '{path}' cannot be written: '{existing}' is a file, not a folder"
        )
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        probe = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.probe")
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        probe.unlink()
    except OSError as err:
        raise ConfigError(f"{what} '{path}' cannot be written: {err.strerror or err}") from None
    return path


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write bytes to path atomically; returns path."""
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


def write_text(path: str | Path, text: str) -> Path:
    """Write text (UTF-8) to path atomically; returns path."""
    return write_bytes(path, text.encode("utf-8"))


def json_default(obj):
    """JSON for NumPy arrays and scalars and paths (``json.dumps(default=...)``)."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def write_result(
    path: str | Path, command: str, params: dict, metrics: dict, rows: list | None = None
) -> Path:
    """The stable result object ``{"command", "params", "metrics", "rows"}``, atomically."""
    doc = {"command": command, "params": params, "metrics": metrics, "rows": rows or []}
    return write_text(path, json.dumps(doc, indent=2, default=json_default) + "\n")


def cache_dir() -> Path:
    """The package's private cache folder (compiled controllers, steps computed on
    demand): ``$FIVELINK_CACHE``, else ``$XDG_CACHE_HOME/fivelink``, else
    ``~/.cache/fivelink``; created with mode 0700, refused when others can write it."""
    from codegen import cache_dir as private_dir

    return private_dir(APP, CACHE_ENV)


def codegen_options() -> dict:
    """``codegen_options`` for the controllers: compile into the package's cache (the
    folder is made when a compile needs it; if it cannot be, the controller warns and
    solves in process)."""
    return {"cache": cache_dir}
