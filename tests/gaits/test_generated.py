"""A step NLP whose functions run as generated C: the same NLP as in process, the same
solution, and the in-process NLP when the C cannot be had."""

from dataclasses import replace

import numpy as np
import pytest

import codegen
from fivelink.climb.config import ClimbConfig
from fivelink.errors import ConfigError
from fivelink.gaits import problems
from fivelink.gaits.gait import GaitOptions
from fivelink.gaits.library import default_library
from fivelink.gaits.problems import perturbed_step_plan, step_plan_options
from fivelink.gaits.storage import _options_json
from fivelink.robot.model import default_walker


def _small_options(generated: bool) -> GaitOptions:
    """A step plan's options on 5 nodes with 2 stair checks per interval: the smallest
    C that holds every kind of row (compiled in about 20 s)."""
    gait = default_library().seed(0.10)
    options = replace(step_plan_options(gait, fast=True), nodes=5, stair_checks_per_interval=2)
    return replace(options, generated=generated)


def _plan(options: GaitOptions):
    gait = default_library().seed(0.10)
    return perturbed_step_plan(default_walker(), gait, gait, options, gait)


@pytest.mark.slow
def test_generated_nlp_solves_to_the_in_process_solution(tmp_path, monkeypatch):
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))
    in_process, generated = _plan(_small_options(False)), _plan(_small_options(True))
    problem = next(p for p in problems._PROBLEMS.values() if p.options == _small_options(True))
    assert problem.generated
    # the same operations in the same order, compiled without reassociation: IPOPT
    # takes the same steps; 1e-9 leaves room for a libm that rounds differently
    assert generated.meta["iterations"] == in_process.meta["iterations"]
    assert np.abs(generated.x - in_process.x).max() < 1e-9
    assert np.abs(generated.u - in_process.u).max() < 1e-9


def test_a_failed_compile_leaves_the_nlp_in_process(tmp_path, monkeypatch):
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path))

    def no_compiler(*args, **kwargs):
        raise codegen.CompilerNotFound("no C compiler found (a test)")

    monkeypatch.setattr(codegen, "compile_solver", no_compiler)
    options = replace(_small_options(True), max_iter=1, accept_violation=0.0)
    with pytest.warns(RuntimeWarning, match="runs in process: its generated C failed"):
        problem = problems.transition_problem(default_walker(), options, 100.0, True, True)
    assert not problem.generated
    assert problem.solver is not None


def test_generated_is_not_part_of_a_stored_key():
    """It changes how a step is computed, not the step: a stored step is found either way."""
    options = GaitOptions()
    assert _options_json(options) == _options_json(replace(options, generated=True))


def test_generated_and_plan_codegen_are_refused_unless_boolean():
    with pytest.raises(ConfigError, match="generated = 'yes'"):
        GaitOptions(generated="yes")
    with pytest.raises(ConfigError, match="plan_codegen is 1"):
        ClimbConfig(plan_codegen=1).check()


def test_plan_codegen_is_refused_offline():
    """Offline the plant waits for the plans: generated C would only add compiles
    inside the climb (its NLPs are compiled before a real-time climb)."""
    with pytest.raises(ConfigError, match="plan_codegen is for planning='realtime'"):
        ClimbConfig(plan_codegen=True).check()
    ClimbConfig(plan_codegen=True, planning="realtime").check()


def test_plan_codegen_asks_for_generated_c_for_every_nlp_built_before_the_climb(monkeypatch):
    """A real-time planner with plan_codegen builds its step NLP and its reveal NLPs
    with generated C (here the request is recorded and declined, so that nothing is
    compiled); without it, none is asked for."""
    from fivelink.climb.planner import StepPlanner
    from fivelink.gaits import collocation

    asked = []

    def record(name, *args):
        asked.append(name)
        return None  # as a failed compile: the NLP stays in process

    monkeypatch.setattr(collocation, "generated_functions", record)
    monkeypatch.setattr(problems, "_PROBLEMS", {})  # every NLP built anew, so each asks
    rises = (0.05, 0.05, -0.05)
    config = ClimbConfig(rises=rises, preview_s=0.3, planning="realtime", plan_codegen=True)
    planner = StepPlanner(config, default_library())
    assert asked.count("transition") == 1
    assert asked.count("reveal") == len(planner._prebuilt_nodes) >= 1
    asked.clear()
    monkeypatch.setattr(problems, "_PROBLEMS", {})
    StepPlanner(replace(config, plan_codegen=False), default_library())
    assert asked == []
