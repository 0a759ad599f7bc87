"""Bad input on the command line: every case is refused with exit code 2 and one line on
stderr ("fivelink <command>: error: ...") that names the bad value and, where there is
one, what would be valid; no traceback, nothing accepted silently, and no long work
(plant, controller, gait NLP, meshcat server) started before the refusal.

Each row of CASES is (argv, fragment): ``{name}`` in argv is a file made under tmp_path
by FILES[name] (URDFs, run files, gait library folders); ``fragment`` is a regex the
error line must match (``has(a, b, ...)``: every part, in any order).

The ``no_work`` fixture makes the constructors of HybridPlant, the receding-horizon
controllers and the gait NLPs, and the start of the meshcat server, raise
AssertionError("work started: ..."): a case whose error is only found after one of
them fails. No case here needs any of them to find its error: the gait library
lookups, the preview check of the climb's planner and the image format check of the
filmstrip all come before them (noted on the rows concerned).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fivelink.cli
import fivelink.gaits.collocation
import fivelink.plant.hybrid
import fivelink.viz.server
import nmpc.controller
from fivelink.robot.model import shipped_urdf

ROOT = Path(__file__).resolve().parents[1]


def has(*parts: str) -> str:
    """A regex that matches a line containing every part (regexes), in any order."""
    return "".join(f"(?=.*(?:{p}))" for p in parts)


# ------------------------------------------------------------------ files for the cases
def _urdf(old: str, new: str, count: int = 1):
    """The shipped walker URDF with ``old`` replaced by ``new`` (``count`` times)."""

    def make(path: Path) -> Path:
        text = shipped_urdf("five_link_walker.urdf").read_text()
        assert old in text, old
        path.write_text(text.replace(old, new, count))
        return path

    return make


def _text(content: str | bytes):
    def make(path: Path) -> Path:
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
        return path

    return make


def _valid_run() -> dict:
    from fivelink.cli.models import NOMINAL_Q

    q = np.repeat(NOMINAL_Q[:, None], 3, axis=1)
    return {
        "format": "fivelink-run",
        "version": 1,
        "labels": "physical",
        "q_names": ["x", "z", "pitch", "q1_right", "q2_right", "q1_left", "q2_left"],
        "t": [0.0, 0.1, 0.2],
        "q": q.tolist(),
        "stairs": [[-1.6, -0.1, 0.0], [-0.1, 0.5, 0.0], [0.5, 0.9, 0.1]],
    }


def _run(**changes):
    """A run file: the valid run with entries replaced (None: removed)."""

    def make(path: Path) -> Path:
        doc = _valid_run()
        for key, value in changes.items():
            if value is None:
                doc.pop(key)
            else:
                doc[key] = value(doc) if callable(value) else value
        path.write_text(json.dumps(doc))
        return path

    return make


def _library(index: str | None, files: dict[str, bytes] | None = None):
    """A gait library folder with this index.json text (None: none) and gait files."""

    def make(path: Path) -> Path:
        path.mkdir()
        if index is not None:
            (path / "index.json").write_text(index)
        for name, data in (files or {}).items():
            (path / name).write_bytes(data)
        return path

    return make


def _truncated_gait() -> bytes:
    return (ROOT / "fivelink" / "data" / "gaits" / "flat.npz").read_bytes()[:200]


def _folder(path: Path) -> Path:
    path.mkdir()
    return path


FILES = {
    # a regular file, to be used as the parent of an output path
    "file": _text("not a folder\n"),
    "folder": _folder,
    "missing.urdf": lambda path: path,
    "not_xml.urdf": _text("this is not XML at all\n"),
    "empty.urdf": _text(""),
    "sdf.urdf": _text("<sdf version='1.6'><model name='walker'/></sdf>\n"),
    "mass_heavy.urdf": _urdf('<mass value="12.0"/>', '<mass value="heavy"/>'),
    "mass_negative.urdf": _urdf('<mass value="12.0"/>', '<mass value="-5"/>'),
    "mass_nan.urdf": _urdf('<mass value="12.0"/>', '<mass value="nan"/>'),
    "mass_inf.urdf": _urdf('<mass value="12.0"/>', '<mass value="inf"/>'),
    "mass_zero.urdf": _urdf('<mass value="12.0"/>', '<mass value="0"/>'),
    "no_mass.urdf": _urdf('<mass value="12.0"/>', ""),
    "inertia_negative.urdf": _urdf('iyy="1.33"', 'iyy="-1.33"'),
    "inertia_text.urdf": _urdf('iyy="1.33"', 'iyy="big"'),
    "inertia_no_izz.urdf": _urdf('iyy="1.33" iyz="0" izz="0"', 'iyy="1.33" iyz="0"'),
    "inertia_triangle.urdf": _urdf(
        'ixx="0" ixy="0" ixz="0" iyy="1.33" iyz="0" izz="0"',
        'ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="5"',
    ),
    "com_text.urdf": _urdf('<origin xyz="0 0 0.24" rpy="0 0 0"/>', '<origin xyz="0 0 up"/>'),
    "joint_floating.urdf": _urdf(
        '<joint name="base_pitch" type="revolute">', '<joint name="base_pitch" type="floating">'
    ),
    "joint_planar.urdf": _urdf(
        '<joint name="q1_right" type="revolute">', '<joint name="q1_right" type="planar">'
    ),
    "joint_continuous.urdf": _urdf(
        '<joint name="q2_left" type="revolute">', '<joint name="q2_left" type="continuous">'
    ),
    "joint_renamed.urdf": _urdf('<joint name="q1_right"', '<joint name="hip_r"'),
    "no_transmission.urdf": _urdf(
        '<joint name="q2_left"><hardwareInterface>', '<joint name="knee_l"><hardwareInterface>'
    ),
    "gear_text.urdf": _urdf(
        "<mechanicalReduction>50</mechanicalReduction>",
        "<mechanicalReduction>fast</mechanicalReduction>",
    ),
    "gear_nan.urdf": _urdf(
        "<mechanicalReduction>50</mechanicalReduction>",
        "<mechanicalReduction>nan</mechanicalReduction>",
    ),
    "gear_zero.urdf": _urdf(
        "<mechanicalReduction>50</mechanicalReduction>",
        "<mechanicalReduction>0</mechanicalReduction>",
    ),
    "rotor_negative.urdf": _urdf(
        "<rotorInertia>3.32e-4</rotorInertia>", "<rotorInertia>-1</rotorInertia>"
    ),
    "run.json": _run(),
    "missing_run.json": lambda path: path,
    "not_json_run.json": _text("{ this is not JSON"),
    "empty_run.json": _text(""),
    "binary_run.json": _text(b"\x89PNG\r\n\x1a\n\xff\xfe\x00"),
    "list_run.json": _text("[1, 2, 3]"),
    "no_q_run.json": _run(q=None),
    "v2_run.json": _run(version=2),
    "stance_labels_run.json": _run(labels="stance"),
    "names_run.json": _run(q_names=["a", "b", "c", "d", "e", "f", "g"]),
    "shape_run.json": _run(q=lambda d: d["q"][:3]),
    "nan_run.json": _run(q=lambda d: [[float("nan")] * 3] + d["q"][1:]),
    "backwards_run.json": _run(t=[0.0, 0.2, 0.1]),
    "overlap_run.json": _run(stairs=[[0.0, 1.0, 0.0], [0.5, 1.5, 0.1]]),
    "reversed_tread_run.json": _run(stairs=[[1.0, 0.0, 0.0]]),
    "no_index_lib": _library(None),
    "bad_index_lib": _library("{ not JSON"),
    "empty_index_lib": _library("{}"),
    "missing_gait_lib": _library(json.dumps({"gaits": [{"file": "flat.npz", "height": 0.0}]})),
    "truncated_gait_lib": _library(
        json.dumps({"gaits": [{"file": "flat.npz", "height": 0.0}]}),
        {"flat.npz": _truncated_gait()},
    ),
}


class _Files(dict):
    """{name} in an argv: the file FILES[name] made under tmp_path on first use."""

    def __init__(self, tmp_path: Path):
        super().__init__(tmp=str(tmp_path))
        self.tmp_path = tmp_path

    def __missing__(self, name: str) -> str:
        self[name] = str(FILES[name](self.tmp_path / name))
        return self[name]


def _argv(argv: list[str], files: _Files) -> list[str]:
    return [re.sub(r"\{([^{}]+)\}", lambda m: files[m.group(1)], arg) for arg in argv]


# ------------------------------------------------------------------ fixtures
def _refuse(what: str):
    def refused(*args, **kwargs):
        raise AssertionError(f"work started: {what}")

    return refused


@pytest.fixture
def no_work(monkeypatch, tmp_path):
    """Long work refused; the current folder and the cache under tmp_path."""
    monkeypatch.setattr(fivelink.plant.hybrid.HybridPlant, "__init__", _refuse("HybridPlant"))
    monkeypatch.setattr(nmpc.controller._RecedingHorizon, "__init__", _refuse("NMPC controller"))
    monkeypatch.setattr(fivelink.gaits.collocation.StepNLP, "__init__", _refuse("gait NLP"))
    monkeypatch.setattr(fivelink.viz.server, "_start_server", _refuse("meshcat server"))
    monkeypatch.setenv("FIVELINK_CACHE", str(tmp_path / "cache"))
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)


def run_cli(argv: list[str], capfd) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``fivelink argv`` in this process; stderr at the
    file descriptor, so that what a C++ library prints there (Pinocchio's URDF parser)
    counts too."""
    try:
        code = fivelink.cli.main(argv)
    except SystemExit as exit_:
        code = exit_.code
    out, err = capfd.readouterr()
    return code, out, err


