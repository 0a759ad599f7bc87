"""solo12 from example-robot-data (the test extra), built once for the folder."""

from __future__ import annotations

import pytest

from fivelink.errors import ModelError


@pytest.fixture(scope="session")
def solo12():
    from fivelink.quadruped.solo12 import Solo12

    try:
        return Solo12()
    except ModelError as err:  # example-robot-data missing
        pytest.skip(str(err))
