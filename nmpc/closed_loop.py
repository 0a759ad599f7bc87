"""Closed-loop simulation: a controller against a plant that integrates its own dynamics.

The plant may differ from the controller's model (another f, scaled parameters), and it
integrates accurately (RK4 with substeps inside each sampling period, or scipy's
adaptive RK45/DOP853) while the controller predicts with its own discretization. Input
noise and saturation act on the plant's input.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.integrate

from .checks import integer, nonnegative, positive
from .controller import SolveResult
from .errors import ConfigurationError
from .ocp import discretize

__all__ = ["Plant", "SimulationResult", "simulate"]

METHODS = ("rk4", "scipy")


class Plant:
    """The true system over one sampling period dt, zero-order hold on u.

    Args:
        f: dx/dt = f(x, u), a casadi.Function.
        dt: sampling period [s]; substeps: RK4 substeps per period (method "rk4").
        method: "rk4" (fixed step, one compiled call per period) or "scipy"
            (solve_ivp DOP853, rtol/atol 1e-10).
        u_min, u_max: input saturation (applied after the noise).
        input_noise: sigma of white Gaussian noise added to u [units of u]; seed.
    """

    def __init__(
        self,
        f: ca.Function,
        dt: float,
        substeps: int = 10,
        method: str = "rk4",
        u_min=None,
        u_max=None,
        input_noise: float = 0.0,
        seed: int | None = None,
    ):
        if method not in METHODS:
            raise ConfigurationError(
                f"unknown plant method {method!r}; valid: {', '.join(METHODS)}"
            )
        input_noise = nonnegative(input_noise, "input_noise")
        dt = positive(dt, "dt")
        substeps = integer(substeps, "substeps", 1)
        self.f, self.dt, self.method = f, float(dt), method
        self.nx, self.nu = f.numel_in(0), f.numel_in(1)
        self.u_min = (
            -np.inf * np.ones(self.nu)
            if u_min is None
            else np.broadcast_to(np.asarray(u_min, float), (self.nu,)).copy()
        )
        self.u_max = (
            np.inf * np.ones(self.nu)
            if u_max is None
            else np.broadcast_to(np.asarray(u_max, float), (self.nu,)).copy()
        )
        self.input_noise = float(input_noise)
        self.rng = np.random.default_rng(seed)
        self._F = discretize(f, self.nx, self.nu, self.dt, "rk4", substeps)
        self._substeps = int(substeps)

    def applied_input(self, u) -> np.ndarray:
        """u with the plant's noise and saturation (what actually drives the plant)."""
        u = np.asarray(u, float).reshape(self.nu)
        if self.input_noise > 0:
            u = u + self.rng.normal(0.0, self.input_noise, self.nu)
        return np.clip(u, self.u_min, self.u_max)

    def step(self, x, u_applied) -> np.ndarray:
        """State after one period from x under the (already applied) input."""
        if self.method == "rk4":
            return np.array(self._F(x, u_applied)).reshape(-1)
        sol = scipy.integrate.solve_ivp(
            lambda _t, y: np.array(self.f(y, u_applied)).reshape(-1),
            (0.0, self.dt),
            np.asarray(x, float),
            method="DOP853",
            rtol=1e-10,
            atol=1e-10,
        )
        return sol.y[:, -1]

    def substep_function(self, h: float) -> ca.Function:
        """One RK4 step of length h (for event location inside a period)."""
        return discretize(self.f, self.nx, self.nu, h, "rk4", 1)


@dataclass
class SimulationResult:
    """A closed-loop run."""

    t: np.ndarray  # (T+1,) [s]
    x: np.ndarray  # (nx, T+1) plant states
    u: np.ndarray  # (nu, T) inputs applied to the plant (after noise, saturation)
    u_cmd: np.ndarray  # (nu, T) inputs the controller asked for
    results: list[SolveResult] = field(default_factory=list)
    stop_reason: str | None = None  # None: ran all steps
    wall_s: float = 0.0  # [s] whole simulation

    @property
    def steps(self) -> int:
        return self.u.shape[1]


def simulate(
    controller,
    plant: Plant,
    x0,
    steps: int,
    k0: int = 0,
    stop: Callable[[np.ndarray, int], str | None] | None = None,
    progress: bool = False,
) -> SimulationResult:
    """Run ``steps`` samples: u = controller.step(x, k).u0, x = plant.step(x, u).

    ``stop(x_next, k)`` may end the run early by returning a reason (kept in
    ``stop_reason``); a non-finite plant state also ends it ("plant state not finite").
    """
    steps = integer(steps, "steps", 0)
    k0 = integer(k0, "k0", 0)
    x = np.asarray(x0, float).reshape(-1).copy()
    xs, us, ucmd, results = [x.copy()], [], [], []
    reason = None
    t0 = time.perf_counter()
    for i in range(steps):
        k = k0 + i
        res = controller.step(x, k)
        u = plant.applied_input(res.u0)
        x = plant.step(x, u)
        results.append(res)
        ucmd.append(res.u0)
        us.append(u)
        xs.append(x.copy())
        if progress and (i % 50 == 0 or i == steps - 1):
            print(f"\r  step {i + 1}/{steps}", end="", file=sys.stderr, flush=True)
        if not np.all(np.isfinite(x)):
            reason = "plant state not finite"
            break
        if stop is not None:
            reason = stop(x, k)
            if reason:
                break
    if progress:
        print(file=sys.stderr)
    n = len(us)
    return SimulationResult(
        t=plant.dt * (k0 + np.arange(n + 1)),
        x=np.stack(xs, axis=1),
        u=np.stack(us, axis=1) if n else np.zeros((plant.nu, 0)),
        u_cmd=np.stack(ucmd, axis=1) if n else np.zeros((plant.nu, 0)),
        results=results,
        stop_reason=reason,
        wall_s=time.perf_counter() - t0,
    )
