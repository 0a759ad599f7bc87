"""The damped pendulum the nmpc and codegen tests share, and its regulator."""

from __future__ import annotations

import casadi as ca
import numpy as np

import nmpc


def pendulum() -> ca.Function:
    """A damped pendulum, nonlinear: x = [angle, rate], u = torque."""
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u", 1)
    return ca.Function("f", [x, u], [ca.vertcat(x[1], -9.81 * ca.sin(x[0]) - 0.1 * x[1] + u)])


def pendulum_regulator(
    backend: str,
    N: int = 12,
    Q=(10.0, 1.0),
    x_min=(-np.inf, -3.0),
    x_max=(np.inf, 3.0),
    **options,
) -> nmpc.RegulatorNMPC:
    """R-NMPC to the hanging rest: dt 0.05 s, |u| <= 4, |rate| <= 3 (x_min, x_max None:
    no state bounds), in process unless ``codegen`` says otherwise; ``options``: further
    RegulatorNMPC options."""
    options.setdefault("codegen", False)
    return nmpc.RegulatorNMPC(
        pendulum(),
        2,
        1,
        0.05,
        N,
        Q=list(Q),
        R=0.1,
        x_set=[0.0, 0.0],
        u_set=[0.0],
        u_min=-4.0,
        u_max=4.0,
        x_min=None if x_min is None else list(x_min),
        x_max=None if x_max is None else list(x_max),
        backend=backend,
        **options,
    )
