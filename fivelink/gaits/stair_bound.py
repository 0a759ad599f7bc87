"""The swing toe's stair checks of a step NLP: the toe's positions inside a collocation
interval, and the C2 lower bound of its height over the stairs (symbolic in the rises)."""

from __future__ import annotations

import casadi as ca

from .. import limits
from ..robot.coordinates import NQ
from .bezier import hermite_basis
from .gait import GaitOptions

__all__ = ["hermite_positions", "stair_bound"]


def hermite_positions(X, tau: float, dt: float):
    """Positions (7, K) at local phase tau of every interval, on the Hermite cubic
    through the node states X (14, K+1) (position slopes dq)."""
    h00, h10, h01, h11 = hermite_basis(tau)
    q, dq = X[:NQ, :], X[NQ:, :]
    return h00 * q[:, :-1] + h10 * dt * dq[:, :-1] + h01 * q[:, 1:] + h11 * dt * dq[:, 1:]


def _ramp(xi, width: float):
    """0 for xi <= 0, 1 for xi >= width, quintic smootherstep in between (C2)."""
    r = ca.fmin(ca.fmax(xi / width, 0), 1)
    return r**3 * (10 - 15 * r + 6 * r**2)


def stair_bound(x, behind, ahead, step_length: float, options: GaitOptions, x_lift):
    """C2 lower bound of the swing toe's height (symbolic in x and the two rises: behind
    the stance stair, its top at -behind, and ahead, the next stair's top): each stair's
    top reaches edge_margin past its edge, then a ramp of width edge_ramp joins the
    lower stair; the ramps sit before a rising riser (rise > 0), after a falling one.
    Over each riser (rise != 0) a bump of riser_clearance rises on a ramp that ends
    edge_margin before the riser and falls on one that starts edge_margin after it.
    Over the stair behind, tread_clearance rises past the toe's lift-off point x_lift
    (:data:`~fivelink.limits.TREAD_LIFT_RUN`) and leaves with that stair's top."""
    ramp, margin, lift = options.edge_ramp, options.edge_margin, options.riser_clearance

    def shift(rise):
        return ca.if_else(rise > 0, margin + ramp, -margin)

    def bump(rise, riser):
        height = ca.if_else(ca.fabs(rise) > 0, lift, 0.0)
        return height * (_ramp(x - riser + margin + ramp, ramp) - _ramp(x - riser - margin, ramp))

    riser_now = -options.nose_setback
    riser_next = step_length - options.nose_setback
    leaves_behind = _ramp(x - riser_now + shift(behind), ramp)  # 0 over the stair behind
    start, run = limits.TREAD_LIFT_RUN
    return (  # a tread clearance of 0 leaves no term: SX folds 0 * e
        -behind
        + behind * leaves_behind
        + ahead * _ramp(x - riser_next + shift(ahead), ramp)
        + bump(behind, riser_now)
        + bump(ahead, riser_next)
        + options.tread_clearance * _ramp(x - x_lift - start, run) * (1 - leaves_behind)
    )
