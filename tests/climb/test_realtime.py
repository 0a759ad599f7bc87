"""The real-time climb: the plant never waits for a plan, a plan takes effect at its
deadline (one slightly late when it is in), and a plan whose wall time exceeds its
deadline by more than the grace is not applied."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest

from fivelink.climb import ClimbConfig, climb
from fivelink.climb import clock as clock_module
from fivelink.climb.clock import LATE_GRACE_S, InlineExecutor, PlanClock
from fivelink.climb.config import REVEAL_LANDING_WINDOW
from fivelink.climb.planner import StepPlanner
from fivelink.errors import ConfigError
from fivelink.gaits import problems
from fivelink.gaits.library import default_library
from fivelink.world.staircase import STEP_LENGTH

RISES = (0.05, 0.05, -0.05)  # library rises: every plan is a lookup or a short solve
LIB = default_library()


class _SlowExecutor(InlineExecutor):
    """Runs the work, and charges it `extra` seconds more than it took."""

    def __init__(self, extra: float):
        self.extra = extra

    def submit(self, work):
        value, wall = super().submit(work)
        return value, wall + self.extra


class _Charged(InlineExecutor):
    """Runs the work and charges exactly `wall` seconds for it."""

    def __init__(self, wall: float):
        self.wall = wall

    def submit(self, work):
        return work(), self.wall


def test_clock_applies_a_plan_at_its_deadline_a_slightly_late_one_when_in():
    clock = PlanClock(realtime=True, executor=_SlowExecutor(0.0))
    on_time = clock.request("step", 1, now=0.5, deadline_s=0.2, work=lambda: "plan")
    assert on_time.effect_s == pytest.approx(0.7) and on_time.usable
    assert not on_time.ready(0.695) and on_time.ready(0.7)
    late = PlanClock(realtime=True, executor=_SlowExecutor(1.0)).request(
        "step", 1, now=0.5, deadline_s=0.2, work=lambda: "plan"
    )
    assert not late.record.on_time and late.value is None and not late.usable
    # made from an iterate stopped on time, but slowly: in effect when it is in
    slow = PlanClock(realtime=True, executor=_Charged(0.2 + 0.6 * LATE_GRACE_S)).request(
        "step", 1, now=0.5, deadline_s=0.2, work=lambda: "plan"
    )
    assert not slow.record.on_time and slow.usable
    assert slow.effect_s == pytest.approx(0.7 + 0.6 * LATE_GRACE_S)
    assert not slow.ready(0.7) and slow.ready(slow.effect_s)
    past_grace = PlanClock(realtime=True, executor=_Charged(0.2 + 1.5 * LATE_GRACE_S))
    assert past_grace.request("step", 1, 0.5, 0.2, lambda: "plan").value is None
    offline = PlanClock(realtime=False, executor=_SlowExecutor(1.0))
    held = offline.request("step", 1, now=0.5, deadline_s=0.2, work=lambda: "plan")
    assert held.effect_s == 0.5 and held.usable and offline.paused_s >= 1.0


def test_a_plans_record_says_how_far_from_feasible_a_stopped_iterate_was():
    """A plan solved just now reports its IPOPT iterations; one stopped at its deadline
    also the row violation its iterate was taken at; a converged one and a lookup none."""

    class _Solved:
        def __init__(self, **meta):
            self.meta = {"solve_s": 0.1, **meta}

    clock = PlanClock(realtime=True, executor=_Charged(0.1))
    kinds = {"dynamics, collocation or stance toe": 0.4, "impact": 0.01}
    stopped = clock.request(
        "step",
        1,
        0.5,
        0.2,
        lambda: _Solved(iterations=21, stopped=True, violation=0.4, violation_by_kind=kinds),
    )
    converged = clock.request("step", 2, 1.5, 0.2, lambda: _Solved(iterations=12))
    lookup = clock.request("step", 3, 2.5, 0.2, lambda: "stored")
    rows = [p.record.as_row() for p in (stopped, converged, lookup)]
    reported = [(r["iterations"], r["violation"]) for r in rows]
    assert reported == [(21, 0.4), (12, None), (None, None)]
    assert [r["violation_by_kind"] for r in rows] == [kinds, None, None]


def test_plans_made_one_after_another_are_each_in_by_their_own_end():
    """Candidate plans run in turn: one that ended by the deadline is kept although the
    whole work ran over it (then the record is late); what the executor charges beyond
    the work's own time comes first; offline every one is kept."""

    def work():  # elapsed from the work's start to each plan's end [s]
        return {0.0: ("a", 0.04), 0.1: ("b", 0.09), 0.2: ("c", 0.13)}

    late = PlanClock(realtime=True, executor=_Charged(0.13)).request(
        "candidates", 1, now=0.5, deadline_s=0.1, work=work, each=True
    )
    assert late.value == {0.0: "a", 0.1: "b"} and not late.record.on_time
    assert not late.record.failed
    queued = PlanClock(realtime=True, executor=_Charged(0.18)).request(
        "candidates", 1, now=0.5, deadline_s=0.1, work=work, each=True
    )
    assert queued.value == {0.0: "a"}  # 0.05 s charged before the first plan
    offline = PlanClock(realtime=False).request(
        "candidates", 1, now=0.5, deadline_s=0.1, work=work, each=True
    )
    assert offline.value == {0.0: "a", 0.1: "b", 0.2: "c"}
    none_in = PlanClock(realtime=True).request(
        "candidates", 1, now=0.5, deadline_s=0.01, work=work, each=True
    )
    assert none_in.value == {} and none_in.record.failed


