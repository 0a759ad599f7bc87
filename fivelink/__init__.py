"""The planar five-link walker (RABBIT) as a hybrid system: symbolic dynamics from
URDF, stair gaits, controllers, animation."""

from .errors import FiveLinkError, GaitError, GaitLibraryError, ModelError, StateError
from .gait import Gait, GaitOptions, optimize_gait
from .library import GaitLibrary
from .robot.model import CartPole, Walker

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
    "GaitError",
    "GaitLibraryError",
]
