"""The study's experiments: one tracked step, Tables II-IV, R-NMPC, perturbations, torque
noise, the comparison with I/O linearization, the cart-pole validation, the benchmark."""

from .track import TrackConfig, TrackResult, track

__all__ = ["TrackConfig", "TrackResult", "track"]
