"""The rise a step is planned onto before its stair is seen: the previous one, raised to
a floor in real time, because a swing toe planned for a step down cannot reach a stair
up revealed late, and one planned for a low stair up can reach every tread."""

from __future__ import annotations

import numpy as np
import pytest
from reveals import late_reveal

from fivelink.climb import ClimbConfig
from fivelink.climb.config import ASSUMED_RISE_MIN
from fivelink.climb.planner import StepPlanner
from fivelink.errors import ConfigError, GaitError
from fivelink.gaits.library import default_library
from fivelink.robot.coordinates import NQ

LIB = default_library()
PREVIEW_S = 0.2  # the shortest preview the real-time climb is measured at
WINDOW = 0.05  # [m] the real-time reveals' landing window


def test_the_assumed_rise_is_the_previous_one_raised_to_the_floor_in_real_time():
    realtime = ClimbConfig(rises=(0.1,), preview_s=0.3, planning="realtime")
    assert realtime.assumed_rise(-0.12) == ASSUMED_RISE_MIN
    assert realtime.assumed_rise(0.12) == 0.12
    offline = ClimbConfig(rises=(0.1,), preview_s=0.3)
    assert offline.assumed_rise(-0.12) == -0.12  # offline: the previous rise
    given = ClimbConfig(rises=(0.1,), preview_s=0.3, assumed_rise_min=-0.05)
    assert given.assumed_rise(-0.12) == -0.05
    # never above the stairs' bound: a stair no higher than it can come
    bounded = ClimbConfig(rises=(0.02,), planning="realtime", assumed_rise_min=0.1, rise_bound=0.04)
    assert bounded.assumed_rise(-0.03) == 0.04


@pytest.mark.parametrize("bad", [0.25, -0.21, float("nan")])
def test_a_floor_outside_the_library_is_refused(bad):
    with pytest.raises(ConfigError, match=f"assumed_rise_min is {bad!r}; valid: a rise in"):
        ClimbConfig(rises=(0.1,), assumed_rise_min=bad).check()


def test_an_unseen_stair_is_planned_onto_the_assumed_rise():
    """After a step down the next step is planned onto the floor until its reveal; a
    stair that has the assumed rise needs no reveal (known, no reveal sample)."""
    rises = (0.12, -0.10, -0.12, ASSUMED_RISE_MIN)
    config = ClimbConfig(rises=rises, preview_s=0.3, planning="realtime", rise_bound=0.15)
    planner = StepPlanner(config, LIB)
    after_up = planner.plan_step(1, None, solve=False)
    assert (after_up.target, after_up.known) == (0.12, False)
    after_down = planner.plan_step(2, None, solve=False)
    assert (after_down.target, after_down.known) == (ASSUMED_RISE_MIN, False)
    assert planner.step_reference(after_down, np.zeros(2)).reveal_sample is not None
    as_assumed = planner.plan_step(3, None, solve=False)
    assert (as_assumed.target, as_assumed.known) == (ASSUMED_RISE_MIN, True)
    assert planner.step_reference(as_assumed, np.zeros(2)).reveal_sample is None


def _reveal(walker, walked: float, revealed: float):
    _, _, options, step = late_reveal(walker, LIB, walked, revealed, PREVIEW_S, WINDOW)
    return step, options


@pytest.mark.parametrize("revealed", [-0.15, 0.15])
def test_from_the_floor_both_ends_of_the_range_are_reachable(walker, revealed):
    """From the gait of the floor's rise, a 0.2 s preview reaches the lowest and the
    highest tread of the random staircases' range, landing on it (1e-6 m, the landing
    rows' tolerance) within the window of its planned point."""
    step, options = _reveal(walker, ASSUMED_RISE_MIN, revealed)
    end = np.array(walker.p_swing(step.x[:NQ, -1])).ravel()
    assert end[1] == pytest.approx(revealed, abs=1e-6)
    assert abs(end[0] - options.step_length) <= WINDOW + 1e-6


@pytest.mark.slow  # IPOPT needs about 2 s to prove it
def test_from_a_step_down_a_stair_up_is_out_of_reach(walker):
    """Why the floor: from the gait of -0.10 m the same preview cannot reach +0.10 m."""
    with pytest.raises(GaitError, match="Infeasible"):
        _reveal(walker, -0.10, 0.10)


def test_the_climb_command_passes_the_floor_on():
    from fivelink.cli import build_parser
    from fivelink.cli.climb import _config

    parser = build_parser()
    args = parser.parse_args(["climb", "--preview", "0.3", "--assumed-rise-min", "0.02"])
    assert _config(args).assumed_rise_min == 0.02
    assert _config(parser.parse_args(["climb"])).assumed_rise_min is None
