"""Bad input gets a package exception whose message names the bad value and the valid ones."""

from __future__ import annotations

import numpy as np
import pytest

from fivelink import CartPole, ModelError, StateError, Walker
from fivelink.robot.model import load_urdf, shipped_urdf


def test_missing_urdf_path(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(ModelError, match="URDF file not found: .*nope.urdf"):
        Walker.from_urdf(missing)


def test_malformed_xml(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ModelError, match=r"malformed URDF .*bad.urdf.*line 1"):
        load_urdf(bad)


def test_not_a_robot(tmp_path):
    bad = tmp_path / "svg.urdf"
    bad.write_text("<svg/>")
    with pytest.raises(ModelError, match=r"root element <svg>, expected <robot>"):
        load_urdf(bad)


def _edited_walker(tmp_path, old: str, new: str):
    """The shipped walker URDF with one text replaced, written under tmp_path."""
    text = shipped_urdf("five_link_walker.urdf").read_text()
    assert old in text
    path = tmp_path / "edited.urdf"
    path.write_text(text.replace(old, new))
    return path


def test_unsupported_joint_type(tmp_path):
    path = _edited_walker(
        tmp_path,
        '<joint name="base_pitch" type="revolute">',
        '<joint name="base_pitch" type="floating">',
    )
    with pytest.raises(
        ModelError, match=r"'base_pitch'.*'floating'.*revolute, continuous, prismatic, fixed"
    ):
        Walker.from_urdf(path)


def test_continuous_joint_is_explained(tmp_path):
    path = _edited_walker(
        tmp_path,
        '<joint name="q1_right" type="revolute">',
        '<joint name="q1_right" type="continuous">',
    )
    with pytest.raises(ModelError, match=r"nq = 8, nv = 7.*not 'continuous'"):
        Walker.from_urdf(path)


def test_missing_joint_lists_the_needed_ones(tmp_path):
    text = shipped_urdf("five_link_walker.urdf").read_text().replace('"q2_left"', '"knee_left"')
    path = tmp_path / "renamed.urdf"
    path.write_text(text)
    with pytest.raises(
        ModelError, match=r"no joint\(s\) 'q2_left'.*needs the joints base_x.*the URDF has"
    ):
        Walker.from_urdf(path)


def test_unknown_frame_lists_frames():
    with pytest.raises(ModelError, match=r"unknown frame 'right_foot'.*left_toe.*right_toe"):
        Walker(stance_frame="right_foot")


def test_unknown_shipped_urdf():
    with pytest.raises(
        ModelError,
        match=r"no shipped URDF 'atlas.urdf'; shipped: cartpole.urdf, five_link_walker.urdf",
    ):
        shipped_urdf("atlas.urdf")


def test_wrong_shape_state(walker):
    with pytest.raises(
        StateError, match=r"f: input 'x' has shape \(13,\); expected 14 entries \[x, z, pitch"
    ):
        walker.f(np.zeros(13), np.zeros(4))
    with pytest.raises(StateError, match=r"has shape \(2, 7\)"):
        walker.D(np.zeros((2, 7)))
    with pytest.raises(StateError, match=r"x has shape \(3,\); expected \(14,\)"):
        walker.check_state([1.0, 2.0, 3.0])


def test_nan_state_names_the_entry(walker):
    x = np.zeros(14)
    x[4] = np.nan
    with pytest.raises(StateError, match=r"input 'x' entry 4 \(q2_right\) is nan"):
        walker.f(x, np.zeros(4))
    u = np.zeros(4)
    u[2] = np.inf
    with pytest.raises(StateError, match=r"input 'u' entry 2 \(u_q1_left\) is inf"):
        walker.grf(np.zeros(14), u)
    with pytest.raises(StateError, match=r"x\[9\] \(dpitch\) is nan"):
        walker.check_state(np.where(np.arange(14) == 9, np.nan, 0.0))


def test_cartpole_checks_too(cartpole):
    with pytest.raises(StateError, match=r"\[x, theta, dx, dtheta\]"):
        cartpole.f(np.zeros(3), [0.0])


def test_state_error_is_a_value_error():
    # callers that catch ValueError still catch our errors
    assert issubclass(StateError, ValueError) and issubclass(ModelError, ValueError)
    assert isinstance(CartPole().pole_length, float)
