"""Climbing staircases through impacts: the config, the step planner, the loop, the report."""

from .config import DEFAULT_RISES, ClimbConfig, config_params
from .planner import StepPlanner, StepReference, gait_for_rise
from .run import ClimbResult, climb

__all__ = [
    "ClimbConfig",
    "ClimbResult",
    "climb",
    "DEFAULT_RISES",
    "StepPlanner",
    "StepReference",
    "gait_for_rise",
    "config_params",
]
