"""Input–output feedback linearization: the law against walker.f, the affine split of
the stance dynamics, the Bezier reference against the gait's own polynomials, closed
loops over the 0.05 m up step, saturation, fallback and errors."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_walker_states
from fivelink import GaitLibrary, StateError
from fivelink.control.io_linearization import (
    IOController,
    stance_affine,
    virtual_constraint_reference,
)
from fivelink.errors import ConfigError as ControllerConfigError
from fivelink.gaits.bezier import bezier, bezier_derivative
from nmpc import Plant, simulate

DT = 0.005  # [s] the study's sampling period
STEPS = 200  # the whole 1.0 s step
Q1R = 0  # index of q1_right among the outputs


@pytest.fixture(scope="module")
def gait():
    return GaitLibrary.load().get(0.05, "up")


@pytest.fixture(scope="module")
def plant(walker):
    return Plant(walker.f, dt=DT, substeps=10)


def reference_by_hand(gait, t: float):
    """b, db/dt, d2b/dt2 at t from the Bezier coefficients (degree-lowered differences),
    independent of the controller's automatic differentiation."""
    T = gait.duration
    alpha = gait.bezier
    m = alpha.shape[1] - 1
    first = m * (alpha[:, 1:] - alpha[:, :-1])
    second = (m - 1) * (first[:, 1:] - first[:, :-1])
    s = t / T
    return bezier(alpha, s), bezier_derivative(alpha, s) / T, bezier(second, s) / T**2


def output_error(sim, gait) -> np.ndarray:
    """(4, T+1) q_a - b(t) along a closed loop [rad]."""
    return sim.x[3:7] - gait.bezier_at(sim.t)


def test_law_linearizes_the_outputs(walker, gait):
    """At random states and times, walker.f under the controller's torque gives
    d2y = -Kp y - Kd dy. The residual is rounding in f and in the 4x4 solve: about
    1e-13 against accelerations of 1e2..1e3 rad/s^2 here, so 1e-9 leaves four orders
    of margin and still catches any wrong term (a missing d2b/dt2 is O(10))."""
    Kp, Kd = np.array([100.0, 80.0, 120.0, 90.0]), 20.0
    controller = IOController(walker, gait, Kp=Kp, Kd=Kd)
    rng = np.random.default_rng(7)
    for q, dq in random_walker_states(8, seed=11):
        x = np.r_[q, dq]
        t = rng.uniform(0.0, gait.duration)
        result = controller.step(x, t / DT)
        assert result.success and not result.saturated
        b, db, ddb = reference_by_hand(gait, t)
        y, dy = q[3:7] - b, dq[3:7] - db
        np.testing.assert_allclose(result.y, y, rtol=0, atol=1e-12)
        np.testing.assert_allclose(result.dy, dy, rtol=0, atol=1e-12)
        ddq = np.array(walker.f(x, result.u0)).ravel()[7:]
        residual = ddq[3:7] - ddb + Kp * y + Kd * dy
        assert np.abs(residual).max() < 1e-9, residual


def test_affine_split_equals_f(walker):
    """a(x) + Bq(x) u == walker.f(x, u)[7:] at random (x, u): same expression graph,
    differences are rounding (~1e-14 here), 1e-9 as stated."""
    affine = stance_affine(walker)
    rng = np.random.default_rng(3)
    for q, dq in random_walker_states(8, seed=5):
        x = np.r_[q, dq]
        u = rng.uniform(-5.0, 5.0, 4)
        a, Bq = (np.array(out) for out in affine(x))
        ddq = np.array(walker.f(x, u)).ravel()[7:]
        np.testing.assert_allclose(a.ravel() + Bq @ u, ddq, rtol=0, atol=1e-9)


