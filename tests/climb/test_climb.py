"""Staircase climbs through impacts (fivelink.climb): what must hold on every step of a
completed climb, and the errors of a bad staircase.

A step counts when the swing toe came down on the tread it was meant for (the plant
ends the run on any other tread, on a riser, or on a slip). On every step the stance
toe's force must stay inside the cone the controller plans with (normal force >=
NORMAL_FORCE_MIN = 10 N, |lam_x| <= MU_CONTROL lam_z = 0.5 lam_z); the plant
integrates with event location, so the touchdown height error is the root finder's
(1e-9 m) and the bounds of eq 14 hold to the solver's 1e-6.
"""

from dataclasses import replace

import numpy as np
import pytest

from fivelink.climb import DEFAULT_RISES, ClimbConfig, climb
from fivelink.climb.planner import blend_references
from fivelink.errors import FiveLinkError
from fivelink.limits import MU_CONTROL
from fivelink.limits import NORMAL_FORCE_MIN_CONTROL as NORMAL_FORCE_MIN
from fivelink.plant import FailureLimits

BOUND_TOL = 1e-6  # solver feasibility tolerance on eq 14's bounds
TOUCHDOWN_TOL = 1e-9  # [m] event location on the tread height


def _check_climb(result, friction=MU_CONTROL):
    m = result.metrics
    assert m["failure"] is None, m["failure"]
    assert m["steps_completed"] == len(result.config.rises)
    assert m["touchdown_error_m_max"] <= TOUCHDOWN_TOL
    assert m["min_normal_force_N"] >= NORMAL_FORCE_MIN - 1e-6
    assert m["max_friction_ratio"] <= friction + 1e-6
    assert m["max_bound_violation"] <= BOUND_TOL
    heights = np.cumsum(result.config.rises)
    landed = np.array([row["touchdown_z_m"] for row in result.rows])
    np.testing.assert_allclose(landed, heights, atol=TOUCHDOWN_TOL)
    # each step lands past the riser it crossed: its offset from the planned landing
    # point (0.15 m past the riser) is far smaller than that setback
    offsets = np.array([row["landing_offset_m"] for row in result.rows])
    assert np.all(np.abs(offsets) < 0.1)


def test_default_staircase_up_landing_down():
    """The README's main job: 6 x 0.10 m up, a landing, 4 x 0.05 m down, with the
    transition steps 0.10 -> 0 and 0 -> -0.05 m between the periodic gaits."""
    result = climb(ClimbConfig())
    assert result.config.rises == DEFAULT_RISES
    _check_climb(result)


@pytest.mark.slow
@pytest.mark.parametrize("rise", [0.10, -0.05])
def test_ten_steps_of_one_rise(rise):
    _check_climb(climb(ClimbConfig(rises=(rise,) * 10)))


def test_model_error_and_torque_noise_on_a_uniform_staircase():
    """Six steps of 0.10 m with the plant's D scaled 1.1 (the controller's model is
    10 % light) and torque noise sigma = 0.1 N m (seed 0): every step lands on its
    tread."""
    _check_climb(climb(ClimbConfig(rises=(0.10,) * 6, torque_noise=0.1, mass_scale=1.1)))


@pytest.mark.slow
def test_mixed_staircase_with_gaits_between_the_library_rises(tmp_path, monkeypatch):
    """Eight seeded random rises in [-0.15, 0.15] m (the CLI's --random 8 --seed 0):
    none is a library rise, so each gets its own gait and transitions, optimized on
    first use into a private cache."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    rises = (0.041, -0.069, -0.138, -0.145, 0.094, 0.124, 0.032, 0.069)
    _check_climb(climb(ClimbConfig(rises=rises)))


PLANT_FRICTION = FailureLimits().friction  # the ground's mu, 0.6


@pytest.mark.parametrize(
    "seed",
    [pytest.param(s, marks=pytest.mark.slow) for s in range(5)],  # 20-40 s each
)
def test_random_staircase_with_the_rise_known_300_ms_ahead(tmp_path, monkeypatch, seed):
    """Eight seeded random rises in [-0.15, 0.15] m (--random 8 --seed S --preview 0.3):
    each step's rise becomes known 0.3 s before its planned touchdown; until then the
    walker assumes the previous rise. Every change of rise goes through a late-reveal
    step, planned from the walker's state at the reveal, and each step is planned from
    the state after the impact."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    rises = tuple(np.random.default_rng(seed).uniform(-0.15, 0.15, 8))
    result = climb(ClimbConfig(rises=rises, preview_s=0.3, seed=seed))
    _check_climb(result)
    changed = [i for i in range(1, 8) if rises[i] != rises[i - 1]]
    assert all(result.rows[i]["plan_reveal_s"] is not None for i in changed)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(5))
