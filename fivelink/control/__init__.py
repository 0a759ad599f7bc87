"""Controllers of the walker: TT-NMPC in stance coordinates, input-output linearization."""

from .io_linearization import IOController
from .stance_nmpc import StanceTrackingNMPC, tracking_controller

__all__ = ["StanceTrackingNMPC", "tracking_controller", "IOController"]
