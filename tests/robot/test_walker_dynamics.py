"""Walker dynamics vs numerical Pinocchio on the same URDF (the oracle), and invariants.

Tolerance 1e-9, relative to max(1, |reference|): the SX graphs and Pinocchio compute the
same recursions in double precision, so they agree to ~1e-14; 1e-9 leaves room for the
different summation orders without hiding a wrong term (a missing Coriolis or armature
term is of order 1e-1..1e2).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from conftest import FROST, needs_frost, random_walker_states

TOL = 1e-9
N_STATES = 100


def rel_err(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    a = a.reshape(b.shape)  # DM column vectors vs numpy 1-D arrays
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


class PinOracle:
    """Pinocchio's numerical algorithms, mapped to the walker's coordinate order."""

    def __init__(self, walker):
        self.w = walker
        self.m = walker.pin_model
        self.d = self.m.createData()
        self.P = np.zeros((7, 7))  # q_pin = P q
        for k, p in enumerate(walker.perm):
            self.P[p, k] = 1.0
        self.fid = {f: self.m.getFrameId(f) for f in ("right_toe", "left_toe")}

    def to_pin(self, v):
        return self.P @ v

    def from_pin(self, v):
        return self.P.T @ v

    def D(self, q):
        M = pin.crba(self.m, self.d, self.to_pin(q))
        M = np.triu(M) + np.triu(M, 1).T
        return self.P.T @ M @ self.P

    def C(self, q, dq):
        return (
            self.P.T
            @ pin.computeCoriolisMatrix(self.m, self.d, self.to_pin(q), self.to_pin(dq))
            @ self.P
        )

    def G(self, q):
        return self.from_pin(pin.computeGeneralizedGravity(self.m, self.d, self.to_pin(q)))

    def h(self, q, dq):
        return self.from_pin(pin.rnea(self.m, self.d, self.to_pin(q), self.to_pin(dq), np.zeros(7)))

    def toe(self, q, dq, frame):
        qp, vp = self.to_pin(q), self.to_pin(dq)
        pin.computeJointJacobians(self.m, self.d, qp)
        pin.forwardKinematics(self.m, self.d, qp, vp, np.zeros(7))
        pin.updateFramePlacements(self.m, self.d)
        fid = self.fid[frame]
        J = pin.getFrameJacobian(self.m, self.d, fid, pin.LOCAL_WORLD_ALIGNED)[[0, 2]] @ self.P
        acc = pin.getFrameClassicalAcceleration(self.m, self.d, fid, pin.LOCAL_WORLD_ALIGNED)
        return self.d.oMf[fid].translation[[0, 2]], J, acc.linear[[0, 2]]

    def constrained(self, q, dq, u):
        _, J, drift = self.toe(q, dq, "right_toe")
        tau = self.to_pin(self.w.B @ u)
        a = pin.forwardDynamics(
            self.m, self.d, self.to_pin(q), self.to_pin(dq), tau, J @ self.P.T, drift
        )
        return self.from_pin(a), self.d.lambda_c.copy()

    def impulse(self, q, dq):
        _, J_sw, _ = self.toe(q, dq, "left_toe")
        v_plus = pin.impulseDynamics(
            self.m, self.d, self.to_pin(q), self.to_pin(dq), J_sw @ self.P.T
        )
        return self.from_pin(v_plus), self.d.impulse_c.copy()


@pytest.fixture(scope="module")
def oracle(walker):
    return PinOracle(walker)


def test_mass_matrix_matches_crba_with_armature(walker, oracle):
    for q, _ in random_walker_states(N_STATES, seed=1):
        assert rel_err(walker.D(q), oracle.D(q)) < TOL


def test_armature_is_reflected_rotor_inertia(walker):
    # 50^2 * 3.32e-4 kg m^2 on each actuated joint, nothing on the base
    np.testing.assert_allclose(walker.armature, [0, 0, 0, 0.83, 0.83, 0.83, 0.83], atol=1e-12)
    q = np.array([0.0, 0.6, 0.1, 2.2, 0.5, 3.1, 0.7])
    bare = walker.pin_model.copy()
    bare.armature[:] = 0.0
    M = pin.crba(bare, bare.createData(), np.asarray(q)[np.argsort(walker.perm)])
    # D - D_without_armature is the armature on the diagonal, nothing else
    P = np.zeros((7, 7))
    for k, p in enumerate(walker.perm):
        P[p, k] = 1.0
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(
        np.array(walker.D(q)) - P.T @ M @ P, np.diag(walker.armature), atol=1e-12
    )


def test_coriolis_gravity_and_rnea(walker, oracle):
    for q, dq in random_walker_states(N_STATES, seed=2):
        assert rel_err(walker.C(q, dq), oracle.C(q, dq)) < TOL
        assert rel_err(walker.G(q), oracle.G(q)) < TOL
        assert rel_err(walker.h(q, dq), oracle.h(q, dq)) < TOL
        # C dq + G is the RNEA at zero acceleration
        Cdq_G = np.array(walker.C(q, dq)) @ dq + np.array(walker.G(q)).ravel()
        assert rel_err(Cdq_G, oracle.h(q, dq)) < TOL


def test_toe_jacobian_drift_and_position(walker, oracle):
    for q, dq in random_walker_states(N_STATES, seed=3):
        p, J, drift = oracle.toe(q, dq, "right_toe")
        assert rel_err(walker.p_stance(q), p) < TOL
        assert rel_err(walker.J(q), J) < TOL
        assert rel_err(walker.dJdq(q, dq), drift) < TOL
        p, J, drift = oracle.toe(q, dq, "left_toe")
        assert rel_err(walker.p_swing(q), p) < TOL
        assert rel_err(walker.J_swing(q), J) < TOL
        assert rel_err(walker.dJdq_swing(q, dq), drift) < TOL


def test_toe_position_formula_of_rabbit_md(walker):
    # p_x = x + 0.4 sin(th + q1) + 0.4 sin(th + q1 + q2), p_z likewise with cos
    for q, _ in random_walker_states(20, seed=4):
        x, z, th, q1, q2 = q[0], q[1], q[2], q[3], q[4]
        px = x + 0.4 * np.sin(th + q1) + 0.4 * np.sin(th + q1 + q2)
        pz = z + 0.4 * np.cos(th + q1) + 0.4 * np.cos(th + q1 + q2)
        np.testing.assert_allclose(np.array(walker.p_stance(q)).ravel(), [px, pz], atol=1e-12)


def test_constrained_dynamics_match_kkt_solve(walker, oracle):
    rng = np.random.default_rng(5)
    for q, dq in random_walker_states(N_STATES, seed=5):
        u = rng.uniform(-1.0, 1.0, 4)
        x = np.concatenate([q, dq])
        ddq_ref, lam_ref = oracle.constrained(q, dq, u)
        dx = np.array(walker.f(x, u)).ravel()
        assert rel_err(dx[:7], dq) < TOL
        assert rel_err(dx[7:], ddq_ref) < TOL
        assert rel_err(walker.grf(x, u), lam_ref) < TOL
        # the implicit residual vanishes at the explicit solution
        r = np.array(walker.residual(x, u, dx[7:], walker.grf(x, u))).ravel()
        assert np.abs(r).max() < 1e-9 * max(1.0, np.abs(lam_ref).max())


def test_impact_matches_impulse_dynamics_then_relabel(walker, oracle):
    R = walker.relabel_matrix
    for q, dq in random_walker_states(N_STATES, seed=6):
        x = np.concatenate([q, dq])
        x_plus, impulse, _ = (np.array(o).ravel() for o in walker.impact(x))
        v_ref, imp_ref = oracle.impulse(q, dq)
        assert rel_err(x_plus[:7], R @ q) < TOL
        assert rel_err(x_plus[7:], R @ v_ref) < TOL
        assert rel_err(impulse, imp_ref) < TOL
        # the new stance toe (relabelled "right") does not move after the impact
        v_toe = np.array(walker.J(x_plus[:7])).dot(x_plus[7:])
        assert np.abs(v_toe).max() < 1e-9 * max(1.0, np.abs(dq).max())


def test_mass_matrix_symmetric_positive_definite(walker):
    for q, _ in random_walker_states(N_STATES, seed=7):
        D = np.array(walker.D(q))
        np.testing.assert_array_equal(D, D.T)
        assert np.linalg.eigvalsh(D).min() > 0.0


def test_ddot_minus_two_c_is_skew(walker):
    q = ca.SX.sym("q", 7)
    dq = ca.SX.sym("dq", 7)
    Dvec = ca.vec(walker.D(q))
    Ddot = ca.reshape(ca.jtimes(Dvec, q, dq), 7, 7)  # dD/dt along dq, exact
    N = ca.Function("N", [q, dq], [Ddot - 2 * walker.C(q, dq)])
    for qq, dd in random_walker_states(N_STATES, seed=8):
        Nm = np.array(N(qq, dd))
        assert np.abs(Nm + Nm.T).max() < 1e-9 * max(1.0, np.abs(Nm).max())


def test_relabel_is_an_involution(walker):
    R = walker.relabel_matrix
    np.testing.assert_array_equal(R @ R, np.eye(7))
    x = np.arange(14.0)
    np.testing.assert_array_equal(walker.relabel(walker.relabel(x)), x)
    np.testing.assert_array_equal(walker.relabel(x)[:7], [0, 1, 2, 5, 6, 3, 4])


def test_passive_stance_dynamics_conserve_energy(walker):
    """u = 0, stance toe pinned: the contact force does no work, so E is constant.

    RK4 over 1 s at 0.5 ms: the local error is O(dt^5), the 2000-step drift ~1e-10
    relative, far below the 1e-6 bound; a wrong Coriolis or drift term breaks it at 1e-2.
    """
    q0 = np.array([-0.4423, 0.6366, 0.1178, 2.1660, 0.5013, 3.0865, 0.7103])
    J = np.array(walker.J(q0))
    dq0 = np.array([1.3, 0.9, -0.4, 2.4, 0.1, -1.8, 1.8])
    dq0 = dq0 - np.linalg.pinv(J) @ (J @ dq0)  # consistent with the pinned toe
    x = np.concatenate([q0, dq0])
    u = np.zeros(4)
    step = _rk4(walker.f, 5e-4)
    E0 = float(walker.energy(x))
    for _ in range(2000):
        x = np.array(step(x, u)).ravel()
    E1 = float(walker.energy(x))
    assert abs(E1 - E0) / abs(E0) < 1e-6


def _rk4(f, dt):
    x = ca.SX.sym("x", 14)
    u = ca.SX.sym("u", 4)
    k1 = f(x, u)
    k2 = f(x + dt / 2 * k1, u)
    k3 = f(x + dt / 2 * k2, u)
    k4 = f(x + dt * k3, u)
    return ca.Function("rk4", [x, u], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


@needs_frost
def test_frost_first_node_has_stance_toe_at_origin(walker):
    data = np.load(FROST / "ascend_0.05.npz")
    p = np.array(walker.p_stance(data["q"][:, 0])).ravel()
    assert np.abs(p).max() < 1e-3


def test_gravity_is_potential_gradient(walker):
    """G = dV/dq with V = M g z_com: ties G, the COM and the masses together."""
    q = ca.SX.sym("q", 7)
    V = walker.total_mass * 9.81 * walker.com(q)[1]
    dV = ca.Function("dV", [q], [ca.gradient(V, q)])
    for qq, _ in random_walker_states(20, seed=9):
        assert rel_err(dV(qq), walker.G(qq)) < TOL


@pytest.mark.parametrize("s", [0.9, 1.0, 1.1])
def test_mass_scaled_functions_are_the_scaled_dynamics_with_the_scale_an_input(walker, s):
    """A plan on an estimate of the plant's mass scale takes s as an input: its
    dynamics (x, u, s) are those of scaled_dynamics(s) and its residual vanishes
    there; at s = 1 they are the walker's own (1e-9 of the accelerations' size:
    the same graph up to rounding)."""
    stance, residual = walker.mass_scaled()
    f, grf, _ = walker.scaled_dynamics(s)
    rng = np.random.default_rng(13)
    for q, dq in random_walker_states(10, seed=13):
        x, u = np.concatenate([q, dq]), rng.uniform(-20, 20, 4)
        dx, lam = (np.array(a).ravel() for a in stance(x, u, s))
        scale = max(1.0, np.abs(dx).max(), np.abs(lam).max())
        assert np.abs(dx - np.array(f(x, u)).ravel()).max() < 1e-9 * scale
        assert np.abs(lam - np.array(grf(x, u)).ravel()).max() < 1e-9 * scale
        r = np.array(residual(x, u, dx[7:], lam, s)).ravel()
        assert np.abs(r).max() < 1e-9 * scale
        if s != 1.0:  # the nominal solution does not solve the scaled equations
            dx1, lam1 = (np.array(a).ravel() for a in (walker.f(x, u), walker.grf(x, u)))
            assert np.abs(np.array(residual(x, u, dx1[7:], lam1, s))).max() > 1e-3 * scale


def test_scaled_dynamics_solve_the_scaled_equations(walker):
    """Plant mismatch: s D(q) ddq + h = b B u + J^T lam and J ddq + dJ dq = 0 hold."""
    s, b = 1.1, 0.9
    f, grf, impact = walker.scaled_dynamics(s, b)
    rng = np.random.default_rng(12)
    for q, dq in random_walker_states(20, seed=12):
        u = rng.uniform(-1, 1, 4)
        x = np.concatenate([q, dq])
        ddq = np.array(f(x, u)).ravel()[7:]
        lam = np.array(grf(x, u)).ravel()
        D, h, J = (np.array(walker.D(q)), np.array(walker.h(q, dq)).ravel(), np.array(walker.J(q)))
        r = s * D @ ddq + h - b * walker.B @ u - J.T @ lam
        assert np.abs(r).max() < 1e-9 * max(1.0, np.abs(h).max())
        assert np.abs(J @ ddq + np.array(walker.dJdq(q, dq)).ravel()).max() < 1e-9
        x_plus = np.array(impact(x)[0]).ravel()
        assert np.abs(np.array(walker.J(x_plus[:7])) @ x_plus[7:]).max() < 1e-9
    assert walker.scaled_dynamics(1.0, 1.0)[0] is walker.f
