"""Exceptions of the `fivelink` package: one root, one class per kind of failure."""

from __future__ import annotations

__all__ = [
    "FiveLinkError",
    "ModelError",
    "StateError",
    "ConfigError",
    "GaitError",
    "GaitLibraryError",
    "ViewerError",
    "StorageError",
]


class FiveLinkError(Exception):
    """Root of every error raised by `fivelink`."""


class ModelError(FiveLinkError, ValueError):
    """A robot description that cannot be used: missing file, malformed URDF,
    unsupported joint, unknown frame or joint name."""


class StateError(FiveLinkError, ValueError):
    """A numeric argument of the wrong shape, or with NaN / inf entries, or outside
    the range its meaning allows (a negative length, a time past the end)."""


class ConfigError(FiveLinkError, ValueError):
    """A setting out of its valid range: of a controller, an experiment, a gait NLP,
    a climb (the message names the setting and what would be valid)."""


class GaitError(FiveLinkError, RuntimeError):
    """A gait, transition or planned step whose optimization did not converge
    (carries the solver status and iteration count)."""

    def __init__(self, message: str, status: str = "", iterations: int = -1):
        super().__init__(message)
        self.status = status
        self.iterations = iterations


class GaitLibraryError(FiveLinkError, KeyError):
    """A stair rise or direction the gait library does not hold, or no library where
    one was asked for."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class ViewerError(FiveLinkError, RuntimeError):
    """The browser view could not be shown: the meshcat server did not start, died or
    did not answer, or the scene refused a command."""


class StorageError(FiveLinkError, OSError):
    """A stored file (a gait, a transition, a planned step) that cannot be read or fails
    its content check: truncated, damaged, or not what its name says."""
