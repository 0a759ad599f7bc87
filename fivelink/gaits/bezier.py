"""Bezier polynomials of the virtual constraints, and the cubic Hermite basis."""

from __future__ import annotations

from math import comb

import numpy as np

__all__ = [
    "bezier",
    "bezier_derivative",
    "derivative_coefficients",
    "fit_bezier",
    "hermite_basis",
]


def bezier(alpha, s):
    """Bezier polynomial with coefficients alpha (n, M+1) at phase s: numbers (s scalar
    or (m,), result (n,) or (n, m)) or CasADi symbols (s a Python number)."""
    m = alpha.shape[1] - 1
    if isinstance(alpha, np.ndarray):
        s = np.asarray(s, dtype=float)
        basis = np.array([comb(m, i) * s**i * (1 - s) ** (m - i) for i in range(m + 1)])
        return alpha @ basis
    return sum(comb(m, i) * s**i * (1 - s) ** (m - i) * alpha[:, i] for i in range(m + 1))


def bezier_derivative(alpha, s):
    """d/ds of :func:`bezier` (same arguments)."""
    return bezier(derivative_coefficients(alpha), s)


def derivative_coefficients(alpha):
    """Coefficients (n, M) of the derivative of the Bezier polynomial alpha (n, M+1)."""
    m = alpha.shape[1] - 1
    return m * (alpha[:, 1:] - alpha[:, :-1])


def fit_bezier(joints: np.ndarray, s: np.ndarray, degree: int) -> np.ndarray:
    """Least-squares Bezier coefficients (n, degree+1) of samples (n, m) at phases s (m,)."""
    basis = np.array([comb(degree, i) * s**i * (1 - s) ** (degree - i) for i in range(degree + 1)])
    coef, *_ = np.linalg.lstsq(basis.T, joints.T, rcond=None)
    return coef.T


def hermite_basis(tau):
    """Cubic Hermite basis (h00, h10, h01, h11) at local phase tau in [0, 1]."""
    return (
        2 * tau**3 - 3 * tau**2 + 1,
        tau**3 - 2 * tau**2 + tau,
        -2 * tau**3 + 3 * tau**2,
        tau**3 - tau**2,
    )
