"""The five-link experiments against the true walker (hybrid plant), with the default
controller (Gauss-Newton RTI, generated C). Each checks what the study could not do."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fivelink.errors import ConfigError, GaitLibraryError
from fivelink.gaits.build import HEIGHTS
from fivelink.limits import GROUND_FRICTION, NO_SLIP
from fivelink.study.noise import noise_study
from fivelink.study.regulate import regulate
from fivelink.study.robustness import convergence, robustness_configs
from fivelink.study.tables import TABLE4_PAIRS, table4_configs
from fivelink.study.track import TrackConfig, track

BOUND_TOL = 1e-6  # the bound on state and input bound violations


def _check_step(m: dict, touchdown_tol: float) -> None:
    assert m["failure"] is None, m["failure"]
    assert m["touchdown"] and m["touchdown_error_m"] <= touchdown_tol
    assert m["max_bound_violation"] <= BOUND_TOL
    assert m["failed_solves"] == 0
    assert m["min_normal_force_N"] > 0 and m["max_friction_ratio"] <= 0.6


def _table2_rows():
    """Every row of Table II; the study's own case (0.05 m up) also in the default run."""
    for height in HEIGHTS:
        for direction in ("up", "down"):
            marks = () if (height, direction) == (0.05, "up") else pytest.mark.slow
            yield pytest.param(height, direction, marks=marks, id=f"{direction}-{height:g}")


@pytest.mark.parametrize(("height", "direction"), list(_table2_rows()))
def test_table2_row(height, direction):
    """Table II: touchdown on the stair within 2 mm (the study missed by up to 18 mm),
    no bound left by more than 1e-6, no failed solve."""
    m = track(TrackConfig(height=height, direction=direction)).metrics
    _check_step(m, 2e-3)
    assert m["pos_err_rms"] < 0.0125  # the study's smallest figure


@pytest.mark.parametrize("old, new", TABLE4_PAIRS)
def test_table4_pair_lands_on_the_correct_stair(old, new):
    """Table IV: reference switched at t_d = 0.055 s with the preview of eq 17 and the
    swing-foot cost: touchdown within 5 mm of the correct stair (the study: 3-95 mm)."""
    cfg = table4_configs()[TABLE4_PAIRS.index((old, new))]
    m = track(cfg).metrics
    _check_step(m, 5e-3)


@pytest.mark.slow  # 10-25 s
def test_regulator_reaches_and_holds_a_pose():
    res = regulate()
    m = res.metrics
    assert m["failure"] is None and m["failed_solves"] == 0
    assert m["final_error"] < 0.1 * m["initial_error"]
    assert m["hold_error_max"] < 0.2 * m["initial_error"]  # held over the last 0.5 s
    assert m["max_bound_violation"] <= BOUND_TOL


@pytest.mark.parametrize("case", range(8))
def test_perturbed_starts_and_mismatch_finish_the_step(case):
    label, cfg = robustness_configs()[case]
    result = track(cfg)
    m = result.metrics
    assert m["failure"] is None, (label, m["failure"])
    assert m["touchdown"] and m["touchdown_error_m"] < 1e-6


@pytest.mark.parametrize("start", [0.04, 0.06])
def test_perturbed_start_converges_on_the_transition_step(start):
    """From the first state of the 0.04 (0.06) m gait on the 0.05 m stair: tracking
    the gait leaves the walker further from the gait's touchdown state than it started
    (the unactuated error cannot be removed by tracking within the step); tracking the
    transition step from that gait onto the 0.05 m gait, a path the dynamics can
    follow, the touchdown state comes within 10 % of the initial error (the issue's
    bound; measured 2.3 %)."""
    configs = dict(robustness_configs())
    study = convergence(track(configs[f"start {start:g}"]))
    ours = convergence(track(configs[f"start {start:g}, transition"]))
    assert ours["initial_error"] == pytest.approx(study["initial_error"])
    assert ours["initial_error"] > 0.09
    assert study["error_ratio"] > 1.0
    assert ours["error_ratio"] <= 0.10


def test_strong_torque_noise_finishes_on_the_studys_ground():
    """sigma = 0.5 N m (seeds 0-2): on the study's ground (no slip) every step lands on
    its stair; the friction its stance force needed, max |lam_x| / lam_z, is above the
    0.6 of our ground in each run: the noise, which acts within the sample before any
    feedback, is what slips the toe there (see noise_study)."""
    rows = noise_study(sigmas=(0.5,), seeds=range(3), grounds=(NO_SLIP,))
    assert rows[0]["falls"] == 0
    assert rows[0]["touchdown_error_m_mean"] < 1e-6
    for seed in range(3):
        cfg = TrackConfig(torque_noise=0.5, seed=seed, ground_friction=NO_SLIP)
        assert track(cfg).metrics["max_friction_ratio"] > GROUND_FRICTION


def test_bad_input_is_refused_clearly():
    with pytest.raises(GaitLibraryError, match=r"0\.07.*available"):
        track(TrackConfig(height=0.07))
    with pytest.raises(ConfigError, match="N is 0; it must be an integer >= 1"):
        track(TrackConfig(N=0))
    with pytest.raises(
        ConfigError, match="torque noise sigma is -0.1; it must be a finite number >= 0"
    ):
        track(TrackConfig(torque_noise=-0.1))
    with pytest.raises(ConfigError, match="direction 'sideways'"):
        track(TrackConfig(direction="sideways"))
    with pytest.raises(ConfigError, match="ground friction is 0.0; it must be a finite number > 0"):
        track(TrackConfig(ground_friction=0.0))
    with pytest.raises(ConfigError, match="give start_from"):
        track(TrackConfig(recover=True))


def test_infeasible_torque_limit_is_reported(tmp_path):
    """A torque limit below what the gait needs: the result says so, no traceback."""
    result = track(TrackConfig(torque_limit=0.2, slack=True))
    m = result.metrics
    assert m["reference_exceeds_torque_limit"] > 0
    assert np.max(np.abs(result.sim.u)) <= 0.2 + 1e-12


def test_track_command_writes_the_json_format(tmp_path):
    from fivelink.cli import main

    out = tmp_path / "track.json"
    code = main(
        [
            "track",
            "--height",
            "0.05",
            "--direction",
            "down",
            "--quiet",
            "--json",
            str(out),
            "--plot",
            str(tmp_path / "track.png"),
        ]
    )
    doc = json.loads(out.read_text())
    assert code == 0 and doc["command"] == "track"
    assert doc["params"]["height"] == 0.05 and doc["params"]["direction"] == "down"
    for key in (
        "touchdown_error_m",
        "max_bound_violation",
        "failed_solves",
        "pos_err_rms",
        "vel_err_rms",
        "solve_ms_median",
        "min_normal_force_N",
        "max_friction_ratio",
    ):
        assert key in doc["metrics"]
    assert (tmp_path / "track.png").stat().st_size > 10_000
