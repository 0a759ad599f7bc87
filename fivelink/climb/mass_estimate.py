"""An online estimate of the plant's mass-matrix scale, for the real-time predictions.

The plans of a real-time climb start from states predicted by running the closed loop
ahead on a model (:mod:`.predict`). On the nominal model a lighter plant (D x 0.9)
runs ahead of its prediction: its plans start from states it has passed, and its
landings come down 40-140 mm short. Each period the walker's measured velocities are
compared with the one-period predictions of models of the walker whose mass matrix is
scaled by each value of a grid (the commanded torque, not the noisy applied one: a
controller does not know the noise); the squared errors are low-pass filtered, and the
grid value with the smallest filtered error is the estimate. The predictions and the
plans then run on that model where it is lighter than the nominal one
(:attr:`MassScaleEstimate.plan_scale` says why not where it is heavier). Periods with
an impact are left out (the jump is the impact's).
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..plant.hybrid import HybridPlant

__all__ = ["MASS_SCALE_GRID", "MassScaleEstimate"]

MASS_SCALE_GRID = tuple(round(0.8 + 0.05 * i, 2) for i in range(9))
"""the D scales the estimate chooses from (0.80 to 1.20; its resolution 0.05)"""
TIME_CONSTANT_S = 0.5
"""[s] time constant of the filtered prediction errors"""


class MassScaleEstimate:
    """The grid D scale whose one-period predictions fit the walker's last periods."""

    def __init__(
        self,
        plant: HybridPlant,
        substeps: int,
        grid: tuple[float, ...] = MASS_SCALE_GRID,
        time_constant_s: float = TIME_CONSTANT_S,
    ):
        if 1.0 not in grid or len(set(grid)) != len(grid) or min(grid) <= 0:
            raise ConfigError(
                f"mass-scale grid {grid}: positive distinct scales including 1.0 needed"
            )
        self.grid = tuple(float(s) for s in grid)
        self.models = {s: plant.nominal_model(substeps, mass_scale=s) for s in self.grid}
        self._gain = min(1.0, plant.dt / float(time_constant_s))
        self._errors = np.zeros(len(self.grid))
        self.scale = 1.0
        """the estimate in effect (1.0 until a period without impact is seen)"""
        self.history: list[float] = []
        """the estimate after each period it was updated in"""

    def update(self, x: np.ndarray, u: np.ndarray, x_next: np.ndarray) -> float:
        """After a period without impact: x -> x_next (world frame) under the
        commanded torque u [N m]. The estimate after it."""
        dq_next = np.asarray(x_next, dtype=float)[7:]
        predicted = [m.stance_flow(x, u)[7:] for m in self.models.values()]
        err = np.array([np.sum((dq - dq_next) ** 2) for dq in predicted])
        self._errors += self._gain * (err - self._errors)
        self.scale = self.grid[int(np.argmin(self._errors))]
        self.history.append(self.scale)
        return self.scale

    @property
    def plan_scale(self) -> float:
        """The scale the predictions and the plans run on: the estimate where it is
        below 1, else 1 (the model's).

        Predictions: a plan starts from the state predicted at a node the walker has
        yet to reach; a shadow of a heavier model than the plant lags the walker, so the
        walker has passed that node when the plan takes effect (D x 0.9, tuning seeds
        0-9, noise 0.1: 0 of 10 climbed on the nominal model, 4 on the estimate's),
        while a lighter shadow is ahead of it and the plan waits for it (D x 1.1: 4 of
        10 on the nominal model, 1 of 10 on the estimate's; on the true plant too, 1-2
        of 10).

        Plans (tuning seeds, real time, noise 0.1, plans on the plant's true scale):
        D x 0.9, seeds 1000-1039, 33 of 40 climbed against 22 of 40 on the model's;
        D x 1.1, seeds 0-19, 7 of 20 against 12 of 20."""
        return min(self.scale, 1.0)

    def model(self) -> HybridPlant:
        """The model the predictions run on (:attr:`plan_scale`)."""
        return self.models[self.plan_scale]
