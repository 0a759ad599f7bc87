"""Climbing a staircase: TT-NMPC step after step through impacts.

Each control period: the reference sample at the walker's phase, one controller step,
the plant through any touchdown. At a reveal and at every touchdown the
:class:`~fivelink.climb.planner.StepPlanner` gives the next
:class:`~fivelink.climb.planner.StepReference`, which this loop applies to the
controller (a new step also drops the controller's warm start: the shifted previous
plan is no warm start for a new reference).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .. import limits
from ..control.offset_free import ModelErrorEstimate
from ..control.stance_nmpc import StanceTrackingNMPC, controller_for
from ..gaits.library import GaitLibrary, default_library
from ..plant.hybrid import HybridPlant
from ..robot.coordinates import NQ, NU, physical_labels
from ..robot.model import Walker, default_walker
from ..world.staircase import Staircase
from .clock import PlanClock
from .config import ClimbConfig
from .mass_estimate import MassScaleEstimate
from .planner import StepPlanner, StepReference
from .predict import PREDICTION_SUBSTEPS
from .report import climb_metrics, plan_metrics, step_row
from .schedule import PlanSchedule

__all__ = ["ClimbResult", "climb", "apply_reference"]

DEFAULT_CONFIG = ClimbConfig()


@dataclass
class ClimbResult:
    """A climb: the run in world coordinates, one row per completed step."""

    config: ClimbConfig
    staircase: Staircase
    t: np.ndarray
    """(n,) [s] sample times"""
    x: np.ndarray
    """(14, n) plant states, stance leg labelled "right\""""
    q_physical: np.ndarray
    """(7, n) configurations with physical leg labels"""
    u: np.ndarray
    """(4, n-1) applied torques [N m]"""
    rows: list[dict] = field(default_factory=list)
    metrics: dict = field(default_factory=dict)


def apply_reference(ctl: StanceTrackingNMPC, ref: StepReference) -> None:
    """Make the controller track ``ref``: its samples, its eq 17 preview, and for a new
    step a cold start."""
    ctl.set_reference(ref.x_ref, ref.u_ref)
    if ref.preview is not None:
        ctl.set_preview(*ref.preview)
    if ref.restart:
        ctl.reset()


def _controller(config: ClimbConfig, walker: Walker, planner: StepPlanner) -> StanceTrackingNMPC:
    """TT-NMPC in the stance coordinates (base x, the one unbounded coordinate on a
    staircase, is not among them), built on the first rise's gait."""
    x_ref, u_ref = planner.first_gait.sample(config.dt)
    return controller_for(
        walker,
        x_ref,
        u_ref,
        config,
        torque_margin=config.cone_torque_margin,
        held_torque=config.holds_torque,
        swing_foot_x_ratio=config.swing_foot_x_ratio,
    )


