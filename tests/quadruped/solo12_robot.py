"""solo12 from example-robot-data (the test extra) for the tests of this folder: built
once, and the tests that need it skipped when the package is not installed."""

from __future__ import annotations

import functools

import pytest

from fivelink.errors import ModelError
from fivelink.quadruped.solo12 import SRDF, URDF, Solo12, robot_file


def _missing() -> str | None:
    try:
        robot_file(URDF)
        robot_file(SRDF)
    except ModelError as err:
        return str(err)
    return None


MISSING = _missing()
needs_solo12 = pytest.mark.skipif(MISSING is not None, reason=MISSING or "")


@functools.lru_cache(maxsize=1)
def robot() -> Solo12:
    """The one Solo12 of the test session."""
    return Solo12()
