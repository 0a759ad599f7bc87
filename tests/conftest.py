"""Shared fixtures: one Walker and one CartPole per session (building them costs ~0.2 s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fivelink import CartPole, Walker

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference"
FROST = REFERENCE / "frost_rabbit_stairs"
needs_frost = pytest.mark.skipif(
    not FROST.is_dir(),
    reason=f"the reference gaits are not at {FROST} (a checkout without ../shared beside it)",
)


@pytest.fixture(scope="session")
def walker() -> Walker:
    return Walker()


@pytest.fixture(scope="session")
def cartpole() -> CartPole:
    return CartPole()


def random_walker_states(n: int, seed: int = 0):
    """n (q, dq) pairs: base anywhere near the stairs, joints over their useful range."""
    rng = np.random.default_rng(seed)
    lo = np.array([-1.0, 0.3, -1.0, 1.5, -0.5, 1.5, -0.5])
    hi = np.array([1.0, 1.0, 1.0, 4.5, 2.0, 4.5, 2.0])
    for _ in range(n):
        yield rng.uniform(lo, hi), rng.uniform(-3.0, 3.0, 7)
