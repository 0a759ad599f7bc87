"""The stair gaits: the shipped library checked against the model, and the optimizer.

Every check on a shipped gait recomputes its quantity from the stored arrays with the
walker's own functions (walker.f, grf, impact, p_swing), so it tests the optimizer's
result, not its bookkeeping.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from fivelink import GaitError, GaitLibrary, optimize_gait
from fivelink.gait import (
    Gait,
    GaitOptions,
    bezier,
    bezier_derivative,
    cold_start_guess,
    reset_map,
    stair_profile,
)

OPTIONS = GaitOptions()
LIBRARY = GaitLibrary.load()
GAITS = list(LIBRARY)
IDS = [f"{g.direction}-{abs(g.height):g}" for g in GAITS]


@pytest.fixture(params=GAITS, ids=IDS)
def gait(request) -> Gait:
    return request.param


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
    """Normal force >= 20 N and friction cone mu = 0.6 at every node and midpoint, from
    walker.grf (1e-6 N: the solver's constraint tolerance in body weights)."""
    x = np.hstack([gait.x, gait.x_mid])
    u = np.hstack([gait.u, gait.u_mid])
    lam = np.array(walker.grf.map(x.shape[1])(x, u))
    assert lam[1].min() >= OPTIONS.normal_force_min - 1e-6
    assert np.all(np.abs(lam[0]) <= OPTIONS.friction * lam[1] + 1e-6)
    assert np.allclose(gait.lam, lam[:, : gait.nodes], atol=1e-9)
    assert np.abs(gait.u).max() <= OPTIONS.torque_max


def test_virtual_constraints(gait):
    """q[3:7] on the Bezier polynomials at every node and midpoint (solver tolerance),
    and the joint velocities within 0.01 rad/s of the Bezier derivative (the
    collocation's discretization error; they are not imposed except at t = 0)."""
    K = gait.nodes - 1
    s_nodes = np.arange(K + 1) / K
    s_mid = (np.arange(K) + 0.5) / K
    assert np.abs(gait.x[3:7] - bezier(gait.bezier, s_nodes)).max() <= 1e-8
    assert np.abs(gait.x_mid[3:7] - bezier(gait.bezier, s_mid)).max() <= 1e-8
    velocity = bezier_derivative(gait.bezier, s_nodes) / gait.duration
    assert np.abs(gait.x[10:14, 0] - velocity[:, 0]).max() <= 1e-8
    assert np.abs(gait.x[10:14] - velocity).max() <= 0.01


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
    tolerance), with a physical impulse and the trailing toe lifting off."""
    x_reset, impulse, v_trailing = reset_map(walker, gait.x[:, -1])
    assert np.abs(x_reset - gait.x[:, 0]).max() <= 1e-6
    assert impulse[1] > 0
    assert abs(impulse[0]) <= OPTIONS.friction * impulse[1] + 1e-9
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
    the actuated joints within 5e-3 rad of the gait (the joint coordinates are angles:
    on the 0.4 m links that is 2 mm at the knee).

    The single-stance walker is an unstable inverted pendulum (its zero dynamics grow
    by e in about 0.25 s), so the collocation's discretization error (~1e-4 at the
    nodes) grows open loop: the shipped gaits stay within 1.8 mrad over the first half
    step and reach 2-31 mrad at touchdown. The full-step check therefore adds a weak
    PD on the actuated joints around the reference, Kp = 1 N m/rad and
    Kd = 0.1 N m s/rad on the motor side (50 N m/rad and 5 N m s/rad at the joint,
    about a third of the walker's gravitational stiffness m g l), which keeps them
    within 1 mrad; the open-loop first half is checked as it is.
    """
    open_loop = _replay(walker, gait, kp=0.0, kd=0.0)
    half = open_loop.size // 2
    assert open_loop[: half + 1].max() <= 5e-3
    closed_loop = _replay(walker, gait, kp=1.0, kd=0.1)
    assert closed_loop.max() <= 5e-3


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
    with pytest.raises(ValueError, match="dt"):
        gait.sample(0.0)
    with pytest.raises(ValueError, match="nodes"):
        GaitOptions(nodes=2)
    with pytest.raises(Exception, match="shape"):
        Gait(
            height=0.0,
            t=gait.t,
            x=gait.x[:, :-1],
            u=gait.u,
            x_mid=gait.x_mid,
            u_mid=gait.u_mid,
            dx=gait.dx,
            lam=gait.lam,
            bezier=gait.bezier,
        )


# ----------------------------------------------------------------- optimizer
def test_cold_start_guess_is_a_stance_pose(walker):
    """The hand-made guess keeps the stance toe at the origin and swaps the legs."""
    guess = cold_start_guess(walker)
    q = np.hstack([guess.x[:7], guess.x_mid[:7]])
    assert np.abs(np.array(walker.p_stance.map(q.shape[1])(q))).max() <= 1e-12
    assert np.allclose(guess.x[[3, 4, 5, 6], 0], guess.x[[5, 6, 3, 4], -1])


def test_iteration_limit_raises_gait_error(walker):
    """A solve that does not converge raises GaitError carrying IPOPT's status."""
    with pytest.raises(GaitError, match="Maximum_Iterations_Exceeded") as err:
        optimize_gait(walker, 0.05, max_iter=3)
    assert err.value.status == "Maximum_Iterations_Exceeded"
    assert err.value.iterations == 3


def test_impossible_height_raises_gait_error(walker):
    """A 1.5 m rise puts the toes 1.68 m apart at touchdown, beyond the reach of the two
    0.8 m legs: IPOPT reports the problem infeasible (about 9 s). (0.6 m, by contrast,
    is feasible for this model within the 100 N m torque bound.)"""
    with pytest.raises(GaitError, match="Infeasible") as err:
        optimize_gait(walker, 1.5, initial=LIBRARY.get(0.2, "up"))
    assert "+1.500" in str(err.value)
    assert err.value.iterations > 0
