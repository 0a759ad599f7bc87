"""Transition steps T(a -> b) between the library's periodic gaits.

What must hold for a step that takes a walker from the gait of rise a onto the gait
of rise b: it starts at the start state of gait a (exactly: the first node is fixed),
it obeys the stance dynamics (Hermite–Simpson defects recomputed with walker.f), its
swing toe leaves the stair behind (top -a) and lands on the stair ahead (top b), it
stays out of the stair boxes between, and the impact map sends its touchdown state
to the start state of gait b. Each check recomputes its quantity from the stored
arrays with the walker's own functions.
"""

from __future__ import annotations

import dataclasses
import json
import time

import casadi as ca
import numpy as np
import pytest

from fivelink import GaitLibrary, limits
from fivelink.errors import ConfigError, GaitError, GaitLibraryError, StateError
from fivelink.gaits.deadline import solve_deadline
from fivelink.gaits.gait import GaitOptions
from fivelink.gaits.problems import (
    PLAN_HELD_TORQUE,
    PLAN_STEP_NODES,
    REVEAL_RESET_WEIGHT,
    REVEAL_TAIL_SCALE,
    TransitionProblem,
    optimize_reveal,
    plan_options,
    reveal_node,
    transition_options,
    transition_problem,
)
from fivelink.gaits.storage import TRANSITION_DIR, shipped_gait_dir, transition_key
from fivelink.robot.coordinates import reset_map
from fivelink.world.staircase import step_profile as stair_profile

LIBRARY = GaitLibrary.load()
OPTIONS = GaitOptions()
L = OPTIONS.step_length
PAIRS = [(0.10, 0.0), (0.0, -0.05), (0.10, -0.05), (-0.20, 0.20)]


@pytest.fixture(scope="module", params=PAIRS, ids=[f"{a:+g}->{b:+g}" for a, b in PAIRS])
def pair(request):
    a, b = request.param
    return LIBRARY.get(a), LIBRARY.get(b), LIBRARY.transition(a, b)


def test_every_pair_is_shipped_and_current():
    """The shipped transitions folder holds one solved step for each ordered pair of
    the 15 gaits (210), each keyed by the gaits it was solved from: a rebuilt gait
    whose transitions were not rebuilt fails here."""
    folder = shipped_gait_dir() / TRANSITION_DIR
    rows = json.loads((folder / "index.json").read_text())["transitions"]
    assert len(rows) == 15 * 14
    failed = [(r["from_m"], r["to_m"], r["status"]) for r in rows if r["file"] is None]
    assert not failed
    stale = []
    for row in rows:
        a, b = LIBRARY.get(row["from_m"]), LIBRARY.get(row["to_m"])
        with np.load(folder / row["file"]) as data:
            if json.loads(str(data["meta"]))["key"] != transition_key(a, b):
                stale.append(row["file"])
    assert not stale


def test_starts_at_the_first_gait_and_resets_to_the_second(walker, pair):
    """reset(x_T) = x_0(b) in all 14 rows (the NLP imposes 10; base position and rate
    follow from the pinned toe): IPOPT's 1e-10, times the impact map's conditioning."""
    before, after, step = pair
    np.testing.assert_array_equal(step.x[:, 0], before.x[:, 0])
    x_reset, impulse, v_trailing = reset_map(walker, step.x[:, -1])
    assert np.abs(x_reset - after.x[:, 0]).max() < 1e-7
    assert impulse[1] >= OPTIONS.impulse_min - 1e-9
    assert abs(impulse[0]) <= OPTIONS.mu_design * impulse[1] + 1e-9
    assert v_trailing[1] >= -1e-9


def test_dynamics_defects(walker, pair):
    """Hermite–Simpson defects with walker.f, as for the periodic gaits (1e-6: IPOPT's
    1e-10 on the implicit equations times the contact KKT conditioning)."""
    _, _, step = pair
    f = walker.f.map(step.x.shape[1])
    f_nodes = np.array(f(step.x, step.u))
    f_mid = np.array(walker.f.map(step.x_mid.shape[1])(step.x_mid, step.u_mid))
    dt = np.diff(step.t)
    defect = (
        step.x[:, 1:] - step.x[:, :-1] - dt / 6 * (f_nodes[:, :-1] + 4 * f_mid + f_nodes[:, 1:])
    )
    assert np.abs(defect).max() < 1e-6


