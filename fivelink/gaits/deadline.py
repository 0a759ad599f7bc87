"""The deadline of the NLP solves of a plan: a context that stops every solve inside it
at a wall-clock time.

A plan made against a deadline runs its prediction and its solve inside one
:func:`solve_deadline`; the solve's iteration callback (:class:`StopAtDeadline`) stops
IPOPT at the first iteration past it, whatever the solve's own options, so that one
mechanism holds for every plan and its end is known only when the plan starts.
"""

from __future__ import annotations

import contextlib
import threading
import time

import casadi as ca

__all__ = ["solve_deadline", "accepted", "current", "past", "StopAtDeadline", "STOPPED"]

STOPPED = "Deadline_Reached"
"""the status of a solve stopped by :func:`solve_deadline`"""

_state = threading.local()  # each thread's deadline: a planner thread has its own


@contextlib.contextmanager
def solve_deadline(end: float | None, accept: float | None = None):
    """Every NLP solve inside stops at ``time.perf_counter()`` = `end` [s] (None: no
    deadline; inside another deadline, the earlier of the two). `accept`: the largest
    row violation of an iterate stopped there that the plan takes instead of its
    fallback, when it is above the solve's own ``accept_violation`` (None: that one)."""
    outer, outer_accept = getattr(_state, "end", None), getattr(_state, "accept", None)
    if end is not None and outer is not None:
        end = min(end, outer)
    _state.end = outer if end is None else end
    _state.accept = outer_accept if accept is None else float(accept)
    try:
        yield
    finally:
        _state.end, _state.accept = outer, outer_accept


def accepted(own: float) -> float:
    """The largest row violation of a stopped iterate that is accepted: the solve's
    `own`, or the deadline's ``accept`` when that is larger."""
    extra = getattr(_state, "accept", None)
    return own if extra is None else max(own, extra)


def current() -> float | None:
    """The deadline in effect (``time.perf_counter()`` [s]), None outside one."""
    return getattr(_state, "end", None)


def past() -> bool:
    """Whether the deadline in effect has passed."""
    end = current()
    return end is not None and time.perf_counter() > end


class StopAtDeadline(ca.Callback):
    """IPOPT's iteration callback of an NLP of `n_x` variables and `n_g` rows: nonzero
    (stop) once the deadline of :func:`solve_deadline` has passed (0.17 ms a call)."""

    def __init__(self, n_x: int, n_g: int):
        ca.Callback.__init__(self)
        self._sizes = {"x": n_x, "lam_x": n_x, "g": n_g, "lam_g": n_g, "f": 1}
        self.construct("deadline", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        n = self._sizes.get(ca.nlpsol_out(i), 0)
        return ca.Sparsity.dense(n, 1) if n else ca.Sparsity(0, 0)

    def eval(self, arg):
        return [float(past())]
