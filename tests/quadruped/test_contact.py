"""solo12 on its four feet: the symbolic contact dynamics against numerical Pinocchio,
the torques that make given forces, the push, and the controller's rigid-body model
against the full model's centroidal dynamics.

Tolerance 1e-9 relative to max(1, |reference|), as in tests/robot (the SX graphs and
Pinocchio run the same recursions in double precision on quantities of order 1-100;
they agree to ~1e-12, and a wrong term is off by 1e-3 or more).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from solo12_robot import needs_solo12, robot

from fivelink.errors import ModelError
from fivelink.quadruped.rigid_body import RigidBodyStance
from fivelink.quadruped.solo12 import FEET
from fivelink.robot.contact import PointContacts, torques_for_forces

pytestmark = needs_solo12

TOL = 1e-9
SEEDS = range(5)


def _close(a, b, tol=TOL):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert np.max(np.abs(a - b)) <= tol * max(1.0, float(np.max(np.abs(b)))), (a, b)


def _state(robot, seed):
    """A configuration near standing (base and joints moved) and a random velocity."""
    rng = np.random.default_rng(seed)
    q = pin.integrate(robot.model, robot.q_standing, 0.2 * rng.standard_normal(robot.nv))
    return q, rng.standard_normal(robot.nv)


def _pinocchio_kkt(robot, q, v, tau):
    """(a, lam) of the contact dynamics from numerical Pinocchio: crba, rnea, the
    foot Jacobians and classical accelerations, and a dense KKT solve."""
    model, data, c = robot.model, robot.model.createData(), robot.contacts
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.rnea(model, data, q, v, np.zeros(model.nv))
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    lwa = pin.LOCAL_WORLD_ALIGNED
    ids = [model.getFrameId(f) for f in FEET]
    J = np.vstack([pin.getFrameJacobian(model, data, i, lwa)[:3] for i in ids])
    gamma = np.concatenate(
        [pin.getFrameClassicalAcceleration(model, data, i, lwa).linear for i in ids]
    )
    p = np.concatenate([data.oMf[i].translation for i in ids])
    gamma = gamma + c.kd * J @ v + c.kp * (p - c.anchors.reshape(-1, order="F"))
    K = np.block([[M, -J.T], [J, np.zeros((12, 12))]])
    sol = np.linalg.solve(K, np.concatenate([c.S.T @ tau - h, -gamma]))
    return sol[: model.nv], sol[model.nv :]


@pytest.fixture(scope="module")
def solo12():
    return robot()


@pytest.fixture(scope="module")
def dynamics(solo12):
    return solo12.contacts.dynamics()


@pytest.mark.parametrize("seed", SEEDS)
def test_contact_dynamics_match_pinocchio(solo12, dynamics, seed):
    q, v = _state(solo12, seed)
    tau = np.random.default_rng(100 + seed).standard_normal(solo12.nu)
    a, lam = dynamics(q, v, tau)
    a_ref, lam_ref = _pinocchio_kkt(solo12, q, v, tau)
    _close(np.array(a).ravel(), a_ref)
    _close(np.array(lam).ravel(), lam_ref)


@pytest.mark.parametrize("seed", SEEDS)
def test_torques_for_forces_make_those_forces(solo12, dynamics, seed):
    """The dynamics under tau(lam*) carry exactly lam* (the controller's forces)."""
    q, v = _state(solo12, seed)
    rng = np.random.default_rng(200 + seed)
    lam_star = np.tile([0.0, 0.0, 6.0], 4) + rng.standard_normal(12)
    terms = solo12.contacts.terms_function()(q, v)
    tau = torques_for_forces(solo12.contacts, terms, lam_star)
    _, lam = dynamics(q, v, tau)
    _close(np.array(lam).ravel(), lam_star)


def test_torques_for_forces_needs_as_many_rows_as_velocities(solo12):
    two_feet = PointContacts(solo12.sym, FEET[:2])
    terms = two_feet.terms_function()(solo12.q_standing, np.zeros(solo12.nv))
    with pytest.raises(ModelError, match="6 unactuated velocities and 6 contact rows"):
        torques_for_forces(two_feet, terms, np.zeros(6))


def test_push_keeps_the_feet_still(solo12):
    v = solo12.push_velocity(0.5, "y")
    J = solo12.foot_jacobian(solo12.q_standing)
    _close(J @ v, np.zeros(12))
    R = pin.Quaternion(solo12.q_standing[3:7]).toRotationMatrix()
    _close(R @ v[:3], [0.0, 0.5, 0.0])
    with pytest.raises(ModelError, match="'w'; valid: x, y, z"):
        solo12.push_velocity(0.5, "w")


def test_rigid_body_model_holds_the_standing_state(solo12):
    model = RigidBodyStance(solo12)
    _close(np.array(model.f(model.x_set, model.u_set)).ravel(), np.zeros(12), 1e-12)
    fz = model.u_set[2::3]
    assert np.all(fz > 0)
    _close(fz.sum(), -solo12.mass * solo12.model.gravity.linear[2])


def test_rigid_body_model_is_the_full_models_centroidal_dynamics(solo12, dynamics):
    """At rest in the standing pose, under any foot forces lam: the full model's centre
    of mass acceleration Jcom a equals the model's, and its angular momentum rate
    (Ag a, angular part) is R I w' of the model (exact there: the momentum is about the
    same centre of mass and the locked inertia is the robot's in that pose)."""
    model = RigidBodyStance(solo12)
    q, v = solo12.q_standing, np.zeros(solo12.nv)
    terms = solo12.contacts.terms_function()(q, v)
    jcom, ag = solo12.sym.function("Jcom"), solo12.sym.function("Ag")
    rng = np.random.default_rng(7)
    for _ in range(3):
        lam = model.u_set + rng.standard_normal(12)
        a, _ = dynamics(q, v, torques_for_forces(solo12.contacts, terms, lam))
        a = np.array(a).ravel()
        rate = np.array(model.f(model.x_set, lam)).ravel()
        _close(np.array(jcom(q)) @ a, rate[6:9])
        R = pin.Quaternion(q[3:7]).toRotationMatrix()
        _close((np.array(ag(q)) @ a)[3:], R @ model.inertia @ rate[9:12])


def test_difference_inverts_integrate(solo12):
    model = RigidBodyStance(solo12)
    rng = np.random.default_rng(3)
    for _ in range(3):
        dx = 0.3 * rng.standard_normal(12)
        x1 = model.integrate(model.x_set, dx)
        _close(np.array(model.difference(model.x_set, x1)).ravel(), dx, 1e-12)
        assert abs(float(ca.norm_2(x1[3:7])) - 1.0) < 1e-12
