"""Bad input through the Python API: each case raises the package's exception class
with a one-line message that names the bad value and, where there is one, what would be
valid (``pytest.raises(cls, match=fragment)``); no CasADi, NumPy or Python error escapes
in its place, and nothing is accepted silently.

Each row of CASES is (call, expected class, fragment): ``call(e)`` gets the namespace
``e`` of the ``env`` fixture (the walker, the shipped library and its 0.05 m up gait, a
small CasADi model for the nmpc cases, tmp_path, monkeypatch, the files of FILES). The
gait NLPs and the meshcat server are refused in every case (a case accepted silently
fails at once instead of solving); ``e.no_work()`` also refuses plants and controllers,
for the study functions that would otherwise run a closed loop.
"""

from __future__ import annotations

import os
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest
from test_bad_input import _Files, _refuse, has

import fivelink.gaits.collocation
import fivelink.plant.hybrid
import fivelink.viz.figures
import fivelink.viz.server
import nmpc
import nmpc.controller
from codegen import CodegenError
from codegen.compile import find_compiler
from fivelink import CartPole, GaitOptions, Walker
from fivelink.climb.config import ClimbConfig
from fivelink.control.io_linearization import IOController
from fivelink.errors import (
    ConfigError,
    FiveLinkError,
    GaitLibraryError,
    ModelError,
    StateError,
    StorageError,
)
from fivelink.fileio import cache_dir, check_output
from fivelink.gaits.library import GaitLibrary, default_library
from fivelink.gaits.storage import load_gait
from fivelink.plant.hybrid import HybridPlant
from fivelink.robot.model import shipped_urdf
from fivelink.study.cartpole import CartPoleSetting
from fivelink.study.regulate import regulate
from fivelink.study.track import TrackConfig
from fivelink.viz.figures import plot_filmstrip
from fivelink.viz.html import write_html
from fivelink.viz.runs import check_stairs, check_trajectory, load_run, save_run
from fivelink.world.staircase import Staircase
from nmpc import ConfigurationError, NMPCError

FINITE = "finite"
NAN = "nan|NaN"

# ------------------------------------------------------------------ a small nmpc model
_x, _u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
F = ca.Function("f", [_x, _u], [ca.vertcat(_x[1], _u)])
"""a double integrator: x = (position, velocity), u = force"""
XREF, UREF = np.zeros((2, 11)), np.zeros((1, 10))
ONE_ROW_PATH = {"path": ca.Function("h", [_x, _u], [_x[0]]), "path_min": [-1.0], "path_max": [1.0]}
"""a path of one row, -1 <= position <= 1"""


def tracking(**changes) -> nmpc.TrackingNMPC:
    """TT-NMPC of the double integrator (IPOPT in process), arguments changed."""
    args = dict(f=F, nx=2, nu=1, dt=0.1, N=5, Q=1.0, R=1.0, x_ref=XREF, u_ref=UREF)
    args.update(backend="ipopt", codegen=False)
    args.update(changes)
    return nmpc.TrackingNMPC(**args)


def regulator(**changes) -> nmpc.RegulatorNMPC:
    args = dict(f=F, nx=2, nu=1, dt=0.1, N=5, Q=1.0, R=1.0, x_set=[0.0, 0.0], u_set=[0.0])
    args.update(backend="ipopt", codegen=False)
    args.update(changes)
    return nmpc.RegulatorNMPC(**args)


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def library() -> GaitLibrary:
    return default_library()


@pytest.fixture(scope="module")
def controller() -> nmpc.TrackingNMPC:
    return tracking()


@pytest.fixture
def env(walker, library, controller, tmp_path, monkeypatch):
    monkeypatch.setattr(fivelink.gaits.collocation.StepNLP, "__init__", _refuse("gait NLP"))
    monkeypatch.setattr(fivelink.viz.server, "_start_server", _refuse("meshcat server"))
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)

    def no_work() -> None:
        monkeypatch.setattr(fivelink.plant.hybrid.HybridPlant, "__init__", _refuse("HybridPlant"))
        monkeypatch.setattr(
            nmpc.controller._RecedingHorizon, "__init__", _refuse("NMPC controller")
        )

    gait = library.get(0.05, "up")
    files = _Files(tmp_path)
    return SimpleNamespace(
        walker=walker,
        lib=library,
        gait=gait,
        x0=gait.x[:, 0].copy(),
        q=gait.x[:7, 0].copy(),
        ctl=controller,
        tmp=tmp_path,
        mp=monkeypatch,
        file=lambda name: files[name],
        no_work=no_work,
        stairs=Staircase.from_rises([0.1, 0.1]),
        t3=np.array([0.0, 0.1, 0.2]),
        q3=np.repeat(gait.x[:7, :1], 3, axis=1),
        treads=[(-1.6, -0.1, 0.0), (-0.1, 0.5, 0.0)],
    )


def _nan_at(x, k: int):
    x = np.array(x, dtype=float)
    x[k] = np.nan
    return x


def _plant(e, **kwargs) -> HybridPlant:
    return HybridPlant(e.walker, 0.005, **kwargs)


def _mode_777(e):
    folder = e.tmp / "open_cache"
    folder.mkdir()
    os.chmod(folder, 0o777)
    e.mp.setenv("FIVELINK_CACHE", str(folder))
    return cache_dir()


def _no_drawing(e):
    """The filmstrip's drawing refused from its first step (the poses' visuals)."""
    e.mp.setattr(fivelink.viz.figures, "WalkerVisuals", _refuse("drawing"))


