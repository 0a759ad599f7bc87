"""The planar five-link walker (RABBIT) as a hybrid system: symbolic dynamics from
URDF, stair gaits, controllers, the study's experiments, staircase climbs, animation."""

from . import errors
from .errors import *  # noqa: F403 (every exception class, errors.__all__)
from .gaits import Gait, GaitLibrary, GaitOptions, optimize_gait
from .robot import CartPole, Walker

__all__ = [
    "Walker",
    "CartPole",
    "Gait",
    "GaitOptions",
    "GaitLibrary",
    "optimize_gait",
    *errors.__all__,
]
