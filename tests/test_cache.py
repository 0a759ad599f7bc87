"""The cache folder: what it holds, the leftovers of killed runs, pruning least recently
used first down to a size limit, and the ``fivelink cache`` command."""

from __future__ import annotations

import json
import os
import time

import pytest

from fivelink import cache
from fivelink.cli import main
from fivelink.errors import ConfigError

KB = 1024


def _file(path, size: int, age_s: float = 0.0):
    """A file of `size` bytes last modified and accessed `age_s` seconds ago."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"x" * size)
    when = time.time() - age_s
    os.utime(path, (when, when))
    return path


def _library(root, name: str, size: int, age_s: float):
    entry = root / name
    _file(entry / "lib.so", size, age_s)
    _file(entry / "meta.json", 10, age_s)
    return entry


@pytest.fixture
def root(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    folder.mkdir(mode=0o700)
    monkeypatch.setenv("FIVELINK_CACHE", str(folder))
    monkeypatch.delenv(cache.LIMIT_ENV, raising=False)
    return folder


def test_entries_by_kind_least_recently_used_first(root):
    _library(root, "rti_N10-aaaa", 30 * KB, age_s=100)
    _file(root / "harness-1234", 5 * KB, age_s=300)
    _file(root / "gaits" / "g.npz", 2 * KB, age_s=50)
    _file(root / "reveals" / "r.npz", 1 * KB, age_s=500)
    _file(root / "notes.txt", 1 * KB)  # not ours: never an entry, never removed
    found = cache.entries(root)
    assert [(e.kind, e.path.name) for e in found] == [
        ("reveals", "r.npz"),
        ("harness", "harness-1234"),
        ("library", "rti_N10-aaaa"),
        ("gaits", "g.npz"),
    ]
    assert found[2].size == 30 * KB + 10


def test_prune_removes_least_recently_used_until_under_limit(root):
    old = _library(root, "a-old", 40 * KB, age_s=1000)
    mid = _file(root / "transitions" / "t.npz", 40 * KB, age_s=500)
    new = _library(root, "b-new", 40 * KB, age_s=10)
    removed, freed = cache.prune(root, limit=90 * KB)
    assert removed == [old] and freed == 40 * KB + 10
    assert mid.exists() and new.exists() and not old.exists()
    # a use (touch) makes the oldest the most recent: it survives the next prune
    cache.touch(mid)
    removed, _ = cache.prune(root, limit=50 * KB)
    assert removed == [new] and mid.exists()


def test_zero_limit_keeps_everything(root):
    _library(root, "a-x", 400 * KB, age_s=10)
    assert cache.prune(root, limit=0) == ([], 0)


def test_leftovers_removed_only_when_stale(root):
    stale_build = root / ".build-abc"
    _file(stale_build / "lib.so", KB, age_s=2 * cache.STALE_AFTER_S)
    os.utime(stale_build, (time.time() - 2 * cache.STALE_AFTER_S,) * 2)
    fresh_gen = root / ".gen-def"
    _file(fresh_gen / "x.c", KB)
    stale_tmp = _file(root / "gaits" / ".g.npz.123.ab.tmp.npz", KB, age_s=2 * cache.STALE_AFTER_S)
    assert sorted(cache.leftovers(root)) == sorted([stale_build, stale_tmp])
    removed, _ = cache.prune(root, limit=0)
    assert sorted(removed) == sorted([stale_build, stale_tmp])
    assert fresh_gen.exists(), "a compile in progress must not lose its folder"


def test_clear_removes_every_entry(root):
    _library(root, "a-x", KB, age_s=10)
    _file(root / "gaits" / "g.npz", KB)
    keep = _file(root / "notes.txt", KB)
    removed, freed = cache.clear(root)
    assert len(removed) == 2 and freed == 2 * KB + 10
    assert cache.entries(root) == [] and keep.exists()


@pytest.mark.parametrize(
    "text, size",
    [("0", 0), ("800K", 800 * KB), ("500M", 500 * 2**20), ("1.5G", 3 * 2**29), ("2GiB", 2**31)],
)
def test_parse_size(text, size):
    assert cache.parse_size(text) == size


@pytest.mark.parametrize("text", ["", "-1M", "ten", "5X", "nanM", "infG"])
def test_parse_size_refuses(text):
    with pytest.raises(ConfigError, match="500M"):
        cache.parse_size(text)


def test_cli_info_prune_clear(root, tmp_path, capsys):
    _library(root, "a-old", 300 * KB, age_s=1000)
    _library(root, "b-new", 300 * KB, age_s=10)
    out = tmp_path / "info.json"
    assert main(["cache", "info", "--json", str(out)]) == 0
    metrics = json.loads(out.read_text())["metrics"]
    assert metrics["entries"] == 2 and metrics["kinds"]["library"]["entries"] == 2
    assert metrics["limit_bytes"] == cache.DEFAULT_LIMIT_BYTES
    assert main(["cache", "prune", "--max-size", "400K"]) == 0
    assert [e.path.name for e in cache.entries(root)] == ["b-new"]
    assert main(["cache", "clear"]) == 0
    assert cache.entries(root) == []
    assert "removed 1 entries" in capsys.readouterr().out


def test_cli_refuses_a_bad_limit(root, monkeypatch, capsys):
    assert main(["cache", "prune", "--max-size", "lots"]) == 2
    assert "'lots'" in capsys.readouterr().err
    monkeypatch.setenv(cache.LIMIT_ENV, "-3")
    assert main(["info"]) == 2
    assert "FIVELINK_CACHE_LIMIT" in capsys.readouterr().err


def test_a_command_prunes_a_cache_past_its_limit(root, monkeypatch, capsys):
    _library(root, "a-old", 300 * KB, age_s=1000)
    _library(root, "b-new", 300 * KB, age_s=10)
    monkeypatch.setenv(cache.LIMIT_ENV, "400K")
    assert main(["info"]) == 0
    assert [e.path.name for e in cache.entries(root)] == ["b-new"]
    assert "cache pruned: 1" in capsys.readouterr().err
