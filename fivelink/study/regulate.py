"""R-NMPC of the walker to a static pose of a gait (the study's Section V-C)."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

import nmpc

from .. import limits
from ..checks import finite, integer, one_of, positive
from ..control.stance_nmpc import friction_cone
from ..errors import ConfigError, FiveLinkError
from ..fileio import codegen_options
from ..gaits.library import default_library
from ..plant.events import FailureLimits
from ..plant.hybrid import HybridPlant
from ..robot.coordinates import NU, NX
from ..robot.model import Walker, default_walker
from ..world.staircase import Staircase

__all__ = ["RegulateResult", "equilibrium_pose", "regulate", "settling_time"]

DT = limits.DT
MAX_DURATION = 3600.0
"""[s] longest simulated run"""
MAX_PERTURBATION = 0.5
"""[rad] largest offset of the actuated joints from the set point at the start"""
U_MAX = limits.U_MAX
X_MAX = limits.X_MAX


@dataclass
class RegulateResult:
    """R-NMPC of the walker to a static pose of a gait."""

    sim: nmpc.SimulationResult
    x_set: np.ndarray  # (14,) the set point (zero velocity)
    u_set: np.ndarray  # (4,) the torque that holds it [N m]
    pose_time_s: float  # [s] the gait instant the pose comes from
    plant: HybridPlant
    metrics: dict = field(default_factory=dict)


def equilibrium_pose(walker: Walker, gait) -> tuple[np.ndarray, np.ndarray, float]:
    """A static equilibrium near the gait's mid-stance: (x_set, u_set, pose time).

    A pose with zero velocity is an equilibrium of the pinned walker only if its
    centre of mass is above the stance toe (the point foot carries no moment); the
    pose of the gait closest to that is moved the least distance to satisfy it
    exactly (toe at the origin, COM over it), and u_set solves B u + J^T lam = G.
    """
    com_x = np.array([float(walker.com(gait.x[:7, k])[0]) for k in range(gait.x.shape[1])])
    k = int(np.argmin(np.abs(com_x)))
    q0 = gait.x[:7, k]
    q = ca.SX.sym("q", 7)
    g = ca.vertcat(walker.p_stance(q), walker.com(q)[0])
    solver = ca.nlpsol(
        "pose",
        "ipopt",
        {"x": q, "f": ca.sumsqr(q - q0), "g": g},
        {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False},
    )
    sol = solver(x0=q0, lbg=0, ubg=0)
    if not solver.stats()["success"]:
        raise FiveLinkError(f"no static pose near the gait: {solver.stats()['return_status']}")
    q_s = np.array(sol["x"]).ravel()
    M = np.hstack([walker.B, np.array(walker.J(q_s)).T])  # B u + J^T lam = G
    sol_ul, *_ = np.linalg.lstsq(M, np.array(walker.G(q_s)).ravel(), rcond=None)
    residual = M @ sol_ul - np.array(walker.G(q_s)).ravel()
    if np.max(np.abs(residual)) > 1e-8:
        raise FiveLinkError(f"the pose is not an equilibrium (residual {np.max(np.abs(residual))})")
    return np.concatenate([q_s, np.zeros(7)]), sol_ul[:4], float(gait.t[k])


def regulate(
    height: float = 0.05,
    direction: str = "up",
    N: int = 40,
    duration: float = 5.0,
    perturbation: float = 0.02,
    backend: str | None = None,
    codegen: bool | None = None,
    terminal: str = "lqr",
    contact_constraints: bool = True,
    ground_friction: float = limits.GROUND_FRICTION,
    progress: bool = False,
) -> RegulateResult:
    """R-NMPC (eq 3) to a static pose of the gait, terminal cost from the LQR of the
    constrained linearization (the modes of the pinned toe, which no input reaches,
    keep Q). The walker starts at the set point with every actuated joint off by
    ``perturbation`` [rad] and must reach it and hold it for ``duration`` [s].
    ``terminal="none"``: Q_term = I only (the study's R-NMPC); ``contact_constraints``:
    the controller's friction-cone rows (not in the study); ``ground_friction``: the
    plant's mu (:data:`~fivelink.limits.NO_SLIP`: the study's ground)."""
    _check(N, duration, perturbation, terminal, ground_friction)
    walker, lib = default_walker(), default_library()
    gait = lib.get(height, direction)
    x_set, u_set, t_pose = equilibrium_pose(walker, gait)
    ctl = _regulator(walker, x_set, u_set, N, backend, codegen, terminal, contact_constraints)
    signed = height if direction == "up" else -height
    plant = HybridPlant(
        walker,
        DT,
        Staircase.from_rises([signed]),
        u_min=-U_MAX,
        u_max=U_MAX,
        limits=FailureLimits(friction=ground_friction),
    )
    x0 = x_set.copy()
    x0[3:7] += perturbation
    x0[:2] -= np.array(walker.p_stance(x0[:7])).ravel()  # keep the stance toe at the origin
    sim = nmpc.simulate(
        ctl, plant, x0, int(round(duration / DT)), stop=plant.stop_on_failure, progress=progress
    )
    out = _metrics(sim, x_set)
    out["failure"] = plant.metrics()["failure"]
    out["pose_time_s"] = t_pose
    out["generated"] = ctl.generated
    out["settling_time_s"] = settling_time(sim.t, np.linalg.norm(sim.x - x_set[:, None], axis=0))
    return RegulateResult(sim, x_set, u_set, t_pose, plant, out)


def _check(N, duration, perturbation, terminal, ground_friction) -> None:
    """regulate's settings, each refused with its valid range."""
    integer(N, "horizon N", 1, 1000, ConfigError)
    positive(duration, "duration", "s", ConfigError)
    if not DT <= duration <= MAX_DURATION:
        raise ConfigError(
            f"duration is {duration} s; valid: one sample ({DT:g} s) to {MAX_DURATION:g} s"
        )
    if abs(finite(perturbation, "perturbation", "rad", ConfigError)) > MAX_PERTURBATION:
        raise ConfigError(
            f"perturbation is {perturbation} rad; valid: |perturbation| <= {MAX_PERTURBATION:g} "
            f"rad (an offset of the set point, not a new pose)"
        )
    one_of(terminal, "terminal", ("lqr", "none"), ConfigError)
    positive(ground_friction, "ground friction", "1", ConfigError)


