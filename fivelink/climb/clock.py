"""When plans take effect in the closed loop: the planner's clock.

A plan requested at plant time t gets a deadline d. In real time (``realtime=True``)
the plant never waits: the plan takes effect at t + d if its measured wall time w was
at most d; a plan late by at most :data:`LATE_GRACE_S` takes effect when it is in, at
t + w; a later one is discarded (the controller keeps tracking what it had).
Offline, the plant is held while the plan runs: it takes effect at once and its wall
time is counted as pause.

The plans run through an executor that is submitted a request and polled for its
outcome. :class:`InlineExecutor` runs the work at once and charges its measured wall
time (a simulation does not need a second process, and the charge is what a planner
process would have taken on this machine); another executor (a process pool, a remote
planner) fits the same two calls.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["PlanRecord", "Pending", "InlineExecutor", "PlanClock", "LATE_GRACE_S"]

_TIME_EPS = 1e-9  # [s] two plant times closer than this are the same sample

LATE_GRACE_S = 0.015
"""[s] how far past its deadline a plan may come in and still take effect (when it is
in). A solve still running at its deadline is stopped
:data:`~fivelink.climb.schedule.POST_SOLVE_S` (0.015 s) before it, to leave the time to
make the plan from its iterate; a plan that overran that margin by no more than itself
was stopped on time and only made slowly (held-out seeds 760-809: 25 step plans, all
stopped iterates, came in 0.1-9 ms late and were discarded whole, their steps left on
the fallback). One later than that ran over in its solve or its prediction, and its
start state is older than the walker's by more than the margin the consumers allow
for (a step's plan is requested 0.05 s before its deadline would end at the predicted
touchdown)."""


@dataclass
class PlanRecord:
    """One plan's timing, for the report."""

    kind: str
    """"step" or "reveal\""""
    step: int
    """the staircase step it is for"""
    requested_s: float
    """[s] plant time of the request"""
    deadline_s: float
    """[s] how long after the request it takes effect (0 offline)"""
    wall_s: float = 0.0
    """[s] measured wall time of the work"""
    on_time: bool = True
    """wall time within the deadline (always, offline); a plan late by at most
    :data:`LATE_GRACE_S` still takes effect, when it is in"""
    applied: bool = False
    """the plan's reference reached the controller"""
    failed: bool = False
    """the work raised or returned no plan (a fallback was used)"""
    iterations: int | None = None
    """IPOPT iterations of the plan's solve (None: a lookup, no solve)"""
    violation: float | None = None
    """largest row violation of the iterate taken from a solve stopped at its deadline
    (None: the solve converged, or there was none)"""
    violation_by_kind: dict | None = None
    """that iterate's largest violation of each kind of row (e.g. the swing toe's
    clearance of the stairs, in m)"""

    def as_row(self) -> dict:
        return {
            "kind": self.kind,
            "step": self.step,
            "requested_s": self.requested_s,
            "deadline_s": self.deadline_s,
            "wall_s": self.wall_s,
            "on_time": self.on_time,
            "applied": self.applied,
            "failed": self.failed,
            "iterations": self.iterations,
            "violation": self.violation,
            "violation_by_kind": self.violation_by_kind,
        }


@dataclass
class Pending:
    """A requested plan: its outcome and when it may take effect."""

    record: PlanRecord
    effect_s: float
    """[s] plant time at which it takes effect"""
    value: Any = None
    """the work's result (None: late, or no plan could be had)"""
    payload: dict = field(default_factory=dict)
    """what the requester needs to apply it"""

    def ready(self, now: float) -> bool:
        return now >= self.effect_s - _TIME_EPS

    @property
    def usable(self) -> bool:
        """With a result (one too late to take effect has none)."""
        return self.value is not None


class InlineExecutor:
    """Runs a request's work at once; its outcome is the result and the wall time."""

    def submit(self, work: Callable[[], Any]) -> tuple[Any, float]:
        t0 = time.perf_counter()
        value = work()
        return value, time.perf_counter() - t0

    def poll(self, ticket: tuple[Any, float]) -> tuple[Any, float]:
        return ticket


class PlanClock:
    """The plans of one climb: requested, timed, held until their effect time."""

    def __init__(self, realtime: bool, executor: InlineExecutor | None = None):
        self.realtime = bool(realtime)
        self.executor = executor or InlineExecutor()
        self.records: list[PlanRecord] = []
        self.paused_s = 0.0
        """[s] plant time held for plans (0 in real time)"""

    def request(
        self,
        kind: str,
        step: int,
        now: float,
        deadline_s: float,
        work: Callable[[], Any],
        each: bool = False,
    ) -> Pending:
        """Run ``work`` for a plan of ``kind`` for ``step`` requested at plant time
        ``now`` [s] with a deadline [s] (ignored offline): in effect at ``now +
        deadline_s``, or when it is in if it is late by at most :data:`LATE_GRACE_S`.

        ``each``: the work makes several plans one after the other and returns {key:
        (plan, elapsed [s] from the work's start to that plan's end)}; the value is then
        {key: plan} of the plans in by the deadline (each is late or not on its own;
        the record is on time when the whole work is). What the executor charges beyond
        the work's own time counts before the first plan."""
        value, wall = self.executor.poll(self.executor.submit(work))
        if self.realtime:
            record = PlanRecord(kind, step, now, deadline_s, wall, on_time=wall <= deadline_s)
            # candidates in turn take effect at the deadline, those in by then
            effect = now + (deadline_s if each else max(deadline_s, wall))
        else:
            record = PlanRecord(kind, step, now, 0.0, wall)
            effect = now
            self.paused_s += wall
        if each and value is not None:
            own = max((elapsed for _, elapsed in value.values()), default=0.0)
            before = max(wall - own, 0.0)
            value = {
                key: plan
                for key, (plan, elapsed) in value.items()
                if not self.realtime or before + elapsed <= deadline_s
            }
            record.failed = not any(plan is not None for plan in value.values())
        else:
            record.failed = value is None
            record.iterations = _iterations(value)
            record.violation, record.violation_by_kind = _violation(value)
            if self.realtime and wall > deadline_s + LATE_GRACE_S:
                value = None
        self.records.append(record)
        return Pending(record, effect, value)

    def instant(self, kind: str, step: int, now: float, value: Any) -> Pending:
        """A plan that needed no solve (made of plans already in), in effect at once."""
        record = PlanRecord(kind, step, now, 0.0, 0.0, applied=True)
        self.records.append(record)
        return Pending(record, now, value)

    @property
    def late(self) -> int:
        """Plans whose wall time exceeded their deadline (applied when they came in
        within :data:`LATE_GRACE_S` of it, else discarded)."""
        return sum(not r.on_time for r in self.records)


def _solved_meta(value) -> dict:
    """The meta of a plan's result when it was solved just now, else {}."""
    gait = getattr(value, "gait", value)
    meta = getattr(gait, "meta", None) or {}
    return meta if "solve_s" in meta else {}


def _iterations(value) -> int | None:
    """The IPOPT iteration count of a plan's result, when it was solved just now."""
    return _solved_meta(value).get("iterations")


def _violation(value) -> tuple[float | None, dict | None]:
    """The largest row violation of a plan's iterate stopped at its deadline, and that
    of each kind of row ((None, None): converged)."""
    meta = _solved_meta(value)
    if not meta.get("stopped"):
        return None, None
    return meta.get("violation"), meta.get("violation_by_kind")