class _Climb:
    """The state of one climb while it runs."""

    def __init__(self, config: ClimbConfig, walker: Walker, library: GaitLibrary):
        self.config = config
        self.planner = StepPlanner(config, library, walker)  # refuses a bad preview
        self.clock = PlanClock(config.realtime)
        self.stairs = Staircase.from_rises(list(config.rises), tread=config.tread)
        self.plant = HybridPlant.perturbed(walker, self.stairs, config, limits.U_MAX)
        self.ctl = _controller(config, walker, self.planner)
        self.mass_estimate = None
        if config.estimates_mass:
            self.mass_estimate = MassScaleEstimate(self.plant, PREDICTION_SUBSTEPS)
            self.planner.mass_estimate = self.mass_estimate  # the plans' model too
        self.schedule = PlanSchedule(
            self.planner, self.clock, self.ctl, self.plant, self.mass_estimate
        )
        self.model_error = ModelErrorEstimate(self.ctl, config.error_gain)
        self.xs = [self.planner.start_state()]
        self.us: list[np.ndarray] = []
        self.rows: list[dict] = []
        self.step, self.failure = 0, None

    def _new_step(self, ref: StepReference) -> None:
        self.ref = ref
        apply_reference(self.ctl, ref)
        self.k, self.k_ref = 0, 0
        self.solve_ms: list[float] = []
        self.failed_solves = 0  # of this step
        self.k_refs: list[int] = []  # reference sample tracked at each sample of the step

    def run(self, progress: bool) -> None:
        self._new_step(self.planner.begin(0, self.plant.stance_toe, self.planner.first_start()))
        fails_in_row = 0
        while self.failure is None:
            x = self.xs[-1]
            new = self.schedule.due(self.step, self.k, self.k_ref, self.ref, x, self.plant)
            if new is not None:  # a plan takes effect now
                self._apply(new)
            res = self._control(x)
            fails_in_row = 0 if res.success else fails_in_row + 1
            touchdown = self._advance(x, res.u0)
            if self.plant.failure is not None:
                self.failure = self.plant.failure.cause
            elif fails_in_row >= self.config.failures_in_row:
                self.failure = f"{fails_in_row} solver failures in a row"
            elif touchdown:
                if not self._touchdown(progress):
                    return
            else:
                self.k += 1
                if self.k > self.ref.samples + self.config.extra_samples:
                    self.failure = "no touchdown"

    def _apply(self, ref: StepReference) -> None:
        """A reference that replaces the current one within the step."""
        self.ref = ref
        apply_reference(self.ctl, ref)
        if ref.phase_start is not None:
            self.k_ref = ref.phase_start

    def _control(self, x: np.ndarray):
        if self.config.phase_indexing:
            self.k_ref = self.ref.phase_index(x, self.k_ref, self.plant.stance_toe)
        else:
            self.k_ref = self.k
        res = self.ctl.step(x, self.k_ref)
        self.solve_ms.append(1e3 * res.solve_time)
        self.failed_solves += int(not res.success)
        self.k_refs.append(self.k_ref)
        return res

    def _advance(self, x: np.ndarray, u0: np.ndarray) -> bool:
        """One plant period under u0; True at a touchdown."""
        applied = self.plant.applied_input(u0)
        x_next = self.plant.step(x, applied)
        if self.plant.last_event is None:
            self.model_error.update(x, applied, x_next)
            if self.mass_estimate is not None:  # the torque commanded: the noise is unknown
                commanded = np.clip(u0, self.plant.u_min, self.plant.u_max)
                self.mass_estimate.update(x, commanded, x_next)
        else:
            self.model_error.clear()
        self.us.append(applied)
        self.xs.append(x_next.copy())
        return self.plant.last_event is not None

    def _touchdown(self, progress: bool) -> bool:
        """Record the completed step and begin the next; False after the last step."""
        n = len(self.solve_ms)
        states = np.stack(self.xs[-n - 1 : -1], axis=1)  # this step's pre-impact states
        event = self.plant.last_event
        rise = self.config.rises[self.step]
        row = step_row(self.step, rise, event, self.ref, states, self.k_refs, self.solve_ms)
        row["failed_solves"] = self.failed_solves
        row["plans"] = [r.as_row() for r in self.clock.records if r.step == self.step]
        self.rows.append(row)
        if progress:
            print(
                f"  step {self.step + 1}/{len(self.config.rises)}: touchdown error "
                f"{1e3 * row['touchdown_error_m']:.2f} mm",
                flush=True,
            )
        self.step += 1
        if self.step >= len(self.config.rises):
            return False
        self._new_step(self.schedule.at_touchdown(self.step, self.xs[-1], self.ref, self.plant))
        return True

    def result(self, wall_s: float) -> ClimbResult:
        x = np.stack(self.xs, axis=1)
        n = x.shape[1]
        flags = np.array(self.plant.stance_is_right_samples[:n], bool)
        u = np.stack(self.us, axis=1) if self.us else np.zeros((NU, 0))
        result = ClimbResult(
            self.config,
            self.stairs,
            self.config.dt * np.arange(n),
            x,
            physical_labels(x[:NQ], flags),
            u,
            self.rows,
        )
        result.metrics = climb_metrics(result, self.plant, self.failure, wall_s)
        result.metrics["failed_solves"] = self.total_failed_solves()
        result.metrics["failed_plans"] = len(self.planner.failures)
        result.metrics["plan_failures"] = list(self.planner.failures)
        result.metrics["plan_speed_check_s"] = self.planner.speed_check_s
        result.metrics.update(plan_metrics(self.clock))
        result.metrics["mass_scale_estimate"] = self._mass_scale_estimate()
        return result

    def _mass_scale_estimate(self) -> dict | None:
        """The online D-scale estimate's median over the run and over its last second,
        and how often it was 1 (None: not estimated)."""
        history = [] if self.mass_estimate is None else self.mass_estimate.history
        if not history:
            return None
        last = history[-int(round(1.0 / self.config.dt)) :]
        return {
            "median": float(np.median(history)),
            "last_second_median": float(np.median(last)),
            "share_at_1": float(np.mean(np.isclose(history, 1.0))),
        }

    def total_failed_solves(self) -> int:
        """Failed controller solves over the run (the completed steps' and the last one's)."""
        return sum(r["failed_solves"] for r in self.rows) + (
            self.failed_solves if self.failure is not None else 0
        )


def climb(
    config: ClimbConfig = DEFAULT_CONFIG,
    walker: Walker | None = None,
    library: GaitLibrary | None = None,
    progress: bool = False,
) -> ClimbResult:
    """Walk the staircase of ``config`` with TT-NMPC through every impact."""
    config.check()
    run = _Climb(config, walker or default_walker(), library or default_library())
    t_start = time.perf_counter()
    run.run(progress)
    return run.result(time.perf_counter() - t_start)
