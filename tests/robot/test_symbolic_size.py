"""The size of the symbolic layer's expressions stays within its targets.

SX instruction counts (``casadi.Function.n_instructions``) of M(q), RNEA(q, v, a) and
ABA(q, v, tau), built as fivelink.robot.benchmark builds them, against the figures of
casadi_kin_dyn 1.6.14 (cmeel-casadi-kin-dyn, Pinocchio 2.6.20 with CasADi scalars) on
the same URDFs, and for the walker against the world-frame layer this one replaced
(M 304, RNEA 415). docs/symbolic.md has the full table.
"""

from __future__ import annotations

import pytest
from erd_robots import needs_erd

from fivelink.robot.benchmark import benchmark_models, sx_functions
from fivelink.robot.symbolic import SymbolicModel

# (robot, function) -> the bound: casadi_kin_dyn's count on the same model (walker:
# the previous layer's, or casadi_kin_dyn's where smaller)
BOUNDS = {
    ("walker", "M"): 230,
    ("walker", "RNEA"): 284,
    ("solo12 fixed", "M"): 624,
    ("solo12 fixed", "RNEA"): 1273,
    ("solo12 fixed", "ABA"): 2044,
    ("solo12 free-flyer", "M"): 1639,
    ("solo12 free-flyer", "RNEA"): 2210,
    ("solo12 free-flyer", "ABA"): 5146,
    ("talos_reduced fixed", "M"): 5246,
    ("talos_reduced fixed", "RNEA"): 5376,
    ("talos_reduced fixed", "ABA"): 10675,
    ("talos_reduced free-flyer", "M"): 7070,
    ("talos_reduced free-flyer", "RNEA"): 6520,
    ("talos_reduced free-flyer", "ABA"): 14268,
}


@pytest.fixture(scope="module")
def counts() -> dict:
    out = {}
    for robot, model in benchmark_models().items():
        for name, fun in sx_functions(SymbolicModel(model)).items():
            out[(robot, name)] = fun.n_instructions()
    return out


@needs_erd
@pytest.mark.parametrize("key", list(BOUNDS), ids=[f"{r}-{f}" for r, f in BOUNDS])
def test_instruction_count_within_bound(counts, key):
    assert counts[key] <= BOUNDS[key], f"{key}: {counts[key]} SX instructions > {BOUNDS[key]}"
