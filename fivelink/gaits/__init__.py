"""Stair gaits: the data, the collocation NLPs that make them, the library that holds them."""

from .gait import Gait, GaitOptions, blend_gaits
from .library import GaitLibrary, default_library
from .problems import optimize_gait, optimize_reveal, optimize_transition

__all__ = [
    "Gait",
    "GaitOptions",
    "GaitLibrary",
    "default_library",
    "blend_gaits",
    "optimize_gait",
    "optimize_transition",
    "optimize_reveal",
]
