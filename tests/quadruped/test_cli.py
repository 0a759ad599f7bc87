"""``fivelink solo12-balance``: its bad options are one-line errors before any work,
and (slow) its JSON holds the run's figures."""

from __future__ import annotations

import json

import pytest
from solo12_robot import needs_solo12

from fivelink.cli import main


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--push", "fast"], "--push: must be a number, got 'fast'"),
        (["--duration", "nan"], "--duration: must be a finite number, got 'nan'"),
        (["--N", "0"], "--N: must be an integer >= 1, got 0"),
        (["--direction", "w"], "--direction: invalid choice: 'w'"),
    ],
)
def test_bad_options_are_one_line_errors(argv, fragment, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["solo12-balance", *argv])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1, err


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--push", "-1"], "push is -1.0; it must be a finite number > 0 [m/s]"),
        (["--duration", "100"], "duration is 100.0 s; it must be in (0, 60.0]"),
    ],
)
def test_bad_values_are_refused_before_any_work(argv, fragment, capsys):
    assert main(["solo12-balance", *argv]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1, err


@pytest.mark.slow
@needs_solo12
def test_json_holds_the_figures(tmp_path, capsys):
    path = tmp_path / "solo12.json"
    assert main(["solo12-balance", "--duration", "1.2", "--json", str(path)]) == 0
    doc = json.loads(path.read_text())
    assert doc["command"] == "solo12-balance" and doc["params"]["N"] == 20
    m = doc["metrics"]
    for key in ("base_err_1s_m", "solve_ms_median", "max_friction_ratio", "final_state"):
        assert key in m
    assert len(m["final_state"]) == 19
    assert "solve_ms_median" in capsys.readouterr().out
