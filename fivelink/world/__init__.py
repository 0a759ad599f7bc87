"""The world the walker walks on: the stairs' geometry."""

from .staircase import NOSE_SETBACK, STEP_LENGTH, Staircase, step_profile

__all__ = ["Staircase", "STEP_LENGTH", "NOSE_SETBACK", "step_profile"]
