"""Which plans a climb requests when, and which reference takes effect when.

Offline (``planning="offline"``) a step is planned at its touchdown from the walker's
state after the impact, a reveal at the sample the rise becomes known from the
walker's state then, and the plant waits for both. In real time nothing waits:

- a reveal is requested at that sample, planned from the state predicted at the first
  collocation node after its deadline, and takes effect at the deadline;
- the next step's plan is requested ``step_deadline_s`` (plus a margin) before the
  predicted touchdown, from the predicted state after the impact; it takes effect at
  the touchdown when it is in by then, else the step starts on the fallback (the
  library's transition step, or the blend of the stored ones around the two rises,
  which need no optimization) and the plan is swapped in when it arrives;
- a plan's work runs inside its deadline (:func:`~fivelink.gaits.deadline.
  solve_deadline`, less :data:`POST_SOLVE_S`): a solve still running then stops, and
  its iterate is the plan when it is nearly feasible (a candidate's within
  :data:`~fivelink.gaits.problems.PLAN_ACCEPT_VIOLATION`, a step's plan and the reveal
  planned once the rise is known within :data:`LAST_RESORT_VIOLATION`);
- a plan whose wall time exceeds its deadline by at most
  :data:`~fivelink.climb.clock.LATE_GRACE_S` takes effect when it is in; a later one is
  discarded: the fallback stays.
"""

from __future__ import annotations

import time

import numpy as np

from ..gaits.deadline import solve_deadline
from .clock import Pending, PlanClock
from .planner import StepPlanner, StepReference, interpolated
from .predict import ClosedLoopPredictor

__all__ = ["PlanSchedule"]

PREDICTION_SLACK = 40
"""periods a prediction may run past the reference's schedule (a walker late on it)"""
REQUEST_MARGIN_S = 0.05
"""[s] a step's plan is requested this much before its deadline would end at the
predicted touchdown (a walker may come down a few samples early)"""
POST_SOLVE_S = 0.015
"""[s] a plan's solve is stopped this long before its deadline: the time it takes to
make the plan from the solver's iterate (its gait, interpolants and figures: 4-6 ms
here; the step plans stopped 10 ms before their deadline ended up to 7 ms past it)"""

LAST_RESORT_VIOLATION = 10.0
"""largest row violation of a real-time plan stopped at its deadline that is still
applied, for the plans nothing planned from the walker's state comes after: the reveal
planned once the rise is known (its candidates failed or were not in; otherwise the
blend of the walked reference onto the stair's periodic gait, which follows no
dynamics, takes its place) and a step's plan (otherwise the stored steps, from the
library gait's start, not the walker's state). Side by side, real time, preview 0.3,
against PLAN_ACCEPT_VIOLATION (1e-2): 1.0 for the reveal, tuning seeds 1000-1019 over
the envelope, 113 -> 118 of 120 climbed; for the step plans as well, tuning seeds
1020-1059 with noise 0.1, 118 -> 120 of 120, failed step plans 3 -> 0. Then 10 against
1.0: with the step deadline cut to 0.12 s (a slower machine's share of it; tuning
seeds 1060-1099, D x 0.9, noise 0 and 0.1) 78 -> 80 of 80, failed step plans 18 -> 1;
at 0.2 s (1100-1119, the envelope) 120 of 120 either way, failed step plans 3 -> 0"""


