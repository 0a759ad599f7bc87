"""Torque noise on the applied torques, several seeds, on two grounds (Section VI-C)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import limits
from .track import STUDY_SETTING, TrackConfig, track

__all__ = ["NOISE_KEYS", "noise_study"]

NOISE_KEYS = (
    "pos_err_rms",
    "vel_err_rms",
    "touchdown_error_m",
    "step_end_error_m",
    "max_bound_violation",
    "max_friction_ratio",
)


def noise_study(
    sigmas=(0.1, 0.5),
    seeds=range(10),
    base: TrackConfig = STUDY_SETTING,
    progress=None,
    grounds=(limits.GROUND_FRICTION, limits.NO_SLIP),
) -> list[dict]:
    """Torque noise N(0, sigma^2) on every applied torque, several seeds, on each
    ground (friction coefficient; NO_SLIP: the study's plant, whose toe never slips):
    mean and standard deviation of the errors and of the friction the stance force
    needed (max |lam_x| / lam_z), falls counted. Both grounds, because strong noise
    slips the toe on the finite-friction ground by itself, before any feedback can act
    (docs/decisions.md, "Torque noise on two grounds")."""
    rows = []
    for ground in grounds:
        for sigma in sigmas:
            rows.append(_noise_row(base, sigma, seeds, ground, progress))
    return rows


def _noise_row(base: TrackConfig, sigma: float, seeds, ground: float, progress) -> dict:
    runs = []
    for seed in seeds:
        cfg = replace(base, torque_noise=sigma, seed=seed, ground_friction=ground)
        runs.append(track(cfg).metrics)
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
