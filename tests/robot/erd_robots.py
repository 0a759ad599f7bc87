"""Robots of example-robot-data for the symbolic-layer tests, and the shared checks.

example-robot-data 6 installs its URDFs under the cmeel prefix and no loader that works
with pin 4, so the files are located on sys.path and read with Pinocchio directly.

Tolerance: 1e-9 relative to max(1, |reference|). The SX graphs and Pinocchio run the
same recursions in double precision on quantities of order 1-100 (masses up to 90 kg,
torques up to ~1e3 N m at the test velocities), so they agree to ~1e-13 (measured:
1e-16 .. 3e-13); 1e-9 leaves four orders of magnitude for different summation orders
and still catches any wrong term, which would be off by 1e-3 or more.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

TOL = 1e-9


def robots_dir() -> Path | None:
    for entry in sys.path:
        cand = Path(entry) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if cand.is_dir():
            return cand
    return None


ROBOTS = robots_dir()
needs_erd = pytest.mark.skipif(
    ROBOTS is None, reason="example-robot-data is not installed (pip install '.[test]')"
)

URDFS = {
    "solo12": "solo_description/robots/solo12.urdf",
    "talos_reduced": "talos_data/robots/talos_reduced.urdf",
    "anymal": "anymal_b_simple_description/robots/anymal.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
}


def load(name: str, free_flyer: bool, armature: bool = True) -> pin.Model:
    """A robot of example-robot-data, with a free-flyer root joint or a fixed base;
    ``armature`` puts a nonzero armature on every actuated joint (it must enter M)."""
    path = str(ROBOTS / URDFS[name])
    model = (
        pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
        if free_flyer
        else pin.buildModelFromUrdf(path)
    )
    if armature:
        arm = np.linspace(0.01, 0.1, model.nv)
        if free_flyer:
            arm[:6] = 0.0
        model.armature = arm
    return model


def random_states(model: pin.Model, n: int, seed: int):
    """n (q, v, a) triples: q uniform in [-2, 2] per coordinate (unit quaternions drawn
    uniformly), v and a uniform in [-2, 2]."""
    pin.seed(seed)
    rng = np.random.default_rng(seed)
    lo, hi = -2.0 * np.ones(model.nq), 2.0 * np.ones(model.nq)
    for _ in range(n):
        q = pin.randomConfiguration(model, lo, hi)
        yield q, rng.uniform(-2, 2, model.nv), rng.uniform(-2, 2, model.nv)


def rel_err(a, b) -> float:
    """max |a - b| / max(1, max |b|)."""
    b = np.asarray(b, dtype=float)
    a = np.asarray(a, dtype=float).reshape(b.shape)
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def crba(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """pin.crba symmetrized (it fills the upper triangle)."""
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T
