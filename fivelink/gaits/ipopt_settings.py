"""How IPOPT is set up for the step NLPs: one BLAS thread, MUMPS's options, the warm
start of a plan against a deadline."""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import casadi as ca

__all__ = [
    "FAST_MUMPS_OPTIONS",
    "MUMPS_OPTIONS",
    "WARM_START_OPTIONS",
    "WARM_START_PUSH",
    "STEP_PLAN_WARM_START_OPTIONS",
    "casadi_openblas",
]


@functools.cache
def casadi_openblas():
    """casadi's own OpenBLAS (ctypes; IPOPT's MUMPS calls it), or None where the wheel
    has none."""
    for path in sorted(Path(ca.__file__).parent.glob("libcasadi-tp-openblas*")):
        try:
            lib = ctypes.CDLL(str(path))
            lib.openblas_get_num_threads()
            return lib
        except (OSError, AttributeError):
            continue
    return None


def _one_ipopt_blas_thread() -> None:
    """IPOPT's linear algebra on one thread for the whole process, from before its first
    solve. Its solutions move in their last digits (5e-9) with the thread count, and
    also with whether any earlier solve in the process ran threaded (a library built
    after one climb differed from a fresh build's by 2e-8); on these KKT systems
    (about 2,600 rows) a second thread is no faster (a step plan 130-160 ms either way,
    measured)."""
    lib = casadi_openblas()
    if lib is not None:
        lib.openblas_set_num_threads(1)


_one_ipopt_blas_thread()

# Pivot ordering and scaling of MUMPS: its default scaling costs more than the whole
# rest of an iteration on this KKT system; METIS ordering with no scaling is 3x faster.
MUMPS_OPTIONS = {"mumps_permuting_scaling": 0, "mumps_scaling": 0, "mumps_pivot_order": 5}
# plans against a deadline: MUMPS's AMF ordering factors these KKT systems 10-15 %
# faster than METIS (the same iterates to 1e-12; the library keeps METIS, so that its
# rebuilds reproduce it bit for bit)
FAST_MUMPS_OPTIONS = {"mumps_pivot_order": 2}
# IPOPT from a good initial point (a plan warm-started from a stored step): a small
# initial barrier and small bound pushes keep it near that point (half the iterations);
# the adaptive barrier update (which fails on cold starts) takes a median of 12 instead
# of 14 iterations on 12 recorded climb step plans, 18 instead of 24 on 18 reveals (the
# same KKT points but one, another local optimum); real-time climbs of seeds 1000-1009
# (D x 1.1, noise 0.1): step plans 132 instead of 148 ms (median), 5 instead of 2 climbed.
# The pushes 1e-3 rather than 1e-6: a start far from the stored step (a lighter plant's)
# leaves the point pushed 1e-6 from its bounds stuck there; on 24 step plans and 50
# reveals recorded from D x 0.9 climbs (tuning seeds 0-2) the step plans took 342
# instead of 473 iterations (median 11 instead of 13, the longest 64 instead of 149)
# and the reveals 868 instead of 913 (longest 28 instead of 46), the same solutions to
# 2.1e-4; 1e-4 and 1e-2 saved less.
WARM_START_PUSH = 1e-3
WARM_START_OPTIONS = {
    "warm_start_init_point": "yes",
    "mu_strategy": "adaptive",
    "mu_init": 1e-4,
    "warm_start_bound_push": WARM_START_PUSH,
    "warm_start_mult_bound_push": WARM_START_PUSH,
    "warm_start_slack_bound_push": WARM_START_PUSH,
    "warm_start_bound_frac": WARM_START_PUSH,
    "warm_start_slack_bound_frac": WARM_START_PUSH,
}
# A whole step's plan (not a reveal) with the slacks of its inequality rows pushed 1e-2
# into their interior: the stored steps it starts from violate the plans' tighter
# contact and clearance rows, and slacks pushed 1e-3 from their bounds cut IPOPT's first
# steps to a few percent of their length (the fraction-to-the-boundary rule). On nine
# step plans: 105 instead of 123 iterations (the (0.10, 0.10) step 7 instead of 12, the
# (0.15, -0.15) step 13 instead of 20, to another local optimum of 0.8 % lower cost);
# on seven reveals 87 either way from the blend guess and 71 instead of 68 from the last
# reveal, so reveals keep 1e-3; 3e-2 saved no more
STEP_PLAN_SLACK_PUSH = 1e-2
STEP_PLAN_WARM_START_OPTIONS = WARM_START_OPTIONS | {
    "warm_start_slack_bound_push": STEP_PLAN_SLACK_PUSH,
    "warm_start_slack_bound_frac": STEP_PLAN_SLACK_PUSH,
}
