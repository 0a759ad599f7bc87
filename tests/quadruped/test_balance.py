"""The push recovery: a short in-process run (quick) and the full run with generated C
(slow), whose figures are the README's targets.

The quick run checks what must hold at any length: the controller never fails, the
plant's forces stay in the ground's cone with every foot pressing, the feet stay put
(the Baumgarte terms keep the drift of the integration below 0.1 mm) and the base is
stopped and coming back by 0.6 s (its distance below the peak and shrinking).
"""

from __future__ import annotations

import numpy as np
import pytest
from solo12_robot import needs_solo12

from fivelink import limits
from fivelink.errors import ConfigError
from fivelink.quadruped.balance import BalanceConfig, balance


def _common_checks(m):
    assert m["failed_solves"] == 0
    assert m["lift_off_samples"] == 0 and m["slip_samples"] == 0
    assert m["max_friction_ratio"] < limits.SOLO12_GROUND_FRICTION
    assert m["min_normal_force_N"] > 0
    assert m["foot_drift_max_m"] < 1e-4


@needs_solo12
def test_short_run_in_process_stops_the_base():
    run = balance(BalanceConfig(duration=0.6, codegen=False))
    m = run.metrics
    _common_checks(m)
    err = np.linalg.norm(run.q[:3] - run.q[:3, :1], axis=0)
    assert err[-1] < 0.8 * m["base_err_max_m"] and err[-1] < err[-5]
    assert not run.generated


@pytest.mark.slow
@needs_solo12
def test_generated_run_meets_the_targets():
    """N = 20 generated C: <= 2 ms per step, within 1 cm of standing at 1 s, no slip."""
    run = balance(BalanceConfig())
    m = run.metrics
    _common_checks(m)
    assert run.generated
    assert m["solve_ms_median"] <= 2.0
    assert m["base_err_1s_m"] < limits.SOLO12_RECOVERY_TOL
    assert m["recovery_time_s"] is not None and m["recovery_time_s"] <= 1.0


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"push": -0.5}, r"push is -0.5; it must be a finite number > 0 \[m/s\]"),
        ({"push": 3.0}, r"push is 3.0 m/s; it must be in \(0, 2.0\]"),
        ({"direction": "w"}, r"push direction is 'w'; valid: 'x', 'y', 'z'"),
        ({"duration": 0.0}, r"duration is 0.0; it must be a finite number > 0 \[s\]"),
        ({"N": 0}, r"horizon N is 0; it must be an integer in \[1, 1000\]"),
        ({"codegen": "yes"}, r"codegen is 'yes'; valid: None, True, False"),
    ],
)
def test_bad_config_is_refused(kwargs, fragment):
    with pytest.raises(ConfigError, match=fragment):
        BalanceConfig(**kwargs)
