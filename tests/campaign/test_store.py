"""The campaign store (fivelink.campaign.store): records written atomically, one per
key; a store belongs to one campaign unless it is grown to a superset on request."""

from __future__ import annotations

import json

import pytest

from fivelink import fileio
from fivelink.campaign.run import tasks_of
from fivelink.campaign.store import MANIFEST, Store
from fivelink.campaign.sweep import Sweep
from fivelink.errors import ConfigError


def _sweep(seeds: str = "0:3") -> Sweep:
    return Sweep.from_mapping({"seeds": seeds, "rises": [0.05]})


def _open(path, seeds="0:3", extend=False) -> Store:
    sweep = _sweep(seeds)
    return Store.open(path, sweep.spec(), tasks_of(sweep), extend=extend)


def _record(key: str, value: float = 1.0) -> dict:
    return {"key": key, "metrics": {"x": value}, "rows": [], "failure": None}


def test_a_write_that_dies_leaves_no_record(tmp_path, monkeypatch):
    store = _open(tmp_path / "s")
    first, second = store.manifest["tasks"][:2]
    store.write(_record(first))

    def dies(tmp, data):  # half the record, then the process is gone
        tmp.write_bytes(data[: len(data) // 2])
        raise KeyboardInterrupt

    monkeypatch.setattr(
        fileio, "write_bytes", lambda p, d: fileio.atomic_write(p, lambda t: dies(t, d))
    )
    with pytest.raises(KeyboardInterrupt):
        store.write(_record(second))
    monkeypatch.undo()
    assert not store.record_path(second).exists()
    # a temporary file left by a killed writer (it starts with '.') is never read
    (store.path / "runs" / f".{second}.json.123.tmp.json").write_text('{"key": "')
    assert list(store.records()) == [first]
    store.write(_record(first, 2.0))  # rewriting a key replaces its one record
    assert store.records()[first]["metrics"] == {"x": 2.0}
    assert len(list((store.path / "runs").glob("[!.]*.json"))) == 1


def test_a_damaged_record_counts_as_not_finished(tmp_path, capsys):
    store = _open(tmp_path / "s")
    a, b, c = store.manifest["tasks"]
    store.write(_record(a))
    store.record_path(b).write_text('{"key": "')  # truncated by something else
    store.record_path(c).write_text(store.record_path(a).read_text())  # a's under c's name
    assert list(store.records()) == [a]
    err = capsys.readouterr().err
    assert "unreadable record" in err and "is not its key's" in err


def test_same_campaign_resumes_another_is_refused(tmp_path):
    path = tmp_path / "s"
    store = _open(path)
    store.write(_record(store.manifest["tasks"][0]))
    again = _open(path)
    assert again.manifest == store.manifest and len(again.records()) == 1
    with pytest.raises(ConfigError) as err:
        _open(path, "5:7")
    text = str(err.value)
    assert "\n" not in text and "holds another campaign (3 runs" in text
    assert "0 of them in this sweep of 2" in text and "use another --store" in text
    with pytest.raises(ConfigError, match="0 of them in this sweep of 2"):
        _open(path, "5:7", extend=True)  # not a superset: refused with extend too
    with pytest.raises(ConfigError, match="that this sweep of 5 runs contains: add --extend"):
        _open(path, "0:5")
    with pytest.raises(ConfigError, match="2 of them in this sweep of 2"):
        _open(path, "1:3")  # a subset is another campaign too


def test_extend_grows_the_store_to_a_superset(tmp_path):
    path = tmp_path / "s"
    store = _open(path)
    first = store.manifest["tasks"][0]
    store.write(_record(first))
    grown = _open(path, "0:5", extend=True)
    assert (
        len(grown.manifest["tasks"]) == 5 and grown.manifest["tasks"][:3] == store.manifest["tasks"]
    )
    assert list(grown.records()) == [first]
    assert json.loads((path / MANIFEST).read_text())["sweep"]["seed"] == [0, 1, 2, 3, 4]
    assert _open(path, "0:5").manifest["tasks"] == grown.manifest["tasks"]


def test_not_a_store(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="is not a campaign store"):
        _open(tmp_path)
    with pytest.raises(ConfigError, match="no campaign store at"):
        Store.existing(tmp_path)
    (tmp_path / MANIFEST).write_text('{"format": "something else"}')
    with pytest.raises(ConfigError, match="not a campaign manifest"):
        Store.existing(tmp_path)
