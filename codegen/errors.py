"""Exceptions of the `codegen` package (one root, :class:`CodegenError`)."""

from __future__ import annotations

__all__ = ["CodegenError", "CompilerNotFound", "CacheWarning"]


class CodegenError(Exception):
    """Generated code that could not be compiled, cached or loaded."""


class CompilerNotFound(CodegenError):
    """No working C compiler on this machine."""


class CacheWarning(RuntimeWarning):
    """A damaged cache entry was found: it is removed and made again."""