def test_realtime_climb_never_holds_the_plant():
    """Plant time advances by one sample per control step: the run's n samples span
    (n - 1) dt and no pause is charged; the same climb offline charges its plans."""
    realtime = climb(ClimbConfig(rises=RISES, planning="realtime"))
    m = realtime.metrics
    assert m["steps_completed"] == len(RISES) and m["failure"] is None
    assert m["plant_paused_s"] == 0.0 and m["planning"] == "realtime"
    np.testing.assert_allclose(np.diff(realtime.t), realtime.config.dt)
    assert m["plans"] == len(RISES) - 1  # one step plan before each touchdown but the last
    offline = climb(ClimbConfig(rises=RISES, planning="offline"))
    assert offline.metrics["plant_paused_s"] > 0.0
    # library lookups on time: the real-time climb walks the same references
    np.testing.assert_allclose(realtime.x, offline.x, atol=1e-12)


def test_a_late_plan_is_not_applied(monkeypatch):
    """Every plan charged 1 s over a 0.2 s deadline: none reaches the controller, the
    climb goes on with the fallbacks (the library's steps) and reports them late."""
    monkeypatch.setattr(clock_module, "InlineExecutor", lambda: _SlowExecutor(1.0))
    result = climb(ClimbConfig(rises=RISES, planning="realtime"))
    m = result.metrics
    assert m["steps_completed"] == len(RISES) and m["failure"] is None
    plans = [p for row in result.rows for p in row["plans"]]
    assert plans and m["plans_late"] == len(plans) == m["plans"]
    assert not any(p["applied"] or p["on_time"] for p in plans)
    assert all(p["wall_s"] > p["deadline_s"] for p in plans)


def test_a_plan_late_within_the_grace_takes_effect_at_the_same_touchdown(monkeypatch):
    """Every plan charged the 0.2 s deadline plus half the grace: late, yet in before its
    touchdown (a step's plan is requested 0.05 s before its deadline would end there), so
    each is applied there and the climb is the one whose plans were all on time."""
    monkeypatch.setattr(clock_module, "InlineExecutor", lambda: _Charged(0.1))
    on_time = climb(ClimbConfig(rises=RISES, planning="realtime"))
    monkeypatch.setattr(clock_module, "InlineExecutor", lambda: _Charged(0.2 + 0.5 * LATE_GRACE_S))
    late = climb(ClimbConfig(rises=RISES, planning="realtime"))
    m = late.metrics
    assert m["steps_completed"] == len(RISES) and m["failure"] is None
    plans = [p for row in late.rows for p in row["plans"]]
    assert plans and m["plans_late"] == len(plans) == m["plans"] == len(RISES) - 1
    assert all(p["applied"] and not p["on_time"] for p in plans)
    assert on_time.metrics["plans_late"] == 0
    np.testing.assert_allclose(late.x, on_time.x, atol=1e-12)


