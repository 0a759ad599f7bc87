"""Offset-free NMPC: the controller's one-step prediction error as a disturbance estimate;
the gap of a model whose mass matrix is scaled by an estimate."""

from __future__ import annotations

import casadi as ca
import numpy as np

import nmpc
from nmpc.ocp import discretize

from ..robot.coordinates import mass_scaled_stance_dynamics

__all__ = ["MassScaleGap", "ModelErrorEstimate"]


class ModelErrorEstimate:
    """The controller model's one-step prediction error in its own coordinates,
    e_k = x_{k+1} - F(x_k, u_k) with the input applied, low-pass filtered
    (w <- w + gain (e_k - w)), set as the right-hand side of every dynamics row of the
    horizon, so that a persistent model error (a plant heavier than the model) is
    predicted instead of being left to the feedback. ``gain`` 0 turns it off; clear it
    at every impact (the state jump is the impact's, and the legs swap roles)."""

    def __init__(self, ctl: nmpc.TrackingNMPC, gain: float):
        self.ctl, self.gain = ctl, float(gain)
        self.w = np.zeros(ctl.nx)

    def update(self, x_prev: np.ndarray, u: np.ndarray, x_next: np.ndarray) -> None:
        """After a sample without impact: x_prev -> x_next under the applied u."""
        if self.gain <= 0:
            return
        error = self.ctl.controller_state(x_next) - self.ctl.predict(x_prev, u)
        self.w = self.w + self.gain * (error - self.w)
        self.ctl.set_disturbance(self.w)

    def clear(self) -> None:
        self.w = np.zeros(self.ctl.nx)
        self.ctl.set_disturbance(None)


class MassScaleGap:
    """The stance controller's dynamics rows on the walker with its mass matrix scaled
    by an estimate s (:class:`~fivelink.climb.mass_estimate.MassScaleEstimate`): the
    one-period gap F_s(x, u) - F(x, u) of the controller's own discretization, at the
    reference's samples (:meth:`nmpc.TrackingNMPC.set_model_gap`). The controller's
    generated code stays the nominal model's; only its right-hand sides move. Its
    friction-cone rows keep the nominal contact force (at the same state and torque
    they differ by (s - 1) times the force of the toe's drift, Lambda dJ dq)."""

    def __init__(self, ctl, walker):
        ocp, nx, nu = ctl.ocp, ctl.nx, ctl.nu
        f_s = mass_scaled_stance_dynamics(walker)
        x, v, u, s = ca.SX.sym("x", nx), ca.SX.sym("v", nu + 1), ca.SX.sym("u", nu), ca.SX.sym("s")
        # the scale as one more input, so that the controller's own discretization takes it
        f_v = ca.Function("f_v", [x, v], [f_s(x, v[:nu], v[nu])])
        F = discretize(f_v, nx, nu + 1, ocp.dt, ocp.integrator, ocp.substeps, ocp.space)
        self._gap = ca.Function("gap", [x, u, s], [F(x, ca.vertcat(u, s)) - F(x, ca.vertcat(u, 1))])
        self.ctl, self.scale = ctl, 1.0
        """the scale in effect (1: no gap)"""

    def apply(self, scale: float) -> None:
        """The controller's rows on the model with mass scale `scale` (1: its own)."""
        scale = float(scale)
        if scale == self.scale:
            return
        self.scale = scale
        if scale == 1.0:
            self.ctl.set_model_gap(None)
            return
        x, u = ca.SX.sym("x", self.ctl.nx), ca.SX.sym("u", self.ctl.nu)
        self.ctl.set_model_gap(ca.Function("gap_s", [x, u], [self._gap(x, u, scale)]))
