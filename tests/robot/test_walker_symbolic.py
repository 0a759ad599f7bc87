"""The five-link walker on the local-frame symbolic layer: the same numbers as before
the rewrite, and the same as numerical Pinocchio.

``data/walker_reference.npz`` holds every walker function's value at 25 random states,
computed by the world-frame implementation of fivelink/robot/symbolic.py at commit
8f32eeb (the last one before the local-frame recursions). The rewrite reorders the
sums, so the values differ by round-off only: measured 7e-15 relative at most; the
bound 1e-12 (relative to max(1, |value|), values up to ~600) is what "the walker's
closed-loop results do not change" needs. Against Pinocchio (crba, rnea, frame
Jacobians and drifts, a KKT solve for the stance dynamics and the impact) the bound is
the 1e-9 of the other symbolic tests (erd_robots).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from erd_robots import TOL, crba, rel_err

from conftest import random_walker_states

REFERENCE = Path(__file__).parent / "data" / "walker_reference.npz"
SAME = 1e-12


@pytest.fixture(scope="module")
def reference():
    return np.load(REFERENCE)


def _values(walker, ref, i: int) -> dict:
    q, dq, u = ref["q"][i], ref["dq"][i], ref["u"][i]
    x = np.r_[q, dq]
    x_plus, impulse, v_trailing = walker.impact(x)
    return {
        "D": walker.D(q),
        "C": walker.C(q, dq),
        "G": walker.G(q),
        "h": walker.h(q, dq),
        "J": walker.J(q),
        "dJdq": walker.dJdq(q, dq),
        "J_swing": walker.J_swing(q),
        "dJdq_swing": walker.dJdq_swing(q, dq),
        "p_stance": walker.p_stance(q),
        "p_swing": walker.p_swing(q),
        "f": walker.f(x, u),
        "grf": walker.grf(x, u),
        "residual": walker.residual(x, u, ref["ddq"][i], ref["lam"][i]),
        "x_plus": x_plus,
        "impulse": impulse,
        "v_trailing": v_trailing,
        "guard": walker.guard(x, ref["h_stair"][i]),
        "energy": walker.energy(x),
        "com": walker.com(q),
    }


def test_walker_functions_unchanged_by_the_rewrite(walker, reference):
    for i in range(len(reference["q"])):
        for name, value in _values(walker, reference, i).items():
            assert rel_err(value, reference[name][i]) < SAME, name


class _Pin:
    """Pinocchio's numerics in the walker's coordinate order."""

    def __init__(self, walker):
        self.w, self.m = walker, walker.pin_model
        self.d = self.m.createData()
        self.P = np.zeros((7, 7))  # q_pin = P q
        for k, p in enumerate(walker.perm):
            self.P[p, k] = 1.0

    def dynamics(self, q, dq):
        qp, vp = self.P @ q, self.P @ dq
        D = self.P.T @ crba(self.m, self.d, qp) @ self.P
        C = self.P.T @ pin.computeCoriolisMatrix(self.m, self.d, qp, vp) @ self.P
        G = self.P.T @ pin.computeGeneralizedGravity(self.m, self.d, qp)
        h = self.P.T @ pin.rnea(self.m, self.d, qp, vp, np.zeros(7))
        return D, C, G, h

    def toe(self, q, dq, frame):
        qp, vp = self.P @ q, self.P @ dq
        pin.forwardKinematics(self.m, self.d, qp, vp, np.zeros(7))
        pin.computeJointJacobians(self.m, self.d, qp)
        pin.updateFramePlacements(self.m, self.d)
        fid = self.m.getFrameId(frame)
        ref = pin.LOCAL_WORLD_ALIGNED
        J = pin.getFrameJacobian(self.m, self.d, fid, ref)[[0, 2]] @ self.P
        drift = pin.getFrameClassicalAcceleration(self.m, self.d, fid, ref).linear[[0, 2]]
        return J, drift


def test_walker_dynamics_and_impact_match_pinocchio(walker):
    oracle = _Pin(walker)
    rng = np.random.default_rng(21)
    for q, dq in random_walker_states(25, seed=21):
        u = rng.uniform(-1.0, 1.0, 4)
        x = np.r_[q, dq]
        D, C, G, h = oracle.dynamics(q, dq)
        assert rel_err(walker.D(q), D) < TOL
        assert rel_err(walker.C(q, dq), C) < TOL
        assert rel_err(walker.G(q), G) < TOL
        # stance toe pinned: D ddq + h = B u + J^T lam, J ddq + drift = 0
        J, drift = oracle.toe(q, dq, walker.stance_frame)
        K = np.block([[D, -J.T], [J, np.zeros((2, 2))]])
        sol = np.linalg.solve(K, np.r_[walker.B @ u - h, -drift])
        assert rel_err(walker.f(x, u), np.r_[dq, sol[:7]]) < TOL
        assert rel_err(walker.grf(x, u), sol[7:]) < TOL
        # swing-toe impact: D (dq+ - dq) = J_sw^T Lambda, J_sw dq+ = 0, then relabel
        J_sw, _ = oracle.toe(q, dq, walker.swing_frame)
        K = np.block([[D, -J_sw.T], [J_sw, np.zeros((2, 2))]])
        sol = np.linalg.solve(K, np.r_[D @ dq, np.zeros(2)])
        x_plus, impulse, v_trailing = walker.impact(x)
        R = walker.relabel_matrix
        assert rel_err(x_plus, np.r_[R @ q, R @ sol[:7]]) < TOL
        assert rel_err(impulse, sol[7:]) < TOL
        assert rel_err(v_trailing, J @ sol[:7]) < TOL
