"""The gait library: lookup, errors, files, reproducible builds, the summary table."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from conftest import FROST, needs_frost
from fivelink import ConfigError, GaitLibrary, GaitLibraryError
from fivelink.gaits.build import (
    HEIGHTS,
    build_gait,
    build_library,
    continuation_chain,
    format_table,
    frost_comparison,
)
from fivelink.gaits.storage import load_gait, save_gait, shipped_gait_dir

LIBRARY = GaitLibrary.load()


def _assert_same_gait(a, b) -> None:
    assert a.height == b.height
    for name in ("t", "x", "u", "x_mid", "u_mid", "dx", "lam", "bezier"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.meta == b.meta


# ----------------------------------------------------------------- lookup
def test_heights_and_lookup():
    assert LIBRARY.heights == sorted(HEIGHTS)
    assert len(LIBRARY) == 15 == len(list(LIBRARY))
    for rise in HEIGHTS:
        assert LIBRARY.get(rise, "up").height == rise
        assert LIBRARY.get(rise, "down").height == -rise
        assert LIBRARY.get(-rise, "down").height == -rise  # a signed rise that agrees
        assert LIBRARY.get(-rise).height == -rise  # no direction: the sign decides
    assert LIBRARY.get(0.0).direction == "flat"
    assert LIBRARY.get(0, "flat").height == 0.0
    assert LIBRARY.get(0.0, "up").direction == "flat"


def test_heights_match_to_1e9():
    assert LIBRARY.get(0.075 + 5e-10, "up").height == 0.075
    with pytest.raises(GaitLibraryError):
        LIBRARY.get(0.075 + 1e-6, "up")


def test_unknown_height_names_it_and_lists_the_available():
    with pytest.raises(GaitLibraryError) as err:
        LIBRARY.get(0.07, "up")
    message = str(err.value)
    assert "0.07" in message
    assert "0.04, 0.05, 0.06, 0.075, 0.1, 0.15, 0.2" in message
    assert isinstance(err.value, KeyError)  # GaitLibraryError is a lookup error


def test_unknown_direction_names_it_and_lists_the_directions():
    with pytest.raises(GaitLibraryError) as err:
        LIBRARY.get(0.05, "sideways")
    assert "'sideways'" in str(err.value)
    assert "up, down, flat" in str(err.value)


@pytest.mark.parametrize(
    ("height", "direction", "fragment"),
    [(-0.05, "up", "-0.05"), (0.05, "flat", "0.05"), ("tall", "up", "'tall'")],
)
def test_inconsistent_requests(height, direction, fragment):
    with pytest.raises(GaitLibraryError, match=fragment):
        LIBRARY.get(height, direction)


def test_missing_library_folder(tmp_path):
    with pytest.raises(GaitLibraryError, match="index.json"):
        GaitLibrary.load(tmp_path)


# ----------------------------------------------------------------- files
def test_index_agrees_with_the_gait_files():
    index = json.loads((shipped_gait_dir() / "index.json").read_text())
    assert len(index["gaits"]) == 15
    for row in index["gaits"]:
        gait = load_gait(shipped_gait_dir() / row["file"])
        assert row["height"] == gait.height
        assert row["direction"] == gait.direction
        assert row["status"] == "Solve_Succeeded"
        assert row["cost"] == gait.meta["cost"]
        assert row["max_abs_u"] == gait.meta["max_abs_u"]
        assert row["step_length_m"] == pytest.approx(0.75, abs=1e-6)
        assert row["duration_s"] == pytest.approx(1.0)
        assert row["iterations"] > 0 and row["solve_s"] > 0
        for key in ("pitch_range_rad", "knee_range_rad", "hip_z_max_m", "max_friction_ratio"):
            assert row[key] == gait.meta[key], key
    assert index["options"]["mu_design"] == 0.5 and index["options"]["friction"] == 0.6
    assert index["options"]["knee_min"] == 0.1 and index["options"]["pitch_max"] == 0.45


def test_save_and_load_round_trip(tmp_path):
    gait = LIBRARY.get(0.15, "down")
    path = tmp_path / "g.npz"
    save_gait(gait, path)
    _assert_same_gait(load_gait(path), gait)
    assert [p.name for p in tmp_path.iterdir()] == ["g.npz"]  # no temporary file left


# ----------------------------------------------------------------- builds
def test_continuation_chain():
    assert continuation_chain(0.0) == [0.0]
    assert continuation_chain(0.04) == [0.0, 0.04]
    assert continuation_chain(-0.075) == [0.0, -0.04, -0.05, -0.06, -0.075]
    assert continuation_chain(0.12) == [0.0, 0.04, 0.05, 0.06, 0.075, 0.10, 0.12]


@pytest.mark.slow
def test_rebuild_reproduces_the_shipped_gait(walker):
    """The build procedure of one height (here 0.05 m up: flat from the cold start,
    0.04, 0.05) gives the shipped cost to 1e-6 relative (the same IPOPT runs; the
    solves end at tol 1e-10, so even another path to the same optimum agrees to ~1e-8)."""
    shipped = LIBRARY.get(0.05, "up")
    rebuilt = build_gait(0.05, walker=walker)
    assert rebuilt.meta["cost"] == pytest.approx(shipped.meta["cost"], rel=1e-6)
    assert rebuilt.meta["continuation"] == shipped.meta["continuation"] == [0.0, 0.04]
    assert np.abs(rebuilt.x - shipped.x).max() <= 1e-5


def test_build_library_writes_a_loadable_library(walker, tmp_path):
    """A small build (rise 0.04 up and down) into a folder: files, index, progress
    calls, and the gaits equal the shipped ones (same chains)."""
    calls = []
    gaits = build_library(
        [0.04],
        out_dir=tmp_path,
        progress=lambda done, total, g: calls.append((done, total, g.height)),
        walker=walker,
    )
    assert calls == [(1, 3, 0.0), (2, 3, 0.04), (3, 3, -0.04)]
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "down_0.040.npz",
        "flat.npz",
        "index.json",
        "up_0.040.npz",
    ]
    built = GaitLibrary.load(tmp_path)
    assert built.heights == [0.04]
    for gait in gaits:
        shipped = LIBRARY.get(gait.height)
        assert gait.meta["cost"] == pytest.approx(shipped.meta["cost"], rel=1e-6)
        assert built.get(gait.height).meta["cost"] == gait.meta["cost"]
    with pytest.raises(GaitLibraryError, match="0.04"):
        built.get(0.05, "up")


def test_build_library_refuses_bad_heights():
    with pytest.raises(ConfigError, match="-0.1"):
        build_library([-0.1], progress=False)


# ----------------------------------------------------------------- table
def test_format_table_without_frost(tmp_path):
    table = format_table(LIBRARY, frost_index=tmp_path / "missing.json")
    lines = table.splitlines()
    assert len(lines) == 2 + 15
    assert "FROST" not in table
    assert lines[0].startswith("| height [m] | direction | status | iterations")
    cells = [len(re.findall(r"(?<!\\)\|", line)) for line in lines]  # unescaped pipes
    assert cells == [15] * len(lines)
    assert "| 0.075 | down | Solve_Succeeded |" in table
    assert lines[0].endswith("| hip z max [m] | max \\|lam_x\\|/lam_z | min lam_z [N] |")
    flat = LIBRARY.get(0.0).meta
    lo, hi = flat["pitch_range_rad"]
    assert f"| {lo:+.3f} to {hi:+.3f} |" in lines[2]
    assert f"| {flat['max_friction_ratio']:.3f} | {flat['min_normal_force_N']:.1f} |" in lines[2]
    assert frost_comparison(tmp_path / "missing.json") is None


@needs_frost
def test_format_table_with_frost_and_comparison():
    """The FROST reference beside the checkout: the same step length and duration as
    the library (0.75 m and 1 s, to 1e-3), and its figures appear in the table."""
    frost = frost_comparison(FROST / "index.json")
    assert len(frost) == 14
    for gait in LIBRARY:
        if gait.direction == "flat":
            continue
        ref = frost[gait.height]
        assert ref["step_length"] == pytest.approx(gait.meta["step_length_m"], abs=1e-3)
        assert ref["duration"] == pytest.approx(gait.duration, abs=1e-3)
    table = format_table(LIBRARY, frost_index=FROST / "index.json")
    assert "FROST iterations" in table
    assert f"{frost[0.05]['umax']:.3f}" in table


def test_transition_guess_is_the_stored_step_or_the_bilinear_blend():
    """A warm start for a step plan between rises off the library: the stored T(a -> b)
    between library rises; between others, the bilinear blend of the four stored
    transitions around (a, b) with the weights of a and b between their library rises
    (exact at every node: the blend is linear in the arrays); refused outside the
    library's range."""
    assert LIBRARY.transition_guess(0.05, 0.10) is LIBRARY.transition(0.05, 0.10, solve=False)
    a, b = 0.083, -0.062  # between 0.075 and 0.10, and between -0.075 and -0.06
    wa, wb = (a - 0.075) / 0.025, (b + 0.075) / 0.015
    guess = LIBRARY.transition_guess(a, b)
    assert guess.height == b
    T = {
        (x, y): LIBRARY.transition(x, y, solve=False) for x in (0.075, 0.1) for y in (-0.075, -0.06)
    }
    expected = (1 - wa) * ((1 - wb) * T[0.075, -0.075].x + wb * T[0.075, -0.06].x) + wa * (
        (1 - wb) * T[0.1, -0.075].x + wb * T[0.1, -0.06].x
    )
    np.testing.assert_allclose(guess.x, expected, atol=1e-12)
    with pytest.raises(GaitLibraryError, match="outside the gait library's range"):
        LIBRARY.transition_guess(0.05, 0.25)