CASES = [
    # --- the walker's checked functions (issue: CasADi NotImplementedError escaped)
    ("D-string", lambda e: e.walker.D("abc"), StateError, has("'abc'", "7")),
    ("D-list-of-strings", lambda e: e.walker.D(["a"] * 7), StateError, has("'a'", "7")),
    ("D-3d", lambda e: e.walker.D(np.zeros((1, 7, 1))), StateError, has(r"\(1, 7, 1\)", "7")),
    ("D-matrix", lambda e: e.walker.D(np.zeros((7, 7))), StateError, has(r"\(7, 7\)", "7")),
    ("D-short", lambda e: e.walker.D(np.zeros(6)), StateError, has(r"\(6,\)", "7")),
    ("D-nan", lambda e: e.walker.D(_nan_at(e.q, 0)), StateError, has(NAN, FINITE, r"\(x\)")),
    ("D-two-inputs", lambda e: e.walker.D(e.q, e.q), StateError, has("D", "1 input")),
    ("grf-None", lambda e: e.walker.grf(e.x0, None), StateError, has("None", "'u'", "4")),
    ("f-short-u", lambda e: e.walker.f(e.x0, np.zeros(3)), StateError, has(r"\(3,\)", "4")),
    (
        "f-inf",
        lambda e: e.walker.f(np.where(np.arange(14) == 9, np.inf, e.x0), np.zeros(4)),
        StateError,
        has("inf", "dpitch"),
    ),
    ("C-string", lambda e: e.walker.C(e.q, "abc"), StateError, has("'abc'", "dq")),
    ("impact-q-only", lambda e: e.walker.impact(e.q), StateError, has(r"\(7,\)", "14")),
    ("p_stance-None", lambda e: e.walker.p_stance(None), StateError, has("None", "7")),
    (
        "check_state-13",
        lambda e: e.walker.check_state(np.zeros(13)),
        StateError,
        has(r"\(13,\)", r"\(14,\)"),
    ),
    (
        "check_state-nan",
        lambda e: e.walker.check_state([np.nan] * 14),
        StateError,
        has(NAN, FINITE),
    ),
    # --- robots from URDF
    (
        "urdf-missing",
        lambda e: Walker.from_urdf(e.file("missing.urdf")),
        ModelError,
        has("missing.urdf", "not found"),
    ),
    (
        "urdf-mass-negative",
        lambda e: Walker.from_urdf(e.file("mass_negative.urdf")),
        ModelError,
        has("torso", "-5", "> 0"),
    ),
    (
        "urdf-mass-text",
        lambda e: Walker.from_urdf(e.file("mass_heavy.urdf")),
        ModelError,
        has("torso", "heavy", FINITE),
    ),
    # urdfdom drops the torso's whole <inertial> for a bad origin (12 kg gone)
    (
        "urdf-com-text",
        lambda e: Walker.from_urdf(e.file("com_text.urdf")),
        ModelError,
        has("torso", "up"),
    ),
    (
        "urdf-gear-nan",
        lambda e: Walker.from_urdf(e.file("gear_nan.urdf")),
        ModelError,
        has("mechanicalReduction", NAN),
    ),
    (
        "urdf-rotor-negative",
        lambda e: Walker.from_urdf(e.file("rotor_negative.urdf")),
        ModelError,
        has("rotorInertia", "-1", ">= 0"),
    ),
    (
        "walker-unknown-frame",
        lambda e: Walker(stance_frame="nose"),
        ModelError,
        has("'nose'", "right_toe"),
    ),
    (
        "cartpole-walker-urdf",
        lambda e: CartPole.from_urdf(shipped_urdf("five_link_walker.urdf")),
        ModelError,
        has("cart", "pole"),
    ),
    (
        "shipped-urdf-unknown",
        lambda e: shipped_urdf("nope.urdf"),
        ModelError,
        has("nope.urdf", "five_link_walker.urdf"),
    ),
    (
        "scaled-negative",
        lambda e: e.walker.scaled_dynamics(-1.0),
        ModelError,
        has("mass_scale", "-1", "> 0"),
    ),
    (
        "scaled-nan",
        lambda e: e.walker.scaled_dynamics(1.0, np.nan),
        ModelError,
        has("input_scale", "nan", "> 0"),
    ),
    (
        "scaled-string",
        lambda e: e.walker.scaled_dynamics("abc"),
        ModelError,
        has("mass_scale", "'?abc'?", "> 0"),
    ),
    # --- Gait.sample and the gait's interpolants (issue: inf, 2 s, 1e-9)
    ("sample-inf", lambda e: e.gait.sample(np.inf), StateError, has("inf", r"\(0, 1\]")),
    ("sample-longer-than-step", lambda e: e.gait.sample(2.0), StateError, has("2.0", r"\(0, 1\]")),
    ("sample-1e-9", lambda e: e.gait.sample(1e-9), StateError, has("1e-09", "1000000|1e\\+06")),
    ("sample-zero", lambda e: e.gait.sample(0.0), StateError, has(r"\b0", r"\(0, 1\]")),
    ("sample-negative", lambda e: e.gait.sample(-0.005), StateError, has("-0.005", r"\(0, 1\]")),
    ("sample-nan", lambda e: e.gait.sample(np.nan), StateError, has(NAN, r"\(0, 1\]")),
    ("sample-None", lambda e: e.gait.sample(None), StateError, has("None", r"\(0, 1\]")),
    ("sample-string", lambda e: e.gait.sample("abc"), StateError, has("'abc'", r"\(0, 1\]")),
    ("state_at-nan", lambda e: e.gait.state_at(np.nan), StateError, has(NAN, r"\[0, 1\]|t")),
    ("input_at-string", lambda e: e.gait.input_at("abc"), StateError, has("'abc'")),
    # --- GaitOptions
    ("options-nodes-2", lambda e: GaitOptions(nodes=2), ConfigError, has("nodes = 2", ">= 3")),
    ("options-nodes-text", lambda e: GaitOptions(nodes="abc"), ConfigError, has("nodes", "'abc'")),
    (
        "options-duration-nan",
        lambda e: GaitOptions(duration=np.nan),
        ConfigError,
        has("duration = nan", "> 0"),
    ),
    (
        "options-friction-negative",
        lambda e: GaitOptions(friction=-1.0),
        ConfigError,
        has("friction = -1", "> 0"),
    ),
    (
        "options-mu-above-friction",
        lambda e: GaitOptions(mu_design=2.0),
        ConfigError,
        has("mu_design = 2.0", "friction"),
    ),
    (
        "options-odd-checks",
        lambda e: GaitOptions(stair_checks_per_interval=3),
        ConfigError,
        has("stair_checks_per_interval = 3", "even"),
    ),
    # --- the gait library
    ("get-0.5", lambda e: e.lib.get(0.5, "up"), GaitLibraryError, has("0.5", "0.2")),
    ("get-nan", lambda e: e.lib.get(np.nan), GaitLibraryError, has(NAN, FINITE)),
    ("get-string", lambda e: e.lib.get("abc"), GaitLibraryError, has("'abc'", "number")),
    ("get-None", lambda e: e.lib.get(None), GaitLibraryError, has("None", "number")),
    (
        "get-sideways",
        lambda e: e.lib.get(0.05, "sideways"),
        GaitLibraryError,
        has("'sideways'", "up", "down"),
    ),
    ("get-negative-up", lambda e: e.lib.get(-0.05, "up"), GaitLibraryError, has("-0.05", "'up'")),
    (
        "get-flat-0.05",
        lambda e: e.lib.get(0.05, "flat"),
        GaitLibraryError,
        has("0.05", "flat", "height 0"),
    ),
    ("gait_at-0.5", lambda e: e.lib.gait_at(0.5), GaitLibraryError, has(r"0\.5", r"-0\.2.*0\.2")),
    ("gait_at-inf", lambda e: e.lib.gait_at(np.inf), GaitLibraryError, has("inf", FINITE)),
    (
        "transition-0.5",
        lambda e: e.lib.transition(0.05, 0.5),
        GaitLibraryError,
        has(r"0\.5", r"-0\.2.*0\.2"),
    ),
    (
        "transition-nan",
        lambda e: e.lib.transition(np.nan, 0.05),
        GaitLibraryError,
        has(NAN, FINITE),
    ),
    (
        "transition_from-shape",
        lambda e: e.lib.transition_from(np.zeros(3), 0.05, 0.1),
        StateError,
        has(r"\(14,\)"),
    ),
    (
        "transition_from-nan",
        lambda e: e.lib.transition_from(_nan_at(e.x0, 2), 0.05, 0.1),
        StateError,
        has(NAN, FINITE),
    ),
    (
        "transition_from-shift",
        lambda e: e.lib.transition_from(e.x0, 0.05, 0.1, shift=np.nan),
        StateError,
        has("shift", NAN),
    ),
    (
        "reveal-negative",
        lambda e: e.lib.reveal(0.05, 0.1, -1.0),
        ConfigError,
        has("-1", r"preview in \["),
    ),
    (
        "reveal-nan",
        lambda e: e.lib.reveal(0.05, 0.1, np.nan),
        ConfigError,
        has(NAN, r"preview in \["),
    ),
    (
        "reveal-string",
        lambda e: e.lib.reveal(0.05, 0.1, "abc"),
        ConfigError,
        has("'abc'", r"preview"),
    ),
    (
        "reveal-whole-step",
        lambda e: e.lib.reveal(0.05, 0.1, 10.0),
        ConfigError,
        has("10", r"preview in \["),
    ),
    (
        "reveal-start-shape",
        lambda e: e.lib.reveal(0.05, 0.1, 0.3, start=np.zeros(3)),
        StateError,
        has(r"\(14,\)"),
    ),
    (
        "load-no-index",
        lambda e: GaitLibrary.load(e.file("no_index_lib")),
        GaitLibraryError,
        has("no_index_lib", "index.json"),
    ),
    (
        "load-a-file",
        lambda e: GaitLibrary.load(e.file("file")),
        GaitLibraryError,
        has("file", "index.json"),
    ),
    (
        "load-bad-index",
        lambda e: GaitLibrary.load(e.file("bad_index_lib")),
        FiveLinkError,
        has("bad_index_lib", "index.json"),
    ),
    (
        "load-empty-index",
        lambda e: GaitLibrary.load(e.file("empty_index_lib")),
        FiveLinkError,
        has("empty_index_lib", "index.json"),
    ),
    (
        "load-missing-gait",
        lambda e: GaitLibrary.load(e.file("missing_gait_lib")),
        StorageError,
        has("flat.npz"),
    ),
    (
        "load-truncated-gait",
        lambda e: GaitLibrary.load(e.file("truncated_gait_lib")),
        StorageError,
        has("flat.npz", "cannot be read"),
    ),
    (
        "load_gait-empty",
        lambda e: load_gait(e.file("empty.urdf")),
        StorageError,
        has("empty.urdf", "cannot be read"),
    ),
    ("load_gait-missing", lambda e: load_gait(e.tmp / "nope.npz"), StorageError, has("nope.npz")),
    # --- the staircase
    ("stairs-no-steps", lambda e: Staircase.from_rises([]), StateError, has("at least one step")),
    (
        "stairs-nan-rise",
        lambda e: Staircase.from_rises([np.nan]),
        StateError,
        has("rise", NAN, FINITE),
    ),
    ("stairs-text-rises", lambda e: Staircase.from_rises("ab"), StateError, has("'a'", FINITE)),
    (
        "stairs-negative-tread",
        lambda e: Staircase.from_rises([0.1], tread=-0.3),
        StateError,
        has("tread", "-0.3", "> 0"),
    ),
    (
        "stairs-tread-count",
        lambda e: Staircase.from_rises([0.1, 0.1], tread=[0.3] * 3),
        StateError,
        has("tread", "2 rises"),
    ),
    (
        "stairs-short-tread",
        lambda e: Staircase.from_rises([0.1], tread=0.01),
        StateError,
        has("0.01", "setback"),
    ),
    (
        "stairs-negative-setback",
        lambda e: Staircase.from_rises([0.1], nose_setback=-0.1),
        StateError,
        has("nose_setback", "-0.1", ">= 0"),
    ),
    (
        "stairs-one-number-step",
        lambda e: Staircase(steps=((0.1,),)),
        StateError,
        has(r"\(0.1,\)", "rise", "tread"),
    ),
    ("stairs-steps-number", lambda e: Staircase(steps=5), StateError, has("5", "rise", "tread")),
    ("stairs-rise-index", lambda e: e.stairs.rise(-1), StateError, has("-1", "0, 1")),
    ("stairs-riser-past-end", lambda e: e.stairs.riser_x(5), StateError, has("5", "0 to 1")),
    ("stairs-fraction-index", lambda e: e.stairs.rise(1.5), StateError, has("1.5")),
    (
        "stairs-boxes-zero",
        lambda e: e.stairs.boxes(behind_length=0.0),
        StateError,
        has("behind_length", "> 0"),
    ),
    ("stairs-surface-text", lambda e: e.stairs.surface("abc"), StateError, has("'abc'")),
    (
        "stairs-risers-nan",
        lambda e: e.stairs.risers_between(np.nan, 1.0),
        StateError,
        has(NAN, FINITE),
    ),
    # --- the hybrid plant
    ("plant-dt-zero", lambda e: HybridPlant(e.walker, 0.0), StateError, has("dt", r"\b0", "> 0")),
    ("plant-dt-nan", lambda e: HybridPlant(e.walker, np.nan), StateError, has("dt", NAN, FINITE)),
    ("plant-substeps-zero", lambda e: _plant(e, substeps=0), StateError, has("substeps", ">= 1")),
    (
        "plant-substeps-fraction",
        lambda e: _plant(e, substeps=2.5),
        StateError,
        has("substeps", "2.5"),
    ),
    (
        "plant-bounds-crossed",
        lambda e: _plant(e, u_min=5.0, u_max=-5.0),
        StateError,
        has("u_min", "u_max"),
    ),
    ("plant-bounds-shape", lambda e: _plant(e, u_min=[1.0, 2.0]), StateError, has("u_min", "4")),
    (
        "plant-noise-negative",
        lambda e: _plant(e, input_noise=-1.0),
        StateError,
        has("input_noise", "-1", ">= 0"),
    ),
    (
        "plant-mass-negative",
        lambda e: _plant(e, mass_scale=-1.0),
        FiveLinkError,
        has("mass_scale", "-1", "> 0"),
    ),
    (
        "plant-mass-text",
        lambda e: _plant(e, mass_scale="abc"),
        FiveLinkError,
        has("mass_scale", "'?abc'?"),
    ),
    (
        "plant-staircase-text",
        lambda e: HybridPlant(e.walker, 0.005, "abc"),
        FiveLinkError,
        has("staircase", "'abc'"),
    ),
    ("plant-limits-text", lambda e: _plant(e, limits="abc"), FiveLinkError, has("limits", "'abc'")),
    (
        "plant-toe-nan",
        lambda e: _plant(e, stance_toe=(np.nan, 0.0)),
        StateError,
        has("stance_toe", NAN),
    ),
    (
        "plant-step-index",
        lambda e: _plant(e, step_index=-1),
        StateError,
        has("step_index", "-1", ">= 0"),
    ),
    (
        "plant-step-state",
        lambda e: _plant(e).step(np.zeros(3), np.zeros(4)),
        StateError,
        has(r"\(3,\)", "14"),
    ),
    (
        "plant-step-input",
        lambda e: _plant(e).step(e.x0, np.zeros(2)),
        StateError,
        has(r"\(2,\)", "4"),
    ),
    (
        "plant-applied-input",
        lambda e: _plant(e).applied_input([1.0, 2.0]),
        StateError,
        has(r"\(2,\)", "4"),
    ),
    # --- input-output linearization
    ("io-gait-text", lambda e: IOController(e.walker, "gait"), ConfigError, has("gait", "str")),
    ("io-walker-text", lambda e: IOController("walker", e.gait), ConfigError, has("walker", "str")),
    (
        "io-Kp-negative",
        lambda e: IOController(e.walker, e.gait, Kp=-1.0),
        ConfigError,
        has("Kp", "-1", "> 0"),
    ),
    (
        "io-Kd-nan",
        lambda e: IOController(e.walker, e.gait, Kd=np.nan),
        ConfigError,
        has("Kd", NAN, "> 0"),
    ),
    (
        "io-Kp-shape",
        lambda e: IOController(e.walker, e.gait, Kp=[1.0, 2.0]),
        ConfigError,
        has("Kp", r"\(2,\)", r"\(4,\)"),
    ),
    (
        "io-torque-limit",
        lambda e: IOController(e.walker, e.gait, torque_limit=0.0),
        ConfigError,
        has("torque_limit", "> 0"),
    ),
    ("io-dt", lambda e: IOController(e.walker, e.gait, dt=0.0), ConfigError, has("dt", "> 0")),
    (
        "io-step-shape",
        lambda e: IOController(e.walker, e.gait).step(np.zeros(3)),
        StateError,
        has(r"\(3,\)", "14"),
    ),
    (
        "io-step-k",
        lambda e: IOController(e.walker, e.gait).step(e.x0, -1),
        StateError,
        has("-1", ">= 0"),
    ),
    (
        "io-step-k-text",
        lambda e: IOController(e.walker, e.gait).step(e.x0, "abc"),
        StateError,
        has("'abc'"),
    ),
    # --- ClimbConfig.check
    (
        "climb-no-rises",
        lambda e: ClimbConfig(rises=()).check(),
        ConfigError,
        has("at least one step"),
    ),
    ("climb-rise-0.5", lambda e: ClimbConfig(rises=(0.5,)).check(), ConfigError, has("0.5", "0.2")),
    (
        "climb-rise-nan",
        lambda e: ClimbConfig(rises=(np.nan,)).check(),
        ConfigError,
        has(NAN, "0.2"),
    ),
    (
        "climb-rises-text",
        lambda e: ClimbConfig(rises="0.1,0.1").check(),
        ConfigError,
        has("0.1,0.1", "rises"),
    ),
    (
        "climb-1001-steps",
        lambda e: ClimbConfig(rises=(0.1,) * 1001).check(),
        ConfigError,
        has("1001", "1000"),
    ),
    (
        "climb-N-zero",
        lambda e: ClimbConfig(N=0).check(),
        ConfigError,
        has("N", r"\b0\b", r"\[1, 1000\]"),
    ),
    ("climb-N-fraction", lambda e: ClimbConfig(N=1.5).check(), ConfigError, has("1.5", "integer")),
    ("climb-N-text", lambda e: ClimbConfig(N="20").check(), ConfigError, has("'20'", "integer")),
    (
        "climb-cone-margin-negative",
        lambda e: ClimbConfig(cone_torque_margin=-0.1).check(),
        ConfigError,
        has("cone_torque_margin", "-0.1", ">= 0"),
    ),
    (
        "climb-swing-x-ratio-nan",
        lambda e: ClimbConfig(swing_foot_x_ratio=float("nan")).check(),
        ConfigError,
        has("swing_foot_x_ratio", "nan", ">= 0"),
    ),
    (
        "climb-held-torque-text",
        lambda e: ClimbConfig(held_torque="yes").check(),
        ConfigError,
        has("held_torque", "'yes'", "None, True or False"),
    ),
    *(
        (
            f"climb-landing-window-{label}",
            lambda e, window=window: ClimbConfig(reveal_landing_window=window).check(),
            ConfigError,
            has("reveal_landing_window", shown, "0.075"),
        )
        for label, window, shown in (("too-wide", 0.1, "0.1"), ("nan", float("nan"), "nan"))
    ),
    (
        "nmpc-path-end-rows-past-the-path",
        lambda e: tracking(**ONE_ROW_PATH, path_end_rows=2),
        ConfigurationError,
        has("path_end_rows", r"\b2\b", "1 rows"),
    ),
    (
        "nmpc-path-end-rows-regulator",
        lambda e: regulator(**ONE_ROW_PATH, path_end_rows=1),
        ConfigurationError,
        has("path_end_rows", "regulator", "valid: 0"),
    ),
    (
        "climb-seed-negative",
        lambda e: ClimbConfig(seed=-1).check(),
        ConfigError,
        has("seed", "-1", ">= 0"),
    ),
    (
        "climb-seed-fraction",
        lambda e: ClimbConfig(seed=1.5).check(),
        ConfigError,
        has("seed", "1.5"),
    ),
    (
        "climb-preview-negative",
        lambda e: ClimbConfig(preview_s=-1.0).check(),
        ConfigError,
        has("preview", "-1", "> 0"),
    ),
    (
        "climb-preview-nan",
        lambda e: ClimbConfig(preview_s=np.nan).check(),
        ConfigError,
        has("preview", NAN),
    ),
    (
        "climb-gain-2",
        lambda e: ClimbConfig(model_error_gain=2.0).check(),
        ConfigError,
        has("gain", r"\b2", r"\[0, 1\]"),
    ),
    (
        "climb-gain-text",
        lambda e: ClimbConfig(model_error_gain="abc").check(),
        ConfigError,
        has("gain", "'abc'", r"\[0, 1\]"),
    ),
    (
        "climb-backend",
        lambda e: ClimbConfig(backend="bogus").check(),
        ConfigError,
        has("'bogus'", "'rti'"),
    ),
    (
        "climb-swing-weight",
        lambda e: ClimbConfig(swing_foot_weight=-5.0).check(),
        ConfigError,
        has("swing_foot_weight", "-5", ">= 0"),
    ),
    (
        "climb-transition",
        lambda e: ClimbConfig(transition="jump").check(),
        ConfigError,
        has("'jump'", "'blend'"),
    ),
    (
        "climb-noise-nan",
        lambda e: ClimbConfig(torque_noise=np.nan).check(),
        ConfigError,
        has("noise", NAN, FINITE),
    ),
    (
        "climb-tread-zero",
        lambda e: ClimbConfig(tread=0.0).check(),
        ConfigError,
        has("tread", "> 0"),
    ),
    ("climb-dt-zero", lambda e: ClimbConfig(dt=0.0).check(), ConfigError, has("dt", "> 0")),
    (
        "climb-mass-zero",
        lambda e: ClimbConfig(mass_scale=0.0).check(),
        ConfigError,
        has("mass_scale", "> 0"),
    ),
    (
        "climb-extra-negative",
        lambda e: ClimbConfig(extra_samples=-1).check(),
        ConfigError,
        has("extra_samples", "-1"),
    ),
    (
        "climb-extra-huge",
        lambda e: ClimbConfig(extra_samples=10**6).check(),
        ConfigError,
        has("1000000", "10000"),
    ),
    (
        "climb-terminal-cost",
        lambda e: ClimbConfig(terminal_cost="x").check(),
        ConfigError,
        has("'x'", "'lqr'"),
    ),
    (
        "climb-failures-zero",
        lambda e: ClimbConfig(failures_in_row=0).check(),
        ConfigError,
        has("failures_in_row", ">= 1"),
    ),
    (
        "climb-start-0.5",
        lambda e: ClimbConfig(start_from=0.5).check(),
        ConfigError,
        has("0.5", "0.2"),
    ),
    # --- TrackConfig.check
    (
        "track-direction",
        lambda e: TrackConfig(direction="sideways").check(),
        ConfigError,
        has("'sideways'", "'up'"),
    ),
    ("track-N-zero", lambda e: TrackConfig(N=0).check(), ConfigError, has("N", r"\b0\b", ">= 1")),
    (
        "track-N-fraction",
        lambda e: TrackConfig(N=1.5).check(),
        ConfigError,
        has("N", "1.5", "integer"),
    ),
    ("track-N-5000", lambda e: TrackConfig(N=5000).check(), ConfigError, has("5000", "1000")),
    (
        "track-noise-nan",
        lambda e: TrackConfig(torque_noise=np.nan).check(),
        ConfigError,
        has("noise", NAN, ">= 0"),
    ),
    (
        "track-noise-text",
        lambda e: TrackConfig(torque_noise="abc").check(),
        ConfigError,
        has("noise", "'?abc'?"),
    ),
    (
        "track-torque-limit",
        lambda e: TrackConfig(torque_limit=-1.0).check(),
        ConfigError,
        has("torque limit", "-1", "> 0"),
    ),
    (
        "track-mass-nan",
        lambda e: TrackConfig(mass_scale=np.nan).check(),
        ConfigError,
        has("mass_scale", NAN, "> 0"),
    ),
    (
        "track-height-negative",
        lambda e: TrackConfig(height=-0.05).check(),
        ConfigError,
        has("-0.05", ">= 0"),
    ),
    (
        "track-height-nan",
        lambda e: TrackConfig(height=np.nan).check(),
        ConfigError,
        has("height", NAN, FINITE),
    ),
    (
        "track-recover",
        lambda e: TrackConfig(recover=True).check(),
        ConfigError,
        has("recover", "start_from"),
    ),
    (
        "track-friction-zero",
        lambda e: TrackConfig(ground_friction=0.0).check(),
        ConfigError,
        has("friction", "> 0"),
    ),
    (
        "track-swing-nan",
        lambda e: TrackConfig(swing_foot_weight=np.nan).check(),
        ConfigError,
        has("swing", NAN, ">= 0"),
    ),
    ("track-seed", lambda e: TrackConfig(seed=-1).check(), ConfigError, has("seed", "-1", ">= 0")),
    (
        "track-coordinates",
        lambda e: TrackConfig(coordinates="polar").check(),
        ConfigError,
        has("'polar'", "'stance'"),
    ),
    ("track-dt", lambda e: TrackConfig(dt=0.0).check(), ConfigError, has("dt", "> 0")),
    ("track-t_d", lambda e: TrackConfig(t_d=-1.0).check(), ConfigError, has("t_d", "-1", ">= 0")),
    (
        "track-weight",
        lambda e: TrackConfig(position_weight=-1.0).check(),
        ConfigError,
        has("position_weight", "-1", ">= 0"),
    ),
    (
        "track-backend",
        lambda e: TrackConfig(backend="bogus").check(),
        ConfigError,
        has("'bogus'", "'rti'"),
    ),
    # --- the cart-pole setting and the walker's regulation
    (
        "cartpole-example",
        lambda e: CartPoleSetting(example=3),
        ConfigError,
        has("example", "3", "1, 2"),
    ),
    (
        "cartpole-duration-negative",
        lambda e: CartPoleSetting(duration=-1.0),
        ConfigError,
        has("duration", "-1", "> 0"),
    ),
    (
        "cartpole-duration-nan",
        lambda e: CartPoleSetting(duration=np.nan),
        ConfigError,
        has("duration", NAN),
    ),
    (
        "cartpole-duration-huge",
        lambda e: CartPoleSetting(duration=1e9),
        ConfigError,
        has("duration", "3600"),
    ),
    (
        "cartpole-duration-tiny",
        lambda e: CartPoleSetting(duration=0.001),
        ConfigError,
        has("duration", "0.001", "0.005|sample"),
    ),
    (
        "cartpole-integrator",
        lambda e: CartPoleSetting(integrator="heun"),
        ConfigError,
        has("'heun'", "'rk4'"),
    ),
    ("cartpole-N", lambda e: CartPoleSetting(N=0), ConfigError, has("N", r"\b0\b", r"\[1, 1000\]")),
    (
        "cartpole-backend",
        lambda e: CartPoleSetting(backend="bogus"),
        ConfigError,
        has("'bogus'", "'rti'"),
    ),
    (
        "regulate-N",
        lambda e: (e.no_work(), regulate(N=0)),
        ConfigError,
        has("N", r"\b0\b", r"\[1, 1000\]"),
    ),
    (
        "regulate-terminal",
        lambda e: (e.no_work(), regulate(terminal="bogus")),
        ConfigError,
        has("'bogus'", "'lqr'"),
    ),
    (
        "regulate-duration",
        lambda e: (e.no_work(), regulate(duration=np.nan)),
        ConfigError,
        has("duration", NAN),
    ),
    (
        "regulate-height",
        lambda e: (e.no_work(), regulate(height=0.5)),
        GaitLibraryError,
        has("0.5", "0.2"),
    ),
    (
        "regulate-perturbation",
        lambda e: (e.no_work(), regulate(perturbation=100.0)),
        ConfigError,
        has("perturbation", "100"),
    ),
    # --- nmpc: the controllers' setup
    ("nmpc-unknown-option", lambda e: tracking(foo=1), ConfigurationError, has("foo", "valid")),
    ("nmpc-N-zero", lambda e: tracking(N=0), ConfigurationError, has("N", r"\b0\b", ">= 1")),
    ("nmpc-N-fraction", lambda e: tracking(N=2.5), ConfigurationError, has("N", "2.5", ">= 1")),
    ("nmpc-N-text", lambda e: tracking(N="abc"), ConfigurationError, has("N", "'?abc'?", ">= 1")),
    ("nmpc-N-None", lambda e: tracking(N=None), ConfigurationError, has("N", "None", ">= 1")),
    ("nmpc-dt-zero", lambda e: tracking(dt=0.0), ConfigurationError, has("dt", "> 0")),
    ("nmpc-dt-inf", lambda e: tracking(dt=np.inf), ConfigurationError, has("dt", "inf", FINITE)),
    (
        "nmpc-Q-shape",
        lambda e: tracking(Q=np.eye(3)),
        ConfigurationError,
        has("Q", r"\(3, 3\)", r"\(2, 2\)"),
    ),
    ("nmpc-Q-negative", lambda e: tracking(Q=-1.0), ConfigurationError, has("Q", "semidefinite")),
    (
        "nmpc-Q-nan",
        lambda e: tracking(Q=[np.nan, 1.0]),
        ConfigurationError,
        has("Q", "non-finite|nan"),
    ),
    (
        "nmpc-Q-asymmetric",
        lambda e: tracking(Q=[[1.0, 2.0], [0.0, 1.0]]),
        ConfigurationError,
        has("Q", "symmetric"),
    ),
    ("nmpc-R-text", lambda e: tracking(R="abc"), ConfigurationError, has("R", "'abc'")),
    (
        "nmpc-bounds-crossed",
        lambda e: tracking(x_min=[1.0, 1.0], x_max=[0.0, 0.0]),
        ConfigurationError,
        has("x_min", "x_max"),
    ),
    (
        "nmpc-bounds-size",
        lambda e: tracking(x_min=[0.0, 0.0, 0.0]),
        ConfigurationError,
        has("x_min", "3", "2"),
    ),
    ("nmpc-bounds-nan", lambda e: tracking(u_max=np.nan), ConfigurationError, has("u_max", NAN)),
    (
        "nmpc-backend",
        lambda e: tracking(backend="bogus"),
        ConfigurationError,
        has("'bogus'", "rti"),
    ),
    (
        "nmpc-solver-option",
        lambda e: tracking(solver_options={"bogus": 1}),
        ConfigurationError,
        has("bogus", "ipopt"),
    ),
    (
        "nmpc-integrator",
        lambda e: tracking(integrator="heun"),
        ConfigurationError,
        has("'heun'", "rk4"),
    ),
    ("nmpc-substeps", lambda e: tracking(substeps=0), ConfigurationError, has("substeps", ">= 1")),
    (
        "nmpc-slack-weight-nan",
        lambda e: tracking(slack_weight=np.nan),
        ConfigurationError,
        has("slack_weight", NAN),
    ),
    (
        "nmpc-f-lambda",
        lambda e: tracking(f=lambda x, u: x),
        ConfigurationError,
        has("f", "Function"),
    ),
    ("nmpc-nx-mismatch", lambda e: tracking(nx=3), ConfigurationError, has("f", "3")),
    (
        "nmpc-x_ref-shape",
        lambda e: tracking(x_ref=np.zeros((3, 11))),
        ConfigurationError,
        has("x_ref", r"\(3, 11\)"),
    ),
    (
        "nmpc-u_ref-shape",
        lambda e: tracking(u_ref=np.zeros((1, 5))),
        ConfigurationError,
        has("u_ref", r"\(1, 5\)", r"\(1, 10\)"),
    ),
    (
        "nmpc-x_ref-nan",
        lambda e: tracking(x_ref=np.full((2, 11), np.nan)),
        ConfigurationError,
        has("reference", NAN),
    ),
    (
        "nmpc-terminal-cost",
        lambda e: tracking(terminal_cost="bogus"),
        ConfigurationError,
        has("terminal_cost", "'lqr'"),
    ),
    (
        "nmpc-terminal-matrix",
        lambda e: tracking(terminal_cost=np.eye(3)),
        ConfigurationError,
        has("terminal_cost", r"\(2, 2\)"),
    ),
    (
        "nmpc-terminal-constraint",
        lambda e: tracking(terminal_constraint="bogus"),
        ConfigurationError,
        has("'bogus'", "'equality'"),
    ),
    (
        "nmpc-terminal-tolerance-nan",
        lambda e: tracking(terminal_constraint=np.nan),
        ConfigurationError,
        has("terminal_constraint", NAN),
    ),
    (
        "nmpc-terminal-tolerance-negative",
        lambda e: tracking(terminal_constraint=-1.0),
        ConfigurationError,
        has("terminal_constraint", "-1"),
    ),
    (
        "nmpc-terminal-pair-shape",
        lambda e: tracking(terminal_constraint=([0.0] * 3, [0.0] * 3)),
        ConfigurationError,
        has("terminal_constraint", "3", "2"),
    ),
    (
        "nmpc-x_set-shape",
        lambda e: regulator(x_set=np.zeros(3)),
        ConfigurationError,
        has("x_set", r"\(3,\)|3", "2"),
    ),
    (
        "nmpc-x_set-nan",
        lambda e: regulator(x_set=[np.nan, 0.0]),
        ConfigurationError,
        has("x_set", NAN),
    ),
    ("nmpc-u_set-None", lambda e: regulator(u_set=None), ConfigurationError, has("u_set", "None")),
    # --- nmpc: a built controller, a plant and the closed loop
    ("nmpc-step-shape", lambda e: e.ctl.step(np.zeros(3)), ConfigurationError, has("3", "2")),
    ("nmpc-step-nan", lambda e: e.ctl.step([np.nan, 0.0]), NMPCError, has(NAN, FINITE)),
    (
        "nmpc-step-k",
        lambda e: e.ctl.step([0.0, 0.0], -1),
        ConfigurationError,
        has("k", "-1", ">= 0"),
    ),
    (
        "nmpc-step-k-text",
        lambda e: e.ctl.step([0.0, 0.0], "abc"),
        ConfigurationError,
        has("k", "'abc'"),
    ),
    (
        "nmpc-preview-shape",
        lambda e: e.ctl.set_preview(0, np.zeros(3)),
        ConfigurationError,
        has(r"\(3,\)|3", "2"),
    ),
    (
        "nmpc-disturbance-nan",
        lambda e: e.ctl.set_disturbance([np.nan, 0.0]),
        ConfigurationError,
        has("disturbance", NAN),
    ),
    (
        "nmpc-reference-short",
        lambda e: e.ctl.set_reference(np.zeros((2, 1)), np.zeros((1, 0))),
        ConfigurationError,
        has("x_ref", "T >= 1"),
    ),
    ("nmpc-plant-dt", lambda e: nmpc.Plant(F, 0.0), ConfigurationError, has("dt", "> 0")),
    (
        "nmpc-plant-method",
        lambda e: nmpc.Plant(F, 0.1, method="heun"),
        ConfigurationError,
        has("'heun'", "rk4"),
    ),
    (
        "nmpc-plant-noise-nan",
        lambda e: nmpc.Plant(F, 0.1, input_noise=np.nan),
        ConfigurationError,
        has("input_noise", NAN),
    ),
    (
        "nmpc-simulate-negative",
        lambda e: nmpc.simulate(e.ctl, nmpc.Plant(F, 0.1), [0.0, 0.0], -5),
        ConfigurationError,
        has("steps", "-5", ">= 0"),
    ),
    (
        "nmpc-simulate-text",
        lambda e: nmpc.simulate(e.ctl, nmpc.Plant(F, 0.1), [0.0, 0.0], "10"),
        ConfigurationError,
        has("steps", "'10'"),
    ),
    (
        "nmpc-simulate-x0",
        lambda e: nmpc.simulate(e.ctl, nmpc.Plant(F, 0.1), [0.0, 0.0, 0.0], 3),
        ConfigurationError,
        has("3", "2"),
    ),
    # --- runs, animation, figures
    (
        "load_run-missing",
        lambda e: load_run(e.file("missing_run.json")),
        StateError,
        has("missing_run", "not found"),
    ),
    (
        "load_run-not-json",
        lambda e: load_run(e.file("not_json_run.json")),
        StateError,
        has("not_json_run", "JSON"),
    ),
    (
        "load_run-version",
        lambda e: load_run(e.file("v2_run.json")),
        StateError,
        has("version 2", "version 1"),
    ),
    (
        "save_run-shape",
        lambda e: save_run(e.tmp / "r.json", e.t3, e.q3[:3], e.treads),
        StateError,
        has(r"\(3, 3\)", r"\(7, 3\)"),
    ),
    (
        "save_run-nan",
        lambda e: save_run(e.tmp / "r.json", [0.0, np.nan, 0.2], e.q3, e.treads),
        StateError,
        has(r"t\[1\]", NAN, FINITE),
    ),
    (
        "trajectory-backwards",
        lambda e: check_trajectory([0.0, 0.2, 0.1], e.q3),
        StateError,
        has("decreases", "0.1"),
    ),
    (
        "trajectory-transposed",
        lambda e: check_trajectory(e.t3, e.q3.T[:, :7]),
        StateError,
        has(r"\(3, 7\)", r"\(7, 3\)"),
    ),
    (
        "stairs-reversed-tread",
        lambda e: check_stairs([(0.0, -1.0, 0.0)]),
        StateError,
        has("x_end", "x_start"),
    ),
    (
        "stairs-two-numbers",
        lambda e: check_stairs([(0.0, 1.0)]),
        StateError,
        has(r"\(0.0, 1.0\)", "z_top"),
    ),
    (
        "html-nan",
        lambda e: write_html(
            e.walker, e.t3, np.where(np.eye(7, 3) > 0, np.nan, e.q3), e.treads, e.tmp / "a.html"
        ),
        StateError,
        has(NAN, FINITE),
    ),
    (
        "html-fps",
        lambda e: write_html(e.walker, e.t3, e.q3, e.treads, e.tmp / "a.html", fps=0.0),
        StateError,
        has("fps", "> 0"),
    ),
    (
        "html-camera",
        lambda e: write_html(e.walker, e.t3, e.q3, e.treads, e.tmp / "a.html", camera="bogus"),
        StateError,
        has("'bogus'", "auto"),
    ),
    (
        "html-parent-file",
        lambda e: write_html(e.walker, e.t3, e.q3, e.treads, e.file("file") + "/a.html"),
        OSError,
        has("file"),
    ),
    (
        "filmstrip-frames",
        lambda e: plot_filmstrip(e.walker, e.t3, e.q3, e.treads, e.tmp / "f.png", n_frames=0),
        StateError,
        has("n_frames", r"\b0", "positive"),
    ),
    (
        "filmstrip-format",
        lambda e: plot_filmstrip(e.walker, e.t3, e.q3, e.treads, e.tmp / "f.xyz"),
        StateError,
        has("xyz", "png"),
    ),
    # ten million stick figures: bounded, not drawn
    (
        "filmstrip-frames-huge",
        lambda e: (
            _no_drawing(e),
            plot_filmstrip(e.walker, e.t3, e.q3, e.treads, e.tmp / "f.png", n_frames=10**7),
        ),
        StateError,
        has("n_frames", "10000000"),
    ),
    # --- output paths, the cache folder, the C compiler
    (
        "check_output-folder",
        lambda e: check_output(e.tmp, "--json"),
        ConfigError,
        has("--json", "folder"),
    ),
    (
        "check_output-parent-file",
        lambda e: check_output(e.file("file") + "/x.json", "--json"),
        ConfigError,
        has("--json", "file", "folder"),
    ),
    (
        "cache-is-a-file",
        lambda e: (e.mp.setenv("FIVELINK_CACHE", e.file("file")), cache_dir()),
        CodegenError,
        has("file", "not a folder", "FIVELINK_CACHE"),
    ),
    ("cache-mode-777", _mode_777, CodegenError, has("open_cache", "777", "chmod 700")),
    # $CC names a compiler that does not exist: not silently replaced by gcc
    (
        "CC-missing",
        lambda e: (e.mp.setenv("CC", "/nonexistent/bin/cc"), find_compiler()),
        CodegenError,
        has("/nonexistent/bin/cc", "CC"),
    ),
]


@pytest.mark.parametrize(
    "call, expected, fragment", [pytest.param(c, x, f, id=i) for i, c, x, f in CASES]
)
def test_api_bad_input(call, expected, fragment, env):
    with pytest.raises(expected, match=fragment) as info:
        call(env)
    message = str(info.value).strip()
    assert message, "empty message"
    assert "\n" not in message, f"message is not one line: {message!r}"


def test_ids_are_unique():
    ids = [case[0] for case in CASES]
    assert len(ids) == len(set(ids))


def test_unusable_cache_keeps_steps_in_memory(env):
    """A cache folder that cannot be used: a warning, and no cache file (no error)."""
    from fivelink.gaits.storage import user_cache

    env.mp.setenv("FIVELINK_CACHE", env.file("file"))
    with pytest.warns(RuntimeWarning, match="not cached on disk"):
        assert user_cache("gaits", "x.npz") is None
