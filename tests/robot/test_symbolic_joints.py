"""Every supported joint type on one hand-built tree, against numerical Pinocchio.

The tree mixes a root (free flyer, planar, spherical or revolute) with spherical,
unbounded revolute, planar, unaligned revolute, translation, unaligned prismatic and
revolute joints on branches, random placements and inertias, and armature on some
joints: mass matrix, RNEA, Coriolis, ABA, centroidal map, integrate and difference to
1e-9 (erd_robots for why); integrate / difference near zero and their derivatives at
zero velocity (the NMPC linearizes there); and the errors for what is not supported.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from erd_robots import TOL, crba, random_states, rel_err

from fivelink.errors import ModelError
from fivelink.robot.symbolic import SUPPORTED_JOINTS, SymbolicModel

ROOTS = {
    "free_flyer": pin.JointModelFreeFlyer,
    "planar": pin.JointModelPlanar,
    "spherical": pin.JointModelSpherical,
    "revolute": pin.JointModelRX,
}


def _unit(*x):
    x = np.array(x, dtype=float)
    return x / np.linalg.norm(x)


def mixed_tree(root: pin.JointModel, seed: int = 3) -> pin.Model:
    """A tree of all supported joint kinds below the given root joint."""
    rng = np.random.default_rng(seed)

    def placement():
        return pin.SE3(pin.exp3(rng.normal(size=3)), 0.3 * rng.normal(size=3))

    def inertia():
        I_c = np.diag(rng.uniform(0.01, 0.2, 3)) + 0.005 * np.ones((3, 3))
        return pin.Inertia(rng.uniform(0.5, 3.0), 0.1 * rng.normal(size=3), I_c)

    model = pin.Model()
    j = model.addJoint(0, root, placement(), "root")
    model.appendBodyToJoint(j, inertia(), pin.SE3.Identity())
    parent = j
    joints = [
        pin.JointModelSpherical(),
        pin.JointModelRUBX(),
        pin.JointModelPlanar(),
        pin.JointModelRevoluteUnaligned(*_unit(0.3, -0.5, 0.8)),
        pin.JointModelTranslation(),
        pin.JointModelPrismaticUnaligned(*_unit(1.0, 2.0, 2.0)),
        pin.JointModelRY(),
    ]
    for k, jm in enumerate(joints):
        j = model.addJoint(parent, jm, placement(), f"j{k}")
        model.appendBodyToJoint(j, inertia(), pin.SE3.Identity())
        parent = j if k % 2 == 0 else 1  # alternate between a chain and branches
    model.addFrame(pin.Frame("tip", parent, 0, placement(), pin.OP_FRAME))
    model.armature = rng.uniform(0.0, 0.1, model.nv) * (rng.uniform(size=model.nv) > 0.5)
    return model


@pytest.fixture(scope="module", params=list(ROOTS))
def tree(request):
    model = mixed_tree(ROOTS[request.param]())
    sym = SymbolicModel(model)
    return model, sym, {n: sym.function(n) for n in ("M", "rnea", "C", "aba", "Ag", "dAg")}


def test_joint_kinds(tree):
    _, sym, _ = tree
    kinds = [b.joint.kind for b in sym.bodies[1:]]
    assert kinds == [
        "spherical",
        "revolute_unbounded",
        "planar",
        "revolute",
        "translation",
        "prismatic",
        "revolute",
    ]


def test_dynamics_and_centroidal(tree):
    model, _, fun = tree
    data = model.createData()
    for q, v, a in random_states(model, 10, seed=11):
        assert rel_err(fun["M"](q), crba(model, data, q)) < TOL
        assert rel_err(fun["rnea"](q, v, a), pin.rnea(model, data, q, v, a)) < TOL
        assert rel_err(fun["C"](q, v), pin.computeCoriolisMatrix(model, data, q, v)) < TOL
        assert rel_err(fun["aba"](q, v, a), pin.aba(model, data, q, v, a)) < TOL
        pin.dccrba(model, data, q, v)
        assert rel_err(fun["Ag"](q), data.Ag) < TOL
        assert rel_err(fun["dAg"](q, v), data.dAg) < TOL


def test_integrate_and_difference(tree):
    model, sym, _ = tree
    integrate, difference = sym.function("integrate"), sym.function("difference")
    states = list(random_states(model, 21, seed=12))
    for (q, v, _), (q1, _, _) in zip(states[:-1], states[1:]):
        for scale in (1.0, 1e-3):  # rotations beyond pi, near the Taylor switches
            vs = scale * v
            assert rel_err(integrate(q, vs), pin.integrate(model, q, vs)) < TOL
            q_end = pin.integrate(model, q, vs)
            assert rel_err(difference(q, q_end), pin.difference(model, q, q_end)) < TOL
        assert rel_err(difference(q, q1), pin.difference(model, q, q1)) < TOL
        for scale in (1e-9, 0.0):  # the Taylor branches and zero itself
            vs = scale * v
            assert rel_err(integrate(q, vs), pin.integrate(model, q, vs)) < TOL
            # Pinocchio's SO(2) log returns 0 when round-off puts the trace above 2, so
            # angles of 1e-9 are compared with the velocity itself (absolute 1e-14:
            # round-off of unit quaternions and (cos, sin) pairs).
            back = np.array(difference(q, pin.integrate(model, q, vs))).ravel()
            assert np.abs(back - vs).max() < 1e-14


def test_lie_derivatives_at_zero_are_finite_and_consistent(tree):
    """d/dv difference(q, integrate(q, v)) at v = 0 is the identity, and the
    Jacobians and a Hessian of integrate at v = 0 are finite (no 0/0 in any branch)."""
    model, sym, _ = tree
    q = ca.SX.sym("q", model.nq)
    v = ca.SX.sym("v", model.nv)
    q_next = sym.integrate(q, v)
    round_trip = sym.difference(q, q_next)
    f = ca.Function(
        "f",
        [q, v],
        [
            ca.jacobian(round_trip, v),
            ca.jacobian(q_next, v),
            ca.jacobian(q_next, q),
            ca.hessian(ca.sumsqr(q_next), v)[0],
        ],
    )
    for q0, _, _ in random_states(model, 5, seed=13):
        J_rt, *rest = (np.array(x) for x in f(q0, np.zeros(model.nv)))
        assert np.abs(J_rt - np.eye(model.nv)).max() < TOL
        assert all(np.isfinite(x).all() for x in rest)


def test_unsupported_joint_is_refused_with_the_supported_list():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSphericalZYX(), pin.SE3.Identity(), "hip_zyx")
    with pytest.raises(ModelError) as err:
        SymbolicModel(model)
    msg = str(err.value)
    assert "'hip_zyx'" in msg and "JointModelSphericalZYX" in msg
    for short in SUPPORTED_JOINTS:
        assert short in msg
    assert "floating" in msg and "planar" in msg


def test_bad_inputs_name_the_value_and_the_valid_ones():
    model = mixed_tree(pin.JointModelFreeFlyer())
    sym = SymbolicModel(model)
    with pytest.raises(ModelError, match=r"q has 3 entries, expected 23"):
        sym.kinematics(ca.SX.sym("q", 3))
    with pytest.raises(ModelError, match=r"v has 2 entries, expected 19"):
        sym.kinematics(ca.SX.sym("q", model.nq), ca.SX.sym("v", 2))
    kin = sym.kinematics(ca.SX.sym("q", model.nq), ca.SX.sym("v", model.nv))
    with pytest.raises(ModelError, match=r"tau has 4 entries, expected 19"):
        sym.aba(kin, ca.SX.sym("tau", 4))
    with pytest.raises(ModelError, match=r"q must be a casadi.SX \(or numbers\) of 23"):
        sym.kinematics(ca.MX.sym("q", model.nq))
    with pytest.raises(ModelError, match=r"unknown reference frame 'BODY'.*LOCAL, WORLD"):
        sym.frame_jacobian(kin, "tip", "BODY")
    with pytest.raises(ModelError, match=r"unknown frame 'toe'.*tip"):
        sym.frame_jacobian(kin, "toe")
    with pytest.raises(ModelError, match=r"unknown function 'mass'; valid: M, rnea"):
        sym.function("mass")
    with pytest.raises(ModelError, match=r"needs a kinematics pass with velocities"):
        sym.rnea(sym.kinematics(ca.SX.sym("q", model.nq)))
