"""A step planned with a landing window: its touchdown comes down on the revealed
tread within the window of its planned point, and the window is what makes a late
reveal onto a stair up after a step down feasible with a short preview."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from reveals import late_reveal

from fivelink import GaitLibrary
from fivelink.errors import GaitError
from fivelink.gaits.problems import LANDING_WEIGHT, REVEAL_RESET_WEIGHT, plan_options, reveal_node
from fivelink.gaits.storage import reveal_key
from fivelink.world.staircase import step_profile as stair_profile

LIBRARY = GaitLibrary.load()
PREVIEW_S = 0.2  # the rise known 0.2 s before the planned touchdown
WALKED, REVEALED = -0.10, 0.05  # a step down, then a stair up revealed
WINDOW = 0.05


def _reveal(walker, window: float):
    return late_reveal(walker, LIBRARY, WALKED, REVEALED, PREVIEW_S, window)


def test_a_reveal_with_a_window_lands_on_the_tread_within_it(walker):
    """Touchdown height on the revealed tread (1e-6 m, the landing rows' tolerance),
    its distance from the planned point within the window (same tolerance), the swing
    toe over the stairs on a 1 ms grid (1 mm, as for every step), and the window with
    its weight in the step's options."""
    before, after, options, step = _reveal(walker, WINDOW)
    L = options.step_length
    end = np.array(walker.p_swing(step.x[:7, -1])).ravel()
    assert end[1] == pytest.approx(REVEALED, abs=1e-6)
    assert abs(end[0] - L) <= WINDOW + 1e-6
    t = np.linspace(0.0, step.duration, 1001)
    toe = np.array(walker.p_swing.map(t.size)(step.state_at(t)[:7]))
    top = stair_profile(toe[0], REVEALED, L, options.nose_setback, from_height=WALKED)
    assert np.min(toe[1] - top) >= -1e-3
    assert step.meta["options"]["landing_window"] == WINDOW
    assert step.meta["options"]["landing_weight"] == LANDING_WEIGHT


@pytest.mark.slow  # IPOPT needs 2-3 s to prove it
def test_without_the_window_that_reveal_is_infeasible(walker):
    """Why the window: the same reveal landing on its planned point has no solution."""
    with pytest.raises(GaitError, match="Infeasible"):
        _reveal(walker, 0.0)


def test_the_window_is_part_of_a_reveals_key():
    """A stored reveal solved with another window (or none) is not reused."""
    before, after = LIBRARY.get(WALKED), LIBRARY.get(REVEALED)
    options = plan_options(after)
    node = reveal_node(PREVIEW_S, options)
    keys = {
        reveal_key(before, after, node, REVEAL_RESET_WEIGHT, opts, None, 0.0, 1.0)
        for opts in (options, replace(options, landing_window=0.03, landing_weight=1.0))
    }
    assert len(keys) == 2