class PlanSchedule:
    """The plans of one climb on the clock."""

    def __init__(self, planner: StepPlanner, clock: PlanClock, ctl, plant, estimate=None):
        self.planner, self.clock, self.ctl = planner, clock, ctl
        self.config = planner.config
        self.predictor = ClosedLoopPredictor(plant, self.config.phase_indexing, estimate)
        self.reveal: Pending | None = None
        self.step_plan: Pending | None = None
        self.candidates: Pending | None = None
        """the late-reveal steps planned for the candidate rises (real time)"""

    # ------------------------------------------------------------ each sample
    def due(
        self, step: int, k: int, k_ref: int, ref: StepReference, x: np.ndarray, plant
    ) -> StepReference | None:
        """Request what is due at sample k of step `step`; the reference that takes
        effect now, if one does."""
        now = plant.time
        if self._speculates(ref):
            self._maybe_request_candidates(step, k, k_ref, ref, x, plant)
        if k == ref.reveal_sample and self.reveal is None:
            self.reveal = self._from_candidates(step, k, ref, now)
            if self.reveal is None:
                self.reveal = self._request_reveal(step, k, k_ref, ref, x, plant)
        if self.reveal is not None and self.reveal.ready(now):
            return self._reveal_reference(step, k, ref)
        if self.config.realtime:
            self._maybe_request_step(step, k, k_ref, ref, x, plant)
            pending = self.step_plan
            if pending is not None and pending.payload["step"] == step and pending.ready(now):
                return self._swap_in(pending, ref)
        return None

    def at_touchdown(self, step: int, x: np.ndarray, ref: StepReference, plant):
        """The reference of step `step`, which begins at this touchdown."""
        self.reveal = self.candidates = None
        if not self.config.realtime:
            replans = self.config.replans
            start = self.planner.measured_start(plant, x) if replans else ref.next_start()
            pending = self._request("step", step, plant.time, 0.0, start=start)
            pending.record.applied = True
            return self.planner.step_reference(
                pending.value, plant.stance_toe, pending.record.wall_s
            )
        pending, now = self.step_plan, plant.time
        # the plans in hand assumed a touchdown (predicted, or the planned one): the
        # reveal lands on the planned point from where the toe came down
        shift = self.planner.measured_start(plant, x)[1] if self.config.replans else None
        if pending is not None and pending.payload["step"] == step and pending.ready(now):
            self.step_plan = None
            if pending.usable:
                pending.record.applied = True
                ref = self.planner.step_reference(
                    pending.value, plant.stance_toe, pending.record.wall_s
                )
                ref.shift_m = shift
                return ref
        elif pending is not None and pending.payload["step"] != step:
            self.step_plan = None
        fallback = self.planner.plan_step(step, None, solve=False)
        ref = self.planner.step_reference(fallback, plant.stance_toe)
        ref.shift_m = shift
        return ref

    # ------------------------------------------------------------ candidates
    def _speculates(self, ref: StepReference) -> bool:
        """Whether this step's late reveal is planned ahead for candidate rises."""
        cfg = self.config
        return (
            cfg.realtime
            and cfg.spacing > 0
            and ref.reveal_sample is not None
            and ref.gait is not None
            and cfg.transition_gaits
        )

    def _maybe_request_candidates(self, step, k, k_ref, ref, x, plant) -> None:
        """Plan the reveal for every candidate rise, from the state predicted at its
        node, early enough that all of them are in by the reveal (one planner runs
        them in turn: the deadline is the reveal deadline per candidate)."""
        cfg, planner = self.config, self.planner
        if self.candidates is not None and self.candidates.payload["ref"] is ref:
            return
        rises = planner.candidate_rises()
        budget = len(rises) * cfg.reveal_deadline_s
        lead = int(np.ceil((budget + REQUEST_MARGIN_S) / cfg.dt))
        if ref.reveal_sample - k > lead:
            return
        deadline = min(budget, (ref.reveal_sample - k) * cfg.dt)
        k_node = planner.reveal_node_sample()
        limit = max(k_node - k_ref, 0) + PREDICTION_SLACK

        def plans():
            t0 = time.perf_counter()
            predicted = self.predictor.to_sample(
                self.ctl, plant, x, ref, k, k_ref, k_node, limit, deadline
            )
            start = None if predicted is None else predicted.x
            if start is None and cfg.replans:
                return None  # no prediction: the reveal falls back to its own plan
            done = {}
            # the middle of the range first: each candidate is in when its own solve
            # ends by the deadline, and a staircase's rises are likelier there than at
            # the range's ends (the hardest plans, the likeliest to run over)
            for r in sorted(rises, key=abs):
                now = time.perf_counter()
                if now - t0 > deadline:
                    break  # the rest could not be in by the deadline
                # each within the reveal deadline, and all within the batch's
                end = min(t0 + deadline, now + cfg.reveal_deadline_s) - POST_SOLVE_S
                with solve_deadline(end):
                    plan = planner.plan_candidate(ref, r, start)
                done[r] = (plan, time.perf_counter() - t0)
            return done

        pending = self.clock.request("candidates", step, plant.time, deadline, plans, each=True)
        pending.payload.update(step=step, ref=ref)
        self.candidates = pending

    def _from_candidates(self, step: int, k: int, ref: StepReference, now: float):
        """The reveal interpolated from the candidates around the true rise, in effect
        at once; None when they are not in, are for another reference, or failed."""
        pending = self.candidates
        if pending is None or pending.payload["ref"] is not ref or not pending.ready(now):
            return None
        if pending.value is None:  # no prediction to plan them from
            return None
        rise = self.config.rises[step]
        # the two around the true rise, when both came in by the deadline
        plans = {r: pending.value.get(r) for r in self.planner.candidate_rises(rise)}
        gait = interpolated(plans, rise)
        if gait is None:
            return None
        pending.record.applied = True
        instant = self.clock.instant("reveal", step, now, gait)
        instant.payload.update(step=step, k=k, restart_phase=False)
        return instant

    # ------------------------------------------------------------ reveals
    def _request_reveal(self, step, k, k_ref, ref, x, plant) -> Pending:
        rise, cfg = self.config.rises[step], self.config
        if not cfg.realtime:
            measured = _stance(x, plant) if cfg.replans else None
            at_s = None if measured is None else self.planner.walked_node_s(k_ref)
            pending = self._request(
                "reveal", step, plant.time, 0.0, ref=ref, rise=rise, start=measured, at_s=at_s
            )
            pending.payload.update(k=k, restart_phase=measured is not None)
            return pending
        # the longer deadline where it leaves a node to plan from, else the candidates'
        for deadline_s in (cfg.last_reveal_deadline_s, cfg.reveal_deadline_s):
            ahead = int(round(deadline_s / cfg.dt))
            node = self.planner.first_node_after(k_ref + ahead)
            if node is not None:
                break
        work, to_node = None, ahead
        if node is None:  # no node left after the deadline: the fallback at its time
            self.planner.failures.append(
                {"kind": "reveal", "step": step, "reason": "no collocation node after the deadline"}
            )
        else:
            at_s, k_node = node
            to_node = max(ahead, k_node - k_ref)
            work = {"ref": ref, "rise": rise, "at_s": at_s}
            if cfg.replans:
                limit = to_node + PREDICTION_SLACK
                work["predict"] = lambda: self.predictor.to_sample(
                    self.ctl, plant, x, ref, k, k_ref, k_node, limit, deadline_s
                )
        pending = self._request("reveal", step, plant.time, deadline_s, **(work or {}))
        pending.record.failed = pending.record.failed or work is None
        predicted = pending.payload.get("prediction")
        if predicted is not None:
            to_node = max(ahead, predicted.samples)
        # in effect when the walker reaches the node it was planned from (the first
        # after the deadline), not before: the walked reference holds until there, and
        # the phase is found by the hip from then on, not jumped to the node
        pending.effect_s = max(pending.effect_s, plant.time + to_node * cfg.dt)
        pending.payload.update(k=k + to_node, restart_phase=False)
        return pending

    def _reveal_reference(self, step: int, k: int, ref: StepReference) -> StepReference:
        pending, self.reveal = self.reveal, None
        pending.record.applied = pending.value is not None
        return self.planner.reveal_reference(
            step, ref, pending.value, k, pending.payload["restart_phase"], pending.record.wall_s
        )

    # ------------------------------------------------------------ steps
    def _maybe_request_step(self, step, k_, k_ref, ref, x, plant) -> None:
        cfg = self.config
        nxt = step + 1
        if nxt >= len(cfg.rises) or not ref.known or self.reveal is not None:
            return  # the last step, or its rise not in yet: the plan would build on it
        if self.step_plan is not None and self.step_plan.payload["step"] == nxt:
            return
        if self.candidates is not None and not self.candidates.ready(plant.time):
            return  # the planner is busy with them
        lead = int(round((cfg.step_deadline_s + REQUEST_MARGIN_S) / cfg.dt))
        if ref.samples - k_ref > lead:
            return
        work = {"start": ref.next_start()}
        if cfg.replans:
            limit = ref.samples - k_ref + PREDICTION_SLACK
            work["predict"] = lambda: self.predictor.to_touchdown(
                self.ctl, plant, x, ref, k_, k_ref, limit, cfg.step_deadline_s
            )
        self.step_plan = self._request("step", nxt, plant.time, cfg.step_deadline_s, **work)

    def _swap_in(self, pending: Pending, ref: StepReference) -> StepReference | None:
        """A step's plan that arrived after its touchdown replaces the fallback."""
        self.step_plan = None
        if not pending.usable:
            return None
        pending.record.applied = True
        new = self.planner.step_reference(pending.value, ref.toe, pending.record.wall_s)
        new.restart = False  # the fallback's solution is a fair warm start
        new.shift_m = ref.shift_m
        return new

    # ------------------------------------------------------------ the clock
    def _request(self, kind: str, step: int, now: float, deadline: float, **work) -> Pending:
        """A plan on the clock; a failure inside it is recorded (the fallback is used).
        ``work["predict"]``, when given, runs inside the plan (its time is the plan's)
        and gives the state the plan starts from."""
        failures = len(self.planner.failures)
        payload: dict = {"step": step}
        plan = self._work(kind, step, work, payload)
        if self.config.realtime:
            # neither a step's plan nor the reveal once the rise is known has a plan
            # from the walker's state after it
            plan = _within(plan, deadline, LAST_RESORT_VIOLATION)
        pending = self.clock.request(kind, step, now, deadline, plan)
        pending.record.failed = len(self.planner.failures) > failures
        pending.payload.update(payload)
        return pending

    def _work(self, kind: str, step: int, work: dict, payload: dict):
        planner = self.planner

        def start():
            """The plan's start: predicted (recorded in the payload), else as given."""
            if "predict" not in work:
                return work.get("start")
            predicted = payload["prediction"] = work["predict"]()
            if predicted is None:
                planner.failures.append(
                    {"kind": kind, "step": step, "reason": "the prediction failed or ran out"}
                )
                return work.get("start") if kind == "step" else None
            return (predicted.x, predicted.shift) if kind == "step" else predicted.x

        if kind == "step":
            return lambda: planner.plan_step(step, start())
        if not work:
            return lambda: None
        # in real time the reveal planned once the rise is known is for that rise alone
        plan = planner.plan_candidate if self.config.realtime else planner.plan_reveal
        return lambda: plan(work["ref"], work["rise"], start(), work.get("at_s"))


def _within(work, deadline_s: float, accept: float | None = None):
    """`work` with every solve in it stopped :data:`POST_SOLVE_S` before `deadline_s`
    [s] from its start, its iterate taken within `accept` of every row (None: the
    plan's own acceptance)."""

    def run():
        with solve_deadline(time.perf_counter() + deadline_s - POST_SOLVE_S, accept):
            return work()

    return run


def _stance(x: np.ndarray, plant) -> np.ndarray:
    from ..robot.coordinates import stance_frame

    return stance_frame(x, plant.stance_toe)
