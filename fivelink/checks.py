"""Checks of scalar arguments that raise the package's errors naming the bad value and
what would be valid. Strings are not numbers here, even when they read as one."""

from __future__ import annotations

import math

from nmpc.checks import number  # one reading of what a number is, for both packages

from .errors import StateError

__all__ = ["number", "finite", "positive", "nonnegative", "integer", "one_of"]


def _require(value, name: str, unit: str, error, ok, what: str) -> float:
    as_float = number(value)
    if not (math.isfinite(as_float) and ok(as_float)):
        raise error(f"{name} is {value!r}; it must be {what}{_unit(unit)}")
    return as_float


def finite(value, name: str, unit: str, error: type[Exception] = StateError) -> float:
    """value as a float; ``error`` naming it when it is not a finite number."""
    return _require(value, name, unit, error, lambda v: True, "a finite number")


def positive(value, name: str, unit: str, error: type[Exception] = StateError) -> float:
    """value as a float > 0, else ``error`` naming it."""
    return _require(value, name, unit, error, lambda v: v > 0, "a finite number > 0")


def nonnegative(value, name: str, unit: str, error: type[Exception] = StateError) -> float:
    """value as a float >= 0, else ``error`` naming it."""
    return _require(value, name, unit, error, lambda v: v >= 0, "a finite number >= 0")


def integer(
    value, name: str, lo: int = 0, hi: int | None = None, error: type[Exception] = StateError
) -> int:
    """value as an int in [lo, hi] (booleans, strings and fractions refused)."""
    as_float = number(value)
    valid = f"an integer in [{lo}, {hi}]" if hi is not None else f"an integer >= {lo}"
    if not (math.isfinite(as_float) and as_float.is_integer()):
        raise error(f"{name} is {value!r}; it must be {valid}")
    if as_float < lo or (hi is not None and as_float > hi):
        raise error(f"{name} is {value!r}; it must be {valid}")
    return int(as_float)


def one_of(value, name: str, valid, error: type[Exception] = StateError):
    """value when it is one of ``valid``, else ``error`` listing them."""
    if value not in valid:
        listed = ", ".join(repr(v) for v in valid)
        raise error(f"{name} is {value!r}; valid: {listed}")
    return value


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit and unit != "1" else ""
