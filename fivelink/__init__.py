"""The planar five-link walker (RABBIT) as a hybrid system: symbolic dynamics from
URDF, stair gaits, controllers, the study's experiments, staircase climbs, animation."""

from .errors import (
    ConfigError,
    FiveLinkError,
    GaitError,
    GaitLibraryError,
    ModelError,
    StateError,
    ViewerError,
)
from .gaits import Gait, GaitLibrary, GaitOptions, optimize_gait
from .robot import CartPole, Walker

__all__ = [
    "Walker",
    "CartPole",
    "Gait",
    "GaitOptions",
    "GaitLibrary",
    "optimize_gait",
    "FiveLinkError",
    "ModelError",
    "StateError",
    "ConfigError",
    "GaitError",
    "GaitLibraryError",
    "ViewerError",
]
