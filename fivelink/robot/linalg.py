"""Tree-sparse linear solves with SX matrices: L^T diag(d) L factorization of a mass
matrix along the kinematic tree (Featherstone, RBDA 6.5), and small dense SPD solves.

With every parent index smaller than its child's, L has the sparsity of the tree (no
fill-in), so D is never inverted symbolically.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["ltdl", "ltdl_solve", "solve_spd"]


def ltdl(D: ca.SX, parents: list[int]) -> tuple[ca.SX, ca.SX]:
    """Factor D = L^T diag(d) L, L unit lower triangular on the tree ``parents``.

    Featherstone's LTDL (RBDA, Table 6.3). Returns (L (n, n), d (n, 1)) as SX.
    """
    n = D.shape[0]
    H = ca.SX(D)
    for k in range(n - 1, -1, -1):
        i = parents[k]
        while i >= 0:
            a = H[k, i] / H[k, k]
            j = i
            while j >= 0:
                H[i, j] = H[i, j] - a * H[k, j]
                j = parents[j]
            H[k, i] = a
            i = parents[i]
    d = ca.diag(H)
    L = ca.SX.eye(n)
    for k in range(n):
        i = parents[k]
        while i >= 0:
            L[k, i] = H[k, i]
            i = parents[i]
    return L, d


def ltdl_solve(L: ca.SX, d: ca.SX, parents: list[int], b: ca.SX) -> ca.SX:
    """Solve L^T diag(d) L x = b (b (n, k)), on the tree."""
    n = L.shape[0]
    z = ca.SX(b)
    for k in range(n - 1, -1, -1):  # L^T z = b: eliminate from the leaves up
        i = parents[k]
        while i >= 0:
            z[i, :] = z[i, :] - L[k, i] * z[k, :]
            i = parents[i]
    for k in range(n):
        z[k, :] = z[k, :] / d[k]
    for k in range(n):  # L x = w: substitute from the root down
        i = parents[k]
        while i >= 0:
            z[k, :] = z[k, :] - L[k, i] * z[i, :]
            i = parents[i]
    return z


def solve_spd(S: ca.SX, b: ca.SX) -> ca.SX:
    """Solve S x = b for a small dense SPD S (contact-space matrices), by L^T diag L."""
    chain = list(range(-1, S.shape[0] - 1))  # dense = a chain: parent of k is k-1
    L, d = ltdl(S, chain)
    return ltdl_solve(L, d, chain, b)
