"""Which plans a climb requests when, and which reference takes effect when.

Offline (``planning="offline"``) a step is planned at its touchdown from the walker's
state after the impact, a reveal at the sample the rise becomes known from the
walker's state then, and the plant waits for both. In real time nothing waits:

- a reveal is requested at that sample, planned from the state predicted at the first
  collocation node after its deadline, and takes effect at the deadline;
- the next step's plan is requested ``step_deadline_s`` (plus a margin) before the
  predicted touchdown, from the predicted state after the impact; it takes effect at
  the touchdown when it is in by then, else the step starts on the fallback (the
  library's transition step or the periodic gaits, which need no optimization) and the
  plan is swapped in when it arrives;
- a plan whose wall time exceeds its deadline is discarded: the fallback stays.
"""

from __future__ import annotations

import numpy as np

from .clock import Pending, PlanClock
from .planner import StepPlanner, StepReference

__all__ = ["PlanSchedule"]

REQUEST_MARGIN_S = 0.05
"""[s] a step's plan is requested this much before its deadline would end at the
predicted touchdown (a walker may come down a few samples early)"""


class PlanSchedule:
    """The plans of one climb on the clock."""

    def __init__(self, planner: StepPlanner, clock: PlanClock, walker):
        self.planner, self.clock, self.walker = planner, clock, walker
        self.config = planner.config
        self.reveal: Pending | None = None
        self.step_plan: Pending | None = None

    # ------------------------------------------------------------ each sample
    def due(
        self, step: int, k: int, k_ref: int, ref: StepReference, x: np.ndarray, plant
    ) -> StepReference | None:
        """Request what is due at sample k of step `step`; the reference that takes
        effect now, if one does."""
        now = plant.time
        if k == ref.reveal_sample and self.reveal is None:
            self.reveal = self._request_reveal(step, k, k_ref, ref, x, plant)
        if self.reveal is not None and self.reveal.ready(now):
            return self._reveal_reference(step, k, ref)
        if self.config.realtime:
            self._maybe_request_step(step, k_ref, ref, x, plant)
            pending = self.step_plan
            if pending is not None and pending.payload["step"] == step and pending.ready(now):
                return self._swap_in(pending, ref)
        return None

    def at_touchdown(self, step: int, x: np.ndarray, ref: StepReference, plant):
        """The reference of step `step`, which begins at this touchdown."""
        self.reveal = None
        if not self.config.realtime:
            replans = self.config.replans
            start = self.planner.measured_start(plant, x) if replans else ref.next_start()
            pending = self._request("step", step, plant.time, 0.0, start=start)
            pending.record.applied = True
            return self.planner.step_reference(
                pending.value, plant.stance_toe, pending.record.wall_s
            )
        pending, now = self.step_plan, plant.time
        if pending is not None and pending.payload["step"] == step and pending.ready(now):
            self.step_plan = None
            if pending.usable:
                pending.record.applied = True
                return self.planner.step_reference(
                    pending.value, plant.stance_toe, pending.record.wall_s
                )
        elif pending is not None and pending.payload["step"] != step:
            self.step_plan = None
        fallback = self.planner.plan_step(step, None, solve=False)
        return self.planner.step_reference(fallback, plant.stance_toe)

    # ------------------------------------------------------------ reveals
    def _request_reveal(self, step, k, k_ref, ref, x, plant) -> Pending:
        rise, cfg = self.config.rises[step], self.config
        if not cfg.realtime:
            measured = _stance(x, plant) if cfg.replans else None
            pending = self._request(
                "reveal", step, plant.time, 0.0, ref=ref, rise=rise, start=measured
            )
            pending.payload.update(k=k, restart_phase=measured is not None)
            return pending
        ahead = int(round(cfg.reveal_deadline_s / cfg.dt))
        node = self.planner.predicted_reveal_start(x, ref, k_ref, ahead, plant.stance_toe)
        if node is None:  # no node left after the deadline: the fallback at its time
            work = None
            start = None
            self.planner.failures.append(
                {"kind": "reveal", "step": step, "reason": "no collocation node after the deadline"}
            )
        else:
            at_s, predicted = node
            start = predicted if cfg.replans else None
            work = {"ref": ref, "rise": rise, "start": start, "at_s": at_s}
        pending = self._request("reveal", step, plant.time, cfg.reveal_deadline_s, **(work or {}))
        pending.record.failed = pending.record.failed or work is None
        pending.payload.update(k=k + ahead, restart_phase=start is not None)
        return pending

    def _reveal_reference(self, step: int, k: int, ref: StepReference) -> StepReference:
        pending, self.reveal = self.reveal, None
        pending.record.applied = pending.value is not None
        return self.planner.reveal_reference(
            step, ref, pending.value, k, pending.payload["restart_phase"], pending.record.wall_s
        )

    # ------------------------------------------------------------ steps
    def _maybe_request_step(self, step, k_ref, ref, x, plant) -> None:
        cfg = self.config
        nxt = step + 1
        if nxt >= len(cfg.rises) or not ref.known or self.reveal is not None:
            return  # the last step, or its rise not in yet: the plan would build on it
        if self.step_plan is not None and self.step_plan.payload["step"] == nxt:
            return
        lead = int(round((cfg.step_deadline_s + REQUEST_MARGIN_S) / cfg.dt))
        if ref.samples - k_ref > lead:
            return
        if cfg.replans:
            start = self.planner.predicted_start(plant, x, ref, k_ref)
        else:
            start = ref.next_start()
        self.step_plan = self._request("step", nxt, plant.time, cfg.step_deadline_s, start=start)

    def _swap_in(self, pending: Pending, ref: StepReference) -> StepReference | None:
        """A step's plan that arrived after its touchdown replaces the fallback."""
        self.step_plan = None
        if not pending.usable:
            return None
        pending.record.applied = True
        new = self.planner.step_reference(pending.value, ref.toe, pending.record.wall_s)
        new.restart = False  # the fallback's solution is a fair warm start
        return new

    # ------------------------------------------------------------ the clock
    def _request(self, kind: str, step: int, now: float, deadline: float, **work) -> Pending:
        """A plan on the clock; a failure inside it is recorded (the fallback is used)."""
        failures = len(self.planner.failures)
        pending = self.clock.request(kind, step, now, deadline, self._work(kind, step, work))
        pending.record.failed = len(self.planner.failures) > failures
        pending.payload["step"] = step
        return pending

    def _work(self, kind: str, step: int, work: dict):
        planner = self.planner
        if kind == "step":
            return lambda: planner.plan_step(step, work.get("start"))
        if not work:
            return lambda: None
        return lambda: planner.plan_reveal(
            work["ref"], work["rise"], work.get("start"), work.get("at_s")
        )


def _stance(x: np.ndarray, plant) -> np.ndarray:
    from ..robot.coordinates import stance_frame

    return stance_frame(x, plant.stance_toe)
