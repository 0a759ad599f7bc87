"""The cart-pole validation (Table I): R-NMPC examples 1 and 2, TT-NMPC of their
closed loops, with the default controller (Gauss-Newton RTI, generated C)."""

from __future__ import annotations

import numpy as np
import pytest

from fivelink.study import cartpole as cps

BOUND_TOL = 1e-6  # the bound: predictions are RK4, so the plant stays inside


@pytest.fixture(scope="module")
def regulated():
    return {ex: cps.regulate(cps.CartPoleSetting(example=ex)) for ex in (1, 2)}


@pytest.mark.parametrize("example", [1, 2])
def test_regulator_reaches_the_set_point_with_saturation(regulated, example):
    run = regulated[example]
    x_end = run.sim.x[:, -1]
    x_set = cps.EXAMPLES[example]["x_set"]
    assert abs(x_end[0] - x_set[0]) < 0.01  # [m]
    assert abs(x_end[1] - x_set[1]) < 0.01  # [rad]
    assert np.all(np.abs(x_end[2:]) < 0.01)  # small velocities
    m = run.metrics
    assert m["saturated"], "the study's examples drive some of dx, dtheta, u to a bound"
    assert m["max_bound_violation"] <= BOUND_TOL
    assert m["failed_solves"] == 0


@pytest.mark.parametrize("example", [1, 2])
def test_tracking_error_shrinks_tenfold(regulated, example):
    run = cps.track(cps.CartPoleSetting(example=example), reference=regulated[example])
    err = np.linalg.norm(run.sim.x - run.x_ref[:, : run.sim.x.shape[1]], axis=0)
    assert err[0] > 0.1  # the perturbed start
    assert err[-1] <= err[0] / 10
    assert run.metrics["failed_solves"] == 0
    assert run.metrics["max_bound_violation"] <= BOUND_TOL


def test_cli_writes_json_and_plot(tmp_path):
    from fivelink.cli import main

    out, png = tmp_path / "cp.json", tmp_path / "cp.png"
    code = main(
        [
            "cartpole",
            "--example",
            "1",
            "--mode",
            "regulate",
            "--duration",
            "0.5",
            "--quiet",
            "--json",
            str(out),
            "--plot",
            str(png),
        ]
    )
    assert code == 0
    import json

    doc = json.loads(out.read_text())
    assert doc["command"] == "cartpole" and doc["params"]["example"] == 1
    for key in ("final_state", "max_bound_violation", "solve_ms_median", "failed_solves"):
        assert key in doc["metrics"]
    assert len(doc["metrics"]["final_state"]) == 4
    assert png.stat().st_size > 10_000