def test_swing_toe_from_the_stair_behind_onto_the_stair_ahead(walker, pair):
    """Starts on the stair of rise a behind (-L, -a), lands at (L, b), and on a 1 ms
    grid stays above the stair boxes with the stair behind at -a and the one ahead at
    b (1 mm: the interpolant between checked points, as for the periodic gaits)."""
    before, after, step = pair
    a, b = before.height, after.height
    start = np.array(walker.p_swing(step.x[:7, 0])).ravel()
    end = np.array(walker.p_swing(step.x[:7, -1])).ravel()
    np.testing.assert_allclose(start, [-L, -a], atol=1e-3)
    np.testing.assert_allclose(end, [L, b], atol=1e-6)
    t = np.linspace(0.0, step.duration, 1001)
    toe = np.array(walker.p_swing.map(t.size)(step.state_at(t)[:7]))
    top = stair_profile(toe[0], b, L, OPTIONS.nose_setback, from_height=a)
    assert np.min(toe[1] - top) >= -1e-3


def test_same_rise_gives_the_periodic_gait(walker):
    """T(a -> a) is solved by the periodic gait of a: every step that starts and resets
    at x_0(a) is a periodic step, so with the periodic gait's own options the optimum
    is the periodic gait's cost (to IPOPT's 1e-10 relative tolerance, 1e-8 here)."""
    gait = LIBRARY.get(0.05)
    assert LIBRARY.transition(0.05, 0.05) is gait
    options = dataclasses.replace(transition_options(gait), bezier_degree=OPTIONS.bezier_degree)
    step = TransitionProblem(walker, options).solve(gait, gait, initial=gait)
    assert abs(step.meta["cost"] - gait.meta["cost"]) < 1e-8 * gait.meta["cost"] + 1e-10


