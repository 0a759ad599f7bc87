"""The engine: Dask distributed, on an embedded LocalCluster or an existing cluster.

Dask is the optional extra ``campaign``; without it :func:`dask_client` says which
extra to install. An embedded cluster has one single-threaded worker process per core
(Dask's nanny sets OMP_NUM_THREADS=1 in each), so a worker is one climb at a time.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType

from ..errors import ConfigError

__all__ = ["EXTRA", "require_dask", "dask_client", "default_workers"]

EXTRA = "campaign"
"""the optional dependency group that installs Dask distributed"""


def require_dask() -> ModuleType:
    """The ``distributed`` module, or ConfigError naming the extra that installs it."""
    try:
        import distributed
    except ImportError:
        raise ConfigError(
            f"Dask distributed is not installed; install the '{EXTRA}' extra: "
            f"pip install 'fivelink[{EXTRA}]' (or pip install '.[{EXTRA}]' in a checkout)"
        ) from None
    return distributed


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@contextmanager
def dask_client(
    workers: int | None = None, scheduler: str | None = None, connect_timeout: float = 10.0
) -> Iterator:
    """A ``distributed.Client``: on the cluster at `scheduler` (its address, e.g.
    ``tcp://host:8786``), else on an embedded LocalCluster of `workers` processes
    (None: one per core), closed on exit. ConfigError for both given, for a bad
    worker count, and for a scheduler that does not answer within `connect_timeout`
    [s]."""
    distributed = require_dask()
    if scheduler is not None and workers is not None:
        raise ConfigError("--workers is for the embedded cluster; with --scheduler give neither")
    if scheduler is not None:
        client = _connect(distributed, scheduler, connect_timeout)
        try:
            yield client
        finally:
            client.close()
        return
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ConfigError(f"workers must be >= 1, got {n}")
    import dask

    # the workers' statistical profiler samples their threads every 10 ms: the plans a
    # real-time climb times against its deadlines ran 1.2-1.5x slower under it
    with dask.config.set({"distributed.worker.profile.enabled": False}):
        cluster = distributed.LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
    client = distributed.Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def _connect(distributed, address: str, timeout: float):
    try:
        return distributed.Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(
            f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s ({why}); "
            f"give the address of a running scheduler, e.g. tcp://127.0.0.1:8786, or drop "
            f"--scheduler for an embedded cluster"
        ) from None