def test_decoupling_matrix_is_symmetric_positive_definite(walker, gait):
    """L_g L_f y = 50 S^T P S with P the constrained inverse inertia (see the module
    docstring): symmetric to rounding, eigenvalues well away from 0 (measured >= 7.8)
    at random states. The law's own copy and its 1-norm condition number agree with
    numpy's."""
    affine = stance_affine(walker)
    law = IOController(walker, gait).law
    for q, dq in random_walker_states(8, seed=9):
        x = np.r_[q, dq]
        A = np.array(affine(x)[1])[3:7, :]
        assert np.abs(A - A.T).max() <= 1e-12 * np.abs(A).max()
        assert np.linalg.eigvalsh((A + A.T) / 2).min() > 1.0
        _, _, _, decoupling, condition = law(x, 0.3)
        np.testing.assert_allclose(np.array(decoupling), A, rtol=1e-12, atol=0)
        assert float(condition) == pytest.approx(np.linalg.cond(A, 1), rel=1e-9)


def test_reference_matches_the_gait(gait):
    """The symbolic b(t) and its AD derivatives equal the gait's Bezier polynomials and
    their hand-lowered differences (1e-10 against values O(1..100))."""
    reference = virtual_constraint_reference(gait)
    for t in np.linspace(0.0, gait.duration, 7):
        b, db, ddb = (np.array(out).ravel() for out in reference(t))
        hb, hdb, hddb = reference_by_hand(gait, t)
        np.testing.assert_allclose(b, gait.bezier_at(t), rtol=0, atol=1e-12)
        np.testing.assert_allclose(db, hdb, rtol=0, atol=1e-10)
        np.testing.assert_allclose(ddb, hddb, rtol=0, atol=1e-10)
        np.testing.assert_allclose(b, hb, rtol=0, atol=1e-12)


def test_reference_is_extrapolated_past_the_step(gait):
    """Past T the reference continues the polynomial (no clip to s = 1, which would
    stop the joints with a velocity step): value and rate at t = 1.02 T."""
    t = 1.02 * gait.duration
    b, db, _ = (np.array(out).ravel() for out in virtual_constraint_reference(gait)(t))
    hb, hdb, _ = reference_by_hand(gait, t)
    np.testing.assert_allclose(b, hb, rtol=0, atol=1e-12)
    np.testing.assert_allclose(db, hdb, rtol=0, atol=1e-10)
    assert np.abs(db).max() > 0.1  # [rad/s] the joints are still moving at touchdown


def test_tracks_the_gait_from_its_initial_state(walker, gait, plant):
    """From x_0 of the gait (y = 0, dy = 0 to 1e-15) the continuous law would keep
    y = 0; under the 5 ms zero-order hold it drifts by O(dt): measured max |y| 1.76e-3
    rad over the step, bound 2.5e-3. Halving dt halves the drift (measured ratio 1.98):
    the error is the sampling, not the law."""
    controller = IOController(walker, gait, dt=DT)
    sim = simulate(controller, plant, gait.x[:, 0], STEPS)
    assert sim.stop_reason is None and sim.steps == STEPS
    assert all(r.success and not r.fallback for r in sim.results)
    drift = np.abs(output_error(sim, gait)).max()
    assert drift < 2.5e-3, drift
    assert controller.worst_condition < 100.0

    fine = IOController(walker, gait, dt=DT / 2)
    fine_plant = Plant(walker.f, dt=DT / 2, substeps=10)
    fine_sim = simulate(fine, fine_plant, gait.x[:, 0], 2 * STEPS)
    ratio = drift / np.abs(output_error(fine_sim, gait)).max()
    assert 1.7 < ratio < 2.3, ratio


def test_perturbed_start_decays_like_the_second_order_system(walker, gait, plant):
    """+0.05 rad on q1R at t = 0 (dy(0) unchanged): with Kp = 100, Kd = 20 the output is
    critically damped, y(t) = e0 (1 + 10 t) exp(-10 t), 25x smaller at 0.5 s. The
    closed loop follows that curve to the zero-order-hold error (measured 0.96 mrad,
    bound 2e-3), and the other outputs stay at that level too."""
    e0 = 0.05
    x0 = gait.x[:, 0].copy()
    x0[3] += e0
    controller = IOController(walker, gait, dt=DT)
    sim = simulate(controller, plant, x0, STEPS)
    assert sim.stop_reason is None
    error = output_error(sim, gait)
    ideal = e0 * (1 + 10 * sim.t) * np.exp(-10 * sim.t)
    assert np.abs(error[Q1R] - ideal).max() < 2e-3
    others = np.delete(error, Q1R, axis=0)
    assert np.abs(others).max() < 2e-3
    half = round(0.5 / DT)
    assert np.abs(error[:, half]).max() < np.abs(error[:, 0]).max() / 10


