"""Exceptions of the `fivelink` package (one root, :class:`FiveLinkError`)."""

from __future__ import annotations

__all__ = [
    "FiveLinkError",
    "ModelError",
    "StateError",
    "GaitError",
    "GaitLibraryError",
]


class FiveLinkError(Exception):
    """Root of every error raised by `fivelink`."""


class ModelError(FiveLinkError, ValueError):
    """A robot description that cannot be used: missing file, malformed URDF,
    unsupported joint, unknown frame or joint name."""


class StateError(FiveLinkError, ValueError):
    """A numeric argument of the wrong shape, or with NaN / inf entries."""


class GaitError(FiveLinkError, RuntimeError):
    """A gait optimization that did not converge (carries the solver status)."""

    def __init__(self, message: str, status: str = "", iterations: int = -1):
        super().__init__(message)
        self.status = status
        self.iterations = iterations


class GaitLibraryError(FiveLinkError, KeyError):
    """A stair height or direction the gait library does not hold."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""
