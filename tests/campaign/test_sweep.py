"""Sweeps (fivelink.campaign.sweep): keys are ClimbConfig's fields, values coerced by
their declared types, every point checked; the task key is the climb's content."""

from __future__ import annotations

import argparse
import json
from dataclasses import fields, replace

import pytest

from fivelink.campaign.sweep import Sweep, random_rises, valid_keys
from fivelink.campaign.task import make_task, task_key
from fivelink.cli.climb import _staircase_rises
from fivelink.climb import ClimbConfig
from fivelink.errors import ConfigError

SHORT = "0.05 0.05"


def test_every_climb_field_is_a_key():
    keys = set(valid_keys())
    assert {f.name for f in fields(ClimbConfig)} <= keys
    assert {"seeds", "preview", "staircase", "random", "rise_max"} <= keys


def test_product_first_axis_slowest_values_typed():
    sweep = Sweep.from_mapping({"seeds": "0:2", "mass-scale": "0.9,1", "staircase": SHORT})
    points = sweep.points()
    assert [(p.values["seed"], p.values["mass_scale"]) for p in points] == [
        (0, 0.9),
        (0, 1.0),
        (1, 0.9),
        (1, 1.0),
    ]
    assert all(p.config.rises == (0.05, 0.05) for p in points)
    assert isinstance(points[1].config.mass_scale, float)


def test_fields_without_a_flag_are_generic():
    """A field the campaign has no code for (a bool, an optional bool, a str, an int)
    goes through the same typed mapping."""
    sweep = Sweep.from_mapping(
        {"rises": [0.05], "replan": "true,false", "transition": ["blend", "switch"], "N": "10"}
    )
    configs = [p.config for p in sweep.points()]
    assert {(c.replan, c.transition, c.N) for c in configs} == {
        (r, t, 10) for r in (True, False) for t in ("blend", "switch")
    }
    sweep = Sweep.from_mapping({"rises": [0.05], "preview": "none,0.3", "codegen": "null"})
    assert [p.config.preview_s for p in sweep.points()] == [None, 0.3]


def test_random_staircase_is_the_climb_commands():
    args = argparse.Namespace(random=8, rise_max=0.15, seed=3, staircase=None, steps=None)
    sweep = Sweep.from_mapping({"seeds": [3], "random": 8, "rise_max": 0.15})
    (point,) = sweep.points()
    assert point.config.rises == _staircase_rises(args) == random_rises(8, 0.15, 3)
    assert point.config.seed == 3  # the noise seed too, as in `fivelink climb --seed 3`


def test_command_line_random_staircase_takes_climbs_default_rise_max():
    from fivelink.cli import build_parser
    from fivelink.cli.campaign import sweep_from_args

    args = build_parser().parse_args(["campaign", "--random", "8", "--seeds", "3:4"])
    (point,) = sweep_from_args(args).points()
    climb_args = build_parser().parse_args(["climb", "--random", "8", "--seed", "3"])
    assert point.config.rises == _staircase_rises(climb_args)  # sets climb's default
    assert point.values["rise_max"] == climb_args.rise_max


@pytest.mark.parametrize(
    ("mapping", "words"),
    [
        ({"mass_scal": "1"}, ["unknown sweep key 'mass_scal'", "valid keys:", "mass_scale"]),
        ({}, ["empty sweep"]),
        ({"seeds": "3:3", "rises": [0.05]}, ["empty sweep: seed has no values"]),
        ({"mass_scale": [], "rises": [0.05]}, ["empty sweep: mass_scale"]),
        ({"mass_scale": "heavy", "rises": [0.05]}, ["mass_scale", "'heavy'", "finite number"]),
        ({"seeds": "0:2.5"}, ["seed", "not an integer"]),
        ({"replan": "maybe"}, ["replan", "valid are true, false"]),
        ({"torque_noise": "-0.1", "rises": [0.05]}, ["torque_noise=-0.1", "sigma is -0.1", ">= 0"]),
        ({"rises": [0.5]}, ["rises [0.5]", "outside the gait library's range"]),
        ({"random": 4}, ["random needs rise_max"]),
        ({"random": 4, "rise_max": 0.1, "rises": [0.1]}, ["exclude each other"]),
        ({"transition": "jump", "rises": [0.05]}, ["transition is 'jump'", "valid:"]),
    ],
)
def test_bad_sweeps_are_one_line_errors(mapping, words):
    with pytest.raises(ConfigError) as err:
        Sweep.from_mapping(mapping)
    text = str(err.value)
    assert "\n" not in text
    for word in words:
        assert word in text


def test_toml_and_json_files_with_overrides(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text('seeds = "0:2"\nmass_scale = [0.9, 1.1]\nstaircase = [0.05, 0.05]\n')
    js = tmp_path / "s.json"
    js.write_text(json.dumps({"seeds": [0, 1], "mass-scale": [0.9, 1.1], "rises": [0.05, 0.05]}))
    a, b = Sweep.load(toml), Sweep.load(js)
    assert [p.config for p in a.points()] == [p.config for p in b.points()]
    c = Sweep.load(toml, {"mass_scale": "1.0"})
    assert {p.config.mass_scale for p in c.points()} == {1.0}
    bad = tmp_path / "bad.toml"
    bad.write_text("seeds = [0,\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        Sweep.load(bad)
    with pytest.raises(ConfigError, match="sweep file"):
        Sweep.load(tmp_path / "missing.toml")


def test_task_key_is_the_climbs_content():
    config = ClimbConfig(rises=(0.05,), mass_scale=1.0)
    key = task_key(config, "1", "lib")
    assert key == task_key(replace(config, rises=[0.05]), "1", "lib")  # list or tuple
    assert key != task_key(replace(config, mass_scale=1.1), "1", "lib")
    assert key != task_key(config, "2", "lib")
    assert key != task_key(config, "1", "other library")
    (p0,) = Sweep.from_mapping({"rises": [0.05], "torque_noise": 0}).points()
    (p1,) = Sweep.from_mapping({"rises": [0.05], "torque_noise": "0.0"}).points()
    assert make_task(p0.values, p0.config).key == make_task(p1.values, p1.config).key
