"""Sparse matrices assembled from stage blocks by index tables.

A *linear map* spec ``(sparsity, idx, coef, n_src)`` says how each nonzero of a sparse
matrix is made from a vector of source values: nonzero r is ``coef[r] * src[idx[r]]``,
or the constant ``coef[r]`` where ``idx[r] == -1``. Applied to MX sources it is one
gather and one elementwise product, so generated code holds two tables whose length
is the number of nonzeros, not one instruction per entry.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["linear_map", "apply_linear_map", "scatter_map"]


def linear_map(M: ca.SX, placeholders: list) -> tuple:
    """How each nonzero of M (whose entries are c or c * one placeholder entry) is
    made: (sparsity, source index (-1: constant), coefficient or constant)."""
    src = ca.vertcat(*[ca.vec(ph) for ph in placeholders])
    nz = M.nonzeros()
    nz = ca.vertcat(*nz) if nz else ca.SX(0, 1)
    Jm = ca.evalf(ca.jacobian(nz, src)) if src.numel() else ca.DM(nz.numel(), 0)
    const = np.array(ca.evalf(ca.substitute(nz, src, ca.DM.zeros(src.numel())))).reshape(-1)
    Jm = ca.sparsify(Jm)
    idx = np.full(nz.numel(), -1, dtype=int)
    coef = const.copy()
    rows_T = Jm.T  # column r of Jm.T = row r of Jm
    colind, row, data = rows_T.sparsity().colind(), rows_T.sparsity().row(), rows_T.nonzeros()
    for r in range(nz.numel()):
        start, end = colind[r], colind[r + 1]
        if end - start > 1 or (end - start == 1 and const[r] != 0.0):
            raise AssertionError("QP assembly: an entry mixes several sources")
        if end - start == 1:
            idx[r], coef[r] = row[start], data[start]
    return M.sparsity(), idx, coef, src.numel()


def apply_linear_map(spec: tuple, sources: list, signed_gather: bool = False):
    """The MX matrix of a linear map spec filled from MX sources (each taken as
    ``vec(source)``, concatenated in order).

    ``signed_gather``: when every coefficient is +1 or -1 (and every constant 1 or 0),
    gather from [src; -src; 1; 0] instead of multiplying by a coefficient table (the
    same values, one table less in generated code).
    """
    sparsity, idx, coef, n_src = spec
    if signed_gather and _is_signed(idx, coef):
        src = ca.vertcat(*[ca.vec(s) for s in sources])
        ext = ca.vertcat(src, -src, ca.MX(1.0), ca.MX(0.0))
        take = np.where(idx >= 0, np.where(coef > 0, idx, idx + n_src), 2 * n_src)
        take = np.where((idx < 0) & (coef == 0.0), 2 * n_src + 1, take).tolist()
        nz = ext[take]
    else:
        src = ca.vertcat(*[ca.vec(s) for s in sources], ca.MX(1.0))
        take = np.where(idx >= 0, idx, n_src).tolist()
        nz = src[take] * ca.DM(coef)
    return ca.MX(sparsity, nz) if nz.numel() else ca.MX(sparsity)


def _is_signed(idx: np.ndarray, coef: np.ndarray) -> bool:
    sources_ok = np.all(np.abs(coef[idx >= 0]) == 1.0)
    constants_ok = np.all(np.isin(coef[idx < 0], (0.0, 1.0)))
    return bool(sources_ok and constants_ok)


def scatter_map(shape: tuple[int, int], rows, cols, src, n_src: int) -> tuple:
    """The linear map spec of the matrix (shape) whose entry (rows[e], cols[e]) is
    source value src[e] (coefficient 1); every other entry is a structural zero.

    Raises AssertionError when two entries land on one position.
    """
    rows, cols, src = (np.asarray(a, dtype=int).reshape(-1) for a in (rows, cols, src))
    order = np.lexsort((rows, cols))  # column-major: by column, then row
    rows, cols, src = rows[order], cols[order], src[order]
    if rows.size > 1:
        same = (np.diff(rows) == 0) & (np.diff(cols) == 0)
        if np.any(same):
            raise AssertionError("scatter: two entries land on one position")
    nrow, ncol = int(shape[0]), int(shape[1])
    colind = np.searchsorted(cols, np.arange(ncol + 1), side="left")
    sparsity = ca.Sparsity(nrow, ncol, colind.tolist(), rows.tolist())
    return sparsity, src, np.ones(src.size), int(n_src)
