"""Offset-free NMPC: the controller's one-step prediction error as a disturbance estimate."""

from __future__ import annotations

import numpy as np

import nmpc

__all__ = ["ModelErrorEstimate"]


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