class _InstantExecutor(InlineExecutor):
    """Runs the work and charges nothing: the plans' timing out of the picture."""

    def submit(self, work):
        return work(), 0.0


PREVIEW_RISES = (0.041, -0.069, -0.138)  # off the candidate grid: every reveal interpolates


@pytest.fixture
def instant_plans(monkeypatch):
    """The plans' timing out of the picture, whatever the machine's speed: the clock
    charges nothing, the plans and predictions see a clock that stands still, and the
    solves have no deadline (on a machine 2.6x slower than the one these tests were
    written on, the candidates onto -0.20 m hit their 0.1 s cap)."""
    from types import SimpleNamespace

    from fivelink.climb import predict, schedule

    still = SimpleNamespace(perf_counter=lambda: 0.0)
    monkeypatch.setattr(clock_module, "InlineExecutor", _InstantExecutor)
    monkeypatch.setattr(schedule, "time", still)
    monkeypatch.setattr(predict, "time", still)
    monkeypatch.setattr(
        schedule, "solve_deadline", lambda end, accept=None: contextlib.nullcontext()
    )


def test_prediction_on_the_exact_model_is_the_walk(instant_plans, monkeypatch):
    """On the nominal plant the closed loop run ahead on the model is the walk itself:
    the state each plan is made from equals the walker's state when the plan takes
    effect, to the integration's difference (2 RK4 substeps per period against the
    plant's 10: below 1e-5 in every coordinate over a step)."""
    from fivelink.climb import schedule
    from fivelink.robot.coordinates import stance_frame

    gaps = []
    original = schedule.PlanSchedule.at_touchdown

    def at_touchdown(self, step, x, ref, plant):
        new = original(self, step, x, ref, plant)
        if new.gait is not None and "start_error" in new.gait.meta:
            gaps.append(np.abs(stance_frame(x, plant.stance_toe) - new.gait.x[:, 0]).max())
        return new

    monkeypatch.setattr(schedule.PlanSchedule, "at_touchdown", at_touchdown)
    config = ClimbConfig(rises=PREVIEW_RISES, preview_s=0.3, planning="realtime")
    m = climb(config).metrics
    assert m["steps_completed"] == len(PREVIEW_RISES) and m["failure"] is None
    assert len(gaps) == len(PREVIEW_RISES) - 1  # every step after the first planned ahead
    assert max(gaps) < 1e-5


def test_reveals_interpolate_plans_made_before_the_rise_is_known(instant_plans):
    """With candidates (real time's default), each reveal takes effect at the reveal
    itself, interpolated from the late-reveal steps of the two candidate rises around
    the true one, planned beforehand: no reveal waits for a deadline."""
    config = ClimbConfig(rises=PREVIEW_RISES, preview_s=0.3, planning="realtime")
    result = climb(config)
    log = result.metrics["plan_log"]
    batches = [p for p in log if p["kind"] == "candidates"]
    reveals = [p for p in log if p["kind"] == "reveal"]
    assert len(batches) == len(reveals) == len(PREVIEW_RISES) - 1
    assert all(p["applied"] for p in batches + reveals)
    assert all(p["deadline_s"] == 0.0 for p in reveals)
    assert result.metrics["failure"] is None
    assert result.metrics["plan_speed_check_s"] > 0.0


def test_step_row_of_a_step_a_late_reveal_shortened():
    """A late reveal can shorten the step (its free duration): the samples tracked on
    the longer reference before it are measured against the new reference's end, not
    an index past it."""
    from types import SimpleNamespace

    from fivelink.climb.report import step_row

    x_ref = np.zeros((14, 196))  # 195 samples after a reveal shortened the step
    ref = SimpleNamespace(x_ref=x_ref, plan_start_s=0.0, plan_reveal_s=0.0, gait=None)
    states = np.ones((14, 4))
    event = SimpleNamespace(
        time=1.0,
        toe=np.zeros(2),
        touchdown_error_m=0.0,
        landing_offset_m=0.0,
        min_normal_force_N=100.0,
        max_friction_ratio=0.3,
    )
    row = step_row(1, 0.05, event, ref, states, [193, 194, 195, 199], [0.1] * 4)
    assert row["pos_err_max"] == pytest.approx(np.sqrt(7))


