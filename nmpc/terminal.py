"""Terminal ingredients: LQR cost-to-go of a linearization, also when it has modes no
input reaches (a constrained robot's contact position and velocity, for instance)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.linalg

from .errors import ConfigurationError

__all__ = ["linearize", "controllable_basis", "lqr_terminal_cost", "riccati_sequence"]


def linearize(F: ca.Function, x, u) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the discrete step F(x, u) at (x, u)."""
    xs = ca.SX.sym("x", F.numel_in(0))
    us = ca.SX.sym("u", F.numel_in(1))
    y = F(xs, us)
    AB = ca.Function("AB", [xs, us], [ca.jacobian(y, xs), ca.jacobian(y, us)])
    A, B = AB(x, u)
    return np.array(A), np.array(B)


def controllable_basis(A: np.ndarray, B: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """Orthonormal basis (n, r) of the controllable subspace of (A, B).

    Block Krylov iteration with re-orthogonalization at every step (the controllability
    matrix itself is too badly conditioned to take an SVD of for n ~ 14).
    """
    n = A.shape[0]
    basis = np.zeros((n, 0))
    block = np.asarray(B, dtype=float)
    for _ in range(n):
        size = max(np.linalg.norm(block, 2), 1e-300)
        # a direction is new if it keeps > rtol of its length after projecting out the
        # basis found so far (projected twice: once is not enough in floating point)
        block = block - basis @ (basis.T @ block)
        block = block - basis @ (basis.T @ block)
        U, s, _ = np.linalg.svd(block, full_matrices=False)
        new = U[:, s > rtol * size]
        if new.shape[1] == 0:
            break
        basis = np.hstack([basis, new])
        if basis.shape[1] >= n:
            break
        # K(A, B) = K(A - I, B); A - I is dt * (continuous A) for a sampled system, so
        # the identity part does not swamp the new directions
        block = A @ new - new
    return basis


def lqr_terminal_cost(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """P of the discrete LQR cost-to-go x^T P x for x+ = A x + B u, stage cost Q, R.

    Modes no input reaches cannot be shaped by a controller; on them P keeps the stage
    weight Q. On the controllable subspace T (orthonormal), P_c solves the Riccati
    equation of (T^T A T, T^T B) with T^T Q T, and P = T P_c T^T + (I - TT^T) Q (I - TT^T).
    """
    n = A.shape[0]
    T = controllable_basis(A, B)
    if T.shape[1] == 0:
        raise ConfigurationError("no state is controllable: an LQR terminal cost is undefined")
    Ac, Bc = T.T @ A @ T, T.T @ B
    Qc = T.T @ Q @ T
    Qc = 0.5 * (Qc + Qc.T) + 1e-12 * np.eye(T.shape[1])
    try:
        Pc = scipy.linalg.solve_discrete_are(Ac, Bc, Qc, R)
    except (np.linalg.LinAlgError, ValueError) as err:
        raise ConfigurationError(
            f"the Riccati equation of the linearization has no stabilizing solution ({err}); "
            f"pass an explicit terminal matrix instead"
        ) from None
    Pu = np.eye(n) - T @ T.T
    P = T @ Pc @ T.T + Pu @ Q @ Pu
    return 0.5 * (P + P.T)


def riccati_sequence(
    F, x_ref: np.ndarray, u_ref: np.ndarray, Q: np.ndarray, R: np.ndarray, P_end: np.ndarray
) -> np.ndarray:
    """Cost-to-go matrices P_k (T+1, n, n) of the time-varying LQR along a reference.

    The discrete step F is linearized at (x_ref[:, k], u_ref[:, k]) and the Riccati
    recursion runs backwards from P_T = P_end with stage cost Q, R:
    P_k = Q + A^T P_{k+1} (A - B K_k), K_k = (R + B^T P_{k+1} B)^-1 B^T P_{k+1} A.
    A finite-horizon recursion needs no stabilizability, so modes no input reaches
    (a pinned contact) are fine. As a terminal cost at sample j, P_j tells a short
    horizon what an error at j costs until the reference ends.
    """
    xs = ca.SX.sym("x", F.numel_in(0))
    us = ca.SX.sym("u", F.numel_in(1))
    y = F(xs, us)
    AB = ca.Function("AB", [xs, us], [ca.jacobian(y, xs), ca.jacobian(y, us)])
    T = u_ref.shape[1]
    As, Bs = AB.map(T)(x_ref[:, :T], u_ref)
    As, Bs = np.array(As), np.array(Bs)
    n, m = x_ref.shape[0], u_ref.shape[0]
    P = np.zeros((T + 1, n, n))
    P[T] = P_end
    for k in range(T - 1, -1, -1):
        A, B = As[:, k * n : (k + 1) * n], Bs[:, k * m : (k + 1) * m]
        PA, PB = P[k + 1] @ A, P[k + 1] @ B
        K = np.linalg.solve(R + B.T @ PB, PB.T @ A)
        Pk = Q + A.T @ PA - (A.T @ PB) @ K
        P[k] = 0.5 * (Pk + Pk.T)
    return P