_WARNING = re.compile(r"^\S.*:\d+: \w*Warning: ")


def error_lines(err: str) -> list[str]:
    """The non-empty lines of stderr, Python warnings (and their source lines) left out."""
    lines, skip_source = [], False
    for line in err.splitlines():
        if _WARNING.match(line):
            skip_source = True
            continue
        if skip_source and line.startswith(" "):
            skip_source = False
            continue
        skip_source = False
        if line.strip():
            lines.append(line)
    return lines


# ------------------------------------------------------------------ the cases
INT = r"integer"
NUM = r"number"
FINITE = r"finite"

CASES = [
    # --- the command line itself
    ([], "command"),
    (["fly"], has("'fly'", "climb")),
    (["track", "--bogus"], has("--bogus")),
    (["track", "--N"], has("--N", "argument")),
    (["bench", "5"], has("'?5'?")),
    (["gaits"], has("gaits_command|build|list")),
    (["gaits", "fly"], has("'fly'", "build")),
    # --- info: the walker URDF and the JSON output
    (["info", "--urdf", "{missing.urdf}"], has("missing.urdf", "not found")),
    (["info", "--urdf", "{folder}"], has("folder", "not found|not a file|folder")),
    (["info", "--urdf", "{not_xml.urdf}"], has("not_xml.urdf", "malformed|XML")),
    (["info", "--urdf", "{empty.urdf}"], has("empty.urdf", "malformed|empty|XML")),
    (["info", "--urdf", "{sdf.urdf}"], has("<sdf>", "<robot>")),
    (["info", "--urdf", "{mass_heavy.urdf}"], has("torso", "heavy", FINITE)),
    (["info", "--urdf", "{mass_negative.urdf}"], has("torso", "-5", "> 0")),
    (["info", "--urdf", "{mass_nan.urdf}"], has("torso", "nan", FINITE)),
    (["info", "--urdf", "{mass_inf.urdf}"], has("torso", "inf", FINITE)),
    (["info", "--urdf", "{mass_zero.urdf}"], has("torso", r"mass\D*0\b", "> 0")),
    (["info", "--urdf", "{no_mass.urdf}"], has("torso", "mass")),
    (["info", "--urdf", "{inertia_negative.urdf}"], has("torso", "-1.33", "semidefinite|>= 0")),
    (["info", "--urdf", "{inertia_text.urdf}"], has("torso", "big", FINITE)),
    (["info", "--urdf", "{inertia_no_izz.urdf}"], has("torso", "izz")),
    (["info", "--urdf", "{inertia_triangle.urdf}"], has("torso", "triangle", r"\b5\b")),
    (["info", "--urdf", "{com_text.urdf}"], has("torso", "'?0 0 up'?|up", FINITE + "|" + NUM)),
    (["info", "--urdf", "{joint_floating.urdf}"], has("base_pitch", "floating", "revolute")),
    (["info", "--urdf", "{joint_planar.urdf}"], has("q1_right", "planar", "revolute")),
    (["info", "--urdf", "{joint_continuous.urdf}"], has("continuous", "revolute")),
    (["info", "--urdf", "{joint_renamed.urdf}"], has("q1_right", "hip_r")),
    (["info", "--urdf", "{no_transmission.urdf}"], has("q2_left", "transmission")),
    (["info", "--urdf", "{gear_text.urdf}"], has("fast", "mechanicalReduction", NUM)),
    (["info", "--urdf", "{gear_nan.urdf}"], has("nan", "mechanicalReduction", FINITE)),
    (["info", "--urdf", "{gear_zero.urdf}"], has("mechanicalReduction", r"\b0\b", "> 0|!= 0")),
    (["info", "--urdf", "{rotor_negative.urdf}"], has("rotorInertia", "-1", ">= 0")),
    (["info", "--json", "{tmp}"], has("--json", "folder")),
    (["info", "--json", "{file}/info.json"], has("--json", "file", "folder")),
    # --- cartpole
    (["cartpole", "--example", "3"], has("--example", "'?3'?", "1, 2")),
    (["cartpole", "--example", "one"], has("--example", "one")),
    (["cartpole", "--mode", "fly"], has("--mode", "fly", "regulate", "track")),
    (["cartpole", "--integrator", "heun"], has("--integrator", "heun", "rk4", "euler")),
    (["cartpole", "--solver", "bogus"], has("--solver", "bogus", "rti", "ipopt")),
    (["cartpole", "--N", "0"], has("--N", r"\b0\b", ">= 1")),
    (["cartpole", "--N", "-5"], has("--N", "-5", ">= 1")),
    (["cartpole", "--N", "2.5"], has("--N", "2.5", INT)),
    (["cartpole", "--N", "100000"], has("100000", "1000")),
    (["cartpole", "--duration", "-1"], has("duration", "-1", "> 0")),
    (["cartpole", "--duration", "0"], has("duration", r"\b0", "> 0")),
    (["cartpole", "--duration", "nan"], has("--duration", "nan", FINITE)),
    (["cartpole", "--duration", "inf"], has("--duration", "inf", FINITE)),
    (["cartpole", "--duration", "abc"], has("--duration", "abc", NUM)),
    (["cartpole", "--duration", "1e9"], has("duration", r"1e\+?0*9|1000000000", "3600")),
    # shorter than one 5 ms sample: no step would be simulated
    (["cartpole", "--duration", "0.001"], has("duration", "0.001", "0.005|sample")),
    (["cartpole", "--plot", "{tmp}"], has("--plot", "folder")),
    (["cartpole", "--json", "{file}/cp.json"], has("--json", "file", "folder")),
    # the image format is known from the name: refused before the run, not after it
    (["cartpole", "--plot", "{tmp}/cp.xyz"], has("xyz", "png")),
    # --- track (one step of TT-NMPC)
    # the stair rise is found out by the gait library lookup, before the controller
    (["track", "--height", "0.5"], has("0.5", "0.2")),
    (["track", "--height", "-0.05"], has("-0.05", ">= 0|direction")),
    (["track", "--height", "nan"], has("--height", "nan", FINITE)),
    (["track", "--direction", "sideways"], has("--direction", "sideways", "up", "down")),
    # a start gait outside the library: it must not wait until the controller is built
    (["track", "--start-from", "0.5"], has("0.5", "0.2")),
    (["track", "--start-from", "-0.05"], has("start.from", "-0.05", ">= 0")),
    (["track", "--recover"], has("recover", "start.from")),
    (["track", "--N", "0"], has("--N", r"\b0\b", ">= 1")),
    (["track", "--N", "1001"], has("1001", "1000")),
    (["track", "--N", "ten"], has("--N", "ten", INT)),
    (["track", "--mass-scale", "0"], has("mass.scale", r"\b0", "> 0")),
    (["track", "--mass-scale", "-1"], has("mass.scale", "-1", "> 0")),
    (["track", "--mass-scale", "nan"], has("--mass-scale", "nan", FINITE)),
    (["track", "--input-scale", "0"], has("input.scale", r"\b0", "> 0")),
    (["track", "--torque-noise", "-1"], has("torque.noise", "-1", ">= 0")),
    (["track", "--seed", "-1"], has("--seed", "-1", ">= 0")),
    (["track", "--seed", "abc"], has("--seed", "abc", INT)),
    (["track", "--torque-limit", "0"], has("torque.limit", r"\b0", "> 0")),
    (["track", "--torque-limit", "-2"], has("torque.limit", "-2", "> 0")),
    (["track", "--ground-friction", "0"], has("friction", r"\b0", "> 0")),
    (["track", "--ground-friction", "-0.5"], has("friction", "-0.5", "> 0")),
    (["track", "--swing-foot-weight", "-5"], has("swing.foot.weight", "-5", ">= 0")),
    (["track", "--solver", "bogus"], has("--solver", "bogus", "rti")),
    (["track", "--json", "{tmp}"], has("--json", "folder")),
    (["track", "--plot", "{file}/track.png"], has("--plot", "file", "folder")),
    (["track", "--plot", "{tmp}/track.xyz"], has("xyz", "png")),
    # --- the tables and experiments (each runs several tracked steps)
    (["table2", "--N", "0"], has("--N", r"\b0\b", ">= 1")),
    (["table2", "--mass-scale", "0"], has("mass.scale", r"\b0", "> 0")),
    (["table2", "--plot", "{tmp}"], has("--plot", "folder")),
    # table3 sets N = 10, 30, 50, 100 itself: it has no --N to be ignored
    (["table3", "--N", "5000"], has("unrecognized arguments", "--N")),
    # table4 sets the swing-foot weight itself: a negative one must not pass unnoticed
    (["table4", "--swing-foot-weight", "-5"], has("swing.foot.weight", "-5", ">= 0")),
    (["robustness", "--torque-noise", "-1"], has("torque.noise", "-1", ">= 0")),
    (["robustness", "--json", "{file}/r.json"], has("--json", "file", "folder")),
    (["noise", "--sigmas", "-0.5"], has("-0.5", ">= 0")),
    # the bad sigma comes second: it must be refused before the first one is run
    (["noise", "--sigmas", "0.1", "-0.5"], has("-0.5", ">= 0")),
    (["noise", "--sigmas", "nan"], has("--sigmas", "nan", FINITE)),
    (["noise", "--sigmas"], has("--sigmas", "argument")),
    (["noise", "--seeds", "0"], has("--seeds", r"\b0\b", ">= 1")),
    # 4 x 1,000,000 tracked steps: bounded with a clear error
    (["noise", "--seeds", "1000000"], has("--seeds|seeds", "1000000")),
    (["compare-io", "--torque-limit", "0"], has("torque.limit", r"\b0", "> 0")),
    (["compare-io", "--height", "0.5"], has("0.5", "0.2")),
    (["compare-io", "--direction", "sideways"], has("--direction", "sideways", "up")),
    # --- regulate
    (["regulate", "--N", "0"], has("--N", r"\b0\b", ">= 1")),
    (["regulate", "--N", "5000"], has("5000", "1000")),
    (["regulate", "--duration", "0"], has("duration", r"\b0", "> 0")),
    (["regulate", "--duration", "-5"], has("duration", "-5", "> 0")),
    (["regulate", "--duration", "1e9"], has("duration", r"1e\+?0*9|1000000000", "3600")),
    (["regulate", "--duration", "0.001"], has("duration", "0.001", "0.005|sample")),
    (["regulate", "--perturbation", "nan"], has("--perturbation", "nan", FINITE)),
    # 100 rad on every joint: far outside the state bounds the controller keeps
    (["regulate", "--perturbation", "100"], has("perturbation", "100")),
    (["regulate", "--terminal-cost", "bogus"], has("--terminal-cost", "bogus", "lqr", "none")),
    (["regulate", "--height", "0.5"], has("0.5", "0.2")),
    (["regulate", "--height", "-0.05"], has("-0.05", "up")),
    (["regulate", "--direction", "x"], has("--direction", "'x'", "up")),
    (["regulate", "--plot", "{tmp}"], has("--plot", "folder")),
    # --- climb: the staircase
    (["climb", "--staircase", ""], has("--staircase", "''", "0.1,0.1")),
    (["climb", "--staircase", " , "], has("--staircase", "' , '", "0.1,0.1")),
    (["climb", "--staircase", "a,b"], has("--staircase", "'a,b'", "0.1,0.1")),
    (["climb", "--staircase", "0.1;0.2"], has("--staircase", "0.1;0.2")),
    (["climb", "--staircase", "0.5"], has("0.5", "0.2")),
    (["climb", "--staircase", "nan"], has("nan", "0.2")),
    (["climb", "--staircase", "0.1,inf"], has("inf", "0.2")),
    (["climb", "--steps", "0"], has("--steps", r"\b0\b", ">= 1")),
    (["climb", "--steps", "-3"], has("--steps", "-3", ">= 1")),
    (["climb", "--steps", "1000000"], has("1000000", "1000")),
    (["climb", "--staircase", "0.1", "--steps", "1001"], has("1001", "1000")),
    (["climb", "--random", "0"], has("--random", r"\b0\b", ">= 1")),
    (["climb", "--random", "1000000"], has("1000000", "1000")),
    (["climb", "--random", "3", "--rise-max", "0.5"], has("--rise-max", "0.5", "0.2")),
    (["climb", "--random", "3", "--rise-max", "0"], has("--rise-max", r"\b0", "0.2")),
    (["climb", "--random", "3", "--rise-max", "-0.1"], has("--rise-max", "-0.1", "0.2")),
    (["climb", "--random", "3", "--rise-max", "nan"], has("--rise-max", "nan", FINITE)),
    # two staircases at once: one of them would be dropped without a word
    (["climb", "--random", "3", "--staircase", "0.1,0.1"], has("--random", "--staircase")),
    (["climb", "--random", "3", "--steps", "5"], has("--random", "--steps")),
    # --rise-max is only read with --random: an out-of-range one is still wrong
    (["climb", "--rise-max", "0.5"], has("--rise-max", "0.5")),
    # --- climb: the preview and the controller
    (["climb", "--preview", "-1"], has("preview", "-1", "> 0")),
    (["climb", "--preview", "0"], has("preview", r"\b0", "> 0")),
    # found by the planner's preview check, which comes before the plant is built
    (["climb", "--preview", "1e-6"], has("1e-06|1e-6", r"preview in \[")),
    (["climb", "--preview", "nan"], has("--preview", "nan", FINITE)),
    (["climb", "--N", "0"], has("--N", r"\b0\b", ">= 1")),
    (["climb", "--N", "5000"], has("5000", "1000")),
    (["climb", "--seed", "-1"], has("--seed", "-1", ">= 0")),
    (["climb", "--seed", "1.5"], has("--seed", "1.5", INT)),
    (["climb", "--torque-noise", "-1"], has("torque.noise", "-1", ">= 0")),
    (["climb", "--mass-scale", "0"], has("mass.scale", r"\b0", "> 0")),
    (["climb", "--mass-scale", "nan"], has("--mass-scale", "nan", FINITE)),
    (["climb", "--swing-foot-weight", "-5"], has("swing.foot.weight", "-5", ">= 0")),
    (["climb", "--model-error-gain", "2"], has("model.error.gain", r"\b2", r"\[0, 1\]")),
    (["climb", "--model-error-gain", "-0.1"], has("model.error.gain", "-0.1", r"\[0, 1\]")),
    (["climb", "--solver", "bogus"], has("--solver", "bogus", "rti")),
    # --- climb: the outputs, checked before the climb
    (["climb", "--json", "{tmp}"], has("--json", "folder")),
    (["climb", "--json", "{file}/climb.json"], has("--json", "file", "folder")),
    (["climb", "--html", "{file}/climb.html"], has("--html", "file", "folder")),
    (["climb", "--html", "{tmp}"], has("--html", "folder")),
    (["climb", "--run", "{tmp}"], has("--run", "folder")),
    (["climb", "--png", "{tmp}/climb.xyz"], has("xyz", "png")),
    # an address the server cannot listen on: refused before the climb, not after it
    (["climb", "--serve", "--host", "999.1.1.1"], has("--host|host", "999.1.1.1")),
    # --- animate: the run file and the outputs
    (["animate", "{missing_run.json}", "--html", "{tmp}/a.html"], has("missing_run", "not found")),
    (["animate", "{folder}", "--html", "{tmp}/a.html"], has("folder", "run file")),
    (["animate", "{not_json_run.json}", "--html", "{tmp}/a.html"], has("not_json_run", "JSON")),
    (["animate", "{empty_run.json}", "--html", "{tmp}/a.html"], has("empty_run", "JSON")),
    (["animate", "{binary_run.json}", "--html", "{tmp}/a.html"], has("binary_run", "JSON")),
    (["animate", "{list_run.json}", "--html", "{tmp}/a.html"], has("list_run", "fivelink-run")),
    (["animate", "{no_q_run.json}", "--html", "{tmp}/a.html"], has("no_q_run", "'q'")),
    (["animate", "{v2_run.json}", "--html", "{tmp}/a.html"], has("version 2", "version 1")),
    (["animate", "{stance_labels_run.json}", "--html", "{tmp}/a.html"], has("stance", "physical")),
    (["animate", "{names_run.json}", "--html", "{tmp}/a.html"], has("q_names", "q1_right")),
    (["animate", "{shape_run.json}", "--html", "{tmp}/a.html"], has(r"\(3, 3\)", r"\(7, 3\)")),
    (["animate", "{nan_run.json}", "--html", "{tmp}/a.html"], has("nan", FINITE)),
    (["animate", "{backwards_run.json}", "--html", "{tmp}/a.html"], has("decreases", "0.1")),
    (["animate", "{overlap_run.json}", "--html", "{tmp}/a.html"], has("overlap")),
    (["animate", "{reversed_tread_run.json}", "--html", "{tmp}/a.html"], has("x_end", "x_start")),
    (["animate", "{run.json}", "--html", "{file}/a.html"], has("--html", "file", "folder")),
    (["animate", "{run.json}", "--html", "{tmp}"], has("--html", "folder")),
    # the filmstrip refuses the format before drawing (no plant, no controller anyway)
    (["animate", "{run.json}", "--png", "{tmp}/a.xyz"], has("xyz", "png")),
    (["animate", "{run.json}", "--serve", "--host", "999.1.1.1"], has("host", "999.1.1.1")),
    # --- gaits build / list
    (["gaits", "build", "--heights", "0.5", "--out", "{tmp}/lib"], has("0.5", "0.2")),
    (["gaits", "build", "--heights", "0", "--out", "{tmp}/lib"], has(r"\b0", "> 0")),
    (["gaits", "build", "--heights", "-0.1", "--out", "{tmp}/lib"], has("-0.1", "> 0")),
    (["gaits", "build", "--heights", "nan"], has("--heights", "nan", FINITE)),
    # the output folder is a regular file: refused before the NLPs are solved
    (["gaits", "build", "--heights", "0.05", "--out", "{file}"], has("--out", "file", "folder")),
    (["gaits", "list", "--dir", "{no_index_lib}"], has("no_index_lib", "index.json")),
    (["gaits", "list", "--dir", "{file}"], has("file", "index.json")),
    (["gaits", "list", "--dir", "{bad_index_lib}"], has("bad_index_lib", "index.json")),
    (["gaits", "list", "--dir", "{empty_index_lib}"], has("empty_index_lib", "index.json")),
    (["gaits", "list", "--dir", "{missing_gait_lib}"], has("flat.npz")),
    (["gaits", "list", "--dir", "{truncated_gait_lib}"], has("flat.npz", "cannot be read")),
    (["gaits", "list", "--json", "{tmp}"], has("--json", "folder")),
    # --- bench
    (["bench", "--json", "{tmp}"], has("--json", "folder")),
    (["bench", "--json", "{file}/bench.json"], has("--json", "file", "folder")),
]


