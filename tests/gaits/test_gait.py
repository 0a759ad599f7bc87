"""The stair gaits: the shipped library checked against the model, and the optimizer.

Every check on a shipped gait recomputes its quantity from the stored arrays with the
walker's own functions (walker.f, grf, impact, p_swing), so it tests the optimizer's
result, not its bookkeeping.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from fivelink import ConfigError, GaitError, GaitLibrary, StateError, optimize_gait
from fivelink.gaits.bezier import bezier, bezier_derivative
from fivelink.gaits.gait import Gait, GaitOptions
from fivelink.gaits.problems import cold_start_guess
from fivelink.robot.coordinates import reset_map
from fivelink.world.staircase import step_profile as stair_profile

OPTIONS = GaitOptions()
LIBRARY = GaitLibrary.load()
GAITS = list(LIBRARY)
IDS = [f"{g.direction}-{abs(g.height):g}" for g in GAITS]


@pytest.fixture(params=GAITS, ids=IDS)
def gait(request) -> Gait:
    return request.param


def _derivative(alpha: np.ndarray) -> np.ndarray:
    """Bezier coefficients of d/ds of the polynomial with coefficients alpha (4, M+1)."""
    m = alpha.shape[1] - 1
    return m * (alpha[:, 1:] - alpha[:, :-1])


def _f(walker, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    return np.array(walker.f.map(x.shape[1])(x, u))


def test_library_holds_fifteen_gaits():
    assert len(GAITS) == 15
    assert sorted(g.height for g in GAITS) == sorted(
        [0.0] + [s * h for h in (0.04, 0.05, 0.06, 0.075, 0.10, 0.15, 0.20) for s in (1, -1)]
    )


def test_collocation_defects(walker, gait):
    """Hermite–Simpson defects recomputed with walker.f. IPOPT solved the implicit
    equations of motion to 1e-10; the explicit f agrees with them to that precision
    times the conditioning of the 9 x 9 contact KKT system (~1e2), hence 1e-6."""
    dt = np.diff(gait.t)
    f_nodes = _f(walker, gait.x, gait.u)
    f_mid = _f(walker, gait.x_mid, gait.u_mid)
    x0, x1 = gait.x[:, :-1], gait.x[:, 1:]
    mid = (x0 + x1) / 2 + dt / 8 * (f_nodes[:, :-1] - f_nodes[:, 1:])
    step = x1 - x0 - dt / 6 * (f_nodes[:, :-1] + 4 * f_mid + f_nodes[:, 1:])
    assert np.abs(gait.x_mid - mid).max() <= 1e-6
    assert np.abs(step).max() <= 1e-6
    assert np.abs(gait.dx - f_nodes).max() <= 1e-9  # stored slopes are walker.f


def test_contact_force_and_friction(walker, gait):
    """Normal force >= 20 N and the design friction cone mu_design = 0.5 (below the
    ground's 0.6) at every node and midpoint, from walker.grf: the ratio |lam_x| / lam_z
    within 1e-6 of 0.5 (the solver's constraint tolerance; the rows are in body weights,
    the forces O(100 N)), the normal force within 1e-6 N of its bound."""
    assert OPTIONS.mu_design == 0.5 and OPTIONS.friction == 0.6
    x = np.hstack([gait.x, gait.x_mid])
    u = np.hstack([gait.u, gait.u_mid])
    lam = np.array(walker.grf.map(x.shape[1])(x, u))
    assert lam[1].min() >= OPTIONS.normal_force_min - 1e-6
    assert np.max(np.abs(lam[0]) / lam[1]) <= OPTIONS.mu_design + 1e-6
    assert gait.meta["max_friction_ratio"] <= OPTIONS.mu_design + 1e-6
    assert np.allclose(gait.lam, lam[:, : gait.nodes], atol=1e-9)
    assert np.abs(gait.u).max() <= OPTIONS.torque_max


def test_posture_bounds(gait):
    """Torso pitch in [-0.1, 0.45] rad and both knees in [0.1, 2.0] rad at every node
    and midpoint (1e-6 rad: IPOPT relaxes variable bounds by 1e-8), so no knee bends
    backwards and the stance leg never goes straight: the hip stays below the leg's
    reach at the smallest knee angle, 0.8 cos(0.05) = 0.799 m above the toe."""
    assert (OPTIONS.pitch_min, OPTIONS.pitch_max) == (-0.1, 0.45)
    assert (OPTIONS.knee_min, OPTIONS.knee_max) == (0.1, 2.0)
    q = np.hstack([gait.x[:7], gait.x_mid[:7]])
    assert q[2].min() >= OPTIONS.pitch_min - 1e-6 and q[2].max() <= OPTIONS.pitch_max + 1e-6
    knees = q[[4, 6]]
    assert knees.min() >= OPTIONS.knee_min - 1e-6 and knees.max() <= OPTIONS.knee_max + 1e-6
    assert q[1].max() <= 0.8 * np.cos(OPTIONS.knee_min / 2) + 1e-6
    m = gait.meta
    assert m["pitch_range_rad"] == [q[2].min(), q[2].max()]
    assert m["knee_range_rad"] == [knees.min(), knees.max()]
    assert m["hip_z_max_m"] == q[1].max()


def test_bounds_on_a_fine_grid(walker, gait):
    """On a 1 ms grid of the interpolants (Gait.state_at, Gait.input_at: what a tracking
    controller is handed), not only at the collocation points: the force walker.grf of
    the interpolated state and torque keeps lam_z >= 20 N and |lam_x| / lam_z <= 0.5
    + 1e-3 (measured: within 1e-9 of 0.5 on the 0.20 m descent, where the cone is active
    at touchdown), so a closed loop near the gait keeps the 0.1 margin to the ground's
    0.6; pitch and knees stay within 2e-3 rad of their bounds (measured 1.3 mrad, the
    knee of the 0.20 m ascent at its 2.0 rad bound: the Hermite cubic between two
    collocation points that touch a bound)."""
    t = np.linspace(0.0, gait.duration, 1001)
    x, u = gait.state_at(t), gait.input_at(t)
    lam = np.array(walker.grf.map(t.size)(x, u))
    assert lam[1].min() >= OPTIONS.normal_force_min
    assert np.max(np.abs(lam[0]) / lam[1]) <= OPTIONS.mu_design + 1e-3
    assert x[2].min() >= OPTIONS.pitch_min - 2e-3 and x[2].max() <= OPTIONS.pitch_max + 2e-3
    knees = x[[4, 6]]
    assert knees.min() >= OPTIONS.knee_min - 2e-3 and knees.max() <= OPTIONS.knee_max + 2e-3


def test_virtual_constraints(gait):
    """q[3:7] and dq[3:7] on the Bezier polynomials B and their derivative at every node,
    and the accelerations on the second derivative at t = 0 (solver tolerance). The
    midpoint positions follow from the collocation: they lie on the Hermite cubic through
    the nodes, within its interpolation error max|B^(4)| dt^4 / (384 T^4) of the quintic
    (measured up to 0.96 of that bound, 3e-5 rad). The accelerations f(x, u) follow
    B''(s) / T^2 within 1 % of its largest value (measured 0.35 %, 0.14 rad/s^2), and the
    torques do not ring between node and midpoint: |u_mid - (u_k + u_k+1) / 2| <= 0.05
    N m (measured 0.03; a free alternating mode +c / -c/2 of the accelerations would show
    there, at 0.1-0.3 N m)."""
    K, T = gait.nodes - 1, gait.duration
    dt = T / K
    s_nodes = np.arange(K + 1) / K
    s_mid = (np.arange(K) + 0.5) / K
    alpha = gait.bezier
    d1 = _derivative(alpha)
    d2 = _derivative(d1)
    d4 = _derivative(_derivative(d2))
    assert np.abs(gait.x[3:7] - bezier(alpha, s_nodes)).max() <= 1e-8
    assert np.abs(gait.x[10:14] - bezier(d1, s_nodes) / T).max() <= 1e-8
    assert np.abs(gait.dx[10:14, 0] - bezier(d2, 0.0) / T**2).max() <= 1e-6
    s_fine = np.linspace(0.0, 1.0, 2001)
    q4_max = np.abs(bezier(d4, s_fine)).max() / T**4
    mid_error = np.abs(gait.x_mid[3:7] - bezier(alpha, s_mid)).max()
    assert mid_error <= q4_max * dt**4 / 384 + 1e-8
    assert mid_error == pytest.approx(gait.meta["vc_midpoint_error"], rel=1e-12)
    acc_max = np.abs(bezier(d2, s_fine)).max() / T**2
    acc_error = np.abs(gait.dx[10:14] - bezier(d2, s_nodes) / T**2).max()
    assert acc_error <= 0.01 * acc_max
    assert acc_error == pytest.approx(gait.meta["vc_acceleration_error"], rel=1e-12)
    assert np.abs(gait.u_mid - (gait.u[:, :-1] + gait.u[:, 1:]) / 2).max() <= 0.05
    assert np.allclose(bezier_derivative(alpha, s_nodes), bezier(d1, s_nodes), atol=1e-12)


def test_stance_toe_pinned(walker, gait):
    """The stance toe starts exactly at the origin at rest; the collocation lets it drift
    by O(dt^4) afterwards, less than 1 mm over the step."""
    q0, dq0 = gait.x[:7, 0], gait.x[7:, 0]
    assert np.abs(np.array(walker.p_stance(q0))).max() <= 1e-9
    assert np.abs(np.array(walker.J(q0)) @ dq0).max() <= 1e-9
    q = np.hstack([gait.x[:7], gait.x_mid[:7]])
    drift = np.abs(np.array(walker.p_stance.map(q.shape[1])(q))).max()
    assert drift <= 1e-3
    assert drift == pytest.approx(gait.meta["max_toe_drift_m"], rel=1e-9)


def test_impact_reset_gives_initial_state(walker, gait):
    """Impact + relabel + re-basing sends x_T to x_0 (all 14 entries, 1e-6: the solver
    tolerance), with a physical impulse (at least 1 N s, in the design friction cone
    mu_design = 0.5) and the trailing toe lifting off."""
    x_reset, impulse, v_trailing = reset_map(walker, gait.x[:, -1])
    assert np.abs(x_reset - gait.x[:, 0]).max() <= 1e-6
    assert impulse[1] >= OPTIONS.impulse_min - 1e-9
    assert abs(impulse[0]) <= OPTIONS.mu_design * impulse[1] + 1e-9
    assert abs(impulse[0]) / impulse[1] == pytest.approx(gait.meta["impulse_friction_ratio"])
    assert v_trailing[1] >= -1e-9


def test_touchdown_and_clearance(walker, gait):
    """The swing toe lands at (L, h) within 1e-6 m moving down, and is at least 0.10 m
    above the stance toe at mid-step. It starts where the previous step's stance toe
    was, (-L, -h) plus that toe's collocation drift at touchdown (below 1 mm)."""
    L = OPTIONS.step_length
    start = np.array(walker.p_swing(gait.x[:7, 0])).ravel()
    end = np.array(walker.p_swing(gait.x[:7, -1])).ravel()
    drift_end = np.array(walker.p_stance(gait.x[:7, -1])).ravel()
    assert np.allclose(end, [L, gait.height], atol=1e-6)
    assert np.allclose(start, drift_end - [L, gait.height], atol=1e-6)
    assert np.allclose(start, [-L, -gait.height], atol=1e-3)
    v_end = np.array(walker.J_swing(gait.x[:7, -1])) @ gait.x[7:, -1]
    assert v_end[1] <= OPTIONS.touchdown_vz_max + 1e-9
    mid = np.array(walker.p_swing(gait.state_at(gait.duration / 2)[:7])).ravel()
    assert mid[1] >= OPTIONS.clearance - 1e-6


def test_swing_toe_never_enters_the_stairs(walker, gait):
    """On a 1 ms grid of the Hermite interpolant (not only where the NLP checks it) the
    swing toe stays above the stair boxes. 1 mm tolerance: the interpolant between the
    checked points is the same cubic, and the bound keeps a 2 cm margin past every
    edge; the only contacts are the start and touchdown points, exactly on a stair top."""
    t = np.linspace(0.0, gait.duration, 1001)
    q = gait.state_at(t)[:7]
    toe = np.array(walker.p_swing.map(t.size)(q))
    top = stair_profile(toe[0], gait.height, OPTIONS.step_length, OPTIONS.nose_setback)
    assert np.min(toe[1] - top) >= -1e-3


def _replay(walker, gait: Gait, kp: float, kd: float, dt: float = 1e-3) -> np.ndarray:
    """Integrate walker.f by RK4 at dt from the gait's initial state with the gait's
    torques (interpolated like Gait.sample) plus PD feedback on the actuated joints;
    returns the max |q[3:7] - reference| [rad] at each step (n+1,)."""
    x = ca.SX.sym("x", 14)
    ref = ca.SX.sym("ref", 18, 3)  # u_ff (4) and x_ref (14) at t, t + dt/2, t + dt

    def rhs(state, col):
        u = ref[:4, col]
        u = u - kp * (state[3:7] - ref[7:11, col]) - kd * (state[10:14] - ref[14:18, col])
        return walker.f(state, u)

    k1 = rhs(x, 0)
    k2 = rhs(x + dt / 2 * k1, 1)
    k3 = rhs(x + dt / 2 * k2, 1)
    k4 = rhs(x + dt * k3, 2)
    step = ca.Function("rk4", [x, ref], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    n = round(gait.duration / dt)
    t = np.arange(n) * dt
    stages = np.stack([t, t + dt / 2, t + dt], axis=1).ravel()
    refs = np.vstack([gait.input_at(stages), gait.state_at(stages)])
    states = np.hstack([gait.x[:, :1], np.array(step.mapaccum(n)(gait.x[:, 0], refs))])
    reference = gait.state_at(np.arange(n + 1) * dt)
    return np.abs(states[3:7] - reference[3:7]).max(axis=0)


def test_replay_in_the_plant(walker, gait):
    """The gait's torques in the stance-constrained plant (walker.f, RK4 at 1 ms) keep
    the actuated joints within 2e-3 rad of the gait over the whole step open loop (the
    joint coordinates are angles: on the 0.4 m links that is 0.8 mm at the knee), and
    within 1e-4 rad with a weak PD on the actuated joints.

    The single-stance walker is an unstable inverted pendulum (its zero dynamics grow
    by e in about 0.25 s), so the collocation's discretization error grows open loop:
    the shipped gaits stay within 0.05 mrad over the first half step and reach
    0.06-0.95 mrad at touchdown. The PD, Kp = 1 N m/rad and Kd = 0.1 N m s/rad on the
    motor side (50 N m/rad and 5 N m s/rad at the joint, about a third of the walker's
    gravitational stiffness m g l), keeps them within 0.05 mrad.
    """
    open_loop = _replay(walker, gait, kp=0.0, kd=0.0)
    assert open_loop.max() <= 2e-3
    closed_loop = _replay(walker, gait, kp=1.0, kd=0.1)
    assert closed_loop.max() <= 1e-4


def test_metadata_matches_the_arrays(gait):
    m = gait.meta
    assert m["status"] == "Solve_Succeeded"
    assert m["duration_s"] == pytest.approx(1.0)
    assert m["step_length_m"] == pytest.approx(0.75, abs=1e-6)
    assert m["max_abs_u"] == pytest.approx(max(np.abs(gait.u).max(), np.abs(gait.u_mid).max()))
    dt = np.diff(gait.t)
    u2, um2 = (gait.u**2).sum(axis=0), (gait.u_mid**2).sum(axis=0)
    simpson = np.sum(dt / 6 * (u2[:-1] + 4 * um2 + u2[1:]))
    assert m["cost"] == pytest.approx(simpson, rel=1e-12)


# ----------------------------------------------------------------- Gait object
def test_interpolants_pass_through_the_collocation_points():
    """state_at hits x_k at the nodes and the HS midpoint x_mid (the midpoint defect is
    a constraint of the NLP); input_at hits u_k and u_mid; sample has the documented
    shapes and times; times outside [0, T] are clipped."""
    gait = LIBRARY.get(0.05, "up")
    K = gait.nodes - 1
    t_mid = (gait.t[:-1] + gait.t[1:]) / 2
    assert np.allclose(gait.state_at(gait.t), gait.x, atol=1e-12)
    assert np.allclose(gait.state_at(t_mid), gait.x_mid, atol=1e-8)
    assert np.allclose(gait.input_at(gait.t), gait.u, atol=1e-12)
    assert np.allclose(gait.input_at(t_mid), gait.u_mid, atol=1e-12)
    assert gait.state_at(0.3).shape == (14,)
    assert np.array_equal(gait.state_at(-1.0), gait.x[:, 0])
    assert np.array_equal(gait.state_at(5.0), gait.x[:, K])
    x_ref, u_ref = gait.sample(0.005)
    assert x_ref.shape == (14, 201) and u_ref.shape == (4, 200)
    assert np.allclose(x_ref[:, 0], gait.x[:, 0]) and np.allclose(x_ref[:, -1], gait.x[:, -1])
    assert np.allclose(u_ref[:, 10], gait.input_at(0.05))


def test_hermite_slope_is_the_dynamics():
    """The interpolant's time derivative at the nodes is dx = f(x, u) (central finite
    difference, step 1e-6 s; error O(h^2 x'''), so 1e-4 relative)."""
    gait = LIBRARY.get(0.10, "down")
    h = 1e-6
    t = gait.t[1:-1]
    slope = (gait.state_at(t + h) - gait.state_at(t - h)) / (2 * h)
    scale = np.abs(gait.dx).max()
    assert np.abs(slope - gait.dx[:, 1:-1]).max() <= 1e-4 * scale


def test_direction_and_validation():
    assert LIBRARY.get(0.0).direction == "flat"
    assert LIBRARY.get(0.2, "up").direction == "up"
    assert LIBRARY.get(0.2, "down").direction == "down"
    gait = LIBRARY.get(0.0)
    with pytest.raises(StateError, match="dt"):
        gait.sample(0.0)
    with pytest.raises(ConfigError, match="nodes"):
        GaitOptions(nodes=2)
    with pytest.raises(StateError, match=r"Gait.x has shape \(14, 20\); expected \(14, 21\)"):
        dataclasses.replace(gait, x=gait.x[:, :-1])


def test_on_grid_keeps_the_interpolants():
    """A gait moved onto a finer grid and back has its nodes and slopes again (the
    Hermite cubic through them passes through its own nodes with its own slopes; the
    finer grid holds the coarse nodes); slope_at is the derivative of state_at
    (central differences, step 1e-6 s: truncation 1e-12, rounding 1e-10 of O(1))."""
    gait = LIBRARY.get(0.10, "up")
    assert gait.on_grid(gait.nodes) is gait
    back = gait.on_grid(2 * gait.nodes - 1).on_grid(gait.nodes)
    np.testing.assert_allclose(back.x, gait.x, atol=1e-12)
    np.testing.assert_allclose(back.dx, gait.dx, atol=1e-10)
    np.testing.assert_allclose(back.u, gait.u, atol=1e-12)
    t, h = np.array([0.013, 0.31, 0.77]), 1e-6
    finite = (gait.state_at(t + h) - gait.state_at(t - h)) / (2 * h)
    np.testing.assert_allclose(gait.slope_at(t), finite, atol=1e-6)


# ----------------------------------------------------------------- optimizer
def test_cold_start_guess_is_a_stance_pose(walker):
    """The hand-made guess keeps the stance toe at the origin, swaps the legs, and lies
    inside the posture bounds (pitch 0.12 rad, knees 0.5-1.3 rad)."""
    guess = cold_start_guess(walker)
    q = np.hstack([guess.x[:7], guess.x_mid[:7]])
    assert np.abs(np.array(walker.p_stance.map(q.shape[1])(q))).max() <= 1e-12
    assert np.allclose(guess.x[[3, 4, 5, 6], 0], guess.x[[5, 6, 3, 4], -1])
    assert OPTIONS.pitch_min < q[2].min() and q[2].max() < OPTIONS.pitch_max
    assert OPTIONS.knee_min < q[[4, 6]].min() and q[[4, 6]].max() < OPTIONS.knee_max


@pytest.mark.parametrize(
    ("field", "options"),
    [
        ("mu_design", {"mu_design": 0.7}),
        ("mu_design", {"mu_design": 0.0}),
        ("knee_min", {"knee_min": 2.5}),
        ("knee_min", {"knee_min": -0.1}),
        ("knee_max", {"knee_max": 4.0}),
        ("pitch_min", {"pitch_min": 0.5}),
        ("pitch_max", {"pitch_max": 2.0}),
        ("stair_curvature", {"stair_curvature": "no"}),
        ("max_wall_s", {"max_wall_s": 0.0}),
        ("accept_violation", {"accept_violation": -1e-3}),
        ("tread_clearance", {"tread_clearance": -0.01}),
        ("tread_clearance", {"tread_clearance": 0.5}),
        ("landing_window", {"landing_window": -0.01}),
        ("landing_window", {"landing_window": 0.08}),
        ("landing_weight", {"landing_weight": -1.0}),
    ],
)
def test_posture_and_friction_options_are_validated(field, options):
    """mu_design in (0, friction]; 0 <= knee_min < knee_max <= pi;
    -1.5 <= pitch_min < pitch_max <= 1.5 (the error names the bad field and value)."""
    with pytest.raises(ConfigError, match=rf"{field} = "):
        GaitOptions(**options)


def test_iteration_limit_raises_gait_error(walker):
    """A solve that does not converge raises GaitError carrying IPOPT's status."""
    with pytest.raises(GaitError, match="Maximum_Iterations_Exceeded") as err:
        optimize_gait(walker, 0.05, max_iter=3)
    assert err.value.status == "Maximum_Iterations_Exceeded"
    assert err.value.iterations == 3


@pytest.mark.slow
def test_impossible_height_raises_gait_error(walker):
    """A 1.5 m rise puts the toes 1.68 m apart at touchdown, beyond the reach of the two
    0.8 m legs: IPOPT reports the problem infeasible (about 7 s). (0.6 m, by contrast,
    is feasible for this model within the 100 N m torque bound.)"""
    with pytest.raises(GaitError, match="Infeasible") as err:
        optimize_gait(walker, 1.5, initial=LIBRARY.get(0.2, "up"))
    assert "+1.500" in str(err.value)
    assert err.value.iterations > 0


def test_interpolate_plans_runs_from_one_plan_to_the_other():
    """Weight 0 and 1 give the two plans back; in between every field is the
    node-wise blend (node times included, still increasing); plans of different
    problems are refused."""
    from fivelink.gaits.gait import interpolate_plans
    from fivelink.gaits.library import default_library

    lib = default_library()
    a, b = lib.transition(0.10, 0.05), lib.transition(0.10, 0.06)
    for w, want in ((0.0, a), (1.0, b)):
        got = interpolate_plans(a, b, w, want.height)
        np.testing.assert_array_equal(got.x, want.x)
        np.testing.assert_array_equal(got.bezier, want.bezier)
    mid = interpolate_plans(a, b, 0.25, 0.0525)
    np.testing.assert_allclose(mid.x, 0.75 * a.x + 0.25 * b.x)
    np.testing.assert_allclose(mid.t, 0.75 * a.t + 0.25 * b.t)
    assert mid.height == 0.0525 and np.all(np.diff(mid.t) > 0)
    with pytest.raises(StateError, match="weight"):
        interpolate_plans(a, b, 1.5, 0.05)
    with pytest.raises(StateError, match="one problem"):
        interpolate_plans(a, lib.get(0.05, "up"), 0.5, 0.05)
