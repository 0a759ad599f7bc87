"""Running a campaign: the unfinished tasks of the store on a Dask client, each record
stored as it arrives.

Only this process writes the store (workers return records), so a worker may be on
another machine and a killed worker loses nothing: Dask runs its task again elsewhere,
and the task's record is written once, when its result arrives.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import TextIO

from .store import Store
from .summary import succeeded
from .sweep import Sweep
from .task import Task, make_task, run_task

__all__ = ["CampaignRun", "tasks_of", "run_campaign", "threaded_workers", "Progress"]


def tasks_of(sweep: Sweep) -> list[Task]:
    """The sweep's tasks in its order, one per distinct climb."""
    tasks: dict[str, Task] = {}
    for point in sweep.points():
        task = make_task(point.values, point.config)
        tasks.setdefault(task.key, task)
    return list(tasks.values())


@dataclass
class Progress:
    """Progress of a campaign on a stream: done (climbed, failed), remaining, rate."""

    total: int
    skipped: int
    """runs finished before this invocation (resumed)"""
    failed: int = 0
    """finished runs that did not climb every step (earlier ones included)"""
    stream: TextIO | None = sys.stderr
    done: int = 0
    """runs finished by this invocation"""
    lost: int = 0
    t0: float = field(default_factory=time.perf_counter)

    def start(self) -> None:
        self._line(
            f"{self.total} runs: {self.skipped} finished earlier, "
            f"{self.total - self.skipped} to run"
        )

    def update(self, record: dict | None) -> None:
        """Count one arrival (None: a task that could not be run)."""
        if record is None:
            self.lost += 1
        else:
            self.done += 1
            self.failed += not succeeded(record)
        finished = self.skipped + self.done
        remaining = self.total - finished - self.lost
        elapsed = time.perf_counter() - self.t0
        rate = 60.0 * self.done / elapsed if elapsed > 0 else 0.0
        eta = f", about {_duration(60.0 * remaining / rate)} left" if rate and remaining else ""
        lost = f", {self.lost} not run" if self.lost else ""
        self._line(
            f"done {finished}/{self.total} ({finished - self.failed} climbed, {self.failed} "
            f"failed{lost}), {remaining} remaining, {rate:.1f} runs/min{eta}"
        )

    def _line(self, text: str) -> None:
        if self.stream is not None:
            self.stream.write(f"campaign: {text}\n")
            self.stream.flush()


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"


@dataclass
class CampaignRun:
    """What one invocation did."""

    store: Store
    records: dict[str, dict]
    """every finished run of the campaign by key (earlier and now), in sweep order"""
    ran: int
    """runs finished by this invocation"""
    skipped: int
    """runs found finished in the store"""
    lost: dict[str, str]
    """key -> why it was not run (a worker died too often, a worker mismatch)"""
    wall_s: float
    """[s] wall time of this invocation's runs"""
    workers: int
    """workers of the cluster at the start"""


def run_campaign(
    client, store: Store, tasks: list[Task], progress: TextIO | None = sys.stderr
) -> CampaignRun:
    """Run every task whose record is not in `store` on `client` (a
    ``distributed.Client``; None will do when every task is finished), writing each
    record as it arrives."""
    t0 = time.perf_counter()
    finished = store.records()
    pending = [t for t in tasks if t.key not in finished]
    failed = sum(not succeeded(r) for r in finished.values())
    meter = Progress(len(tasks), len(tasks) - len(pending), failed, progress)
    meter.start()
    workers = 0 if client is None else len(client.scheduler_info().get("workers", {}))
    lost = _run_pending(client, store, pending, finished, meter) if pending else {}
    ordered = {t.key: finished[t.key] for t in tasks if t.key in finished}
    return CampaignRun(
        store, ordered, meter.done, meter.skipped, lost, time.perf_counter() - t0, workers
    )


def _run_pending(client, store: Store, pending: list[Task], finished: dict, meter) -> dict:
    """Submit the tasks, store each record as it arrives; {key: why} of those lost."""
    from distributed import as_completed

    futures = {
        client.submit(run_task, t, key=f"climb-{t.key}", pure=False, retries=0): t for t in pending
    }
    lost: dict[str, str] = {}
    try:
        for future in as_completed(futures):
            task = futures[future]
            try:
                record = future.result()
            except Exception as exc:  # the task could not run: its worker died, a mismatch
                lost[task.key] = f"{type(exc).__name__}: {exc}".splitlines()[0]
                meter.update(None)
                continue
            finally:
                future.release()
            store.write(record)
            finished[task.key] = record
            meter.update(record)
    finally:
        for future in futures:
            future.cancel()
    return lost


def threaded_workers(client) -> list[str]:
    """Workers of the cluster with more than one thread (they would run climbs side by
    side in one process, where each climb should have its own)."""
    return sorted(w for w, n in client.nthreads().items() if n > 1)
