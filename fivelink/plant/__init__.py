"""The true walker as a hybrid system: single stance, touchdown events, impact and relabel."""

from .events import FAILURE_CAUSES, Failure, FailureLimits, Touchdown
from .hybrid import HybridPlant

__all__ = ["HybridPlant", "FailureLimits", "Failure", "Touchdown", "FAILURE_CAUSES"]
