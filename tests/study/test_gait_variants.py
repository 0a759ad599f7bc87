"""The gaits made with other settings than the library's: the alternative lower-torque
set as stored, and the swing-toe bound of the natural-swing measurement."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fivelink.errors import ConfigError
from fivelink.gaits.library import GaitLibrary, default_library
from fivelink.robot.model import default_walker
from fivelink.study.gait_variants import (
    LOW_TORQUE_BOUND,
    LOW_TORQUE_DIR,
    SwingBoundOptions,
    SwingBoundProblem,
    swing_height,
    variant_options,
)
from fivelink.world.staircase import STEP_LENGTH

IPOPT_TOL = 1e-6  # relative: the bound holds to IPOPT's tolerance (1e-10) with room


def test_low_torque_set_meets_its_bound_on_the_library_stairs():
    """Every stored gait: |u| <= 0.48 N m at the nodes and midpoints, a 1.5 s step of
    the library's length landing on its stair; the shipped library is not it."""
    lib = GaitLibrary.load(LOW_TORQUE_DIR)
    index = json.loads((LOW_TORQUE_DIR / "index.json").read_text())
    assert index["variant"]["torque_max"] == LOW_TORQUE_BOUND
    assert len(lib) >= 3 and lib.get(0.05, "up") is not None
    for gait in lib:
        assert gait.meta["max_abs_u"] <= LOW_TORQUE_BOUND * (1 + IPOPT_TOL)
        assert gait.duration == pytest.approx(1.5)
        assert gait.meta["step_length_m"] == pytest.approx(STEP_LENGTH, abs=1e-6)
        assert gait.meta["touchdown_z_m"] == pytest.approx(gait.height, abs=1e-6)
    shipped = default_library().get(0.05, "up")
    assert shipped.meta["max_abs_u"] > 1.0 and shipped.duration == 1.0


def test_variant_options_keep_the_step_length():
    base = SwingBoundOptions()
    opts = variant_options(base, {"duration": 1.5, "speed_for_step": True})
    assert opts.step_length == pytest.approx(base.step_length)
    with pytest.raises(ConfigError, match="bogus"):
        variant_options(base, {"bogus": 1.0})


def test_swing_bound_option_is_checked():
    assert math.isinf(SwingBoundOptions().swing_height_max)  # off: the library's NLP
    with pytest.raises(ConfigError, match="swing_height_max = -0.1"):
        SwingBoundOptions(swing_height_max=-0.1)


@pytest.mark.slow
def test_swing_bound_holds_and_costs_torque():
    """The 0.05 m up gait with the swing toe at most 0.20 m over the higher tread: the
    bound holds on a fine grid (to 5 mm between the collocation points, where it is not
    imposed), the torque cost rises."""
    walker, gait = default_walker(), default_library().get(0.05, "up")
    options = SwingBoundOptions(**gait.meta["options"], swing_height_max=0.20)
    bounded = SwingBoundProblem(walker, options).solve(0.05, gait)
    assert swing_height(walker, gait) > 0.3
    assert swing_height(walker, bounded) <= 0.20 + 5e-3
    assert bounded.meta["cost"] > gait.meta["cost"]
    assert np.isfinite(bounded.meta["max_abs_u"])


@pytest.mark.slow  # 10-25 s
def test_natural_swing_library_has_its_own_transitions(tmp_path, monkeypatch):
    """A two-gait natural-swing library (flat, 0.05 m up): its gaits and the
    transitions between them keep the swing toe at most 0.20 m over the higher tread
    (to 5 mm between the collocation points, as above), against 0.37 m for the
    shipped transition; each transition's impact leads to the start of its own
    library's gait (exact reset, IPOPT's 1e-10 with room: 1e-7), and the library finds
    them by their keys."""
    from fivelink.gaits.build import build_transitions
    from fivelink.robot.coordinates import reset_map
    from fivelink.study.gait_variants import natural_swing_library

    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path / "cache"))
    walker, shipped = default_walker(), default_library()
    lib = GaitLibrary([shipped.get(0.0, "flat"), shipped.get(0.05, "up")])
    natural = natural_swing_library(walker, lib, tmp_path / "natural")
    assert swing_height(walker, shipped.transition(0.0, 0.05, solve=False)) > 0.3
    for a, b in ((0.0, 0.05), (0.05, 0.0)):
        step = natural.transition(a, b, solve=False)
        assert step is not None
        assert swing_height(walker, step) <= 0.20 + 5e-3
        x_reset = reset_map(walker, step.x[:, -1])[0]
        np.testing.assert_allclose(x_reset, natural.get(b).x[:, 0], atol=1e-7)
    with pytest.raises(ConfigError, match="runs serially"):
        build_transitions(lib, tmp_path / "x", executor=object(), solve=lambda a, b: a)