def test_a_reveal_from_a_toe_past_the_nose_setback_falls_back():
    """A touchdown 0.3 m short of its planned point leaves no late-reveal step to plan
    (the stance toe would stand off the tread): the planner says so and the reveal
    falls back, the closed loop goes on."""
    planner = StepPlanner(ClimbConfig(rises=RISES, preview_s=0.3, planning="realtime"), LIB)
    ref = planner.step_reference(planner.plan_step(1, None, solve=False), np.zeros(2))
    ref.shift_m = -0.3
    with pytest.warns(UserWarning, match="no late-reveal step"):
        assert planner.plan_candidate(ref, 0.10) is None
    assert planner.failures[-1]["kind"] == "reveal"


def test_a_real_time_reveal_at_a_node_not_built_falls_back_at_once():
    """A walker far behind its reference reveals at a node whose NLP was not built
    before the climb: building it inside the loop held the planner for 0.7-1.4 s and
    the plan came in late, so the planner refuses it at once and the reveal falls
    back."""
    planner = StepPlanner(ClimbConfig(rises=RISES, preview_s=0.3, planning="realtime"), LIB)
    ref = planner.step_reference(planner.plan_step(1, None, solve=False), np.zeros(2))
    h = planner._options.duration / (planner._options.nodes - 1)
    node = min(planner._prebuilt_nodes) - 1
    built = dict(problems._PROBLEMS)
    with pytest.warns(UserWarning, match=f"no reveal NLP was built for node {node}"):
        assert planner.plan_candidate(ref, 0.10, at_s=node * h) is None
    assert problems._PROBLEMS == built  # none built inside the loop
    assert planner.failures[-1]["kind"] == "reveal"


def test_a_real_time_reveal_starts_from_the_last_one_onto_its_stair(monkeypatch, tmp_path):
    """In real time the planner hands each late reveal the last one it solved onto the
    same stair from the same node as a guess (none for the first, nor for another
    stair; the library starts from it when it is the nearer, tests/gaits/
    test_reveal_guess.py); offline every reveal starts from its own guess."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    seen = []
    original = type(LIB).reveal

    def reveal(self, *args, initial=None, **kwargs):
        seen.append(initial)
        return original(self, *args, initial=initial, **kwargs)

    monkeypatch.setattr(type(LIB), "reveal", reveal)
    for planning in ("realtime", "offline"):
        planner = StepPlanner(ClimbConfig(rises=RISES, preview_s=0.3, planning=planning), LIB)
        ref = planner.step_reference(planner.plan_step(1, None, solve=False), np.zeros(2))
        seen.clear()
        first = planner.plan_candidate(ref, 0.10)
        planner.plan_candidate(ref, -0.10)
        planner.plan_candidate(ref, 0.10)
        assert first is not None and seen[:2] == [None, None]
        assert seen[2] is (first if planning == "realtime" else None)


def test_a_climbs_landing_window_reaches_its_reveals(monkeypatch, tmp_path):
    """``reveal_landing_window`` is the window of every late reveal the planner asks
    for (by default REVEAL_LANDING_WINDOW in real time, 0 offline), and the reveal it
    gets back lands within it."""
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    seen = []
    original = type(LIB).reveal

    def reveal(self, *args, landing_window=0.0, **kwargs):
        seen.append(landing_window)
        return original(self, *args, landing_window=landing_window, **kwargs)

    monkeypatch.setattr(type(LIB), "reveal", reveal)
    assert ClimbConfig(planning="realtime").landing_window == REVEAL_LANDING_WINDOW > 0
    assert ClimbConfig(planning="offline").landing_window == 0.0
    for window in (0.0, 0.04):
        config = ClimbConfig(rises=RISES, preview_s=0.3, reveal_landing_window=window)
        planner = StepPlanner(config, LIB)
        ref = planner.step_reference(planner.plan_step(1, None, solve=False), np.zeros(2))
        step = planner.plan_candidate(ref, 0.10)
        assert seen[-1] == window and step.meta["options"]["landing_window"] == window
        end = np.array(planner.walker.p_swing(step.x[:7, -1])).ravel()
        planned = STEP_LENGTH - step.meta["shift_m"]  # the tread's planned landing point
        assert abs(end[0] - planned) <= window + 1e-6


def test_a_real_time_climb_times_a_step_plan_before_it_starts(monkeypatch):
    """Before a real-time climb that plans steps from predicted states, one step plan is
    timed on this machine, with a warning when it takes more than SLOW_PLAN_SHARE of
    the step deadline (its plans would come in late); none when it fits, and nothing
    is timed offline."""
    import warnings

    from fivelink.climb import planner as planner_module

    config = ClimbConfig(rises=RISES, preview_s=0.3, planning="realtime")
    monkeypatch.setattr(planner_module, "SLOW_PLAN_SHARE", 0.0)
    with pytest.warns(UserWarning, match="step plan took"):
        assert StepPlanner(config, LIB).speed_check_s > 0.0
    monkeypatch.setattr(planner_module, "SLOW_PLAN_SHARE", 1e9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        StepPlanner(config, LIB)
    assert StepPlanner(ClimbConfig(rises=RISES, preview_s=0.3), LIB).speed_check_s is None


def test_a_step_without_a_prediction_optimizes_no_gait_in_real_time(monkeypatch):
    """A step planned in real time without a start state (its prediction failed) on a
    rise off the library, the same as the previous one: its reference is the blend of
    the library gaits around it, with no gait optimized inside the loop (that took
    0.3-1.1 s); offline the rise's own gait is optimized."""
    rises = (0.066, 0.066, 0.066)  # off the library's grid, above the assumed rise's floor
    optimized = []
    original = type(LIB).gait_at

    def gait_at(self, height, walker=None, solve=True):
        gait = original(self, height, walker, solve=False)
        if gait is None and solve:
            optimized.append(height)
            return self.seed(height)  # stands for the optimized gait
        return gait

    monkeypatch.setattr(type(LIB), "gait_at", gait_at)
    realtime = StepPlanner(ClimbConfig(rises=rises, preview_s=0.3, planning="realtime"), LIB)
    optimized.clear()  # the first step's gait, before the loop
    plan = realtime.plan_step(1, None)
    assert optimized == [] and plan.gait.meta.get("blend_of") is not None
    offline = StepPlanner(ClimbConfig(rises=rises, preview_s=0.3), LIB)
    optimized.clear()
    offline.plan_step(1, None)
    assert optimized == [0.066]


