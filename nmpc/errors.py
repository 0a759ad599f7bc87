"""Exceptions of the `nmpc` package (one root, :class:`NMPCError`)."""

from __future__ import annotations

__all__ = ["NMPCError", "ConfigurationError"]


class NMPCError(Exception):
    """Root of every error raised by `nmpc`."""


class ConfigurationError(NMPCError, ValueError):
    """A problem or controller set up with invalid sizes, weights, bounds or names."""
