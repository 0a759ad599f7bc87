"""The study's perturbation experiments (Section VI-A, VI-B): perturbed starts and model
mismatch, and how close to the gait a perturbed start ends."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..gaits.library import GaitLibrary, default_library
from ..robot.coordinates import stance_frame
from .track import STUDY_SETTING, TrackConfig, TrackResult

__all__ = ["RECOVER_WEIGHTS", "robustness_configs", "convergence"]

RECOVER_WEIGHTS = (100.0, 30.0)
"""(position, velocity) weights of Q for a perturbed start tracked on the transition
step (the touchdown state holds rates: docs/decisions.md)"""


def robustness_configs(base: TrackConfig = STUDY_SETTING) -> list[tuple[str, TrackConfig]]:
    """The study's perturbation experiments on 0.05 m up: perturbed starts (the first
    states of the 0.04 and 0.06 m gaits), tracking the gait as the study did and
    tracking the transition step from the start gait onto it; plant D and B scaled 0.9
    and 1.1."""
    b = replace(base, height=0.05, direction="up")
    pw, vw = RECOVER_WEIGHTS
    recover = dict(recover=True, position_weight=pw, velocity_weight=vw)
    return [
        ("start 0.04", replace(b, start_from=0.04)),
        ("start 0.06", replace(b, start_from=0.06)),
        ("start 0.04, transition", replace(b, start_from=0.04, **recover)),
        ("start 0.06, transition", replace(b, start_from=0.06, **recover)),
        ("D x 0.9", replace(b, mass_scale=0.9)),
        ("D x 1.1", replace(b, mass_scale=1.1)),
        ("B x 0.9", replace(b, input_scale=0.9)),
        ("B x 1.1", replace(b, input_scale=1.1)),
    ]


def convergence(result: TrackResult, library: GaitLibrary | None = None) -> dict:
    """How far the walker is from the gait of the config's stair (the perturbed-start
    figure), 2-norm of the 14 states: at the start, against the gait's start state; at
    touchdown, the state at the located touchdown event (stance frame) against the
    gait's touchdown state (when the run ends without a touchdown: the last state
    against the gait's at that sample)."""
    cfg = result.config
    gait = (library or default_library()).get(cfg.height, cfg.direction)
    toe = result.plant.stance_toe_samples[0]
    initial = float(np.linalg.norm(stance_frame(result.sim.x[:, 0], toe) - gait.x[:, 0]))
    if result.plant.events:
        x_td = stance_frame(result.plant.events[0].x_minus, toe)
        final = float(np.linalg.norm(x_td - gait.x[:, -1]))
    else:
        x_ref = gait.sample(cfg.dt)[0]
        k = min(result.sim.x.shape[1] - 1, x_ref.shape[1] - 1)
        final = float(np.linalg.norm(stance_frame(result.sim.x[:, -1], toe) - x_ref[:, k]))
    return {
        "initial_error": initial,
        "touchdown_state_error": final,
        "error_ratio": final / initial if initial > 0 else None,  # no start error: no ratio
    }
