"""A late reveal as a climb plans it, for the tests of what makes one reachable."""

from __future__ import annotations

from fivelink.gaits.problems import (
    PLAN_HELD_TORQUE,
    REVEAL_RESET_WEIGHT,
    optimize_reveal,
    plan_options,
    reveal_node,
)


def late_reveal(walker, library, walked: float, revealed: float, preview_s: float, window: float):
    """(before, after, options, step): the late reveal from the library gait of rise
    `walked` [m], from its own state at the reveal node, onto the stair of `revealed`,
    as a climb plans it (plan options with the landing `window` [m], held torque,
    weighted reset), offline (no deadline)."""
    before, after = library.get(walked), library.get(revealed)
    options = plan_options(after, landing_window=window)
    start = before.x[:, reveal_node(preview_s, options)]
    step = optimize_reveal(
        walker,
        before,
        after,
        preview_s,
        options=options,
        start=start,
        reset_weight=REVEAL_RESET_WEIGHT,
        held_torque=PLAN_HELD_TORQUE,
    )
    return before, after, options, step