def _case_id(argv: list[str]) -> str:
    text = " ".join(a if a else "''" for a in argv) or "(no arguments)"
    return re.sub(r"[{}]", "", text)


@pytest.mark.parametrize("argv, fragment", [pytest.param(a, f, id=_case_id(a)) for a, f in CASES])
def test_cli_bad_input(argv, fragment, no_work, tmp_path, capfd):
    argv = _argv(argv, _Files(tmp_path))
    code, _, err = run_cli(argv, capfd)
    assert "Traceback" not in err
    lines = error_lines(err)
    assert code == 2, f"exit code {code}; stderr: {lines}"
    assert len(lines) == 1, f"stderr is not one line: {lines}"
    line = lines[0]
    assert line.startswith("fivelink"), line
    assert "error:" in line, line
    shown = [a.replace(str(tmp_path), "TMP") for a in argv]
    assert re.search(fragment, line), f"{line!r} does not name what is wrong ({shown})"


@pytest.mark.parametrize("staircase", ["", " ", ",", " , ,"])
def test_empty_staircase_is_not_the_default(staircase, no_work, capfd):
    """``climb --staircase ''`` is a staircase without steps, not the default one."""
    code, out, err = run_cli(["climb", "--staircase", staircase], capfd)
    assert code == 2
    assert "climbing" not in out
    assert "--staircase" in err


