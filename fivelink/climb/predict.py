"""Where the walker will be when a plan takes effect: the closed loop run ahead on the
controller's model.

A plan made in real time starts from a state the walker has not reached yet: the state
at the collocation node a reveal is planned from, or the state after the next impact
for a step's plan. Both come from running the closed loop forward from the present
state: a shadow of the controller (its own warm start, counters and reference; the
real one is untouched) tracking the same reference on the plant's nominal model (no
mass or input scale, no noise), or with a mass-scale estimate on the model its
:meth:`~.mass_estimate.MassScaleEstimate.model` gives, through the touchdown for a
step's plan. The model's error is the prediction's error; the feedback after the plan
takes effect corrects it.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass

import numpy as np

from ..plant.hybrid import HybridPlant
from ..robot.coordinates import stance_frame
from .planner import StepReference

__all__ = ["Prediction", "ClosedLoopPredictor", "PREDICTION_SUBSTEPS", "TOUCHDOWN_WATCH"]

PREDICTION_SUBSTEPS = 2
"""RK4 substeps per control period of the prediction's model (the plant takes 10). On
the three-step preview climb of the tests (nominal plant), the predicted post-impact
states missed the walker's by at most 2.6e-11 with 4 substeps, 4.3e-10 with 2 and
6.8e-9 with 1; a predicted period cost 1.18, 0.67 and 0.76 ms (median; the touchdown's
root finding takes more substeps' work where each substep is longer)"""
TOUCHDOWN_WATCH = 20
"""periods before the reference's touchdown from which a prediction through the
touchdown runs the model's full period (its touchdown search and contact checks);
before them its stance flow alone, 0.09 ms a period instead of 0.58 ms. A touchdown
more than 0.1 s before the planned one is a walker far off its step, and its
prediction fails: the toe was not watched, and the model's first full period refuses a
toe inside a stair"""


@dataclass
class Prediction:
    """The closed loop run ahead."""

    x: np.ndarray
    """(14,) the predicted state, stance frame (after the impact at a touchdown)"""
    samples: int
    """control periods run ahead"""
    k_ref: int
    """reference sample the walker is predicted to track then"""
    shift: float = 0.0
    """[m] at a touchdown: how far past its planned landing point the toe came down"""
    touchdown: bool = False


class ClosedLoopPredictor:
    """Runs the closed loop ahead on a model of a plant (nominal, or an estimate's)."""

    def __init__(self, plant: HybridPlant, phase_indexing: bool = True, estimate=None):
        # the estimate holds its own models, the nominal one among them
        self.model = plant.nominal_model(PREDICTION_SUBSTEPS) if estimate is None else None
        self.phase_indexing = phase_indexing
        self.estimate = estimate
        """a :class:`~.mass_estimate.MassScaleEstimate`: predict on its model (None:
        on the nominal model)"""

    def to_sample(
        self,
        ctl,
        plant,
        x,
        ref: StepReference,
        k: int,
        k_ref: int,
        k_target: int,
        limit: int,
        budget_s: float = math.inf,
    ):
        """From state x at sample k of the step (reference sample k_ref tracked at the
        sample before): the state when the walker reaches reference sample k_target, at
        most `limit` periods ahead; None if it touches down or fails first, or when it
        runs past `budget_s` [s] of wall time (the deadline of the plan it is for: the
        plan would be late anyway, and it would hold the planner).

        The model runs its stance flow alone (:meth:`~fivelink.plant.hybrid.HybridPlant.
        stance_flow`: no touchdown search, contact or riser checks), 0.09 ms a period
        against 0.39 ms with them: a reveal's node comes before the touchdown, and a
        walker that touches down or fails before it has no use for the plan."""
        return self._run(ctl, plant, x, ref, k, k_ref, limit, k_target, budget_s)

    def to_touchdown(
        self,
        ctl,
        plant,
        x,
        ref: StepReference,
        k: int,
        k_ref: int,
        limit: int,
        budget_s: float = math.inf,
    ):
        """As :meth:`to_sample`, the state after the next impact; None when the model
        fails first, has no touchdown within `limit` periods or runs past `budget_s`.
        Up to :data:`TOUCHDOWN_WATCH` periods before the reference's touchdown the model
        runs its stance flow alone, its full period from there."""
        return self._run(ctl, plant, x, ref, k, k_ref, limit, None, budget_s)

    def _run(self, ctl, plant, x, ref, k, k_ref, limit, k_target, budget_s) -> Prediction | None:
        t_end = time.perf_counter() + budget_s
        # a shallow copy: every attribute a solve changes is rebound, not mutated, so
        # the shadow's warm start and counters are its own and the real controller's stay
        shadow = copy.copy(ctl)
        model = self.model if self.estimate is None else self.estimate.model()
        model.follow(plant)
        x = np.asarray(x, float).copy()
        for n in range(1, limit + 1):
            if time.perf_counter() > t_end:
                return None
            if self.phase_indexing:  # as the climb's loop tracks the reference
                k_ref = ref.phase_index(x, k_ref, model.stance_toe)
            else:
                k_ref = k + n - 1
            u = model.applied_input(shadow.step(x, k_ref).u0)
            if k_target is not None:
                x = model.stance_flow(x, u)
            elif ref.samples - k_ref > TOUCHDOWN_WATCH:
                x = model.stance_flow(x, u, clock=True)
            else:
                x = model.step(x, u)
            if not np.all(np.isfinite(x)):
                return None
            if model.failure is not None:
                return None
            if model.last_event is not None:
                if k_target is not None:
                    return None
                event = model.last_event
                planned = model.staircase.landing_point(event.step)[0]
                shift = float(event.toe[0] - planned)
                return Prediction(stance_frame(x, model.stance_toe), n, k_ref, shift, True)
            if k_target is not None and k_ref >= k_target:
                return Prediction(stance_frame(x, model.stance_toe), n, k_ref)
        return None
