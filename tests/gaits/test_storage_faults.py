"""Damaged step files in the user cache: a gait, transition or reveal file that is
truncated, empty, not an .npz, changed after it was written, or without its content
digest is detected when read, removed with a warning and computed again; the file
written in its place is sound and read back without a warning.

The optimizers are stood in for by functions that return a library gait and count
their calls (what is tested is the file cache, not the optimization); one test runs
the real late-reveal optimization."""

from __future__ import annotations

import re
import warnings
from dataclasses import replace

import numpy as np
import pytest

from fivelink import GaitLibrary
from fivelink.gaits import library as library_module
from fivelink.gaits.storage import REVEAL_DIR, TRANSITION_DIR, load_gait

SHIPPED = GaitLibrary.load()
GAITS = [SHIPPED.get(0.0), SHIPPED.get(0.04)]
PREVIEW_S = 0.3

KINDS = {  # what a fresh library is asked for, and the cache folder it is kept in
    "gait": (lambda lib, walker: lib.gait_at(0.02, walker=walker), "gaits"),
    "transition": (lambda lib, walker: lib.transition(0.0, 0.04, walker=walker), TRANSITION_DIR),
    "reveal": (lambda lib, walker: lib.reveal(0.04, 0.0, PREVIEW_S, walker=walker), REVEAL_DIR),
}


def _rewrite(path, drop=(), change=()):
    """Write the .npz at path again, without the members ``drop`` and with the arrays
    ``change`` altered (its recorded digest left as it was)."""
    with np.load(path, allow_pickle=False) as data:
        members = {k: data[k] for k in data.files if k not in drop}
    for name in change:
        members[name] = members[name] + 1e-3
    with open(path, "wb") as fh:
        np.savez(fh, **members)


DAMAGE = {
    "truncated": (
        lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]),
        "cannot be read",
    ),
    "empty": (lambda p: p.write_bytes(b""), "cannot be read"),
    "not an npz": (lambda p: p.write_bytes(b"plain text, no archive\n" * 40), "cannot be read"),
    "changed": (lambda p: _rewrite(p, change=("x",)), "does not match its content digest"),
    "no digest": (lambda p: _rewrite(p, drop=("digest",)), "has no content digest"),
}


@pytest.fixture
def solver_calls(monkeypatch, tmp_path):
    """The three optimizers replaced by stand-ins that record their calls; a private
    user cache."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path / "cache"))
    calls = []

    class Problem:
        def __init__(self, walker, options):
            pass

        def solve(self, height, start):
            calls.append("gait")
            return replace(start, height=height, meta=dict(start.meta))

    def transition(walker, a, b, **options):
        calls.append("transition")
        return replace(b, meta=dict(b.meta))

    def reveal(walker, a, b, preview_s, **options):
        calls.append("reveal")
        return replace(b, meta=dict(b.meta))

    monkeypatch.setattr(library_module, "gait_problem", Problem)
    monkeypatch.setattr(library_module, "optimize_transition", transition)
    monkeypatch.setattr(library_module, "optimize_reveal", reveal)
    return calls


@pytest.mark.parametrize("damage", list(DAMAGE))
@pytest.mark.parametrize("kind", list(KINDS))
def test_damaged_step_file_is_removed_and_computed_again(
    kind, damage, solver_calls, tmp_path, walker
):
    ask, folder = KINDS[kind]
    first = ask(GaitLibrary(GAITS), walker)
    assert solver_calls == [kind]
    (path,) = (tmp_path / "cache" / folder).glob("*.npz")
    hurt, message = DAMAGE[damage]
    hurt(path)
    pattern = f"{re.escape(str(path))}'? {message}.*removed, it will be computed again"
    with pytest.warns(RuntimeWarning, match=pattern):
        again = ask(GaitLibrary(GAITS), walker)
    assert solver_calls == [kind, kind]
    np.testing.assert_array_equal(again.x, first.x)
    assert load_gait(path, require_digest=True).meta["key"] == again.meta["key"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        third = ask(GaitLibrary(GAITS), walker)  # read from the file written again
    assert solver_calls == [kind, kind]
    np.testing.assert_array_equal(third.x, first.x)


def test_damaged_reveal_is_optimized_again(tmp_path, monkeypatch, walker):
    """The real late-reveal optimization: computed, cached, its file truncated, removed
    with a warning, computed again to the same step, cached again."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    first = GaitLibrary(GAITS).reveal(0.04, 0.0, PREVIEW_S, walker=walker)
    (path,) = (tmp_path / REVEAL_DIR).glob("*.npz")
    path.write_bytes(path.read_bytes()[:100])
    with pytest.warns(RuntimeWarning, match="cannot be read.*computed again"):
        again = GaitLibrary(GAITS).reveal(0.04, 0.0, PREVIEW_S, walker=walker)
    np.testing.assert_allclose(again.x, first.x, atol=1e-8)
    np.testing.assert_allclose(load_gait(path, require_digest=True).x, again.x, atol=0)


def test_a_damaged_file_of_a_library_folder_is_never_removed(tmp_path):
    """A library's own files are the user's: a damaged one is reported and not used,
    and stays where it is (only the package's cache heals itself by removing)."""
    import warnings as _warnings

    from fivelink.gaits.storage import cached

    path = tmp_path / "transitions" / "t_0p050_up_to_0p100_up.npz"
    path.parent.mkdir()
    path.write_bytes(b"PK\x03\x04 not a whole archive")
    with _warnings.catch_warnings(record=True) as caught:
        _warnings.simplefilter("always")
        assert cached(path, "some key") is None
    assert path.read_bytes() == b"PK\x03\x04 not a whole archive"
    assert any("not used" in str(w.message) for w in caught)
