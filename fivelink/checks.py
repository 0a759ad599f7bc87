"""Checks of scalar arguments that raise the package's errors naming the bad value."""

from __future__ import annotations

import math

from .errors import StateError

__all__ = ["finite", "positive", "nonnegative"]


def finite(value, name: str, unit: str, error: type[Exception] = StateError) -> float:
    """value as a float; ``error`` naming it when it is not a finite number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number):
        raise error(f"{name} is {value!r}; it must be a finite number [{unit}]")
    return number


def positive(value, name: str, unit: str, error: type[Exception] = StateError) -> float:
    """value as a float > 0, else ``error`` naming it."""
    number = finite(value, name, unit, error)
    if number <= 0:
        raise error(f"{name} is {value!r}; it must be > 0 [{unit}]")
    return number


def nonnegative(value, name: str, unit: str, error: type[Exception] = StateError) -> float:
    """value as a float >= 0, else ``error`` naming it."""
    number = finite(value, name, unit, error)
    if number < 0:
        raise error(f"{name} is {value!r}; it must be >= 0 [{unit}]")
    return number
