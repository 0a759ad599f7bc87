"""What a run of the study covers (:class:`Plan`: the full run and the quick one) and
what its sections share while it runs (:class:`Context`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ...gaits.build import HEIGHTS
from ...gaits.library import GaitLibrary
from ..compare_io import STUDY_FRACTIONS
from ..gait_variants import LADDER, LOW_TORQUE_VARIANTS
from ..report import mm
from ..setups import Setup
from ..tables import TABLE4_PAIRS
from ..track import TrackConfig, TrackResult, track

__all__ = ["FIGURES", "Plan", "FULL", "QUICK", "Context", "step_row", "end_cells"]

FIGURES = "study_figures"
"""subfolder of the report's folder with its PNGs"""


@dataclass(frozen=True)
class Plan:
    """What a run of the study covers."""

    name: str
    table2: tuple = tuple((h, d) for h in HEIGHTS for d in ("up", "down"))
    table3: tuple = (10, 30, 50, 100)
    table4: tuple = TABLE4_PAIRS
    regulate_s: float = 5.0
    robustness: tuple = (
        "start 0.04",
        "start 0.06",
        "start 0.04, transition",
        "start 0.06, transition",
        "D x 0.9",
        "D x 1.1",
        "B x 0.9",
        "B x 1.1",
    )
    sigmas: tuple = (0.1, 0.5)
    seeds: int = 10
    io_fractions: tuple = STUDY_FRACTIONS
    io_absolute: tuple = (0.45, 0.35)
    cartpole_examples: tuple = (1, 2)
    cartpole_s: float = 10.0
    low_torque: tuple = tuple(LOW_TORQUE_VARIANTS)
    swing_heights: tuple = (0.0,) + tuple(s * h for h in HEIGHTS for s in (1, -1))
    swing_bound_m: float = 0.20
    ladder: tuple = LADDER
    io_sweep: tuple = (0.6, 0.5, 0.4)
    swing_sweep: tuple = (0.30, 0.25, 0.20, 0.15)


FULL = Plan("full")
QUICK = Plan(
    "quick",
    table2=((0.05, "up"), (0.05, "down")),
    table3=(10, 30),
    table4=((0.04, 0.06),),
    regulate_s=5.0,
    robustness=("start 0.06", "start 0.06, transition", "D x 1.1"),
    sigmas=(0.5,),
    seeds=2,
    io_absolute=(),
    cartpole_examples=(1,),
    cartpole_s=2.0,
    low_torque=("step 1.5 s, pitch <= 1.2 rad",),
    swing_heights=(0.05,),
    ladder=(0.6, 0.48),
    io_sweep=(),
    swing_sweep=(0.30,),
)


@dataclass
class Context:
    """What every section of a run reads: the setups, the plan, the report's folder, the
    progress log, the walker and the gait library."""

    setups: list[Setup]
    plan: Plan
    out: Path
    log: Callable[[str], None]
    walker: object = None
    library: GaitLibrary = None
    kept: dict = field(default_factory=dict)
    """results other sections draw on (the tracked 0.05 m up step of each setup)"""

    @property
    def figures(self) -> Path:
        """the folder of the figures"""
        return self.out / FIGURES

    def names(self) -> list[str]:
        return [s.name for s in self.setups]

    def track(self, config: TrackConfig, library: GaitLibrary | None = None) -> TrackResult:
        """One tracked step on the run's walker and library (or ``library``)."""
        return track(
            config, walker=self.walker, library=self.library if library is None else library
        )


def end_cells(row: dict) -> list:
    """How a tracked step ended, as the last cells of its table row: the touchdown error
    [mm], the failed solves, the failure."""
    return [mm(row["touchdown_error_m"]), row["failed_solves"], row["failure"] or "-"]


def step_row(setup: str, result: TrackResult, **extra) -> dict:
    """The JSON row of one tracked step: its stair, horizon, metrics and settings."""
    cfg = result.config
    row = {"setup": setup, "height": cfg.height, "direction": cfg.direction, "N": cfg.N, **extra}
    row.update(result.metrics)
    row.update(
        backend=cfg.backend or "rti",
        coordinates=cfg.coordinates,
        contact_constraints=cfg.contact_constraints,
        ground_friction=cfg.ground_friction,
        swing_foot_weight=cfg.swing_foot_weight,
    )
    return row
