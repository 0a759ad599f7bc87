"""The online estimate of the plant's mass-matrix scale: the real-time predictions'
model (fivelink.climb.mass_estimate)."""

from __future__ import annotations

import pytest

from fivelink.climb import ClimbConfig, climb
from fivelink.climb.mass_estimate import MASS_SCALE_GRID, MassScaleEstimate
from fivelink.climb.planner import StepPlanner
from fivelink.errors import ConfigError
from fivelink.gaits.library import default_library
from fivelink.plant.hybrid import HybridPlant
from fivelink.robot.coordinates import rebase_reference
from fivelink.robot.model import default_walker
from fivelink.world.staircase import Staircase

DT = 0.005  # [s] the climb's control period


@pytest.mark.parametrize("mass_scale", [0.9, 1.0, 1.1])
def test_the_estimate_finds_the_plants_mass_scale_under_torque_noise(mass_scale):
    """0.5 s of stance under the 0.05 m gait's torques, with torque noise 0.1 N m the
    estimate does not see: the filtered one-period velocity errors single out the
    plant's D scale among the grid's. Measured on this run without noise, a model 0.1
    off in D predicts the velocities 0.010-0.014 rad/s off (rms per period); the noise
    alone moves them by 0.03-0.04 rad/s, so it takes many periods (after 40, the
    estimate was one grid step off)."""
    gait = default_library().get(0.05, "up")
    x_ref, u_ref = gait.sample(DT)
    plant = HybridPlant(
        default_walker(),
        DT,
        Staircase.from_rises([0.05]),
        input_noise=0.1,
        seed=3,
        mass_scale=mass_scale,
        u_min=-10.0,
        u_max=10.0,
    )
    estimate = MassScaleEstimate(plant, substeps=4)
    x = rebase_reference(x_ref[:, :1], plant.stance_toe)[:, 0]
    for k in range(100):
        u = u_ref[:, k]
        x_next = plant.step(x, plant.applied_input(u))
        assert plant.last_event is None and plant.failure is None
        estimate.update(x, u, x_next)
        x = x_next
    assert estimate.scale == pytest.approx(mass_scale)
    assert estimate.model().mass_scale == pytest.approx(min(mass_scale, 1.0))


def test_a_grid_without_the_model_itself_is_refused():
    plant = HybridPlant(default_walker(), DT)
    with pytest.raises(ConfigError, match="including 1.0"):
        MassScaleEstimate(plant, 4, grid=(0.9, 1.1))
    assert 1.0 in MASS_SCALE_GRID


def test_the_mass_estimate_is_refused_offline_and_reported_in_real_time():
    with pytest.raises(ConfigError, match="realtime"):
        ClimbConfig(rises=(0.05,), planning="offline", mass_estimate=True).check()
    m = climb(ClimbConfig(rises=(0.05, 0.05), planning="realtime", mass_scale=1.1)).metrics
    assert m["mass_scale_estimate"]["last_second_median"] == pytest.approx(1.1)
    off = climb(ClimbConfig(rises=(0.05,), planning="realtime", mass_estimate=False)).metrics
    assert off["mass_scale_estimate"] is None


def test_the_plans_are_made_on_the_estimate_where_it_is_below_the_model():
    """The real-time plans run on the estimate's scale where it is lighter than the
    model, on the model's where it is heavier (MassScaleEstimate.plan_scale says why),
    and on the model's without an estimate. (A deadline of 10 s: the plans are solved
    whatever the machine's speed, this checks what they are solved on.)"""
    config = ClimbConfig(
        rises=(0.05, 0.10), preview_s=0.3, planning="realtime", step_deadline_s=10.0
    )
    planner = StepPlanner(config, default_library())
    start = planner.first_start()
    assert planner.plan_step(0, start).gait.meta["mass_scale"] == 1.0
    estimate = MassScaleEstimate(HybridPlant(default_walker(), DT), 4)
    planner.mass_estimate = estimate
    for scale, planned in ((0.85, 0.85), (1.1, 1.0)):
        estimate.scale = scale
        assert estimate.plan_scale == planned
        assert planner.plan_step(0, start).gait.meta["mass_scale"] == planned