def test_a_prediction_stops_at_the_wall_time_of_its_plan():
    """The closed loop run ahead for a plan stops once it has used the plan's deadline
    (the plan would be late, and it would hold the planner: a reveal's prediction ran
    1.1 s): no prediction with no time, the touchdown with time."""
    import fivelink.climb.run as run
    from fivelink.robot.model import default_walker

    loop = run._Climb(ClimbConfig(rises=RISES, planning="realtime"), default_walker(), LIB)
    ref = loop.planner.begin(0, loop.plant.stance_toe, None)
    args = (loop.ctl, loop.plant, loop.xs[0], ref, 0, 0, ref.samples + 40)
    assert loop.schedule.predictor.to_touchdown(*args, budget_s=0.0) is None
    predicted = loop.schedule.predictor.to_touchdown(*args)
    assert predicted is not None and predicted.touchdown


def test_a_prediction_coasting_to_the_touchdown_watch_lands_as_a_watched_one(monkeypatch):
    """The stance flow before the touchdown watch is the full period's integration
    without its checks: the post-impact state, the touchdown's shift and the periods
    are those of a prediction that runs the full period throughout (1e-9: the two
    share the RK4 substeps; only the touchdown search differs, and it happens inside
    the watch)."""
    import fivelink.climb.predict as predict
    import fivelink.climb.run as run
    from fivelink.robot.model import default_walker

    loop = run._Climb(ClimbConfig(rises=RISES, planning="realtime"), default_walker(), LIB)
    ref = loop.planner.begin(0, loop.plant.stance_toe, None)
    args = (loop.ctl, loop.plant, loop.xs[0], ref, 0, 0, ref.samples + 40)
    coasted = loop.schedule.predictor.to_touchdown(*args)
    monkeypatch.setattr(predict, "TOUCHDOWN_WATCH", ref.samples + 40)
    watched = loop.schedule.predictor.to_touchdown(*args)
    assert coasted.touchdown and watched.touchdown
    assert coasted.samples == watched.samples > predict.TOUCHDOWN_WATCH // 2
    assert np.abs(coasted.x - watched.x).max() < 1e-9
    assert abs(coasted.shift - watched.shift) < 1e-9


