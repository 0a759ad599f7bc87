"""The planar five-link walker (RABBIT) as a hybrid system: symbolic dynamics from
URDF, stair gaits, controllers, animation."""

from .errors import FiveLinkError, GaitError, GaitLibraryError, ModelError, StateError
from .model import CartPole, Walker

__all__ = [
    "Walker",
    "CartPole",
    "FiveLinkError",
    "ModelError",
    "StateError",
    "GaitError",
    "GaitLibraryError",
]
