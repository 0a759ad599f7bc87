"""The hybrid walker: staircase geometry, touchdown location, impact, relabel, failures.

The replays drive the true plant with a shipped gait's torques plus a weak PD on the
actuated joints (Kp = 1 N m/rad, Kd = 0.1 N m s/rad motor side, as in test_gait.py: the
single-stance walker is an unstable inverted pendulum and the open-loop torques alone
drift off), sampled and held every 5 ms like a controller's output.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import nmpc
from fivelink import GaitLibrary, StateError
from fivelink.gaits.gait import GaitOptions
from fivelink.plant import FAILURE_CAUSES, FailureLimits, HybridPlant
from fivelink.robot.coordinates import (
    physical_labels,
    rebase_reference,
    relabel_input,
    reset_map,
    stance_frame,
)
from fivelink.world.staircase import Staircase
from fivelink.world.staircase import step_profile as stair_profile

DT = 0.005  # [s] control period of the replays
KP, KD = 1.0, 0.1  # [N m/rad], [N m s/rad] motor side
OPTIONS = GaitOptions()
L, SETBACK = OPTIONS.step_length, OPTIONS.nose_setback
GAIT = GaitLibrary.load().get(0.05, "up")


def _pd_input(gait, x: np.ndarray, t: float, toe: np.ndarray) -> np.ndarray:
    """Gait torques at gait time t plus PD on the actuated joints around the gait
    re-based to the stance toe (the joints do not depend on the frame; the re-basing
    only matters for the base rows, kept for a faithful reference)."""
    ref = rebase_reference(gait.state_at(t), toe)
    return gait.input_at(t) - KP * (x[3:7] - ref[3:7]) - KD * (x[10:14] - ref[10:14])


def _replay(plant: HybridPlant, gait, x0, duration: float = 1.2, t_gait0: float = 0.0):
    """Run the plant from x0 with the PD-corrected gait torques until the first
    touchdown, a failure or ``duration`` [s]. The gait's clock starts at t_gait0 [s]
    (plant time). Returns (states (14, n+1), applied inputs (4, n))."""
    x = np.asarray(x0, float).copy()
    xs, us = [x], []
    k0 = round(plant.time / plant.dt)
    for k in range(round(duration / plant.dt)):
        t = (k0 + k) * plant.dt - t_gait0
        u = plant.applied_input(_pd_input(gait, x, max(t, 0.0), plant.stance_toe))
        x = plant.step(x, u)
        xs.append(x)
        us.append(u)
        if plant.failure is not None or plant.last_event is not None:
            break
    return np.array(xs).T, np.array(us).T


@pytest.fixture(scope="module")
def stairs() -> Staircase:
    return Staircase.from_rises([0.05, 0.05])


@pytest.fixture(scope="module")
def replay(walker, stairs):
    """One step of the 0.05 m up gait through its touchdown, then the second step with
    the same (periodic) gait re-based to the new stance toe."""
    plant = HybridPlant(walker, DT, stairs)
    x1, u1 = _replay(plant, GAIT, GAIT.x[:, 0])
    first = SimpleNamespace(x=x1, u=u1, event=plant.events[0], failure=plant.failure)
    state_after_first = SimpleNamespace(
        step_index=plant.step_index,
        stance_toe=plant.stance_toe.copy(),
        stance_is_right_physical=plant.stance_is_right_physical,
        time=plant.time,
    )
    x2, _ = _replay(plant, GAIT, x1[:, -1], t_gait0=first.event.time)
    return SimpleNamespace(
        plant=plant, first=first, after_first=state_after_first, x2=x2, failure=plant.failure
    )


# ============================================================================ staircase
def test_staircase_geometry_of_a_mixed_staircase():
    """Up 5 cm, up 10 cm, down 5 cm, flat, one tread 0.9 m long: risers, heights,
    surface (right-continuous at each riser), landing points and viewer boxes, exact."""
    stairs = Staircase.from_rises([0.05, 0.10, -0.05, 0.0], tread=[0.75, 0.9, 0.75, 0.75])
    assert stairs.n_steps == 4
    risers = [0.6, 1.35, 2.25, 3.0]  # first_x = L - s, then one tread after another
    heights = [0.05, 0.15, 0.10, 0.10]
    np.testing.assert_allclose([stairs.riser_x(i) for i in range(4)], risers, atol=1e-15)
    np.testing.assert_allclose(stairs.heights, heights, atol=1e-15)
    assert stairs.start_riser_x == -SETBACK and stairs.behind_z == -0.05
    # surface: ground behind, start tread, each step's tread, the landing beyond
    x = [-2.0, -0.1500001, -0.15, 0.0, 0.5999, 0.6, 1.3, 1.35, 2.2, 2.25, 2.99, 3.0, 9.0]
    z = [-0.05, -0.05, 0.0, 0.0, 0.0, 0.05, 0.05, 0.15, 0.15, 0.10, 0.10, 0.10, 0.10]
    np.testing.assert_allclose(stairs.surface(x), z, atol=1e-15)
    assert isinstance(stairs.surface(0.3), float)
    # landing points s past each riser, L apart along the landing past the last step
    expected = [(0.75, 0.05), (1.5, 0.15), (2.4, 0.10), (3.15, 0.10), (3.9, 0.10)]
    for i, point in enumerate(expected):
        np.testing.assert_allclose(stairs.landing_point(i), point, atol=1e-14)
    assert stairs.rise(4) == 0.0 and stairs.tread_height(7) == pytest.approx(0.10)
    np.testing.assert_allclose(stairs.nose(1), [1.35, 0.15])
    np.testing.assert_allclose(stairs.nose(2), [2.25, 0.15])  # down: the upper tread's edge
    boxes = stairs.boxes(behind_length=1.0)
    np.testing.assert_allclose(
        boxes,
        [
            (-1.15, -0.15, -0.05),
            (-0.15, 0.6, 0.0),
            (0.6, 1.35, 0.05),
            (1.35, 2.25, 0.15),
            (2.25, 3.0, 0.10),
            (3.0, 3.75, 0.10),
        ],
        atol=1e-14,
    )
    for x0, x1, top in boxes:  # each box is the surface over its span
        assert stairs.surface((x0 + x1) / 2) == pytest.approx(top)
    # a swing toe moving forward meets the risers of non-zero height in order
    crossed = [(-0.15, 0.0), (0.6, 0.05), (1.35, 0.15), (2.25, 0.15)]
    np.testing.assert_allclose(stairs.risers_between(-0.5, 3.5), crossed, atol=1e-15)
    np.testing.assert_allclose(stairs.risers_between(3.5, -0.5), crossed[::-1], atol=1e-15)


def test_staircase_matches_the_gait_geometry():
    """Seen from each stance toe (the previous landing point, the origin at the start),
    the stairs under the swing toe's path [-L, L + 0.2] are the gait optimizer's
    profile for that step's rise (gait.stair_profile): previous riser at -s, next riser
    at L - s, landing at (L, h). Behind the stance toe the profile assumes the previous
    step had the same rise, so for the later steps of a mixed staircase the check
    starts at the previous riser."""
    stairs = Staircase.from_rises([0.05, 0.10, -0.075, 0.0])
    stance = np.zeros(2)
    for i in range(stairs.n_steps):
        start = -L if i == 0 else -SETBACK
        rel = np.linspace(start, L + 0.2, 2001)
        profile = stair_profile(rel, stairs.rise(i), L, SETBACK)
        np.testing.assert_allclose(stairs.surface(stance[0] + rel) - stance[1], profile, atol=1e-12)
        landing = stairs.landing_point(i)
        np.testing.assert_allclose(landing - stance, [L, stairs.rise(i)], atol=1e-12)
        stance = landing


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: Staircase.from_rises([0.05, float("nan")]), r"steps\[1\] rise is nan"),
        (lambda: Staircase.from_rises([0.05], tread=0.0), r"steps\[0\] tread is 0.0"),
        (lambda: Staircase.from_rises([0.05, 0.1], tread=[0.75, -1]), r"steps\[1\] tread is -1"),
        (lambda: Staircase.from_rises([0.05], tread=0.1), r"tread 0.1 m is not longer"),
        (lambda: Staircase.from_rises([0.05], tread=[0.7, 0.7]), r"one per rise"),
        (lambda: Staircase.from_rises([]), r"at least one step"),
        (lambda: Staircase.from_rises([0.05], first_x=-0.1), r"first_x is -0.1"),
        (lambda: Staircase.from_rises([0.05], start_rise=float("inf")), r"start_rise is inf"),
        (lambda: Staircase(steps=[(0.05,)]), r"steps\[0\] = \(0.05,\)"),
        (lambda: Staircase.from_rises([0.05]).riser_x(1), r"step index 1 .* valid: 0 to 0"),
    ],
)
def test_staircase_rejects_bad_values(build, message):
    with pytest.raises(StateError, match=message):
        build()


# ============================================================================ one impact
def test_touchdown_of_the_replayed_gait(walker, replay):
    """The replay lands within one period of the gait's end (1 s), within 1 cm of the
    gait's landing point (0.75, 0.05) (5 ms sampling and the PD's lag shorten the step
    by about 5 mm), on step 0's tread, with a physical impact, and the plant moves on:
    stance toe, stance leg, step index."""
    event = replay.first.event
    assert replay.first.failure is None
    assert abs(event.time - GAIT.duration) <= DT
    np.testing.assert_allclose(event.toe, [L, 0.05], atol=1e-2)
    assert event.step == 0 and event.target_z == 0.05 and event.surface_z == 0.05
    assert event.touchdown_error_m <= 1e-9
    assert event.toe_velocity[1] < 0 and event.impulse[1] > 0 and event.v_trailing[1] > 0
    after = replay.after_first
    np.testing.assert_array_equal(after.stance_toe, event.toe)
    assert after.step_index == 1 and after.stance_is_right_physical is False
    assert event.stance_is_right_physical is False
    # the contact margins of the replay stay near the gait's (95 N, 0.48)
    assert event.min_normal_force_N > 50 and event.max_friction_ratio < 0.55


@pytest.mark.parametrize("gait", list(GaitLibrary.load()), ids=lambda g: f"{g.height:+.3f}")
def test_every_shipped_gait_lands_on_its_stair(walker, gait):
    """Each shipped gait, replayed on a staircase of its own rise, touches down within
    one period of 1 s, within 1 cm of (L, h), on its tread, with the guard below 1e-9 m,
    the new stance toe at rest and the stance toe pinned (as in the tests above).

    The -0.15 m and -0.20 m down gaits use the whole friction cone (their optimum has
    |lam_x| / lam_z = 0.6 = mu at some node), so the replay's small deviation may push
    the ratio past mu: for those the plant may report "stance toe slip" instead, just
    past the cone (ratio < 0.65)."""
    plant = HybridPlant(walker, DT, Staircase.from_rises([gait.height]))
    _replay(plant, gait, gait.x[:, 0])
    on_the_cone = gait.meta["max_friction_ratio"] >= OPTIONS.friction - 1e-6
    if plant.failure is not None:
        assert on_the_cone and plant.failure.cause == "stance toe slip"
        assert 0.6 < plant.max_friction_ratio < 0.65
        return
    event = plant.events[0]
    assert abs(event.time - gait.duration) <= DT
    np.testing.assert_allclose(event.toe, [L, gait.height], atol=1e-2)
    assert event.surface_z == event.target_z and abs(event.guard_m) <= 1e-9
    assert event.new_stance_toe_speed <= 1e-9 and plant.max_stance_toe_drift <= 1e-9


def test_event_location_accuracy(walker, stairs, replay):
    """At the located touchdown the guard z_sw - surface(x_sw), recomputed from x_minus
    with walker.p_swing, is below 1e-9 m (Brent's method to 1e-12 s on a toe moving
    below 2 m/s gives ~1e-12 m). The time is a property of the trajectory, not of the
    substep grid: with 4x finer substeps it moves by less than 1e-7 s (RK4 at 0.5 ms
    and 0.125 ms differ by ~1e-10 in the state; a touchdown snapped to a substep end
    would be off by up to 0.5 ms)."""
    event = replay.first.event
    toe = np.array(walker.p_swing(event.x_minus[:7])).ravel()
    guard = toe[1] - stairs.surface(toe[0])
    assert abs(guard) <= 1e-9 and abs(event.guard_m) <= 1e-9
    fine = HybridPlant(walker, DT, stairs, substeps=40)
    _replay(fine, GAIT, GAIT.x[:, 0])
    assert abs(fine.events[0].time - event.time) <= 1e-7


def test_impact_state_and_new_stance_toe(walker, replay):
    """x_plus is exactly the walker's impact map at x_minus (nominal plant), the new
    stance toe is where the swing toe touched down and does not move after the impact
    (|J(q+) dq+| <= 1e-9 m/s: the impact solves J_sw dq+ = 0 to round-off), and the
    integration keeps the stance toe pinned (drift <= 1e-9 m: J qdd = -Jdot qd holds
    in the dynamics, RK4 at 0.5 ms drifts by O(h^4))."""
    event = replay.first.event
    x_plus = np.array(walker.impact(event.x_minus)[0]).ravel()
    np.testing.assert_array_equal(event.x_plus, x_plus)
    np.testing.assert_allclose(np.array(walker.p_stance(x_plus[:7])).ravel(), event.toe, atol=1e-12)
    speed = np.linalg.norm(np.array(walker.J(x_plus[:7])) @ x_plus[7:])
    assert speed <= 1e-9 and event.new_stance_toe_speed <= 1e-9
    assert replay.plant.max_stance_toe_drift <= 1e-9


def test_post_impact_state_is_the_gait_start(walker, replay):
    """The gait is periodic (impact + relabel + re-base sends its touchdown state to
    its initial state), so the replay's post-impact state, re-based to the new stance
    toe, is the gait's initial state up to the replay error. Measured against the
    gait's touchdown state, the replay is off by e_q in positions and e_dq in rates
    (sampling at 5 ms, the touchdown 0.7 ms late). Positions do not jump at the impact
    and are only relabelled; re-basing adds at most the toe's landing miss. Rates go
    through the impact map dq+ = P(q) dq-, which here amplifies errors about twice;
    3 e_dq leaves a margin."""
    event = replay.first.event
    pre = np.abs(event.x_minus - GAIT.x[:, -1])
    e_q, e_dq = pre[:7].max(), pre[7:].max()
    assert e_q <= 0.03 and e_dq <= 0.06  # the replay itself stays near the gait
    post = np.abs(stance_frame(event.x_plus, event.toe) - GAIT.x[:, 0])
    miss = np.abs(event.toe - [L, 0.05]).max()
    assert post[:7].max() <= e_q + miss
    assert post[7:].max() <= 3 * e_dq
    # the gait's own reset, for the record: 1e-6 (its solver tolerance)
    assert np.abs(reset_map(walker, GAIT.x[:, -1])[0] - GAIT.x[:, 0]).max() <= 1e-6


def test_relabelled_input_after_the_impact(walker, stairs, replay):
    """In the period of the impact the plant integrates the rest of the period from
    x_plus with u[[2, 3, 0, 1]]: the same physical motors keep their torques. A plant
    started at x_plus on the new stance toe over that remainder with the relabelled
    input gives the same state (1e-8: the two runs cut the remainder into substeps of
    slightly different lengths, RK4 errors ~1e-10); with the input left in the old
    labels it is clearly different (> 1e-4)."""
    event = replay.first.event
    x_end, u_held = replay.first.x[:, -1], replay.first.u[:, -1]
    remainder = len(replay.first.u[0]) * DT - event.time
    assert remainder > 1e-3  # the impact is well inside its period (4.3 ms remain)
    substeps = int(np.ceil(remainder / (DT / 10)))

    def rest(u):
        plant = HybridPlant(
            walker,
            remainder,
            stairs,
            substeps=substeps,
            stance_toe=event.toe,
            stance_is_right_physical=False,
            step_index=1,
        )
        return plant.step(event.x_plus, u)

    np.testing.assert_allclose(rest(relabel_input(u_held)), x_end, atol=1e-8)
    assert np.abs(rest(u_held) - x_end).max() > 1e-4


def test_physical_labels_are_continuous_through_the_impact(replay):
    """Joint positions do not jump at an impact: in physical labels (viz) the four
    joint angles before and after it agree to round-off, while in the plant's labels
    (stance = "right") they swap legs."""
    event = replay.first.event
    before = physical_labels(event.x_minus[:7], True)
    after = physical_labels(event.x_plus[:7], event.stance_is_right_physical)
    np.testing.assert_allclose(after, before, atol=1e-14)
    assert np.abs(event.x_plus[3:7] - event.x_minus[3:7]).max() > 0.1
    flags = replay.plant.stance_is_right_samples
    q = physical_labels(replay.first.x[:7], flags[: replay.first.x.shape[1]])
    assert q.shape == replay.first.x[:7].shape


def test_second_step_in_the_world_frame(replay, stairs):
    """The same gait re-based to the new stance toe takes the walker up the second
    step: touchdown on step 1's tread, at its landing point (1.5, 0.10) within 2.5 cm.

    The replay is open loop but for a weak joint PD, so the first step's post-impact
    error (about 0.01 rad and 0.05 rad/s, mostly base forward velocity) carries into
    the second step and lengthens it by about 2 cm; the tread is what must be right."""
    assert replay.failure is None
    second = replay.plant.events[1]
    assert second.step == 1 and second.surface_z == pytest.approx(0.10)
    np.testing.assert_allclose(second.toe, stairs.landing_point(1), atol=2.5e-2)
    assert second.stance_is_right_physical is True
    assert replay.plant.step_index == 2
    metrics = replay.plant.metrics()
    assert metrics["steps_completed"] == 2 and metrics["failure"] is None
    assert metrics["touchdown_x_m"] == second.toe[0] and metrics["touchdown_error_m"] <= 1e-9
    per_stance = min(e.min_normal_force_N for e in replay.plant.events)
    assert 50 < metrics["min_normal_force_N"] <= per_stance  # run-wide covers every stance
    assert [row["step"] for row in replay.plant.touchdown_rows()] == [0, 1]


def test_rebase_reference_round_trip():
    x_ref, _ = GAIT.sample(DT)
    toe = np.array([1.5, 0.1])
    world = rebase_reference(x_ref, toe)
    np.testing.assert_array_equal(world[2:], x_ref[2:])
    np.testing.assert_allclose(world[:2] - x_ref[:2], toe[:, None] * np.ones(x_ref.shape[1]))
    np.testing.assert_allclose(stance_frame(world, toe), x_ref, atol=1e-15)
    with pytest.raises(StateError, match="shape"):
        rebase_reference(np.zeros((3, 5)), toe)


# ============================================================================ failures
def test_zero_torques_fall(walker):
    """Without torques the walker cannot keep its step: it fails, with a cause, a time
    and a detail, and step() keeps returning the frozen state without raising."""
    plant = HybridPlant(walker, DT, Staircase.from_rises([0.05]))
    x = GAIT.x[:, 0].copy()
    for _ in range(round(1.5 / DT)):
        x = plant.step(x, np.zeros(4))
        if plant.failure:
            break
    failure = plant.failure
    assert failure is not None and failure.cause in FAILURE_CAUSES
    assert failure.cause in (
        "torso pitch",
        "swing toe in stair",
        "swing toe hit riser",
        "wrong tread",
    )
    assert 0.0 < failure.time < 1.0 and failure.detail
    frozen = [plant.step(x, np.zeros(4)) for _ in range(3)]
    for state in frozen:
        np.testing.assert_array_equal(state, failure.state)
    assert plant.failure is failure and plant.last_event is None


def test_huge_torques_pull_the_stance_toe_off(walker):
    """grf is affine in u; torques of 10 N m against the sign of d lam_z / du take the
    normal force from +291 N below zero (by > 1000 N). The plant reports a lift-off at
    the first check, the start of the period."""
    x0 = GAIT.x[:, 0]
    lam0 = np.array(walker.grf(x0, np.zeros(4))).ravel()
    gain = np.array(
        [np.array(walker.grf(x0, e)).ravel() - lam0 for e in np.eye(4)]
    ).T  # (2, 4) [N per N m]
    u = -10.0 * np.sign(gain[1])
    assert lam0[1] + gain[1] @ u < -1000
    plant = HybridPlant(walker, DT, Staircase.from_rises([0.05]))
    x = plant.step(x0, u)
    assert plant.failure.cause == "stance toe lift-off" and plant.failure.time == 0.0
    np.testing.assert_array_equal(x, x0)
    plant.step(x, u)  # does not raise


def test_toe_into_a_high_riser(walker):
    """A 0.30 m riser at the gait's next-riser position (0.60 m): the 0.05 m gait's swing
    toe passes x = 0.60 m at z = 0.23 m, so it runs into the riser."""
    plant = HybridPlant(walker, DT, Staircase.from_rises([0.30]))
    _replay(plant, GAIT, GAIT.x[:, 0])
    assert plant.failure.cause == "swing toe hit riser" and not plant.events
    assert 0.5 < plant.failure.time < 1.0


def test_touchdown_on_the_wrong_tread(walker):
    """With step 0's riser at 0.80 m, past the landing point, the toe comes down at
    about 0.78 m onto the start tread (z = 0) instead of step 0's tread (0.05 m): the
    touchdown is recorded, then reported as a failure."""
    plant = HybridPlant(walker, DT, Staircase.from_rises([0.05], first_x=0.8))
    _replay(plant, GAIT, GAIT.x[:, 0], duration=1.4)
    assert plant.failure.cause == "wrong tread"
    metrics = plant.metrics()
    assert metrics["steps_completed"] == 0  # the one touchdown was the failure
    event = plant.events[0]
    assert event.surface_z == 0.0 and event.touchdown_error_m == pytest.approx(0.05, abs=1e-9)
    assert event.toe[0] < 0.8
    # the figures of the failure come with it: where the toe landed, on what
    assert metrics["failure_detail"] == plant.failure.detail
    assert f"x = {event.toe[0]:.4f} m" in metrics["failure_detail"]
    assert "z = 0.0000 m" in metrics["failure_detail"] and "0.0500 m" in metrics["failure_detail"]


def test_frame_mix_up_raises(walker):
    """A gait-frame state handed to a plant whose stance toe is elsewhere is a caller
    error (the state must be in the world frame), not a plant failure."""
    plant = HybridPlant(walker, DT, stance_toe=(0.75, 0.05))
    with pytest.raises(StateError, match="world coordinates"):
        plant.step(GAIT.x[:, 0], GAIT.u[:, 0])


# ============================================================================ plant options
def test_mass_and_input_mismatch(walker):
    """The plant takes its dynamics from walker.scaled_dynamics: unit scales give the
    nominal walker's functions (identical trajectories); mass_scale 1.1 changes the
    trajectory; input_scale 2 with u equals the nominal plant with 2 u (B enters only
    as B u; 1e-10 for the differently built expression graphs); and a scaled mass
    matrix leaves the post-impact velocity unchanged while scaling the impulse
    (dq+ = dq- - D^-1 J^T (J D^-1 J^T)^-1 J dq- does not depend on the scale of D)."""
    x0, u0 = GAIT.x[:, 0], GAIT.u[:, 0]
    stairs = Staircase.from_rises([0.05])

    def plant(**scales):
        return HybridPlant(walker, DT, stairs, **scales)

    nominal = plant().step(x0, u0)
    assert np.abs(nominal - x0).max() > 1e-3  # it moved: no failure at the start
    unit = plant(mass_scale=1.0, input_scale=1.0).step(x0, u0)
    np.testing.assert_array_equal(unit, nominal)
    heavy = plant(mass_scale=1.1)
    assert heavy.f is walker.scaled_dynamics(1.1, 1.0)[0]
    assert np.abs(heavy.step(x0, u0) - nominal).max() > 1e-4
    assert heavy.failure is None
    strong = plant(input_scale=2.0).step(x0, u0)
    doubled = plant().step(x0, 2 * u0)
    np.testing.assert_allclose(strong, doubled, atol=1e-10)
    x_T = GAIT.x[:, -1]
    plus_h, impulse_h, _ = (np.array(a).ravel() for a in heavy.impact(x_T))
    plus_n, impulse_n, _ = (np.array(a).ravel() for a in walker.impact(x_T))
    np.testing.assert_allclose(plus_h, plus_n, atol=1e-10)
    np.testing.assert_allclose(impulse_h, 1.1 * impulse_n, rtol=1e-10)


def test_applied_input_noise_then_saturation(walker):
    clipped = HybridPlant(walker, DT, u_min=-0.5, u_max=0.5)
    np.testing.assert_array_equal(clipped.applied_input([1.0, -2.0, 0.2, 0.0]), [0.5, -0.5, 0.2, 0])
    noisy = [HybridPlant(walker, DT, input_noise=0.3, seed=7) for _ in range(2)]
    draws = [np.array([p.applied_input(np.zeros(4)) for _ in range(2000)]) for p in noisy]
    np.testing.assert_array_equal(draws[0], draws[1])  # same seed, same noise
    # 8000 samples: the sample std is within 5% of sigma (its own spread is 0.8%)
    assert abs(draws[0].std() - 0.3) < 0.05 * 0.3
    saturated = HybridPlant(walker, DT, input_noise=5.0, seed=1, u_min=-1, u_max=1)
    assert np.abs([saturated.applied_input(np.zeros(4)) for _ in range(50)]).max() <= 1.0


def test_plant_rejects_bad_settings(walker):
    with pytest.raises(StateError, match="dt is 0"):
        HybridPlant(walker, 0.0)
    with pytest.raises(StateError, match="substeps is 0"):
        HybridPlant(walker, DT, substeps=0)
    with pytest.raises(StateError, match="input_noise is -1"):
        HybridPlant(walker, DT, input_noise=-1)
    with pytest.raises(StateError, match="u_min"):
        HybridPlant(walker, DT, u_min=1.0, u_max=-1.0)
    with pytest.raises(StateError, match="max_pitch is -1"):
        FailureLimits(max_pitch=-1)


def test_runs_under_nmpc_simulate(walker):
    """nmpc.simulate drives the plant (dt, nx, nu, applied_input, step) and stops on a
    failure through the plant's stop hook; the per-sample stance flags line up with
    the simulated states."""

    class PD:
        def step(self, x, k):
            return SimpleNamespace(u0=_pd_input(GAIT, x, k * DT, np.zeros(2)))

    plant = HybridPlant(walker, DT, Staircase.from_rises([0.05]))
    result = nmpc.simulate(PD(), plant, GAIT.x[:, 0], 40, stop=plant.stop_on_failure)
    assert result.stop_reason is None and result.x.shape == (14, 41)
    assert len(plant.stance_is_right_samples) == 41
    ref = GAIT.state_at(result.t)
    assert np.abs(result.x[3:7] - ref[3:7]).max() < 5e-3  # 0.2 s of the replay
    falling = HybridPlant(walker, DT, Staircase.from_rises([0.05]))
    zero = SimpleNamespace(step=lambda x, k: SimpleNamespace(u0=np.zeros(4)))
    result = nmpc.simulate(zero, falling, GAIT.x[:, 0], 300, stop=falling.stop_on_failure)
    assert result.stop_reason == falling.failure.cause