def test_candidate_rises_end_at_the_known_bound_of_the_stairs():
    """With the stairs' bound known (a random staircase's rise_max), the candidates
    end there instead of at the library's range: the rise nearest the true one is
    interpolated from, and no plan is made for rises that cannot come."""
    rises = (0.12, -0.15, 0.0)
    bounded = ClimbConfig(rises=rises, preview_s=0.3, planning="realtime", rise_bound=0.15)
    planner = StepPlanner(bounded, LIB)
    assert planner.candidate_rises() == (-0.15, -0.1, 0.0, 0.1, 0.15)
    assert planner.candidate_rises(0.12) == (0.1, 0.15)
    assert planner.candidate_rises(-0.15) == (-0.15,)
    library_range = StepPlanner(ClimbConfig(rises=rises, preview_s=0.3, planning="realtime"), LIB)
    assert library_range.candidate_rises() == (-0.2, -0.1, 0.0, 0.1, 0.2)
    assert library_range.candidate_rises(0.12) == (0.1, 0.2)


@pytest.mark.parametrize(
    ("bound", "rises", "match"),
    [
        (0.0, (0.1,), "rise_bound is 0.0; valid"),
        (0.3, (0.1,), "rise_bound is 0.3; valid"),
        (0.1, (0.05, 0.12), r"rises \[0.12\] exceed rise_bound 0.1 m"),
    ],
)
def test_a_rise_bound_the_stairs_break_is_refused(bound, rises, match):
    with pytest.raises(ConfigError, match=match):
        ClimbConfig(rises=rises, rise_bound=bound).check()


def test_random_stairs_tell_the_planner_their_bound():
    """fivelink climb --random and a campaign's random staircase set rise_bound to
    their rise_max; given stairs leave it to the library's range."""
    from fivelink.campaign.sweep import _config
    from fivelink.cli import build_parser
    from fivelink.cli.climb import _config as cli_config

    parser = build_parser()
    args = parser.parse_args(["climb", "--random", "4", "--rise-max", "0.12"])
    assert cli_config(args).rise_bound == 0.12
    assert cli_config(parser.parse_args(["climb", "--staircase", "0.1,0.05"])).rise_bound is None
    assert _config({"random": 4, "rise_max": 0.15, "seed": 3}).rise_bound == 0.15


def test_a_late_step_plan_falls_back_on_a_planned_step():
    """A step whose plan is late starts on the blend of the stored transition steps
    around its two rises (off the library's rises none is stored itself): a planned
    step, so that the late reveal can still be planned from it, which a blend of the
    two periodic gaits (no planned step) could not."""
    rises = (0.083, -0.121)  # neither a library rise
    planner = StepPlanner(ClimbConfig(rises=rises, preview_s=1.5, planning="realtime"), LIB)
    fallback = planner.plan_step(1, None, solve=False)
    assert fallback.known and fallback.gait is not None
    assert fallback.gait.meta["blend_of"] == sorted(fallback.gait.meta["blend_of"])
    assert fallback.gait.height == pytest.approx(-0.121)
    ref = planner.step_reference(fallback, np.zeros(2))
    assert ref.gait is fallback.gait and ref.x_ref.shape[0] == 14


def test_a_failed_step_plan_falls_back_on_a_planned_step(monkeypatch):
    """A step plan that fails (here IPOPT's error, injected) falls back as a late one
    does, on the blend of the stored transitions around its two rises, so that the
    step's late reveal can still be planned from it; the failure is recorded."""
    from fivelink.errors import GaitError

    rises = (0.083, -0.121)
    planner = StepPlanner(ClimbConfig(rises=rises, preview_s=1.5, planning="realtime"), LIB)

    def fails(*args, **kwargs):
        raise GaitError("IPOPT status Maximum_Iterations_Exceeded (injected)")

    monkeypatch.setattr(LIB, "transition_from", fails)
    start = (LIB.seed(0.083).x[:, 0], 0.0)
    with pytest.warns(UserWarning, match="walking the stored steps' blend instead"):
        plan = planner.plan_step(1, start)
    assert plan.gait is not None and plan.gait.height == pytest.approx(-0.121)
    assert plan.gait.meta["blend_of"] == LIB.transition_guess(0.083, -0.121).meta["blend_of"]
    assert planner.failures[-1]["kind"] == "step"
    assert "injected" in planner.failures[-1]["reason"]
    assert planner.step_reference(plan, np.zeros(2)).gait is plan.gait


