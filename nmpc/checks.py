"""Argument checks that raise ConfigurationError naming the bad value and what would be
valid. Strings, None and booleans are not numbers here, even when they read as one."""

from __future__ import annotations

import math

import numpy as np

from .errors import ConfigurationError

__all__ = ["number", "integer", "positive", "nonnegative", "vector"]


def number(value) -> float:
    """value as a float; nan when it is not a real number."""
    if isinstance(value, (str, bytes, bool)) or value is None:
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def integer(value, name: str, lo: int) -> int:
    """value as an int >= lo (fractions, strings, booleans and None refused)."""
    as_float = number(value)
    if not (math.isfinite(as_float) and as_float.is_integer() and as_float >= lo):
        raise ConfigurationError(f"{name} is {value!r}; it must be an integer >= {lo}")
    return int(as_float)


def positive(value, name: str) -> float:
    """value as a finite float > 0."""
    as_float = number(value)
    if not (math.isfinite(as_float) and as_float > 0):
        raise ConfigurationError(f"{name} is {value!r}; it must be a finite number > 0")
    return as_float


def nonnegative(value, name: str) -> float:
    """value as a finite float >= 0."""
    as_float = number(value)
    if not (math.isfinite(as_float) and as_float >= 0):
        raise ConfigurationError(f"{name} is {value!r}; it must be a finite number >= 0")
    return as_float


def vector(value, n: int, name: str) -> np.ndarray:
    """value as a finite float vector (n,)."""
    try:
        arr = np.asarray(value, dtype=float).reshape(-1) if value is not None else None
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.size != n:
        shape = None if arr is None else arr.shape
        raise ConfigurationError(f"{name} is {value!r} (shape {shape}); it must be {n} numbers")
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{name} is {arr.tolist()}; it must be finite (no nan, inf)")
    return arr