def test_outputs_are_not_created_by_a_refused_run(no_work, tmp_path, capfd):
    """A run refused for a bad setting leaves no output file (nor the default ones)."""
    code, _, _ = run_cli(["climb", "--seed", "-1", "--json", str(tmp_path / "c.json")], capfd)
    assert code == 2
    code, _, _ = run_cli(["climb", "--swing-foot-weight", "-5"], capfd)
    assert code == 2
    left = sorted(p.name for p in tmp_path.rglob("*") if p.is_file())
    assert left == [], left


def test_animate_does_not_create_folders_for_its_input(no_work, tmp_path, capfd):
    """The run file is read, not written: a missing one leaves no folder behind."""
    run = tmp_path / "no" / "such" / "folder" / "run.json"
    code, _, err = run_cli(["animate", str(run), "--html", str(tmp_path / "a.html")], capfd)
    assert code == 2
    assert "not found" in err
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["climb", "--seed", "-1"], has("--seed", "-1", ">= 0")),
        (["track", "--N", "0"], has("--N", r"\b0\b", ">= 1")),
    ],
)
def test_console_exit_code(argv, fragment, tmp_path):
    """``python -m fivelink.cli``: exit code 2 and one line, as in process."""
    env = {
        "PYTHONPATH": str(ROOT),
        "FIVELINK_CACHE": str(tmp_path / "cache"),
        "PATH": "/usr/bin:/bin",
    }
    proc = subprocess.run(
        [sys.executable, "-m", "fivelink.cli", *argv],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=60,
    )
    lines = error_lines(proc.stderr)
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("fivelink"), lines
    assert re.search(fragment, lines[0]), lines[0]
