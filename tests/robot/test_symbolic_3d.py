"""The symbolic layer against numerical Pinocchio on 3D robots of example-robot-data:
floating bases (solo12, talos_reduced, anymal) and fixed-base arms (ur5, panda).

Mass matrix, RNEA, gravity, ABA, Coriolis matrix, frame Jacobians in the three
reference frames and their drift, centre of mass and its Jacobian, the centroidal map
and its rate, integrate / difference; at random states (fixed seeds), tolerance
erd_robots.TOL = 1e-9 relative (see erd_robots for why). Each robot's SX functions are
built once for the module.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from erd_robots import TOL, crba, load, needs_erd, random_states, rel_err

from fivelink.robot.symbolic import SymbolicModel

CASES = [  # (robot, free flyer, frame for the Jacobians)
    ("solo12", True, "FL_FOOT"),
    ("solo12", False, "HR_FOOT"),
    ("talos_reduced", True, "left_sole_link"),
    ("anymal", True, "RH_FOOT"),
    ("ur5", False, "tool0"),
    ("panda", False, "panda_hand"),
]
REFS = {"LOCAL": pin.LOCAL, "WORLD": pin.WORLD, "LOCAL_WORLD_ALIGNED": pin.LOCAL_WORLD_ALIGNED}
N_STATES = 8
pytestmark = needs_erd


@dataclass
class Robot:
    model: pin.Model
    data: pin.Data
    frame: str
    dyn: ca.Function  # (q, v, a, tau) -> M, rnea, g, C, aba
    frames: ca.Function  # (q, v) -> J, velocity, classical acc at a = 0, per reference
    cent: ca.Function  # (q, v) -> com, Jcom, Ag, dAg, h_G
    lie: ca.Function  # (q, v, q1) -> integrate(q, v), difference(q, q1)


def _build(name: str, free_flyer: bool, frame: str) -> Robot:
    model = load(name, free_flyer)
    sym = SymbolicModel(model)
    q, q1 = ca.SX.sym("q", model.nq), ca.SX.sym("q1", model.nq)
    v, a, tau = (ca.SX.sym(n, model.nv) for n in ("v", "a", "tau"))
    kin = sym.kinematics(q, v, a)
    kin0 = sym.kinematics(q, v)  # a = 0: accelerations are the drift
    dyn = ca.Function(
        "dyn",
        [q, v, a, tau],
        [
            sym.mass_matrix(kin),
            sym.rnea(kin),
            sym.gravity_vector(q),
            sym.coriolis_matrix(kin),
            sym.aba(kin, tau),
        ],
    )
    outs = []
    for ref in REFS:
        outs += [
            sym.frame_jacobian(kin0, frame, ref),
            sym.frame_velocity(kin0, frame, ref),
            sym.frame_classical_acceleration(kin0, frame, ref),
        ]
    frames = ca.Function("frames", [q, v], outs)
    cent = ca.Function(
        "cent",
        [q, v],
        [
            sym.center_of_mass(kin0),
            sym.com_jacobian(kin0),
            sym.centroidal_map(kin0),
            sym.centroidal_map_time_variation(kin0),
            sym.centroidal_momentum(kin0),
        ],
    )
    lie = ca.Function("lie", [q, v, q1], [sym.integrate(q, v), sym.difference(q, q1)])
    return Robot(model, model.createData(), frame, dyn, frames, cent, lie)


@pytest.fixture(
    scope="module", params=CASES, ids=[f"{n}-{'ff' if f else 'fixed'}" for n, f, _ in CASES]
)
def robot(request) -> Robot:
    return _build(*request.param)


def test_mass_matrix_rnea_gravity_aba(robot):
    m, d = robot.model, robot.data
    for q, v, a in random_states(m, N_STATES, seed=1):
        tau = a[::-1].copy()
        M, tau_id, g, _, acc = robot.dyn(q, v, a, tau)
        assert rel_err(M, crba(m, d, q)) < TOL
        assert rel_err(tau_id, pin.rnea(m, d, q, v, a)) < TOL
        assert rel_err(g, pin.computeGeneralizedGravity(m, d, q)) < TOL
        assert rel_err(acc, pin.aba(m, d, q, v, tau)) < TOL


def test_aba_inverts_rnea(robot):
    m = robot.model
    for q, v, a in random_states(m, N_STATES, seed=2):
        tau = np.array(robot.dyn(q, v, a, np.zeros(m.nv))[1]).ravel()
        assert rel_err(robot.dyn(q, v, a, tau)[4], a) < TOL


def test_coriolis_matrix(robot):
    m, d = robot.model, robot.data
    for q, v, a in random_states(m, N_STATES, seed=3):
        _, _, g, C, _ = robot.dyn(q, v, a, a)
        assert rel_err(C, pin.computeCoriolisMatrix(m, d, q, v)) < TOL
        # C v + g is the nonlinear-effects vector
        nle = np.array(C) @ v + np.array(g).ravel()
        assert rel_err(nle, pin.nonLinearEffects(m, d, q, v)) < TOL


def test_coriolis_matrix_makes_mdot_minus_2c_skew(robot):
    """dM/dt along v by a central difference on the configuration manifold (step 1e-6,
    truncation ~1e-12 of entries ~1e2, round-off ~1e-10): the skew test holds to 1e-6."""
    m = robot.model
    h = 1e-6
    for q, v, _ in random_states(m, 3, seed=4):
        M_plus = np.array(robot.dyn(pin.integrate(m, q, h * v), v, v, v)[0])
        M_minus = np.array(robot.dyn(pin.integrate(m, q, -h * v), v, v, v)[0])
        dM = (M_plus - M_minus) / (2 * h)
        C = np.array(robot.dyn(q, v, v, v)[3])
        N = dM - 2 * C
        assert np.abs(N + N.T).max() < 1e-6 * max(1.0, np.abs(dM).max())


def test_frame_jacobians_velocities_and_drift(robot):
    m, d = robot.model, robot.data
    fid = m.getFrameId(robot.frame)
    for q, v, _ in random_states(m, N_STATES, seed=5):
        out = robot.frames(q, v)
        pin.forwardKinematics(m, d, q, v, np.zeros(m.nv))
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        for i, rf in enumerate(REFS.values()):
            J, vel, drift = out[3 * i : 3 * i + 3]
            assert rel_err(J, pin.getFrameJacobian(m, d, fid, rf)) < TOL
            assert rel_err(vel, pin.getFrameVelocity(m, d, fid, rf).vector) < TOL
            ref = pin.getFrameClassicalAcceleration(m, d, fid, rf).linear
            assert rel_err(drift, ref) < TOL
            assert rel_err(np.array(J) @ v, np.array(vel).ravel()) < TOL


def test_center_of_mass_and_centroidal_map(robot):
    m, d = robot.model, robot.data
    for q, v, _ in random_states(m, N_STATES, seed=6):
        com, Jcom, Ag, dAg, hg = robot.cent(q, v)
        assert rel_err(com, pin.centerOfMass(m, d, q)) < TOL
        assert rel_err(Jcom, pin.jacobianCenterOfMass(m, d, q)) < TOL
        pin.dccrba(m, d, q, v)
        assert rel_err(Ag, d.Ag) < TOL
        assert rel_err(dAg, d.dAg) < TOL
        assert rel_err(hg, d.hg.vector) < TOL
        # pin 4.1's computeCentroidalMapTimeVariation reads data.vcom[0] without
        # computing it: set it first (centerOfMass with v), then it equals dccrba.
        d2 = m.createData()
        pin.centerOfMass(m, d2, q, v)
        pin.computeCentroidalMapTimeVariation(m, d2, q, v)
        assert rel_err(dAg, d2.dAg) < TOL


def test_integrate_and_difference(robot):
    m = robot.model
    states = list(random_states(m, N_STATES + 1, seed=7))
    for (q, v, _), (q1, _, _) in zip(states[:-1], states[1:]):
        q_next, dq = robot.lie(q, v, q1)
        assert rel_err(q_next, pin.integrate(m, q, v)) < TOL
        assert rel_err(dq, pin.difference(m, q, q1)) < TOL
        # difference(q, integrate(q, v)) = v for |rotation| < pi
        small = 0.3 * v
        back = robot.lie(q, small, pin.integrate(m, q, small))[1]
        assert rel_err(back, small) < TOL
