"""The gait library built on Dask (fivelink gaits build --workers): each gait and each
transition a task, the same arrays and content keys as the serial build."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("distributed", reason="Dask distributed: pip install '.[campaign]'")

from fivelink.campaign import dask_client  # noqa: E402
from fivelink.cli import main  # noqa: E402
from fivelink.errors import ConfigError  # noqa: E402
from fivelink.gaits.build import build_transitions  # noqa: E402
from fivelink.gaits.library import GaitLibrary, default_library  # noqa: E402
from fivelink.gaits.storage import load_gait  # noqa: E402

ARRAYS = ("t", "x", "u", "x_mid", "u_mid", "dx", "lam", "bezier")


def _same(a, b) -> None:
    """Bit for bit: every array, and the content key where the gait has one."""
    for name in ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.meta.get("key") == b.meta.get("key")


@pytest.mark.slow  # 10-25 s
def test_transitions_on_workers_are_the_serial_ones(tmp_path, monkeypatch):
    """Bit for bit, also after another IPOPT solve in this process (a gait solved on
    demand, as a climb does): its solutions once moved in their last digits (2e-8) with
    whether an earlier solve had run on two OpenBLAS threads."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path / "cache"))
    shipped = default_library()
    shipped.gait_at(0.083)  # an IPOPT solve before the build
    lib = GaitLibrary([shipped.get(0.0, "flat"), shipped.get(0.05, "up")])
    serial = build_transitions(lib, tmp_path / "serial", progress=False)
    with dask_client(workers=2) as client:
        parallel = build_transitions(
            lib, tmp_path / "dask", progress=False, executor=client.get_executor()
        )
    assert list(serial) == list(parallel) == [(0.0, 0.05), (0.05, 0.0)]
    for pair, gait in serial.items():
        _same(gait, parallel[pair])
    for name in ("flat_to_up_0.050.npz", "up_0.050_to_flat.npz"):
        _same(load_gait(tmp_path / "serial" / name), load_gait(tmp_path / "dask" / name))
    with pytest.raises(ConfigError, match="uses the shipped walker"):
        build_transitions(lib, tmp_path / "x", executor=object(), walker=object())


@pytest.mark.slow
def test_library_build_on_workers_is_the_serial_one(tmp_path):
    """The command: gaits by continuation (the flat gait, then the up and down chains
    side by side) and every transition, serial and on 2 workers."""
    for out, extra in (("serial", []), ("dask", ["--workers", "2"])):
        argv = ["gaits", "build", "--heights", "0.05", "0.1", "--out", str(tmp_path / out)]
        assert main([*argv, *extra]) == 0
    files = sorted(p.relative_to(tmp_path / "serial") for p in (tmp_path / "serial").rglob("*.npz"))
    assert len(files) == 5 + 20
    for name in files:
        _same(load_gait(tmp_path / "serial" / name), load_gait(tmp_path / "dask" / name))
