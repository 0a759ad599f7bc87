"""The controller's contact rows after a touchdown (touchdown_cone, held_torque).

The torque of the sample in which the swing toe lands is held through the impact until
the next control update, so right after it the new stance toe carries the force of the
post-impact state under that torque on the relabelled legs. The rows must be that
force's cone, hold only at the stages that end at the reference's touchdown, and make
the controller choose a torque that keeps it."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from fivelink.control.stance_nmpc import friction_cone, touchdown_cone, tracking_controller
from fivelink.errors import ConfigError
from fivelink.gaits.library import default_library
from fivelink.limits import DT, MU_CONTROL, NORMAL_FORCE_MIN_CONTROL
from fivelink.robot.coordinates import REDUCED, relabel_input, stance_functions

MU, LAM_MIN = MU_CONTROL, NORMAL_FORCE_MIN_CONTROL  # [1], [N]


@pytest.fixture(scope="module")
def down():
    """The 0.10 m down gait sampled at the control period."""
    gait = default_library().get(0.10, "down")
    x_ref, u_ref = gait.sample(DT)
    return gait, x_ref, u_ref


def _cone(lam):
    lam_x, lam_z = lam
    return np.array([lam_z, lam_x - MU * lam_z, -lam_x - MU * lam_z])


def _after_impact(walker, x, u):
    """The new stance toe's force [N] after the impact of the full state x (14,) under
    the held torque u (4,), from the walker's own impact map and contact force."""
    x_plus = np.array(walker.impact(x)[0]).ravel()
    return np.array(walker.grf(x_plus, relabel_input(u))).ravel()


def test_the_rows_are_the_cone_of_the_force_after_the_impact_under_the_held_torque(walker, down):
    _, x_ref, u_ref = down
    rows = touchdown_cone(walker, MU, LAM_MIN)[0]
    to_full = stance_functions(walker)[1]
    T = u_ref.shape[1]
    for k in (T - 2, T - 1):
        x_r, u = x_ref[REDUCED, k], u_ref[:, k]
        lam = _after_impact(walker, np.array(to_full(x_r)).ravel(), u)
        # forces of 100-300 N through two different compositions: round-off
        np.testing.assert_allclose(np.array(rows(x_r, u)).ravel(), _cone(lam), atol=1e-8)


def test_the_rows_hold_only_at_the_stages_that_end_at_the_touchdown(walker, down):
    _, x_ref, u_ref = down
    T, N = u_ref.shape[1], 5
    ctl = tracking_controller(walker, x_ref, u_ref, N=N, codegen=False, held_torque=True)
    ocp = ctl.ocp
    assert ocp.nh == 6 and ocp.path_end_rows == 3

    def held_stages(k):
        data = ctl.problem_data(x_ref[:, min(k, T)], k)
        held = []
        for stage, rows in ocp.path_rows.items():
            end = rows[3:]
            finite = np.isfinite(data.lbg[end]) | np.isfinite(data.ubg[end])
            assert finite.all() or not finite.any()
            if finite.any():
                held.append(stage)
            # the plain cone holds at every live stage
            assert np.isfinite(data.lbg[rows[0]]) == (stage < data.live)
        return held

    assert held_stages(0) == []  # the touchdown past the horizon
    assert held_stages(T - N - 1) == []
    assert held_stages(T - N) == [N - 2, N - 1]  # the last stage ends at the touchdown
    assert held_stages(T - 3) == [1, 2]
    assert held_stages(T - 1) == [0]
    assert held_stages(T + 2) == [0]  # a walker late on its reference: the coming period


def test_the_controller_holds_the_cone_after_the_impact_where_the_reference_would_not(walker, down):
    """A reference torque at the touchdown that would make the new stance toe slip
    (its friction row 15 N outside the cone) and leaves the stance force before the
    impact as it was: the controller with the rows applies one that keeps the new toe
    inside the cone, without them about the reference's."""
    _, x_ref, u_ref = down
    T = u_ref.shape[1]
    k = T - 1
    after = touchdown_cone(walker, MU, LAM_MIN)[0]
    before = friction_cone(stance_functions(walker)[2], MU, LAM_MIN)[0]
    xs, us = ca.SX.sym("x", 10), ca.SX.sym("u", 4)

    def jacobian(rows):
        return np.array(ca.Function("j", [xs, us], [ca.jacobian(rows(xs, us), us)])(x_r, u))

    x_r, u = x_ref[REDUCED, k], u_ref[:, k].copy()
    h, G = _rows(after, x_r, u), jacobian(after)
    i = 1 + int(np.argmax(h[1:]))  # the friction row nearer its bound
    # the one input direction that leaves the three rows before the impact unchanged
    d = np.linalg.svd(jacobian(before))[2][-1]
    u_bad = u + (15.0 - h[i]) / (G[i] @ d) * d
    np.testing.assert_allclose(_rows(before, x_r, u_bad), _rows(before, x_r, u), atol=1e-9)
    assert _rows(after, x_r, u_bad)[i] == pytest.approx(15.0, abs=1e-9)
    bad_ref = u_ref.copy()
    bad_ref[:, k] = u_bad

    def applied_row(held):
        ctl = tracking_controller(walker, x_ref, bad_ref, N=5, codegen=False, held_torque=held)
        res = ctl.step(x_ref[:, k], k)
        assert res.success, res.status
        return _rows(after, x_r, res.u0)

    # with the rows: inside the cone to the QP's tolerance (at the fixed x_0 the rows
    # are affine in u, so their linearization is exact); without: most of the
    # reference's 15 N outside (the state tracking pulls the torque a little back)
    assert np.all(applied_row(True)[1:] <= 1e-6)
    assert applied_row(False)[i] > 5.0


def _rows(f, x, u):
    return np.array(f(x, u)).ravel()


def test_held_torque_needs_the_contact_cone(walker, down):
    _, x_ref, u_ref = down
    with pytest.raises(ConfigError, match="held_torque.*contact"):
        tracking_controller(
            walker, x_ref, u_ref, N=5, codegen=False, contact=False, held_torque=True
        )
