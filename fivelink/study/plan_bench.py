"""The plans of a real-time climb against their deadlines: ``fivelink bench``'s plan rows.

A real-time climb holds only on a machine that solves its plans inside their deadlines
(their defaults, :data:`~fivelink.gaits.problems.STEP_DEADLINE_S` 0.20 s for a step and
:data:`~fivelink.gaits.problems.REVEAL_DEADLINE_S` 0.10 s for a late reveal), so the
bench measures them as a climb makes them, on fixed cases:

- step plans (:func:`~fivelink.gaits.problems.perturbed_step_plan`): from the start
  state of the library gait of the rise before, perturbed as a prediction's error is
  (joint rates off by 0.05 rad/s), the toe 5 mm past its planned point, onto the rise
  after; started from the stored transition, on the plans'
  coarse grid (:data:`~fivelink.gaits.problems.PLAN_STEP_NODES` nodes);
- late reveals onto each candidate rise of a random staircase within 0.15 m, 0.3 s
  before the touchdown, the walked step the 0.10 m gait and its state at the reveal the
  0.05 m gait's: from the walked step blended onto the stair's gait (the first reveal
  onto a stair), and from the last reveal onto the same stair (the next ones).

Each plan is solved to convergence with no wall-time cap (a climb stops it at its
deadline), so that a row says how far over the deadline this machine is. The same rows
with the NLPs' functions from generated C (``plan_rows(generated=True)``, the climb's
``--plan-codegen``) compile two NLPs into the cache first (about a minute each).
"""

from __future__ import annotations

import time

import numpy as np

from ..gaits.library import default_library
from ..gaits.problems import (
    PLAN_HELD_TORQUE,
    REVEAL_DEADLINE_S,
    REVEAL_RESET_WEIGHT,
    STEP_DEADLINE_S,
    optimize_reveal,
    perturbed_step_plan,
    plan_options,
    reveal_node,
    step_plan_options,
)
from ..robot.model import default_walker

__all__ = ["plan_rows", "PLAN_KEYS"]

STEP_PAIRS = (
    (0.10, 0.10),
    (0.05, 0.05),
    (-0.05, -0.05),
    (-0.10, -0.10),
    (0.0, 0.15),
    (0.15, -0.15),
)
"""(rise before, rise after) [m] of the step plans"""
REVEAL_RISES = (-0.15, -0.10, 0.0, 0.10, 0.15)
"""[m] the candidate rises of a staircase within 0.15 m (spacing 0.1 m)"""
PLAN_KEYS = [
    "kind",
    "plan",
    "generated",
    "cases",
    "wall_ms_median",
    "wall_ms_max",
    "iters_median",
    "deadline_ms",
    "over_deadline",
]


def _row(plan: str, solved: list, deadline_s: float, generated: bool) -> dict:
    wall = np.array([s for s, _ in solved])
    return {
        "kind": "plan",
        "plan": plan,
        "generated": generated,
        "cases": len(solved),
        "wall_ms_median": float(np.median(wall) * 1e3),
        "wall_ms_max": float(wall.max() * 1e3),
        "iters_median": float(np.median([it for _, it in solved])),
        "deadline_ms": deadline_s * 1e3,
        "over_deadline": int((wall > deadline_s).sum()),
    }


def _timed(solve, *args, **kwargs) -> tuple[float, int]:
    """(wall time [s], IPOPT iterations) of solve(*args, **kwargs)."""
    t0 = time.perf_counter()
    gait = solve(*args, **kwargs)
    return time.perf_counter() - t0, int(gait.meta["iterations"])


def plan_rows(generated: bool = False) -> list[dict]:
    """One row per kind of plan: median and largest wall time [ms], IPOPT iterations,
    and how many of the cases ran over the climb's default deadline; ``generated``: the
    NLPs call generated C."""
    lib, walker = default_library(), default_walker()
    steps = []
    for before, after in STEP_PAIRS:
        a, b = lib.seed(before), lib.seed(after)
        args = (
            walker,
            a,
            b,
            step_plan_options(b, fast=True, generated=generated),
            lib.transition_guess(before, after),
        )
        perturbed_step_plan(*args)  # its NLP built before timing
        steps.append(_timed(perturbed_step_plan, *args))
    common = {"reset_weight": REVEAL_RESET_WEIGHT, "held_torque": PLAN_HELD_TORQUE}
    common["warm_start"] = True
    walked = lib.seed(0.10)
    first, again = [], []
    for rise in REVEAL_RISES:
        b = lib.seed(rise)
        options = plan_options(b, fast=True, generated=generated)
        own = optimize_reveal(walker, walked, b, 0.3, options=options, **common)
        start = lib.seed(0.05).x[:, reveal_node(0.3, options)]
        kw = {"options": options, "start": start, **common}
        first.append(_timed(optimize_reveal, walker, walked, b, 0.3, **kw))
        again.append(_timed(optimize_reveal, walker, walked, b, 0.3, initial=own, **kw))
    return [
        _row("step", steps, STEP_DEADLINE_S, generated),
        _row("reveal (first onto its stair)", first, REVEAL_DEADLINE_S, generated),
        _row("reveal (from the last onto its stair)", again, REVEAL_DEADLINE_S, generated),
    ]
