"""solo12 recovering from a push: R-NMPC on the rigid-body model, the full model as plant.

At t = 0 the standing robot's base moves at ``push`` [m/s] along a world axis, its
feet still (the joint rates that keep them so). Every control period (10 ms) the
controller measures the plant's centre of mass, its velocity, the base orientation
and angular velocity, solves the regulator NMPC of :class:`RigidBodyStance` (N
stages, the foot forces inside the controller's friction pyramid, an LQR terminal
cost from the tangent linearization, the Lie-group state of :mod:`nmpc.state_space`)
and applies the joint torques that make its first forces on the full model
(:func:`fivelink.robot.contact.torques_for_forces`). The plant is the full rigid-body
model on its held feet (:class:`ContactPlant`).

The weights (position 200, orientation 5, velocity 1, angular velocity 0.1 against
force 0.1 per N^2) give the linearized loop a natural frequency of about 6 rad/s and
a damping ratio of about 0.7 in translation: a 0.5 m/s push is then stopped in about
0.15 s with the decelerating forces at the friction pyramid, and the base is back
within a centimetre well before 1 s.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

import nmpc

from .. import limits
from ..checks import integer, one_of, positive
from ..errors import ConfigError
from ..fileio import codegen_options
from ..robot.contact import torques_for_forces
from .plant import ContactPlant, ContactRecord, cone_report
from .rigid_body import RigidBodyStance
from .solo12 import PUSH_DIRECTIONS, Solo12

__all__ = ["BalanceConfig", "BalanceRun", "balance", "balance_controller"]

WEIGHTS = {"position": 200.0, "orientation": 5.0, "velocity": 1.0, "angular": 0.1}
"""state weights of the regulator (per m^2, rad^2, (m/s)^2, (rad/s)^2)"""
FORCE_WEIGHT = 0.1
"""input weight of the regulator, per N^2 of each force component"""
PUSH_MAX = 2.0
"""[m/s] the largest push the command takes (beyond it no cone holds the base)"""
DURATION_MAX = 60.0
"""[s] the longest simulation the command takes"""


@dataclass(frozen=True)
class BalanceConfig:
    """One push-recovery run."""

    push: float = 0.5
    """[m/s] the base's initial speed"""
    direction: str = "x"
    """world axis of the push: x, y or z"""
    duration: float = 2.0
    """[s] simulated time"""
    N: int = 20
    """horizon [samples of SOLO12_DT]"""
    codegen: bool | None = None
    """None or True: the controller as generated C; False: in process"""
    substeps: int = 10
    """RK4 substeps of the plant per control period"""

    def __post_init__(self):
        positive(self.push, "push", "m/s", ConfigError)
        if self.push > PUSH_MAX:
            raise ConfigError(f"push is {self.push!r} m/s; it must be in (0, {PUSH_MAX}]")
        one_of(self.direction, "push direction", PUSH_DIRECTIONS, ConfigError)
        positive(self.duration, "duration", "s", ConfigError)
        if self.duration > DURATION_MAX:
            raise ConfigError(f"duration is {self.duration!r} s; it must be in (0, {DURATION_MAX}]")
        integer(self.N, "horizon N", 1, limits.MAX_HORIZON, ConfigError)
        integer(self.substeps, "plant substeps", 1, None, ConfigError)
        if self.codegen not in (None, True, False):
            raise ConfigError(f"codegen is {self.codegen!r}; valid: None, True, False")


@dataclass
class BalanceRun:
    """A push-recovery run: the plant's trajectory, the controller's figures."""

    t: np.ndarray
    """(n+1,) [s] sample times"""
    q: np.ndarray
    """(19, n+1) plant configurations"""
    v: np.ndarray
    """(18, n+1) plant velocities"""
    tau: np.ndarray
    """(12, n) [N m] joint torques applied (after saturation)"""
    forces: np.ndarray
    """(12, n) [N] the controller's planned foot forces u_0"""
    contacts: ContactRecord
    """the plant's foot forces at every substep"""
    metrics: dict
    generated: bool


def balance_controller(model: RigidBodyStance, N: int, codegen: bool | None) -> nmpc.RegulatorNMPC:
    """The regulator: RTI (the package's default back end), generated C in the
    package's cache unless ``codegen`` is False."""
    w = WEIGHTS
    Q = np.diag(
        [w["position"]] * 3 + [w["orientation"]] * 3 + [w["velocity"]] * 3 + [w["angular"]] * 3
    )
    return nmpc.RegulatorNMPC(
        model.f,
        model.nx,
        model.nu,
        limits.SOLO12_DT,
        N,
        Q,
        FORCE_WEIGHT * np.eye(model.nu),
        model.x_set,
        model.u_set,
        integrator="rk4",
        path=model.cone,
        path_min=model.cone_min,
        path_max=np.inf,
        state_difference=model.difference,
        state_integrate=model.integrate,
        terminal_cost="lqr",
        backend=nmpc.DEFAULT_BACKEND,
        codegen=codegen,
        codegen_options=codegen_options(),
    )


