"""The geometry of the state: a vector space by default, a Lie group when it is given.

A state whose configuration holds a unit quaternion (a floating base, a ball joint) is
not a vector space: x + h f is not a motion and x - x_ref is not an error (q and -q
are one rotation). Such a state is stored in its own coordinates x (nx,) (positions,
a quaternion (x, y, z, w), velocities) and moved by tangent vectors dx (ndx,),
ndx <= nx, with two CasADi Functions:

    integrate(x, dx) -> x (+) dx (nx,)        difference(x0, x1) -> x1 (-) x0 (ndx,)

With them the OCP

- takes f(x, u) as the tangent rate (ndx,) and steps on the group: forward Euler is
  x (+) h f(x, u); RK4 evaluates its stages at x (+) h/2 k1, ... and steps with
  x (+) h/6 (k1 + 2 k2 + 2 k3 + k4), the stage rates taken as tangent vectors at the
  step's start (exact for a constant body twist, and what a short control step needs);
- weighs the error x (-) x_ref with Q and the terminal P, both (ndx, ndx);
- keeps its dynamics rows x_{k+1} - F(x_k, u_k) - w_k = 0 in x's own coordinates.
  F lands on the group, so these rows hold every x_{k+1} on it exactly, and the
  coefficient of x_{k+1} stays the identity that the Riccati recursion, HPIPM and
  FATROP's stage form need. Rows written as F (-) x_{k+1} would have ndx < nx rows
  and leave a quaternion's norm free (a singular KKT system).

Without the two Functions every expression is built by the operations a vector space
uses, in the same order as before they existed, so Euclidean problems are unchanged
to the bit.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .errors import ConfigurationError

__all__ = ["StateSpace", "discretize", "INTEGRATORS"]

INTEGRATORS = ("euler", "rk4")


class StateSpace:
    """x (nx,) in its own coordinates, moved and compared by tangent vectors (ndx,).

    Args:
        nx: size of x.
        difference: None (x1 - x0), or a casadi.Function (x0 (nx,), x1 (nx,)) ->
            x1 (-) x0 (ndx,).
        integrate: None (x + dx), or a casadi.Function (x (nx,), dx (ndx,)) ->
            x (+) dx (nx,). Given together with ``difference`` or not at all.
    """

    def __init__(self, nx: int, difference=None, integrate=None):
        self.nx = int(nx)
        self.difference, self.integrate = difference, integrate
        if difference is None and integrate is None:
            self.ndx = self.nx
            return
        if difference is None or integrate is None:
            given = "state_difference" if integrate is None else "state_integrate"
            raise ConfigurationError(
                f"{given} is given alone; a Lie-group state needs both state_difference "
                f"(x0, x1) -> x1 (-) x0 and state_integrate (x, dx) -> x (+) dx"
            )
        for fun, name in ((difference, "state_difference"), (integrate, "state_integrate")):
            if not isinstance(fun, ca.Function) or fun.n_in() != 2 or fun.n_out() != 1:
                raise ConfigurationError(
                    f"{name} is {fun!r}; it must be a casadi.Function of two inputs, one output"
                )
        self.ndx = int(difference.numel_out(0))
        if difference.numel_in(0) != nx or difference.numel_in(1) != nx or not 1 <= self.ndx <= nx:
            raise ConfigurationError(
                f"state_difference must map (x0 ({nx},), x1 ({nx},)) to dx (ndx,) with "
                f"1 <= ndx <= {nx}; got {difference}"
            )
        if (
            integrate.numel_in(0) != nx
            or integrate.numel_in(1) != self.ndx
            or (integrate.numel_out(0) != nx)
        ):
            raise ConfigurationError(
                f"state_integrate must map (x ({nx},), dx ({self.ndx},)) to x ({nx},); "
                f"got {integrate}"
            )

    @property
    def euclidean(self) -> bool:
        """True when x is a plain vector (no Functions given)."""
        return self.difference is None

    def error(self, x_ref, x):
        """x (-) x_ref (ndx,): x - x_ref in a vector space."""
        return x - x_ref if self.euclidean else self.difference(x_ref, x)

    def advance(self, x, dx):
        """x (+) dx (nx,): x + dx in a vector space."""
        return x + dx if self.euclidean else self.integrate(x, dx)

    def linearize(self, F: ca.Function, x, u) -> tuple[np.ndarray, np.ndarray]:
        """(A (ndx, ndx), B (ndx, nu)) of the discrete step F at (x, u) in tangent
        coordinates: dx_next = F(x (+) dx, u + du) (-) F(x, u) to first order."""
        nu = F.numel_in(1)
        x0, u0 = ca.DM(np.asarray(x, float)), ca.DM(np.asarray(u, float))
        dx, du = ca.SX.sym("dx", self.ndx), ca.SX.sym("du", nu)
        moved = self.error(F(x0, u0), F(self.advance(x0, dx), u0 + du))
        AB = ca.Function("AB", [dx, du], [ca.jacobian(moved, dx), ca.jacobian(moved, du)])
        A, B = AB(np.zeros(self.ndx), np.zeros(nu))
        return np.array(A), np.array(B)


def discretize(
    f: ca.Function,
    nx: int,
    nu: int,
    dt: float,
    integrator: str = "euler",
    substeps: int = 1,
    space: StateSpace | None = None,
) -> ca.Function:
    """Discrete step F(x, u) of dx/dt = f(x, u) over dt: forward Euler (the study's
    choice) or classical RK4, with ``substeps`` equal substeps; on the group of
    ``space`` when it is one (see the module docstring)."""
    if integrator not in INTEGRATORS:
        raise ConfigurationError(
            f"unknown integrator {integrator!r}; valid: {', '.join(INTEGRATORS)}"
        )
    if substeps < 1:
        raise ConfigurationError(f"substeps must be >= 1, got {substeps}")
    step = (space or StateSpace(nx)).advance
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", nu)
    h = dt / substeps
    xk = x
    for _ in range(substeps):
        if integrator == "euler":
            xk = step(xk, h * f(xk, u))
        else:
            k1 = f(xk, u)
            k2 = f(step(xk, h / 2 * k1), u)
            k3 = f(step(xk, h / 2 * k2), u)
            k4 = f(step(xk, h * k3), u)
            xk = step(xk, h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    return ca.Function("F", [x, u], [xk], ["x", "u"], ["x_next"])
