"""The accelerations and forces an initial guess brings to a plan's NLP.

A guess is a gait solved on some model: the walker's own (the library's gaits and
stored steps) or the walker with its mass matrix scaled (a step planned on an estimate
of the plant's mass). Its states follow that model's accelerations, so the
accelerations and contact forces of the decision vector come from that model, whatever
mass scale the plan itself is solved on: they keep the guess's Hermite–Simpson
defects as small as its solve left them, and the mismatch with the plan's model stays
in the dynamics rows alone.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fivelink import GaitLibrary
from fivelink.gaits.problems import (
    PLAN_HELD_TORQUE,
    REVEAL_RESET_WEIGHT,
    step_plan_options,
    transition_problem,
)
from fivelink.robot.coordinates import NQ

LIBRARY = GaitLibrary.load()


@pytest.fixture(scope="module")
def problem(walker):
    options = step_plan_options(LIBRARY.get(0.05, "up"), fast=True)
    return transition_problem(walker, options, REVEAL_RESET_WEIGHT, PLAN_HELD_TORQUE, True)


@pytest.fixture(scope="module")
def light_step(walker, tmp_path_factory):
    """A step planned on the walker with its mass matrix scaled by 0.9."""
    cache = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("FIVELINK_CACHE", str(cache))
        start = LIBRARY.get(0.10, "up").x[:, 0]
        kw = {"walker": walker, "fast": True, "mass_scale": 0.9}
        return LIBRARY.transition_from(start, 0.10, 0.05, **kw)


def _accelerations(walker, gait, scale: float) -> np.ndarray:
    stance = walker.mass_scaled()[0]
    return np.array(stance.map(gait.x.shape[1])(gait.x, gait.u, scale)[0])[NQ:]


def _hermite_simpson(gait, ddq: np.ndarray, ddq_mid: np.ndarray) -> np.ndarray:
    """The Simpson defects of the gait's states under the accelerations given."""
    f = np.vstack([gait.x[NQ:], ddq])
    f_mid = np.vstack([gait.x_mid[NQ:], ddq_mid])
    dt = np.diff(gait.t)
    return gait.x[:, 1:] - gait.x[:, :-1] - dt / 6 * (f[:, :-1] + 4 * f_mid + f[:, 1:])


def test_a_guess_solved_on_a_lighter_model_brings_that_models_accelerations(
    walker, problem, light_step
):
    """The step solved on the 0.9 model, as the guess of a plan: its accelerations are
    that model's (to 1e-9, the same functions), its defects under them stay within the
    plan's 1e-6; the walker's own model's accelerations differ by more than 1e-3, and
    would leave defects of that size."""
    assert light_step.meta["mass_scale"] == 0.9
    blocks = problem._unpack(problem.initial_vector(light_step))
    np.testing.assert_allclose(blocks["ddq"], _accelerations(walker, light_step, 0.9), atol=1e-9)
    assert np.abs(_hermite_simpson(light_step, blocks["ddq"], blocks["ddq_mid"])).max() < 1e-6
    own = _accelerations(walker, light_step, 1.0)
    assert np.abs(blocks["ddq"] - own).max() > 1e-3


def test_a_guess_without_a_mass_scale_brings_the_walkers_own(walker, problem, light_step):
    """A gait that says nothing of its model (the library's) was solved on the walker's
    own: its accelerations are the walker's, not those of the scale of the plan that
    takes it as a guess."""
    stored = dataclasses.replace(light_step, meta={})
    blocks = problem._unpack(problem.initial_vector(stored))
    np.testing.assert_allclose(blocks["ddq"], _accelerations(walker, stored, 1.0), atol=1e-9)
