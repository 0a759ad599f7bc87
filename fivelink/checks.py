"""Checks of scalar arguments that raise the package's errors naming the bad value."""

from __future__ import annotations

import math

from .errors import StateError

__all__ = ["finite", "positive", "nonnegative", "integer", "one_of"]


def finite(value, name: str, unit: str, error: type[Exception] = StateError) -> float:
    """value as a float; ``error`` naming it when it is not a finite number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number):
        raise error(f"{name} is {value!r}; it must be a finite number{_unit(unit)}")
    return number


def positive(value, name: str, unit: str, error: type[Exception] = StateError) -> float:
    """value as a float > 0, else ``error`` naming it."""
    number = finite(value, name, unit, error)
    if number <= 0:
        raise error(f"{name} is {value!r}; it must be > 0{_unit(unit)}")
    return number


def nonnegative(value, name: str, unit: str, error: type[Exception] = StateError) -> float:
    """value as a float >= 0, else ``error`` naming it."""
    number = finite(value, name, unit, error)
    if number < 0:
        raise error(f"{name} is {value!r}; it must be >= 0{_unit(unit)}")
    return number


def integer(
    value, name: str, lo: int = 0, hi: int | None = None, error: type[Exception] = StateError
) -> int:
    """value as an int in [lo, hi] (booleans and fractions refused), else ``error``."""
    if isinstance(value, bool) or not float(value if _is_number(value) else "nan").is_integer():
        raise error(f"{name} is {value!r}; it must be an integer >= {lo}")
    number = int(value)
    if number < lo or (hi is not None and number > hi):
        valid = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise error(f"{name} is {value!r}; it must be an integer {valid}")
    return number


def one_of(value, name: str, valid, error: type[Exception] = StateError):
    """value when it is one of ``valid``, else ``error`` listing them."""
    if value not in valid:
        listed = ", ".join(repr(v) for v in valid)
        raise error(f"{name} is {value!r}; valid: {listed}")
    return value


def _is_number(value) -> bool:
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit and unit != "1" else ""