@pytest.mark.parametrize("limit", [0.45, 0.35])
def test_saturation_is_applied_and_reported(walker, gait, plant, limit):
    """The 0.05 m up gait itself needs up to 1.08 N m, so both of the study's limits
    clip the law; every applied torque respects the limit and the count is the number
    of flagged steps."""
    controller = IOController(walker, gait, torque_limit=limit, dt=DT)
    sim = simulate(controller, plant, gait.x[:, 0], STEPS)
    flagged = sum(r.saturated for r in sim.results)
    assert controller.saturated_steps == flagged > 0
    assert controller.saturation_ratio == flagged / sim.steps
    assert np.abs(sim.u_cmd).max() <= limit
    first = sim.results[0]
    assert first.saturated and np.abs(first.u_law).max() > limit
    np.testing.assert_allclose(first.u0, np.clip(first.u_law, -limit, limit))
    controller.reset()
    assert controller.steps == controller.saturated_steps == 0


def test_ill_conditioned_decoupling_falls_back_to_the_feedforward(walker, gait):
    """With max_condition = 1 every decoupling matrix counts as singular (cond >= 1):
    the step fails over to the gait's torque at t, clipped, and says why."""
    controller = IOController(walker, gait, torque_limit=0.4, max_condition=1.0)
    t = 0.25
    result = controller.step(gait.state_at(t), round(t / DT))
    assert not result.success and result.fallback
    assert "near-singular" in result.status and result.condition > 1.0
    np.testing.assert_allclose(result.u0, np.clip(gait.input_at(t), -0.4, 0.4))
    assert result.saturated == bool(np.any(np.abs(gait.input_at(t)) > 0.4))
    assert controller.failed_steps == 1


def test_non_finite_state_falls_back(walker, gait):
    controller = IOController(walker, gait)
    x = gait.x[:, 0].copy()
    x[4] = np.nan
    result = controller.step(x, 0)
    assert not result.success and result.fallback
    assert "q2_right" in result.status
    np.testing.assert_allclose(result.u0, gait.input_at(0.0))
    assert np.isnan(result.y[1]) and np.all(np.isfinite(np.delete(result.y, 1)))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"Kp": 0.0}, "Kp must be finite and > 0, got 0.0"),
        ({"Kd": -20.0}, "Kd must be finite and > 0, got -20.0"),
        ({"Kp": float("nan")}, "Kp must be finite and > 0, got nan"),
        ({"Kp": [100.0, 100.0, 100.0]}, r"Kp has shape \(3,\)"),
        ({"Kd": "soft"}, "Kd must be a number, got 'soft'"),
        ({"torque_limit": 0.0}, r"torque_limit must be finite and > 0 \[N m\], got 0.0"),
        ({"torque_limit": -0.35}, "got -0.35"),
        ({"dt": 0.0}, r"dt must be finite and > 0 \[s\], got 0.0"),
    ],
)
def test_bad_settings_are_refused(walker, gait, kwargs, message):
    with pytest.raises(ControllerConfigError, match=message):
        IOController(walker, gait, **kwargs)


def test_bad_gait_and_walker_are_refused(walker, gait):
    with pytest.raises(ControllerConfigError, match="gait must be a fivelink Gait, got dict"):
        IOController(walker, {"bezier": gait.bezier})
    with pytest.raises(ControllerConfigError, match="str has no 'f'"):
        IOController("rabbit", gait)


def test_bad_step_arguments_are_refused(walker, gait):
    controller = IOController(walker, gait)
    with pytest.raises(StateError, match=r"state has shape \(13,\); expected \(14,\)"):
        controller.step(gait.x[:13, 0], 0)
    with pytest.raises(StateError, match="sample index k must be finite and >= 0, got -1"):
        controller.step(gait.x[:, 0], -1)
    assert controller.steps == 0
