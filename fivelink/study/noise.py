"""Torque noise on the applied torques, several seeds, on two grounds (Section VI-C)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .. import limits
from .track import STUDY_SETTING, TrackConfig, track

__all__ = ["NOISE_KEYS", "noise_study", "NoiseSeries"]

NOISE_KEYS = (
    "pos_err_rms",
    "vel_err_rms",
    "touchdown_error_m",
    "step_end_error_m",
    "max_bound_violation",
    "max_friction_ratio",
)


@dataclass
class NoiseSeries:
    """The error norms of one noise row's runs against time, for its figure."""

    torque_noise: float
    """[N m] sigma"""
    ground_friction: float
    t: list = field(default_factory=list)
    """per run: (n,) [s] up to the touchdown"""
    pos: list = field(default_factory=list)
    """per run: (n,) |q - q_ref|"""
    vel: list = field(default_factory=list)
    """per run: (n,) |dq - dq_ref|"""


def noise_study(
    sigmas=(0.1, 0.5),
    seeds=range(10),
    base: TrackConfig = STUDY_SETTING,
    progress=None,
    grounds=(limits.GROUND_FRICTION, limits.NO_SLIP),
    series: list | None = None,
) -> list[dict]:
    """Torque noise N(0, sigma^2) on every applied torque, several seeds, on each
    ground (friction coefficient; NO_SLIP: the study's plant, whose toe never slips):
    mean and standard deviation of the errors and of the friction the stance force
    needed (max |lam_x| / lam_z), falls counted. Both grounds, because strong noise
    slips the toe on the finite-friction ground by itself, before any feedback can act
    (docs/decisions.md, "Torque noise on two grounds"). ``series``: a list that gets
    one :class:`NoiseSeries` per row (the error norms of every run against time)."""
    rows = []
    for ground in grounds:
        for sigma in sigmas:
            kept = NoiseSeries(sigma, ground)
            rows.append(_noise_row(base, sigma, seeds, ground, progress, kept))
            if series is not None:
                series.append(kept)
    return rows


def _noise_row(
    base: TrackConfig, sigma: float, seeds, ground: float, progress, kept: NoiseSeries
) -> dict:
    runs = []
    for seed in seeds:
        cfg = replace(base, torque_noise=sigma, seed=seed, ground_friction=ground)
        result = track(cfg)
        runs.append(result.metrics)
        t, pos, vel = result.error_norms()
        kept.t.append(t)
        kept.pos.append(pos)
        kept.vel.append(vel)
        if progress:
            progress(sigma, seed, runs[-1])
    row = {
        "height": base.height,
        "direction": base.direction,
        "N": base.N,
        "torque_noise": sigma,
        "ground_friction": ground,
        "seeds": len(runs),
        "falls": sum(r["failure"] is not None for r in runs),
    }
    for key in NOISE_KEYS:
        values = np.array([r[key] for r in runs], float)
        row[f"{key}_mean"] = float(np.mean(values))
        row[f"{key}_std"] = float(np.std(values))
    return row
