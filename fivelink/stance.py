"""TT-NMPC in the stance leg's minimal coordinates.

With the stance toe pinned, the base position and velocity are functions of the
angles and their rates (the toe does not move), so the stance dynamics live in 10
states, x_r = [pitch, q1R, q2R, q1L, q2L, their rates], not 14. The controller
predicts in x_r: its QP loses the four modes no input reaches (toe position and
velocity) and is about half the work per Riccati stage ((10 + 4)^3 against
(14 + 4)^3). It takes and returns the plant's 14-state world-frame quantities; the
base rows of Q and of the bounds drop out (they are not independent any more).

Reconstruction of the full state from x_r, stance toe at the origin:
base = -(toe offset from the hip)(angles), base rate = -J[:, 2:] (angle rates), since
J = [I_2 | J_angles] for the toe's x, z rows (the base translation moves the toe one
for one).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

import nmpc

from .robot.model import Walker

__all__ = ["REDUCED", "StanceTrackingNMPC", "full_state", "stance_functions"]

# rows of the 14-state kept in the minimal coordinates
REDUCED = np.array([2, 3, 4, 5, 6, 9, 10, 11, 12, 13])


def full_state(walker: Walker, x_r):
    """x (14,) with the stance toe at the origin from x_r (10,); SX, MX or numbers."""
    angles, rates = x_r[:5], x_r[5:]
    q0 = ca.vertcat(0, 0, angles)
    base = -walker.p_stance(q0)  # the toe at the origin
    q = ca.vertcat(base, angles)
    J = walker.J(q)
    base_rate = -ca.mtimes(J[:, 2:], rates)
    return ca.vertcat(q, base_rate, rates)


def stance_functions(walker: Walker):
    """(f_r (x_r, u) -> dx_r/dt, to_full x_r -> x, contact force (x_r, u) -> lam,
    swing toe (x_r) -> [x, z] relative to the stance toe), as casadi.Functions."""
    xr = ca.SX.sym("xr", 10)
    u = ca.SX.sym("u", 4)
    x = full_state(walker, xr)
    dx = walker.f(x, u)
    f_r = ca.Function("f_stance", [xr, u], [dx[REDUCED]], ["x", "u"], ["dx"])
    to_full = ca.Function("stance_full", [xr], [x])
    grf = ca.Function("grf_stance", [xr, u], [walker.grf(x, u)])
    swing = ca.Function("swing_toe_stance", [xr], [walker.p_swing(x[:7])])
    return f_r, to_full, grf, swing


def _reduce(v):
    v = np.asarray(v, float)
    return v[REDUCED] if v.ndim == 1 else v[REDUCED, :]


class StanceTrackingNMPC(nmpc.TrackingNMPC):
    """nmpc.TrackingNMPC on x_r; states, references and previews are the 14-state
    ones (they are reduced on the way in).

    Args: the walker, then as nmpc.TrackingNMPC with 14-state Q (its 10 x 10 block
    on x_r is used), x_ref (14, T+1), bounds x_min, x_max (14,). ``contact``: the
    friction-cone rows (mu, normal force min) on the predicted stance force, or None.
    ``swing_foot_weight``: weight of the swing toe's position relative to the stance
    toe, against the reference's.
    """

    def __init__(
        self,
        walker: Walker,
        dt: float,
        N: int,
        Q,
        R,
        x_ref,
        u_ref,
        x_min=None,
        x_max=None,
        contact=None,
        swing_foot_weight: float = 0.0,
        **kwargs,
    ):
        f_r, self._to_full, grf, swing = stance_functions(walker)
        Q = np.asarray(Q, float)
        Q_r = Q[np.ix_(REDUCED, REDUCED)] if Q.ndim == 2 else Q
        Q_term = kwargs.pop("Q_term", None)
        if Q_term is not None:
            Q_term = np.asarray(Q_term, float)[np.ix_(REDUCED, REDUCED)]
        if contact is not None:
            mu, lam_min = contact
            xr, u = ca.SX.sym("xr", 10), ca.SX.sym("u", 4)
            lam = grf(xr, u)
            h = ca.vertcat(lam[1], lam[0] - mu * lam[1], -lam[0] - mu * lam[1])
            kwargs.update(
                path=ca.Function("contact", [xr, u], [h]),
                path_min=[lam_min, -np.inf, -np.inf],
                path_max=[np.inf, 0.0, 0.0],
            )
        if swing_foot_weight > 0:
            kwargs.update(output=swing, output_weight=swing_foot_weight * np.eye(2))
        super().__init__(
            f_r,
            10,
            4,
            dt,
            N,
            Q_r,
            R,
            x_ref,
            u_ref,
            x_min=None if x_min is None else _reduce(x_min),
            x_max=None if x_max is None else _reduce(x_max),
            Q_term=Q_term,
            **kwargs,
        )

    def set_reference(self, x_ref, u_ref) -> None:
        super().set_reference(_reduce(x_ref), u_ref)

    def set_preview(self, k_abs: int, w) -> None:
        super().set_preview(k_abs, _reduce(w))

    def set_disturbance(self, w) -> None:
        """As :meth:`nmpc.TrackingNMPC.set_disturbance`, w in the 14 full states (its
        stance coordinates are taken) or the 10 reduced ones."""
        if w is not None and np.asarray(w).size == 14:
            w = _reduce(w)
        super().set_disturbance(w)

    def controller_state(self, x) -> np.ndarray:
        """The controller's state x_r (10,) of a plant state x (14,) (x_r itself passes)."""
        x = np.asarray(x, float).reshape(-1)
        return _reduce(x) if x.size == 14 else x

    def problem_data(self, x, k: int = 0, w_preview=None):
        if w_preview is not None:
            w_preview = _reduce(w_preview)
        return super().problem_data(self.controller_state(x), k, w_preview)

    def predict(self, x, u) -> np.ndarray:
        """x_r (10,) one sample after the plant state x (14,) or x_r (10,) under u."""
        return super().predict(self.controller_state(x), u)

    def step(self, x, k: int = 0, w_preview=None):
        """Solve at the plant's state x (14,) (or x_r (10,)); the result's X, U are
        the prediction in x_r."""
        if w_preview is not None:
            w_preview = _reduce(w_preview)
        return super().step(self.controller_state(x), k, w_preview)
