"""Figures of a gait computed from its arrays (the library's index, the tests)."""

from __future__ import annotations

import numpy as np

from ..robot.coordinates import ACTUATED, NQ, reset_map
from .bezier import bezier, bezier_derivative, derivative_coefficients
from .gait import Gait

__all__ = ["gait_metrics"]


def gait_metrics(
    walker, gait: Gait, lam_mid: np.ndarray | None = None, target: np.ndarray | None = None
) -> dict:
    """Figures of a gait computed from its arrays: torque size and cost, step length,
    touchdown height, stance-toe drift, impact-reset error (max |reset(x_T) - target|,
    target None: the gait's own start x_0), contact-force and impulse margins, posture
    (pitch and knee ranges, hip height) at the nodes and midpoints, agreement of the
    joints with the Bezier polynomials and their derivatives."""
    K, T = gait.nodes - 1, gait.duration
    q_all = np.hstack([gait.x[:NQ], gait.x_mid[:NQ]])
    drift = np.abs(np.array(walker.p_stance.map(q_all.shape[1])(q_all))).max()
    x_reset, impulse, v_trailing = reset_map(walker, gait.x[:, K])
    target = gait.x[:, 0] if target is None else np.asarray(target, dtype=float)
    lam = gait.lam if lam_mid is None else np.hstack([gait.lam, lam_mid])
    toe_T = np.array(walker.p_swing(gait.x[:NQ, K])).ravel()
    # the virtual constraints hold from gait.bezier_start on (0 but for a late reveal)
    s_nodes, s_mid = gait.phase(gait.t), gait.phase((gait.t[:-1] + gait.t[1:]) / 2)
    on, on_mid = s_nodes > -1e-9, s_mid > 0
    T_vc = T - gait.bezier_start
    vc_velocity = bezier_derivative(gait.bezier, s_nodes[on]) / T_vc
    ddalpha = derivative_coefficients(gait.bezier)
    vc_acceleration = bezier_derivative(ddalpha, s_nodes[on]) / T_vc**2
    vc_joints = bezier(gait.bezier, s_mid[on_mid])
    knees = q_all[[4, 6]]
    dt = np.diff(gait.t)
    u2, um2 = np.sum(gait.u**2, axis=0), np.sum(gait.u_mid**2, axis=0)
    return {
        "height": gait.height,
        "direction": gait.direction,
        "nodes": gait.nodes,
        "bezier_degree": gait.bezier.shape[1] - 1,
        "duration_s": gait.duration,
        "step_length_m": float(toe_T[0]),
        "touchdown_z_m": float(toe_T[1]),
        "torque_cost": float(np.sum(dt / 6 * (u2[:-1] + 4 * um2 + u2[1:]))),
        "max_abs_u": float(max(np.abs(gait.u).max(), np.abs(gait.u_mid).max())),
        "max_toe_drift_m": float(drift),
        "reset_error": float(np.abs(x_reset - target).max()),
        "impulse_Ns": impulse.tolist(),
        "v_trailing_mps": v_trailing.tolist(),
        "min_normal_force_N": float(lam[1].min()),
        "max_friction_ratio": float(np.max(np.abs(lam[0]) / lam[1])),
        "impulse_friction_ratio": float(abs(impulse[0]) / impulse[1]),
        "pitch_range_rad": [float(q_all[2].min()), float(q_all[2].max())],
        "knee_range_rad": [float(knees.min()), float(knees.max())],
        "hip_z_max_m": float(q_all[1].max()),
        "vc_midpoint_error": float(np.abs(gait.x_mid[ACTUATED][:, on_mid] - vc_joints).max()),
        "vc_velocity_error": float(np.abs(gait.x[NQ + 3 :, on] - vc_velocity).max()),
        "vc_acceleration_error": float(np.abs(gait.dx[NQ + 3 :, on] - vc_acceleration).max()),
    }


_PROBLEMS: dict = {}