def _regulator(
    walker: Walker, x_set, u_set, N, backend, codegen, terminal, contact_constraints
) -> nmpc.RegulatorNMPC:
    """The walker's R-NMPC to (x_set, u_set): Q = R = Q_term = I, the bounds of eq 14,
    the friction-cone rows with ``contact_constraints``."""
    extra = {}
    if contact_constraints:
        cone = friction_cone(walker.grf, limits.MU_CONTROL, limits.NORMAL_FORCE_MIN_CONTROL)
        extra = dict(path=cone[0], path_min=cone[1], path_max=cone[2])
    return nmpc.RegulatorNMPC(
        walker.f,
        NX,
        NU,
        DT,
        N,
        np.eye(NX),
        np.eye(NU),
        x_set=x_set,
        u_set=u_set,
        Q_term=np.eye(NX),
        x_min=-X_MAX,
        x_max=X_MAX,
        u_min=-U_MAX,
        u_max=U_MAX,
        backend=backend or nmpc.DEFAULT_BACKEND,
        codegen=codegen,
        terminal_cost="lqr" if terminal == "lqr" else None,
        codegen_options=codegen_options(),
        **extra,
    )


def _metrics(sim: nmpc.SimulationResult, x_set: np.ndarray) -> dict:
    """The tracking figures against the set point, the initial error and the largest
    error over the last 0.5 s."""
    ref = np.repeat(x_set[:, None], sim.x.shape[1], axis=1)
    m = nmpc.tracking_metrics(
        sim,
        ref,
        {"pos": slice(0, 7), "vel": slice(7, 14)},
        (-X_MAX, X_MAX),
        (-U_MAX * np.ones(4), U_MAX * np.ones(4)),
    )
    out = m.as_dict()
    out["initial_error"] = float(np.linalg.norm(sim.x[:, 0] - x_set))
    hold = sim.x[:, -int(0.5 / DT) :] - x_set[:, None]
    out["hold_error_max"] = float(np.max(np.linalg.norm(hold, axis=0)))  # last 0.5 s
    return out


def settling_time(t: np.ndarray, err: np.ndarray, tol: float = 0.02) -> float | None:
    """[s] time after which err stays below tol; None if it never does."""
    above = np.flatnonzero(err > tol)
    if above.size == 0:
        return 0.0
    return None if above[-1] + 1 >= err.size else float(t[above[-1] + 1])