def test_the_plans_with_no_plan_after_them_take_a_rougher_iterate():
    """In real time the reveal requested at the reveal sample and a step's plan (no
    plan from the walker's state comes after either) run under a deadline that accepts
    LAST_RESORT_VIOLATION; outside it a plan keeps its own PLAN_ACCEPT_VIOLATION."""
    from types import SimpleNamespace

    from fivelink.climb.schedule import LAST_RESORT_VIOLATION, PlanSchedule
    from fivelink.gaits import deadline
    from fivelink.gaits.problems import PLAN_ACCEPT_VIOLATION

    seen = {}

    def plan(kind):
        return lambda *args: seen.setdefault(kind, deadline.accepted(PLAN_ACCEPT_VIOLATION))

    schedule = PlanSchedule.__new__(PlanSchedule)
    schedule.config = ClimbConfig(rises=RISES, preview_s=0.3, planning="realtime")
    schedule.clock = PlanClock(True)
    schedule.planner = SimpleNamespace(
        failures=[], plan_candidate=plan("reveal"), plan_step=plan("step")
    )
    schedule._request("reveal", 1, 0.0, 0.1, ref=None, rise=0.05)
    schedule._request("step", 1, 0.0, 0.2)
    assert seen == {"reveal": LAST_RESORT_VIOLATION, "step": LAST_RESORT_VIOLATION}
    assert deadline.accepted(PLAN_ACCEPT_VIOLATION) == PLAN_ACCEPT_VIOLATION
    assert LAST_RESORT_VIOLATION > PLAN_ACCEPT_VIOLATION


def test_the_reveal_planned_once_the_rise_is_known_takes_the_longer_deadline():
    """That reveal runs to ``last_reveal_deadline_s`` when the first node after it is
    one a reveal can be planned from, else to the candidates' ``reveal_deadline_s``;
    with no node after either it falls back, as before."""
    from types import SimpleNamespace

    from fivelink.climb.schedule import PlanSchedule

    config = ClimbConfig(rises=RISES, preview_s=0.3, planning="realtime", replan=False)
    offline = StepPlanner(ClimbConfig(rises=RISES, preview_s=0.3), LIB)  # builds no NLP
    schedule = PlanSchedule.__new__(PlanSchedule)
    schedule.config, schedule.clock = config, PlanClock(True)
    schedule.planner = SimpleNamespace(
        failures=[], first_node_after=offline.first_node_after, plan_candidate=lambda *a: None
    )
    options = offline._options
    per_node = int(round(options.duration / (options.nodes - 1) / config.dt))
    last = (options.nodes - 3) * per_node  # the sample of the last node to plan from
    longer = int(round(config.last_reveal_deadline_s / config.dt))
    shorter = int(round(config.reveal_deadline_s / config.dt))
    assert longer > shorter

    def deadline_from(k_ref):
        now = SimpleNamespace(time=0.0)
        return schedule._request_reveal(1, k_ref, k_ref, None, None, now).record.deadline_s

    assert deadline_from(last - longer) == config.last_reveal_deadline_s
    assert deadline_from(last - longer + 1) == config.reveal_deadline_s
    assert not schedule.planner.failures
    deadline_from(last - shorter + 1)
    assert schedule.planner.failures[-1]["reason"] == "no collocation node after the deadline"


def test_a_last_reveal_deadline_is_positive_and_set_by_the_climb_command():
    from fivelink.cli import build_parser
    from fivelink.cli.climb import _config

    argv = ["climb", "--preview", "0.3", "--last-reveal-deadline", "0.12"]
    args = build_parser().parse_args(argv)
    assert _config(args).last_reveal_deadline_s == 0.12
    with pytest.raises(ConfigError, match="last_reveal_deadline_s"):
        ClimbConfig(last_reveal_deadline_s=0.0).check()