def balance(config: BalanceConfig | None = None) -> BalanceRun:
    """Push the standing robot and let the controller recover it."""
    config = config or BalanceConfig()
    robot = Solo12()
    model = RigidBodyStance(robot)
    ctl = balance_controller(model, config.N, config.codegen)
    plant = ContactPlant(robot, limits.SOLO12_DT, config.substeps)
    terms = robot.contacts.terms_function()
    com, jcom = robot.sym.function("com"), robot.sym.function("Jcom")
    q, v = robot.q_standing.copy(), robot.push_velocity(config.push, config.direction)
    n = int(round(config.duration / limits.SOLO12_DT))
    Q, V, TAU, U = [q], [v], [], []
    solve_ms, step_ms, iters, qp_calls = [], [], [], []
    for _ in range(n):
        t0 = time.perf_counter()
        c = np.array(com(q)).reshape(-1)
        vc = np.array(jcom(q)) @ v
        res = ctl.step(model.state_of(c, vc, q, v))
        tau = plant.applied(torques_for_forces(robot.contacts, terms(q, v), res.u0))
        step_ms.append(1e3 * (time.perf_counter() - t0))
        solve_ms.append(1e3 * res.solve_time)
        iters.append(res.iterations)
        if res.info.get("qp_solves"):  # HPIPM ran (the LQ step left a cone)
            qp_calls.append((res.info.get("qp_iterations"), solve_ms[-1]))
        q, v = plant.step(q, v, tau)
        Q.append(q)
        V.append(v)
        TAU.append(tau)
        U.append(res.u0)
    run = BalanceRun(
        t=limits.SOLO12_DT * np.arange(n + 1),
        q=np.array(Q).T,
        v=np.array(V).T,
        tau=np.array(TAU).T,
        forces=np.array(U).T,
        contacts=plant.record(),
        metrics={},
        generated=ctl.generated,
    )
    timing = {"solve_ms": solve_ms, "step_ms": step_ms, "iters": iters, "qp_calls": qp_calls}
    run.metrics = _metrics(robot, run, timing, ctl.failed_solves)
    return run


def _metrics(robot: Solo12, run: BalanceRun, timing: dict, failed: int) -> dict:
    """The run's figures (JSON keys of the package's schema where they apply;
    ``final_error`` is the base's distance from standing at the end [m])."""
    q0 = robot.q_standing
    err = np.linalg.norm(run.q[:3] - q0[:3, None], axis=0)
    rot = [np.linalg.norm(pin.difference(robot.model, q0, qk)[3:6]) for qk in run.q.T]
    out = np.flatnonzero(err >= limits.SOLO12_RECOVERY_TOL)
    recovered = out.size == 0 or out[-1] < err.size - 1
    k1 = int(round(1.0 / limits.SOLO12_DT))
    solve = np.asarray(timing["solve_ms"])
    qp_iters = [n for n, _ in timing["qp_calls"]]  # (HPIPM's iterations, solve ms)
    qp_known = bool(qp_iters) and None not in qp_iters  # HPIPM's count, where reported
    qp_ms = [ms for _, ms in timing["qp_calls"]]
    metrics = {
        "base_err_max_m": float(err.max()),
        "base_err_1s_m": float(err[k1]) if k1 < err.size else None,
        "final_error": float(err[-1]),
        "recovery_time_s": (float(run.t[out[-1] + 1]) if out.size else 0.0) if recovered else None,
        "orientation_err_max_rad": float(max(rot)),
        "orientation_err_final_rad": float(rot[-1]),
        **cone_report(run.contacts.forces, limits.SOLO12_GROUND_FRICTION),
        "foot_drift_max_m": float(run.contacts.drift.max()),
        "max_torque_Nm": float(np.abs(run.tau).max()),
        "saturated_samples": int(np.count_nonzero(np.abs(run.tau) >= limits.SOLO12_TORQUE_MAX)),
        "solve_ms_median": float(np.median(solve)),
        "solve_ms_p95": float(np.percentile(solve, 95)),
        "solve_ms_max": float(solve.max()),
        "step_ms_median": float(np.median(timing["step_ms"])),
        "iters_median": float(np.median(timing["iters"])),
        "qp_solves": len(qp_iters),
        "qp_iters_median": float(np.median(qp_iters)) if qp_known else None,
        "qp_solve_ms_median": float(np.median(qp_ms)) if qp_ms else None,
        "failed_solves": int(failed),
        "generated": bool(run.generated),
        "final_state": run.q[:, -1],
    }
    return metrics
