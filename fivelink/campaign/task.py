"""One run of a campaign: a climb, its content key, and the record a worker returns.

The key is the SHA-256 of what the climb's outcome depends on: the package version,
every ClimbConfig field (the staircase included) and the hash of the gait library's
index files; so a finished run is found again by the same key, and a run under other
code or another library is a different run.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import time
import traceback
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from importlib import metadata

from ..climb.config import ClimbConfig, config_params
from ..gaits.storage import INDEX_NAME, TRANSITION_DIR, shipped_gait_dir

__all__ = ["Task", "make_task", "run_task", "package_version", "library_hash", "WorkerMismatch"]


class WorkerMismatch(RuntimeError):
    """A worker whose package version or gait library is not the campaign's: its
    results would be stored under keys they do not belong to."""


@functools.cache
def package_version() -> str:
    """The installed fivelink's version ("unknown" when it is not installed)."""
    try:
        return metadata.version("fivelink")
    except metadata.PackageNotFoundError:
        return "unknown"


@functools.cache
def library_hash() -> str:
    """SHA-256 of the shipped gait library's index files (gaits and transitions): a
    rebuilt library changes it."""
    digest = hashlib.sha256()
    folder = shipped_gait_dir()
    for path in (folder / INDEX_NAME, folder / TRANSITION_DIR / INDEX_NAME):
        digest.update(path.read_bytes() if path.is_file() else b"")
    return digest.hexdigest()


@dataclass(frozen=True)
class Task:
    """A climb of the campaign and where it came from."""

    key: str
    """SHA-256 hex of (version, library, config)"""
    point: dict
    """the sweep point (sweep key -> value)"""
    config: ClimbConfig
    version: str
    """fivelink version the campaign runs"""
    library: str
    """gait library hash the campaign runs with"""


def task_key(config: ClimbConfig, version: str, library: str) -> str:
    """The content key of a climb under this version and library."""
    doc = {"fivelink": version, "library": library, "climb": asdict(config)}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def make_task(point: dict, config: ClimbConfig) -> Task:
    """The task of a sweep point under the installed package and library."""
    version, library = package_version(), library_hash()
    return Task(task_key(config, version, library), dict(point), config, version, library)


def _worker_name() -> str:
    try:
        from distributed import get_worker

        worker = get_worker()
        return str(worker.name if worker.name is not None else worker.address)
    except (ImportError, ValueError):
        return "local"


def run_task(task: Task) -> dict:
    """Run the climb of `task` and return its record (JSON-able). A climb that raises
    is recorded as failed with the exception; a worker on other code or another gait
    library raises :class:`WorkerMismatch` (nothing is recorded)."""
    from ..climb.run import climb

    here = (package_version(), library_hash())
    if here != (task.version, task.library):
        raise WorkerMismatch(
            f"worker {_worker_name()} runs fivelink {here[0]} with gait library "
            f"{here[1][:12]}, the campaign {task.version} with {task.library[:12]}"
        )
    t0, cpu0 = time.perf_counter(), time.process_time()
    metrics, rows, error = {}, [], None
    try:
        result = climb(task.config)
        metrics, rows = result.metrics, result.rows
    except Exception as exc:  # a run that raises is a result of the sweep, not a crash
        # the whole traceback: a run that raised must be debuggable from its record
        error = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)).strip()
    failure = metrics.get("failure") if error is None else f"error: {error.splitlines()[-1]}"
    return {
        "key": task.key,
        "fivelink": task.version,
        "library": task.library,
        "point": task.point,
        "config": config_params(task.config),
        "metrics": metrics,
        "rows": rows,
        "failure": failure,
        "error": error,
        "wall_s": time.perf_counter() - t0,
        "cpu_s": time.process_time() - cpu0,
        "worker": _worker_name(),
        "host": platform.node(),
        "pid": os.getpid(),
        "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
