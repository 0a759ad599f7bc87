"""The shipped URDFs: Pinocchio and yourdfpy read the same joints and the same kinematics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import yourdfpy

from conftest import random_walker_states


def _load_yourdfpy(path):
    return yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)


def test_walker_joint_names_and_order_agree(walker):
    robot = _load_yourdfpy(walker.urdf_path)
    # yourdfpy keeps the document order, which is the study's q order ...
    assert tuple(robot.actuated_joint_names) == walker.coordinates
    # ... Pinocchio orders sibling subtrees its own way: the walker maps by name
    pin_names = list(walker.pin_model.names)[1:]
    assert set(pin_names) == set(walker.coordinates)
    for k, joint in enumerate(walker.coordinates):
        jid = walker.pin_model.getJointId(joint)
        assert walker.pin_model.joints[jid].idx_v == walker.perm[k]


def test_walker_forward_kinematics_agree(walker):
    robot = _load_yourdfpy(walker.urdf_path)
    model = walker.pin_model
    data = model.createData()
    for q, _ in random_walker_states(20, seed=11):
        robot.update_cfg(dict(zip(walker.coordinates, q)))
        q_pin = np.zeros(7)
        q_pin[walker.perm] = q
        pin.framesForwardKinematics(model, data, q_pin)
        for frame in ("right_toe", "left_toe", "torso"):
            p_yd = robot.get_transform(frame, "world")[:3, 3]
            p_pin = data.oMf[model.getFrameId(frame)].translation
            np.testing.assert_allclose(p_yd, p_pin, atol=1e-12)


def test_walker_masses_match_rabbit_parameters(walker):
    masses = walker.masses()
    assert masses["torso"] == 12.0
    assert masses["right_thigh"] == masses["left_thigh"] == 6.8
    assert masses["right_shin"] == masses["left_shin"] == 3.2
    assert walker.total_mass == 32.0
    inertias = {walker.pin_model.names[j]: walker.pin_model.inertias[j] for j in range(1, 8)}
    assert np.isclose(inertias["base_pitch"].inertia[1, 1], 1.33)
    np.testing.assert_allclose(inertias["base_pitch"].lever, [0, 0, 0.24])
    np.testing.assert_allclose(inertias["q1_left"].lever, [0, 0, 0.11])
    np.testing.assert_allclose(inertias["q2_right"].lever, [0, 0, 0.24])


def test_cartpole_loads_in_both(cartpole):
    robot = _load_yourdfpy(cartpole.urdf_path)
    assert tuple(robot.actuated_joint_names) == cartpole.coordinates
    robot.update_cfg({"cart": 0.3, "pole": np.pi})
    tip = robot.get_transform("pole_tip", "world")[:3, 3]
    np.testing.assert_allclose(tip, [0.3, 0.0, 0.5], atol=1e-12)  # upright at theta = pi