def test_computed_once_then_cached(tmp_path, monkeypatch, walker):
    """A library without shipped transitions computes one on demand, writes it to the
    user cache under its key, and a fresh library reads it back; a cached file whose
    key does not match its gaits is not used."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    gaits = [LIBRARY.get(0.0), LIBRARY.get(0.04)]
    first = GaitLibrary(gaits).transition(0.0, 0.04, walker=walker)
    cached = list((tmp_path / TRANSITION_DIR).glob("flat_to_up_0.040_*.npz"))
    assert len(cached) == 1
    again = GaitLibrary(gaits).transition(0.0, 0.04, walker=walker)
    np.testing.assert_array_equal(again.x, first.x)
    assert again.meta["key"] == transition_key(*gaits)
    other = dataclasses.replace(gaits[1], u=gaits[1].u * (1 + 1e-9))
    assert transition_key(gaits[0], other) != transition_key(*gaits)


def test_rise_outside_the_library_is_refused():
    with pytest.raises(GaitLibraryError, match=r"0\.33 m is outside .*\[-0\.2, \+0\.2\]"):
        LIBRARY.transition(0.10, 0.33)


def test_gait_between_library_rises(tmp_path, monkeypatch, walker):
    """A rise the library does not hold gets its own periodic gait: impact-consistent
    (reset error at IPOPT's tolerance), landing on its stair, cached by key."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    gait = GaitLibrary.load().gait_at(0.083, walker=walker)
    assert gait.height == pytest.approx(0.083)
    assert gait.meta["solved_from"] == pytest.approx(0.075)
    x_reset, _, _ = reset_map(walker, gait.x[:, -1])
    assert np.abs(x_reset - gait.x[:, 0]).max() < 1e-7
    end = np.array(walker.p_swing(gait.x[:7, -1])).ravel()
    np.testing.assert_allclose(end, [L, 0.083], atol=1e-6)
    assert len(list((tmp_path / "gaits").glob("up_0.083_*.npz"))) == 1


# --------------------------------------------------------------- late-reveal steps
REVEAL_PAIRS = [(0.10, -0.05), (-0.05, 0.10), (0.0, -0.15)]
PREVIEW_S = 0.3  # the rise becomes known 0.3 s before the planned touchdown: node 14


@pytest.fixture(
    scope="module", params=REVEAL_PAIRS, ids=[f"{a:+g}->{b:+g}" for a, b in REVEAL_PAIRS]
)
def reveal(request):
    a, b = request.param
    return LIBRARY.get(a), LIBRARY.get(b), LIBRARY.reveal(a, b, PREVIEW_S)


def _defects(walker, step, f=None):
    """Hermite-Simpson defects of the step's arrays under f (None: walker.f)."""
    f = walker.f if f is None else f
    f_nodes = np.array(f.map(step.x.shape[1])(step.x, step.u))
    f_mid = np.array(f.map(step.x_mid.shape[1])(step.x_mid, step.u_mid))
    dt = np.diff(step.t)
    return step.x[:, 1:] - step.x[:, :-1] - dt / 6 * (f_nodes[:, :-1] + 4 * f_mid + f_nodes[:, 1:])


def test_reveal_keeps_the_walked_past(reveal):
    """Up to the reveal (node 14, t = 0.7 s) the step is the assumed gait, exactly: the
    walker has already walked it (fixed by the variable bounds)."""
    before, _, step = reveal
    node = reveal_node(PREVIEW_S, OPTIONS)
    assert node == 14 and step.t[node] == pytest.approx(0.7)
    assert step.meta["reveal_s"] == pytest.approx(0.7)
    np.testing.assert_array_equal(step.x[:, : node + 1], before.x[:, : node + 1])
    np.testing.assert_array_equal(step.u[:, :node], before.u[:, :node])
    np.testing.assert_array_equal(step.x_mid[:, :node], before.x_mid[:, :node])


def test_reveal_obeys_the_dynamics_after_the_reveal(walker, reveal):
    """Hermite–Simpson defects with walker.f on the free intervals (their length is the
    free part's duration over 6; 1e-6 as for the transitions), and that duration inside
    its bounds."""
    _, _, step = reveal
    node = reveal_node(PREVIEW_S, OPTIONS)
    assert np.abs(_defects(walker, step)[:, node:]).max() < 1e-6
    rest = 1.0 - 0.7
    tail = step.duration - 0.7
    assert REVEAL_TAIL_SCALE[0] * rest - 1e-9 <= tail <= REVEAL_TAIL_SCALE[1] * rest + 1e-9
    assert np.allclose(np.diff(step.t[node:]), tail / (len(step.t) - 1 - node))


def test_reveal_lands_on_the_revealed_stair(walker, reveal):
    """Lands at (L, b) moving down, clears the stair boxes of a behind and b ahead on a
    1 ms grid (1 mm, as for the periodic gaits), with a physical impact; the reset state
    it reports is the impact map's, and its distance from x_0(b) is the reported
    reset error."""
    before, after, step = reveal
    a, b = before.height, after.height
    end = np.array(walker.p_swing(step.x[:7, -1])).ravel()
    np.testing.assert_allclose(end, [L, b], atol=1e-6)
    t = np.linspace(0.0, step.duration, 1001)
    toe = np.array(walker.p_swing.map(t.size)(step.state_at(t)[:7]))
    top = stair_profile(toe[0], b, L, OPTIONS.nose_setback, from_height=a)
    assert np.min(toe[1] - top) >= -1e-3
    x_reset, impulse, v_trailing = reset_map(walker, step.x[:, -1])
    np.testing.assert_allclose(step.meta["reset_state"], x_reset, atol=1e-12)
    assert step.meta["reset_error"] == pytest.approx(np.abs(x_reset - after.x[:, 0]).max())
    assert impulse[1] >= OPTIONS.impulse_min - 1e-9
    assert abs(impulse[0]) <= OPTIONS.mu_design * impulse[1] + 1e-9
    assert v_trailing[1] >= -1e-9


def test_reveal_of_the_assumed_rise_is_the_walked_step():
    gait = LIBRARY.get(0.05)
    assert LIBRARY.reveal(0.05, 0.05, PREVIEW_S) is gait


def test_reveal_lands_on_the_planned_point_from_the_toe_it_stands_on(walker):
    """A stance toe 20 mm past its planned landing point (a touchdown other than the
    walked step assumed): the rest of the step lands 20 mm shorter, on the planned
    point (1e-6 m, as the landing rows), the walked past unchanged; also when the
    revealed rise is the assumed one. A shift beyond the nose setback is refused."""
    node = reveal_node(PREVIEW_S, OPTIONS)
    for a, b in [(0.10, -0.05), (0.05, 0.05)]:
        before = LIBRARY.get(a)
        step = LIBRARY.reveal(a, b, PREVIEW_S, walker, shift=0.02)
        end = np.array(walker.p_swing(step.x[:7, -1])).ravel()
        np.testing.assert_allclose(end, [L - 0.02, b], atol=1e-6)
        np.testing.assert_array_equal(step.x[:, : node + 1], before.x[:, : node + 1])
        assert step.meta["shift_m"] == 0.02
    with pytest.raises(StateError, match="nose setback"):
        LIBRARY.reveal(0.10, -0.05, PREVIEW_S, walker, shift=-0.3)


@pytest.mark.slow  # 10-25 s
def test_exact_reset_after_a_late_reveal_is_infeasible(walker):
    """Why the reveal's reset is weighted: from flat ground with 0.15 m up revealed
    0.3 s before touchdown, no step lands with the impact exactly onto x_0(+0.15)
    (IPOPT: infeasible); with the reset weighted it solves, within 0.1 (rad, rad/s)."""
    before, after = LIBRARY.get(0.0), LIBRARY.get(0.15, "up")
    with pytest.raises(GaitError, match="Infeasible"):
        optimize_reveal(walker, before, after, PREVIEW_S, reset_weight=None)
    step = optimize_reveal(walker, before, after, PREVIEW_S)
    assert 0 < step.meta["reset_error"] < 0.1


@pytest.mark.parametrize("preview_s", [0.05, 1.0, 1.5])
def test_preview_that_is_not_a_late_reveal_is_refused(preview_s):
    with pytest.raises(ConfigError, match="late reveal needs a preview in"):
        reveal_node(preview_s, OPTIONS)
    with pytest.raises(ConfigError, match="late reveal"):
        LIBRARY.reveal(0.0, 0.05, preview_s)


def test_transition_from_a_state_lands_on_the_planned_point(walker):
    """A step planned from the walker's own state with its stance toe 8 mm past the
    planned landing point lands 8 mm short of a step length, on the planned point; it
    starts at that state exactly and obeys the dynamics."""
    before = LIBRARY.get(0.10, "up")
    start = before.x[:, 0] + np.r_[np.zeros(9), 0.05, -0.05, 0.0, 0.05, 0.0]  # rates off
    step = LIBRARY.transition_from(start, 0.10, 0.05, shift=0.008)
    np.testing.assert_array_equal(step.x[:, 0], start)
    end = np.array(walker.p_swing(step.x[:7, -1])).ravel()
    np.testing.assert_allclose(end, [L - 0.008, 0.05], atol=1e-6)
    assert np.abs(_defects(walker, step)).max() < 1e-6
    assert step.meta["shift_m"] == 0.008


def test_transition_from_a_bad_state_is_refused():
    with pytest.raises(StateError, match="finite start state"):
        LIBRARY.transition_from(np.full(14, np.nan), 0.10, 0.05)
    with pytest.raises(StateError, match="nose setback"):
        LIBRARY.transition_from(LIBRARY.get(0.1, "up").x[:, 0], 0.10, 0.05, shift=0.2)


# ------------------------------------------------------------------ fast plans
def _plan_problems(walker, **changes):
    """A step plan's NLP as a deadline gets it (no stair-check curvature in the
    Hessian) and the same NLP with the exact Hessian (both with `changes`)."""
    fast = dataclasses.replace(plan_options(LIBRARY.get(0.05, "up"), fast=True), **changes)
    exact = dataclasses.replace(fast, stair_curvature=True)
    args = (REVEAL_RESET_WEIGHT, PLAN_HELD_TORQUE, True)
    return transition_problem(walker, fast, *args), transition_problem(walker, exact, *args)


def test_fast_plan_hessian_leaves_out_only_the_stair_checks(walker):
    """The fast plan's Hessian of the Lagrangian is the exact one with the stair checks'
    multipliers set to zero (the same to rounding), and differs from it where they are
    not zero (the curvature it leaves out is theirs)."""
    fast, exact = _plan_problems(walker)
    assert not fast.options.stair_curvature
    stair = np.setdiff1d(np.arange(fast.n_constraints), fast.curved_rows)
    assert stair.size == 20 * fast.options.stair_checks_per_interval - 1  # the inner points
    np.testing.assert_array_equal(exact.curved_rows, np.arange(exact.n_constraints))
    rng = np.random.default_rng(0)
    w = rng.uniform(-0.5, 0.5, fast.n_variables)
    p = np.r_[0.05, 0.10, 0.0, LIBRARY.get(0.10, "up").x[:, 0], 1.0]  # last: the mass scale
    lam = rng.normal(size=fast.n_constraints)
    lam[stair] = 0.0

    def hessian(problem, lam_g):
        h = problem.solver.get_function("nlp_hess_l")(w, p, 1.0, lam_g)
        return np.array(ca.DM(h).full())

    scale = np.abs(hessian(exact, lam)).max()
    np.testing.assert_allclose(hessian(fast, lam), hessian(exact, lam), atol=1e-12 * scale)
    lam[stair] = 1.0
    assert np.abs(hessian(fast, lam) - hessian(exact, lam)).max() > 1e-3 * scale


def test_fast_plan_converges_to_the_exact_hessian_plan(walker):
    """Leaving curvature out of the Hessian changes IPOPT's path, not the KKT point it
    stops at: from the same guess both plans reach the same step, solved to 1e-8 on
    the KKT conditions (at the plans' 1e-6 the swing toe's active tread clearance
    leaves a shallow direction: states 2e-4 apart at costs 2e-8 apart): cost within
    1e-8, states within 1e-5, dynamics defects below the tolerance."""
    before, after = LIBRARY.get(0.05, "up"), LIBRARY.get(0.10, "up")
    start = before.x[:, 0] + np.r_[np.zeros(9), 0.05, -0.05, 0.0, 0.05, 0.0]
    guess = LIBRARY.transition_guess(0.05, 0.10)
    problems = _plan_problems(walker, tol=1e-8, max_iter=500)
    steps = [problem.solve(before, after, guess, start, 0.004) for problem in problems]
    assert abs(steps[0].meta["cost"] - steps[1].meta["cost"]) < 1e-8
    np.testing.assert_allclose(steps[0].x, steps[1].x, atol=1e-5)
    assert np.abs(_defects(walker, steps[0])).max() < 1e-6


def test_step_plan_against_a_deadline_on_the_coarse_grid(tmp_path, monkeypatch, walker):
    """A whole step planned against a deadline is solved on PLAN_STEP_NODES nodes: it
    starts at the walker's state, lands on the planned point and meets its own
    Hermite-Simpson defects; a late reveal on top of it is planned on the library's
    grid with the walked plan's interpolants as its fixed past."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    before = LIBRARY.get(0.10, "up")
    start = before.x[:, 0] + np.r_[np.zeros(9), 0.05, -0.05, 0.0, 0.05, 0.0]
    step = LIBRARY.transition_from(start, 0.10, 0.05, shift=0.008, walker=walker, fast=True)
    assert step.nodes == PLAN_STEP_NODES
    np.testing.assert_array_equal(step.x[:, 0], start)
    end = np.array(walker.p_swing(step.x[:7, -1])).ravel()
    np.testing.assert_allclose(end, [L - 0.008, 0.05], atol=1e-6)
    assert np.abs(_defects(walker, step)).max() < 1e-6
    reveal = LIBRARY.reveal(step, 0.075, 0.3, walker=walker, fast=True)
    assert reveal.nodes == OPTIONS.nodes
    walked = reveal.t[reveal.t < reveal.meta["reveal_s"] - 1e-12]
    np.testing.assert_allclose(reveal.x[:, : walked.size], step.state_at(walked), atol=1e-12)


def test_a_step_planned_on_a_lighter_model_obeys_that_models_dynamics(
    tmp_path, monkeypatch, walker
):
    """A step plan on the walker with its mass matrix scaled by 0.9 (an estimate of a
    lighter plant) meets its Hermite-Simpson defects under that model's dynamics
    (1e-6, the plans' tolerance), not under the walker's own (the lighter model's
    accelerations differ by about 10 %); it is keyed apart from the plan on the
    walker's model from the same start, and says what it was planned on."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    start = LIBRARY.get(0.10, "up").x[:, 0]
    light = LIBRARY.transition_from(start, 0.10, 0.05, walker=walker, fast=True, mass_scale=0.9)
    own = LIBRARY.transition_from(start, 0.10, 0.05, walker=walker, fast=True)
    assert light.meta["mass_scale"] == 0.9 and own.meta["mass_scale"] == 1.0
    f_light = walker.scaled_dynamics(0.9)[0]
    assert np.abs(_defects(walker, light, f_light)).max() < 1e-6
    assert np.abs(_defects(walker, light)).max() > 1e-3
    assert np.abs(_defects(walker, own)).max() < 1e-6
    np.testing.assert_array_equal(light.x[:, 0], start)
    end = np.array(walker.p_swing(light.x[:7, -1])).ravel()
    np.testing.assert_allclose(end, [L, 0.05], atol=1e-6)  # lands on the planned point
    assert len(list((tmp_path / TRANSITION_DIR).glob("state_*"))) == 2
    with pytest.raises(ConfigError, match="mass_scale"):
        LIBRARY.transition_from(start, 0.10, 0.05, walker=walker, fast=True, mass_scale=0.0)


def test_a_reveal_planned_on_a_lighter_model_obeys_that_models_dynamics(
    tmp_path, monkeypatch, walker
):
    """A late reveal on the walker with its mass matrix scaled by 0.9, on top of a step
    planned on it, meets its defects after the reveal under that model (1e-6), not
    under the walker's own, and says what it was planned on."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    start = LIBRARY.get(0.10, "up").x[:, 0]
    kw = {"walker": walker, "fast": True, "mass_scale": 0.9}
    step = LIBRARY.transition_from(start, 0.10, 0.05, **kw)
    reveal = LIBRARY.reveal(step, 0.075, 0.3, **kw)
    assert reveal.meta["mass_scale"] == 0.9
    free = reveal_node(0.3, plan_options(LIBRARY.get(0.075, "up"), fast=True))
    defects = _defects(walker, reveal, walker.scaled_dynamics(0.9)[0])[:, free:]
    assert np.abs(defects).max() < 1e-6
    assert np.abs(_defects(walker, reveal)[:, free:]).max() > 1e-3


def test_plan_stops_at_its_deadline(tmp_path, monkeypatch, walker):
    """A plan against a deadline is stopped there (it would be discarded as late): a
    deadline of 1 ms ends it before its iterate is near feasible, as a GaitError that
    names the stop and the violation; without a deadline the same plan converges."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    before = LIBRARY.get(0.10, "up")
    start = before.x[:, 0] + np.r_[np.zeros(9), 0.05, -0.05, 0.0, 0.05, 0.0]
    with solve_deadline(time.perf_counter() + 1e-3):
        with pytest.raises(GaitError, match="Deadline_Reached.*row violated by"):
            LIBRARY.transition_from(start, 0.10, 0.05, walker=walker, fast=True)
    step = LIBRARY.transition_from(start, 0.10, 0.05, walker=walker, fast=True)
    assert step.meta["status"] == "Solve_Succeeded"


def test_a_plan_stopped_nearly_feasible_is_kept_but_not_cached(tmp_path, monkeypatch, walker):
    """Stopped at its deadline a few iterations before it converges, a plan's iterate
    is the plan when no row is violated by more than PLAN_ACCEPT_VIOLATION: it is
    returned (``meta["stopped"]``), close to the converged plan, and neither kept nor
    stored under the key of the converged one. Stopped after its first iteration it
    is refused. The deadline is counted in the solver's iterations here (the clock's
    is the machine's)."""
    from fivelink.gaits import deadline
    from fivelink.gaits.problems import PLAN_ACCEPT_VIOLATION

    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    library = GaitLibrary(list(LIBRARY), LIBRARY.path)
    before = LIBRARY.get(0.10, "up")
    start = before.x[:, 0] + np.r_[np.zeros(9), 0.05, -0.05, 0.0, 0.05, 0.0]
    converged = library.transition_from(start, 0.10, 0.05, walker=walker, fast=True)
    library._computed.clear()
    n_iter = converged.meta["iterations"]
    again = tmp_path / "again"
    monkeypatch.setenv("FIVELINK_CACHE", str(again))  # no stored plan to find

    def stop_after(calls):
        count = iter(range(10**6))
        monkeypatch.setattr(deadline, "past", lambda: next(count) >= calls)

    stop_after(n_iter - 1)  # one iteration short of convergence
    with solve_deadline(0.0):
        stopped = library.transition_from(start, 0.10, 0.05, walker=walker, fast=True)
    assert stopped.meta["stopped"] and stopped.meta["status"] == "Deadline_Reached"
    assert stopped.meta["iterations"] < n_iter
    assert stopped.meta["violation"] <= PLAN_ACCEPT_VIOLATION
    by_kind = stopped.meta["violation_by_kind"]  # every kind of row, the worst among them
    assert "swing toe over the stairs or touchdown" in by_kind and "impact" in by_kind
    assert max(by_kind.values()) == stopped.meta["violation"]
    # the iterate, one Newton step from the KKT point: its states within 1e-2
    assert np.abs(stopped.x - converged.x).max() < 1e-2
    assert "key" not in stopped.meta and converged.meta["key"] not in library._computed
    assert not list(again.rglob("state_*.npz"))
    stop_after(1)
    with solve_deadline(0.0), pytest.raises(GaitError, match="row violated by"):
        library.transition_from(start, 0.10, 0.05, walker=walker, fast=True)


def test_a_reveal_started_from_the_last_one_onto_its_stair(walker):
    """A late reveal onto a stair from another walked state, started from the last
    reveal's solution onto the same stair from the same node, is the same step as from
    the blend guess (cost to 1e-6, states to 1e-4: both are IPOPT's 1e-6 KKT points of
    one problem) in fewer iterations. The solution is read on its own grid, the free
    part's duration included (resampled on a uniform grid it was no better a start)."""
    before, after = LIBRARY.get(0.10, "up"), LIBRARY.get(-0.15, "down")
    options = plan_options(after, fast=True)
    node = reveal_node(0.3, options)
    kw = {"options": options, "held_torque": PLAN_HELD_TORQUE, "warm_start": True}
    last = optimize_reveal(walker, before, after, 0.3, **kw)
    start = LIBRARY.get(0.05, "up").x[:, node]  # another walked state at the node
    cold = optimize_reveal(walker, before, after, 0.3, start=start, **kw)
    warm = optimize_reveal(walker, before, after, 0.3, start=start, initial=last, **kw)
    assert warm.meta["iterations"] < cold.meta["iterations"]
    assert warm.meta["cost"] == pytest.approx(cold.meta["cost"], rel=1e-6)
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-4)
    assert warm.duration == pytest.approx(cold.duration, abs=1e-6)


@pytest.mark.parametrize("before, after", [(-0.10, -0.10), (0.04, 0.0)])
def test_step_plan_keeps_its_swing_toe_above_the_tread_it_leaves(
    tmp_path, monkeypatch, walker, before, after
):
    """A step planned during a climb keeps its swing toe TREAD_CLEARANCE_PLAN above the
    tread it lifted off from, from TREAD_LIFT_RUN past the lift-off point up to that
    tread's edge (1 mm: the interpolant between checked points). The start is the
    gait's with its rates 10 % low, a walker behind its gait as a heavier plant leaves
    it: planned with the tread alone as the bound, these steps skim it (0 and 15 mm)."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    start = LIBRARY.get(before).x[:, 0].copy()
    start[7:] *= 0.9
    shift = 0.015
    step = LIBRARY.transition_from(start, before, after, shift=shift, walker=walker, fast=True)
    assert step.meta["options"]["tread_clearance"] == limits.TREAD_CLEARANCE_PLAN
    t = np.linspace(0.0, step.duration, 1001)
    toe = np.array(walker.p_swing.map(t.size)(step.state_at(t)[:7]))
    x = toe[0] + shift  # in the stair bound's frame (the planned landing point's)
    lift, run = limits.TREAD_LIFT_RUN
    edge = -OPTIONS.nose_setback - OPTIONS.edge_margin - OPTIONS.edge_ramp
    over = (x > x[0] + lift + run) & (x < edge) & (t < step.duration / 2)
    assert over.sum() > 50  # the check sees the tread
    height = toe[1][over] + before  # above the tread behind, its top at -before
    assert height.min() >= limits.TREAD_CLEARANCE_PLAN - 1e-3, height.min()


def test_accept_violation_also_keeps_an_iterate_stopped_at_the_wall_time_limit(walker):
    """GaitOptions.accept_violation holds for IPOPT's own wall-time limit too: a
    transition stopped after 1 ms is returned with its violation when the option
    admits it, and fails with the default 0."""
    from dataclasses import replace

    from fivelink.gaits.problems import optimize_transition, transition_options

    before, after = LIBRARY.get(0.10, "up"), LIBRARY.get(0.05, "up")
    capped = replace(transition_options(after), max_wall_s=1e-3)
    with pytest.raises(GaitError, match="Maximum_WallTime_Exceeded"):
        optimize_transition(walker, before, after, options=capped)
    lenient = replace(capped, accept_violation=1e9)
    step = optimize_transition(walker, before, after, options=lenient)
    assert step.meta["stopped"] and step.meta["status"] == "Maximum_WallTime_Exceeded"
    assert 0.0 <= step.meta["violation"] <= 1e9


def test_solve_deadlines_nest_to_the_earlier():
    """Inside a plan's deadline a shorter one holds for the solves within it, a longer
    one does not extend it, and leaving a deadline restores the one around it."""
    from fivelink.gaits.deadline import current as end

    assert end() is None
    with solve_deadline(10.0):
        with solve_deadline(5.0):
            assert end() == 5.0
        with solve_deadline(20.0):
            assert end() == 10.0
        with solve_deadline(None):
            assert end() == 10.0
        assert end() == 10.0
    assert end() is None


def test_a_deadline_that_accepts_more_keeps_an_iterate_its_plan_would_refuse(
    tmp_path, monkeypatch, walker
):
    """The same plan stopped after its first iteration: refused within
    PLAN_ACCEPT_VIOLATION, returned with its violation under a deadline that accepts
    more (the last plan of a step, whose fallback follows no dynamics); the deadline's
    acceptance ends with it, and never lowers the plan's own."""
    from fivelink.gaits import deadline
    from fivelink.gaits.problems import PLAN_ACCEPT_VIOLATION

    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    count = iter(range(10**6))
    monkeypatch.setattr(deadline, "past", lambda: next(count) >= 1)
    library = GaitLibrary(list(LIBRARY), LIBRARY.path)
    before = LIBRARY.get(0.10, "up")
    start = before.x[:, 0] + np.r_[np.zeros(9), 0.05, -0.05, 0.0, 0.05, 0.0]
    with solve_deadline(0.0), pytest.raises(GaitError, match="row violated by"):
        library.transition_from(start, 0.10, 0.05, walker=walker, fast=True)
    count = iter(range(10**6))
    with solve_deadline(0.0, accept=1e9):
        stopped = library.transition_from(start, 0.10, 0.05, walker=walker, fast=True)
        assert deadline.accepted(PLAN_ACCEPT_VIOLATION) == 1e9
    assert stopped.meta["stopped"] and stopped.meta["violation"] > PLAN_ACCEPT_VIOLATION
    assert deadline.accepted(PLAN_ACCEPT_VIOLATION) == PLAN_ACCEPT_VIOLATION
    with solve_deadline(0.0, accept=0.0):
        assert deadline.accepted(PLAN_ACCEPT_VIOLATION) == PLAN_ACCEPT_VIOLATION
