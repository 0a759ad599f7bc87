"""Argument checks that raise ConfigurationError naming the bad value and what would be
valid. Strings, None and booleans are not numbers here, even when they read as one."""

from __future__ import annotations

import math

import numpy as np

from .errors import ConfigurationError

__all__ = [
    "number",
    "integer",
    "positive",
    "nonnegative",
    "vector",
    "weight_matrix",
    "bound_vector",
]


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


def weight_matrix(M, n: int, name: str) -> np.ndarray:
    """M as a symmetric positive semidefinite (n, n) matrix: a number (times I), n
    diagonal entries or the matrix itself."""
    try:
        A = np.asarray(M, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"{name} is {M!r}; it must be a number, {n} diagonal entries or an ({n}, {n}) matrix"
        ) from None
    if A.ndim == 0:
        A = A * np.eye(n)
    elif A.ndim == 1:
        if A.size != n:
            raise ConfigurationError(f"{name} has {A.size} diagonal entries, expected {n}")
        A = np.diag(A)
    if A.shape != (n, n):
        raise ConfigurationError(f"{name} has shape {A.shape}, expected ({n}, {n})")
    if not np.all(np.isfinite(A)):
        raise ConfigurationError(f"{name} has non-finite entries")
    if not np.allclose(A, A.T):
        raise ConfigurationError(f"{name} must be symmetric")
    if np.linalg.eigvalsh(A).min() < -1e-12:
        raise ConfigurationError(f"{name} must be positive semidefinite")
    return A


def bound_vector(b, n: int, default: float, name: str) -> np.ndarray:
    """b as n bounds: None (all `default`), one number for all, or n numbers (no NaN)."""
    if b is None:
        return np.full(n, default)
    try:
        arr = np.asarray(b, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} is {b!r}; it must be a number or {n} numbers") from None
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.size != n:
        raise ConfigurationError(f"{name} has {arr.size} entries, expected {n}")
    if np.any(np.isnan(arr)):
        raise ConfigurationError(f"{name} contains NaN")
    return arr