def test_preview_with_a_heavier_plant_and_torque_noise(tmp_path, monkeypatch, seed):
    """The same staircases with the plant's D scaled 1.1 and torque noise 0.1 N m: no
    failure. The controller plans its cone (0.5) on its own, 10 % light model; the
    plant's stance force stays inside the ground's cone (0.6), which the planned
    steps' margins (mu 0.35, normal force >= 100 N) keep it in. Seed 4 slipped when the
    controller's cone had no torque margin (docs/robustness_analysis.md, 'A seed the
    changes lose'): the noise of one sample took its command at 0.49 past 0.6."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    rises = tuple(np.random.default_rng(seed).uniform(-0.15, 0.15, 8))
    config = ClimbConfig(rises=rises, preview_s=0.3, seed=seed, torque_noise=0.1, mass_scale=1.1)
    _check_climb(climb(config), friction=PLANT_FRICTION)


def test_replanning_plans_the_first_step_and_estimates_the_model_error():
    """With a preview each step is planned from the walker's own state, the first one
    from its first state (so it keeps the plan margins too), and offline the
    model-error estimate is on (gain 0.2); without one neither, unless asked."""
    from fivelink.climb.config import REPLAN_MODEL_ERROR_GAIN
    from fivelink.climb.planner import StepPlanner
    from fivelink.gaits.library import default_library

    rises = (-0.15, 0.05)
    planner = StepPlanner(ClimbConfig(rises=rises, preview_s=0.3), default_library())
    state, shift = planner.first_start()
    np.testing.assert_array_equal(state, planner.start_state())
    assert shift == 0.0
    assert StepPlanner(ClimbConfig(rises=rises), default_library()).first_start() is None
    assert ClimbConfig(rises=rises, preview_s=0.3).error_gain == REPLAN_MODEL_ERROR_GAIN
    assert ClimbConfig(rises=rises).error_gain == 0.0
    assert ClimbConfig(rises=rises, preview_s=0.3, model_error_gain=0.0).error_gain == 0.0
    assert ClimbConfig(rises=rises, model_error_gain=0.5).error_gain == 0.5
    realtime = ClimbConfig(rises=rises, preview_s=0.3, planning="realtime")
    assert realtime.error_gain == 0.0  # its run-ahead predictions do not model it


@pytest.mark.slow
def test_first_step_down_with_a_heavier_plant_and_torque_noise(tmp_path, monkeypatch):
    """--random 8 --seed 1004 (first rise -0.15 m) with D x 1.1 and torque noise 0.1:
    tracking the library's down gait, whose stance normal force ends near its 20 N
    minimum, the stance toe slipped just before the first touchdown (t = 0.95 s); the
    first step planned with the plan margins lands and the climb completes."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    rises = tuple(np.random.default_rng(1004).uniform(-0.15, 0.15, 8))
    config = ClimbConfig(rises=rises, preview_s=0.3, seed=1004, torque_noise=0.1, mass_scale=1.1)
    _check_climb(climb(config), friction=PLANT_FRICTION)


