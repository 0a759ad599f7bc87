"""TT-NMPC against input-output feedback linearization, torques saturated (Section VII)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

import nmpc

from .. import limits
from ..control.io_linearization import IOController
from ..gaits.library import default_library
from ..plant.hybrid import HybridPlant
from ..robot.model import Walker, default_walker
from ..world.staircase import Staircase
from .track import (
    EXTRA_SAMPLES,
    STUDY_SETTING,
    TrackConfig,
    TrackResult,
    padded_reference,
    track,
    track_metrics,
)

__all__ = ["compare_io"]


def compare_io(
    torque_limit: float,
    height: float = 0.05,
    direction: str = "up",
    base: TrackConfig = STUDY_SETTING,
) -> list[dict]:
    """TT-NMPC (soft state bounds) and input-output linearization on the same gait,
    both with the torques saturated at +-torque_limit: actuated-joint errors and state
    bound violations (one JSON row per controller)."""
    walker, lib = default_walker(), default_library()
    cfg = replace(base, height=height, direction=direction, torque_limit=torque_limit, slack=True)
    rows = [{"controller": "nmpc", **_joint_figures(track(cfg), walker)}]
    gait = lib.get(height, direction)
    io = IOController(walker, gait, torque_limit=torque_limit, dt=cfg.dt)
    x_ref, u_ref = gait.sample(cfg.dt)
    plant = HybridPlant(
        walker,
        cfg.dt,
        Staircase.from_rises([cfg.signed_height]),
        u_min=-torque_limit,
        u_max=torque_limit,
    )

    def stop(x, k):
        return "touchdown" if plant.last_event is not None else plant.stop_on_failure(x, k)

    sim = nmpc.simulate(io, plant, x_ref[:, 0], u_ref.shape[1] + EXTRA_SAMPLES, stop=stop)
    result = TrackResult(cfg, sim, x_ref, u_ref, plant)
    result.metrics = track_metrics(result, walker)
    row = {"controller": "io", **_joint_figures(result, walker)}
    row["saturated_fraction"] = io.saturation_ratio
    rows.append(row)
    for r in rows:
        r.update(torque_limit=torque_limit, height=height, direction=direction)
    return rows


def _joint_figures(result: TrackResult, walker: Walker) -> dict:
    n = result.pre_impact
    ref = padded_reference(result.x_ref, result.x_ref.shape[1] + EXTRA_SAMPLES + 1)
    err = result.sim.x[3:7, :n] - ref[3:7, :n]
    norms = np.linalg.norm(err, axis=0)
    m = result.metrics
    return {
        "joint_err_rms": float(np.sqrt(np.mean(norms**2))),
        "joint_err_max": float(np.max(norms)),
        "max_bound_violation": m["max_bound_violation"],
        "state_bound_violation": float(
            nmpc.metrics.bound_violation(result.sim.x[:, :n], -limits.X_MAX, limits.X_MAX)
        ),
        "touchdown_error_m": m["touchdown_error_m"],
        "failure": m["failure"],
        "failed_solves": m["failed_solves"],
        "samples": m["samples"],
    }
