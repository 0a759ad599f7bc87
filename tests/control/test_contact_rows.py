"""The controller's contact rows backed off against a torque error (friction_cone's
torque_margin): they must hold for every input error within the margin, and no more
than that (the back-off is the worst case over the ball, reached by one error)."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from fivelink.control.stance_nmpc import friction_cone, touchdown_cone
from fivelink.errors import ConfigError
from fivelink.gaits.library import default_library
from fivelink.robot.coordinates import REDUCED, stance_functions

MU, LAM_MIN, MARGIN = 0.5, 10.0, 0.2  # [1], [N], [N m]


@pytest.fixture(scope="module")
def cone(walker):
    grf = stance_functions(walker)[2]
    plain = friction_cone(grf, MU, LAM_MIN)[0]
    backed = friction_cone(grf, MU, LAM_MIN, MARGIN)[0]
    gait = default_library().get(0.05, "up")
    return grf, plain, backed, gait


def _rows(f, x, u):
    return np.array(f(x, u)).ravel()


def test_backed_off_rows_hold_for_every_torque_error_within_the_margin(cone):
    _, plain, backed, gait = cone
    rng = np.random.default_rng(0)
    for k in range(0, gait.nodes, 4):
        x, u = gait.x[REDUCED, k], gait.u[:, k]
        guard = _rows(backed, x, u)
        for _ in range(50):
            e = rng.normal(size=4)
            e *= MARGIN * rng.uniform() ** 0.25 / np.linalg.norm(e)  # inside the ball
            moved = _rows(plain, x, u + e)
            # the normal force stays above the backed-off one, the friction rows below
            # theirs (1e-9 N: round-off of forces of a few hundred N)
            assert moved[0] >= guard[0] - 1e-9
            assert np.all(moved[1:] <= guard[1:] + 1e-9)


def test_the_back_off_is_reached_by_the_worst_torque_error(cone):
    """Each row's back-off is exactly the margin times its input gradient's norm: the
    error along that gradient moves the plain row onto the backed-off one."""
    _, plain, backed, gait = cone
    xs, us = ca.SX.sym("x", 10), ca.SX.sym("u", 4)
    grad = ca.Function("g", [xs, us], [ca.jacobian(plain(xs, us), us)])
    x, u = gait.x[REDUCED, 10], gait.u[:, 10]
    G = np.array(grad(x, u))
    guard = _rows(backed, x, u)
    for i, sign in ((0, -1.0), (1, 1.0), (2, 1.0)):
        e = sign * MARGIN * G[i] / np.linalg.norm(G[i])
        assert _rows(plain, x, u + e)[i] == pytest.approx(guard[i], abs=1e-9)
    # on this walker a torque error of 1 N m moves the rows by 50-130 N
    assert np.all((50 < np.linalg.norm(G, axis=1)) & (np.linalg.norm(G, axis=1) < 130))


def test_no_margin_is_the_plain_cone_and_a_negative_one_is_refused(cone):
    grf, plain, _, gait = cone
    zero = friction_cone(grf, MU, LAM_MIN, 0.0)[0]
    x, u = gait.x[REDUCED, 3], gait.u[:, 3]
    np.testing.assert_array_equal(_rows(zero, x, u), _rows(plain, x, u))
    with pytest.raises(ConfigError, match="torque_margin"):
        friction_cone(grf, MU, LAM_MIN, -0.1)


def test_the_swing_toe_along_the_ground_weighs_the_ratio_times_its_height(walker):
    """swing_foot_x_ratio scales the swing toe's weight along the ground (the output's
    first component, stance frame) and leaves its height's."""
    from fivelink.control.stance_nmpc import tracking_controller

    gait = default_library().get(0.05, "up")
    x_ref, u_ref = gait.sample(0.005)
    ctl = tracking_controller(
        walker, x_ref, u_ref, N=5, codegen=False, swing_foot_weight=30.0, swing_foot_x_ratio=2.0
    )
    np.testing.assert_array_equal(np.asarray(ctl.ocp.W), np.diag([60.0, 30.0]))
    with pytest.raises(ConfigError, match="swing_foot_x_ratio"):
        tracking_controller(
            walker, x_ref, u_ref, N=5, codegen=False, swing_foot_weight=30.0, swing_foot_x_ratio=-1
        )


def test_a_climbs_margin_and_ratio_reach_its_controller(walker):
    """ClimbConfig.cone_torque_margin, held_torque and swing_foot_x_ratio are the
    climb's controller's: its path rows are the backed-off cone of that margin, then
    the same cone after a touchdown, its swing-toe weight the ratio along the
    ground."""
    from fivelink.climb import ClimbConfig
    from fivelink.climb.planner import StepPlanner
    from fivelink.climb.run import _controller
    from fivelink.limits import MU_CONTROL, NORMAL_FORCE_MIN_CONTROL

    config = ClimbConfig(
        rises=(0.05, 0.05), cone_torque_margin=0.3, swing_foot_x_ratio=2.5, held_torque=True
    )
    ctl = _controller(config, walker, StepPlanner(config, default_library()))
    grf = stance_functions(walker)[2]
    expected = friction_cone(grf, MU_CONTROL, NORMAL_FORCE_MIN_CONTROL, 0.3)[0]
    gait = default_library().get(0.05, "up")
    x, u = gait.x[REDUCED, 6], gait.u[:, 6]
    after = touchdown_cone(walker, MU_CONTROL, NORMAL_FORCE_MIN_CONTROL, 0.3)[0]
    rows = _rows(ctl.ocp.path, x, u)
    np.testing.assert_allclose(rows[:3], _rows(expected, x, u), rtol=1e-12)
    np.testing.assert_allclose(rows[3:], _rows(after, x, u), rtol=1e-12)
    assert ctl.ocp.path_end_rows == 3
    np.testing.assert_array_equal(np.asarray(ctl.ocp.W), np.diag([2.5, 1.0]) * 30.0)
    without = _controller(
        replace(config, held_torque=False), walker, StepPlanner(config, default_library())
    )
    assert without.ocp.nh == 3 and without.ocp.path_end_rows == 0
    # by default where the steps are re-planned (a preview), not on the library's steps
    assert not ClimbConfig().holds_torque
    assert ClimbConfig(preview_s=0.3).holds_torque
    assert not ClimbConfig(preview_s=0.3, replan=False).holds_torque