@pytest.mark.slow
def test_model_error_estimate_with_a_heavier_plant(tmp_path, monkeypatch):
    """D x 1.1 and torque noise 0.1 on the random staircase of seed 3, rises known at
    each step's start: without the model-error estimate the walker does not come down
    on step 2 within 0.5 s past the gait's end; with it (gain 0.2) it climbs all 8."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    rises = tuple(np.random.default_rng(3).uniform(-0.15, 0.15, 8))
    config = ClimbConfig(rises=rises, seed=3, torque_noise=0.1, mass_scale=1.1)
    assert climb(config).metrics["failure"] == "no touchdown"
    _check_climb(climb(replace(config, model_error_gain=0.2)), friction=PLANT_FRICTION)


def test_failed_transition_falls_back_to_the_blend(monkeypatch):
    """When a transition step cannot be optimized (IPOPT fails on that pair) and none is
    stored around it, the climb warns, names the pair, blends the two periodic gaits
    and walks on."""
    from fivelink.errors import GaitError
    from fivelink.gaits.library import GaitLibrary

    def fail(self, before, after, walker=None, solve=True):
        if not solve:
            return None  # none stored: the pair had to be optimized
        raise GaitError(f"IPOPT status 'Restoration_Failed' for {before} -> {after}")

    monkeypatch.setattr(GaitLibrary, "transition", fail)
    with pytest.warns(UserWarning, match=r"\+0\.050 -> -0\.050 m.*Restoration_Failed"):
        result = climb(ClimbConfig(rises=(0.05, 0.05, -0.05, -0.05)))
    _check_climb(result)
    failures = result.metrics["plan_failures"]
    assert result.metrics["failed_plans"] == len(failures) >= 1
    assert failures[0]["kind"] == "step" and "Restoration_Failed" in failures[0]["reason"]


def test_failed_gait_optimization_falls_back_to_the_bracketing_blend(monkeypatch):
    """A rise whose own gait cannot be optimized is walked on the blend of the two
    library gaits around it, with a warning that names the failure."""
    from fivelink.errors import GaitError
    from fivelink.gaits.library import GaitLibrary

    real = GaitLibrary.gait_at

    def fail_off_library(self, height, walker=None, solve=True):
        if min(abs(height - g.height) for g in self) > 1e-9:
            if not solve:  # nothing stored for it
                return None
            raise GaitError(f"gait optimization for stair height {height:+.3f} m failed")
        return real(self, height, walker, solve)

    monkeypatch.setattr(GaitLibrary, "gait_at", fail_off_library)
    with pytest.warns(UserWarning, match=r"\+0\.055 m failed; blending"):
        result = climb(ClimbConfig(rises=(0.055,) * 3, transition_gaits=False))
    _check_climb(result)
    assert result.metrics["failed_plans"] >= 1
    assert {f["kind"] for f in result.metrics["plan_failures"]} == {"gait"}


def test_blend_reference_is_consistent():
    """The blend's rates are its positions' time derivatives (central differences of
    a smooth blend, O(dt^2)), and it starts on a and ends on b."""
    dt, T = 0.005, 200
    t = dt * np.arange(T + 1)
    x_a = np.vstack([np.sin(t + i) for i in range(7)] + [np.cos(t + i) for i in range(7)])
    x_b = np.vstack(
        [np.sin(2 * t + i) for i in range(7)] + [2 * np.cos(2 * t + i) for i in range(7)]
    )
    u_a, u_b = np.zeros((4, T)), np.ones((4, T))
    x, u = blend_references(x_a, u_a, x_b, u_b, dt, k_start=50)
    np.testing.assert_allclose(x[:, :51], x_a[:, :51])
    np.testing.assert_allclose(x[:, -1], x_b[:, -1])
    rate = (x[:7, 2:] - x[:7, :-2]) / (2 * dt)
    assert np.abs(rate - x[7:, 1:-1]).max() < 5e-3
    assert u[0, 0] == 0.0 and u[0, -1] > 0.99


@pytest.mark.parametrize(
    "config, words",
    [
        (ClimbConfig(rises=()), "at least one step"),
        (ClimbConfig(rises=(0.1, 0.33)), "0.33"),
        (ClimbConfig(rises=(0.1, float("nan"))), "nan"),
        (ClimbConfig(preview_s=-0.1), "preview"),
        (ClimbConfig(transition="jump"), "'blend', 'switch'"),
        (
            ClimbConfig(model_error_gain=1.5),
            r"model error gain is 1.5; it must be a number in \[0, 1\]",
        ),
    ],
)
def test_bad_staircase_is_refused(config, words):
    with pytest.raises(FiveLinkError, match=words):
        climb(config)
