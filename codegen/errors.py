"""Exceptions of the `codegen` package (one root, :class:`CodegenError`)."""

from __future__ import annotations

__all__ = ["CodegenError", "CompilerNotFound"]


class CodegenError(Exception):
    """Generated code that could not be compiled, cached or loaded."""


class CompilerNotFound(CodegenError):
    """No working C compiler on this machine."""
