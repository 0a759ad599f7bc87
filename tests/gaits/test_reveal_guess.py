"""Which initial guess a late reveal starts from.

A stored solution is a good guess only near the state it was solved from: the reveal
fixes the walker's state at its node, so a guess whose state there is farther from it
than the walked step's own starts IPOPT farther from feasible. The rule is
:func:`~fivelink.gaits.library.nearer_guess`, and :meth:`GaitLibrary.reveal` applies it
to the guess it is given.
"""

from __future__ import annotations

import numpy as np
import pytest

from fivelink import GaitLibrary
from fivelink.errors import GaitError
from fivelink.gaits import library as library_module
from fivelink.gaits.library import nearer_guess
from fivelink.gaits.problems import plan_options, reveal_node

LIBRARY = GaitLibrary.load()
WALKED, OTHER, AFTER = LIBRARY.get(0.10, "up"), LIBRARY.get(-0.10, "down"), 0.0
PREVIEW_S = 0.3


def _reveal_time() -> float:
    options = plan_options(LIBRARY.get(AFTER), fast=True)
    return options.duration * reveal_node(PREVIEW_S, options) / (options.nodes - 1)


def test_the_guess_nearer_the_start_is_taken():
    t_r = _reveal_time()
    at_other = OTHER.state_at(t_r)
    assert np.abs(at_other - WALKED.state_at(t_r)).max() > 0.1  # two distinct states
    assert nearer_guess(OTHER, WALKED, t_r, at_other) is OTHER
    assert nearer_guess(OTHER, WALKED, t_r, WALKED.state_at(t_r)) is None
    # no start: the walker is where the walked step is, which no other guess beats
    assert nearer_guess(OTHER, WALKED, t_r, None) is None
    assert nearer_guess(None, WALKED, t_r, at_other) is None


@pytest.mark.parametrize("start_from, passed", [("walked", False), ("other", True)])
def test_reveal_passes_on_only_the_nearer_guess(tmp_path, monkeypatch, walker, start_from, passed):
    """The library's reveal hands IPOPT the given guess only when it is the nearer."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    seen = []

    def record(walker, before, after, preview_s, **kw):
        seen.append(kw["initial"])
        raise GaitError("recorded")

    monkeypatch.setattr(library_module, "optimize_reveal", record)
    start = (WALKED if start_from == "walked" else OTHER).state_at(_reveal_time())
    start = start + 1e-3  # near, not at: a walker's own state
    with pytest.raises(GaitError, match="recorded"):
        GaitLibrary.load().reveal(
            WALKED, AFTER, PREVIEW_S, walker, start=start, fast=True, initial=OTHER
        )
    assert seen == [OTHER if passed else None]
