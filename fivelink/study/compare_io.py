"""TT-NMPC against input-output feedback linearization, torques saturated (Section VII).

The study saturated the torques at +-0.45 and +-0.35 N m, 92-96 % and 71-74 % of its
gaits' peak torque (0.47-0.49 N m). Our gaits need up to 1.3-1.7 N m, so the limit is
given either absolutely (``torque_limit`` [N m]) or as a fraction of the peak torque
of the reference the controllers track (``fraction``: the study's two cases are 0.94
and 0.72).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

import nmpc

from .. import limits
from ..checks import positive
from ..control.io_linearization import IOController
from ..errors import ConfigError
from ..gaits.library import GaitLibrary, default_library
from ..plant.events import FailureLimits
from ..plant.hybrid import HybridPlant
from ..robot.model import default_walker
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

__all__ = ["IOComparison", "compare_io", "io_torque_limit", "STUDY_FRACTIONS", "IO_KEYS"]

STUDY_FRACTIONS = (0.94, 0.72)
"""the study's torque limits (0.45 and 0.35 N m) as fractions of its gaits' peak"""
MAX_FRACTION = 10.0
"""largest torque limit relative to the peak (beyond it nothing saturates anyway)"""
IO_KEYS = (
    "joint_err_rms",
    "joint_err_max",
    "state_bound_violation",
    "max_bound_violation",
    "touchdown_error_m",
    "failed_solves",
    "saturated_fraction",
    "failure",
)
"""the figures of each controller that the comparison's metrics carry"""


def io_torque_limit(
    u_ref: np.ndarray, torque_limit: float | None = None, fraction: float | None = None
) -> tuple[float, float]:
    """(torque limit [N m], peak |u_ref| [N m]) of a reference u_ref (4, T): the
    absolute ``torque_limit``, or ``fraction`` times the peak (exactly one of them)."""
    if (torque_limit is None) == (fraction is None):
        raise ConfigError(
            "give the torque limit either in N m or as a fraction of the gait's peak "
            f"torque, not {'both' if torque_limit is not None else 'neither'}"
        )
    peak = float(np.max(np.abs(u_ref)))
    if torque_limit is not None:
        return positive(torque_limit, "torque limit", "N m", ConfigError), peak
    value = positive(fraction, "torque limit fraction", "1", ConfigError)
    if value > MAX_FRACTION:
        raise ConfigError(
            f"torque limit fraction is {fraction!r}; valid: (0, {MAX_FRACTION:g}] of the "
            f"gait's peak torque ({peak:.3f} N m)"
        )
    return value * peak, peak


@dataclass
class IOComparison:
    """Both controllers on the same gait with the same torque limit."""

    torque_limit: float
    """[N m] the saturation of both controllers (and of the plant)"""
    reference_peak: float
    """[N m] peak |u_ref| of the reference both track"""
    fraction: float | None
    """torque_limit / reference_peak when the limit was given so (else None)"""
    nmpc: TrackResult
    io: TrackResult
    rows: list[dict]
    """one JSON row per controller ("nmpc", "io")"""

    def metrics(self) -> dict:
        """The comparison's figures: the limit, the peak, and each controller's
        figures under ``nmpc_<key>`` and ``io_<key>``."""
        out = {
            "torque_limit": self.torque_limit,
            "reference_peak_torque": self.reference_peak,
            "torque_limit_fraction": self.torque_limit / self.reference_peak,
        }
        for row in self.rows:
            for key in IO_KEYS:
                if key in row:
                    out[f"{row['controller']}_{key}"] = row[key]
        out["nmpc_failed_statuses"] = self.rows[0]["failed_statuses"]
        return out


def compare_io(
    torque_limit: float | None = None,
    height: float = 0.05,
    direction: str = "up",
    base: TrackConfig = STUDY_SETTING,
    *,
    fraction: float | None = None,
    slack: bool = True,
    library: GaitLibrary | None = None,
    progress: bool = False,
) -> IOComparison:
    """TT-NMPC and input-output linearization on the same gait, both with the torques
    saturated at +-torque_limit [N m] or at ``fraction`` of the reference's peak torque:
    actuated-joint errors, state bound violations, the NMPC's failed solves. ``slack``:
    soft state bounds in the NMPC (the study's proposed fix; False: hard bounds, as the
    study ran it). The plant's ground is ``base.ground_friction``'s for both.
    ``progress``: a progress bar on stderr for each run."""
    walker, lib = default_walker(), library or default_library()
    gait = lib.get(height, direction)
    x_ref, u_ref = gait.sample(base.dt)
    limit, peak = io_torque_limit(u_ref, torque_limit, fraction)
    cfg = replace(base, height=height, direction=direction, torque_limit=limit, slack=slack)
    cfg.check()
    ctl_result = track(cfg, walker=walker, library=lib, progress=progress)
    io = IOController(walker, gait, torque_limit=limit, dt=cfg.dt)
    plant = HybridPlant(
        walker,
        cfg.dt,
        Staircase.from_rises([cfg.signed_height]),
        u_min=-limit,
        u_max=limit,
        limits=FailureLimits(friction=cfg.ground_friction),
    )

    def stop(x, k):
        return "touchdown" if plant.last_event is not None else plant.stop_on_failure(x, k)

    steps = u_ref.shape[1] + EXTRA_SAMPLES
    sim = nmpc.simulate(io, plant, x_ref[:, 0], steps, stop=stop, progress=progress)
    io_result = TrackResult(cfg, sim, x_ref, u_ref, plant)
    io_result.metrics = track_metrics(io_result, walker)
    nmpc_row = {"controller": "nmpc", **_joint_figures(ctl_result, limit)}
    io_row = {"controller": "io", **_joint_figures(io_result, limit)}
    io_row["law_saturated_fraction"] = io.saturation_ratio
    rows = [nmpc_row, io_row]
    for r in rows:
        r.update(
            torque_limit=limit,
            reference_peak_torque=peak,
            torque_limit_fraction=limit / peak,
            height=height,
            direction=direction,
            slack=slack if r["controller"] == "nmpc" else None,
        )
    return IOComparison(limit, peak, fraction, ctl_result, io_result, rows)


def _joint_figures(result: TrackResult, torque_limit: float) -> dict:
    n = result.pre_impact
    ref = padded_reference(result.x_ref, result.x_ref.shape[1] + EXTRA_SAMPLES + 1)
    err = result.sim.x[3:7, :n] - ref[3:7, :n]
    norms = np.linalg.norm(err, axis=0)
    m = result.metrics
    failed = Counter(str(r.status) for r in result.sim.results if not getattr(r, "success", True))
    u = result.sim.u_cmd[:, : n - 1] if result.sim.u_cmd is not None else result.sim.u
    saturated = np.any(np.abs(u) >= torque_limit * (1 - 1e-9), axis=0)
    return {
        "joint_err_rms": float(np.sqrt(np.mean(norms**2))),
        "joint_err_max": float(np.max(norms)),
        "max_bound_violation": m["max_bound_violation"],
        "state_bound_violation": float(
            nmpc.metrics.bound_violation(result.sim.x[:, :n], -limits.X_MAX, limits.X_MAX)
        ),
        "touchdown": m["touchdown"],
        "touchdown_error_m": m["touchdown_error_m"],
        "failure": m["failure"],
        "failed_solves": m["failed_solves"],
        "failed_statuses": dict(failed),
        "saturated_fraction": float(np.mean(saturated)) if saturated.size else math.nan,
        "samples": m["samples"],
        "duration_s": float(result.sim.t[n - 1]),
    }
