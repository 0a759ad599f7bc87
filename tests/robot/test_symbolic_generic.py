"""The generic symbolic layer on robots of example-robot-data made of supported joints.

Mass matrix and nonlinear effects against Pinocchio, 1e-9 relative (see
test_walker_dynamics for why). example-robot-data is in the test extra; it installs its
URDFs under the cmeel prefix and no loader that works with pin 4, so the files are
located directly.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from erd_robots import ROBOTS, needs_erd

from fivelink.robot.symbolic import SymbolicModel

CASES = [
    "ur_description/urdf/ur5_robot.urdf",  # revolute, fixed
    "panda_description/urdf/panda.urdf",  # revolute, prismatic fingers, fixed
    "double_pendulum_description/urdf/double_pendulum_continuous.urdf",  # continuous
    "kinova_description/robots/kinova.urdf",  # continuous and revolute, rotated frames
    "z1_description/urdf/z1.urdf",  # revolute arm, rotated axes
]


def _rel(a, b):
    a, b = np.asarray(a, float).reshape(np.shape(b)), np.asarray(b, float)
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


@needs_erd
@pytest.mark.parametrize("rel_path", CASES)
def test_mass_matrix_and_nonlinear_effects(rel_path):
    model = pin.buildModelFromUrdf(str(ROBOTS / rel_path))
    model.armature = np.linspace(0.01, 0.1, model.nv)  # armature must enter D
    data = model.createData()
    sym = SymbolicModel(model)
    q = ca.SX.sym("q", model.nq)
    v = ca.SX.sym("v", model.nv)
    kin = sym.kinematics(q, v)
    F = ca.Function("F", [q, v], [sym.mass_matrix(kin), sym.rnea(kin), sym.coriolis_matrix(kin)])
    rng = np.random.default_rng(0)
    for _ in range(100):
        qq = pin.randomConfiguration(model)
        vv = rng.uniform(-2, 2, model.nv)
        D, h, C = (np.array(o) for o in F(qq, vv))
        M = pin.crba(model, data, qq)
        M = np.triu(M) + np.triu(M, 1).T
        assert _rel(D, M) < 1e-9
        assert _rel(h, pin.nonLinearEffects(model, data, qq, vv)) < 1e-9
        assert _rel(C, pin.computeCoriolisMatrix(model, data, qq, vv)) < 1e-9
