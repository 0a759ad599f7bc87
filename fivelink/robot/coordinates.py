"""The walker's coordinates: sizes, leg labels, stance <-> world frames, stance coordinates.

q = [x, z, pitch, q1R, q2R, q1L, q2L], x = [q, dq]; the stance leg is "right" in
coordinates and the impact relabels the legs (eq 9). A gait is written with its stance
toe at the origin (the stance frame); the plant lives in the world frame.

Stance coordinates: with the stance toe pinned, the base position and velocity follow
from the angles and their rates, so the stance dynamics live in the 10 states
x_r = x[REDUCED] = [pitch, q1R, q2R, q1L, q2L, their rates]. The base is rebuilt from
them as base = -(toe offset from the hip)(angles), base rate = -J[:, 2:] (angle rates),
since J = [I_2 | J_angles] for the toe's x, z rows.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import StateError

__all__ = [
    "NQ",
    "NX",
    "NU",
    "ACTUATED",
    "REDUCED",
    "relabel_input",
    "physical_labels",
    "rebase_reference",
    "stance_frame",
    "full_state",
    "stance_functions",
    "reset_map",
]

NQ = 7
"""configuration size (nq = nv)"""
NX = 14
"""state size [q, dq]"""
NU = 4
"""motor torques: q1R, q2R, q1L, q2L"""
ACTUATED = slice(3, 7)
"""rows of q (and of dq in x[NQ:]) driven by the motors"""
REDUCED = np.array([2, 3, 4, 5, 6, 9, 10, 11, 12, 13])
"""rows of x kept in the stance coordinates: pitch, joints and their rates"""


def relabel_input(u) -> np.ndarray:
    """Motor torques (4,) in the labels after an impact: the stance leg's motors
    (u[0:2]) become the swing leg's and vice versa, so the same physical motors keep
    their torques."""
    u = np.asarray(u, dtype=float).reshape(-1)
    if u.shape != (NU,):
        raise StateError(f"u has shape {u.shape}; expected ({NU},) [N m]")
    return u[[2, 3, 0, 1]]


def _labels(stance_is_right, n: int) -> np.ndarray:
    labels = np.asarray(stance_is_right)
    if labels.ndim == 0:
        labels = np.full(n, bool(labels))
    if labels.shape != (n,):
        raise StateError(
            f"stance_is_right has shape {labels.shape}; expected ({n},), one label per "
            f"column of q, or one label for all"
        )
    if labels.dtype != bool:
        if labels.dtype.kind not in "iuf" or not np.all((labels == 0) | (labels == 1)):
            raise StateError(
                f"stance_is_right must hold booleans (or 0 / 1); got dtype {labels.dtype}"
            )
        labels = labels.astype(bool)
    return labels


def physical_labels(q, stance_is_right) -> np.ndarray:
    """Single-stance coordinates -> physical leg labels (for the animation).

    In the coordinates the stance leg is "right" (rows 3, 4) and the swing leg "left"
    (rows 5, 6). ``stance_is_right`` says whether the stance leg is the physical right
    leg: one flag, or (T,) flags, one per column of q (the plant's
    ``stance_is_right_samples``). Where it is False the two legs' rows are swapped, so
    that in the result rows 3, 4 always belong to the physical right leg; the base rows
    are shared and kept. q (7,) or (7, T) [m, rad]; returns a new array.
    """
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    q2 = q.reshape(-1, 1) if single else q
    if q2.ndim != 2 or q2.shape[0] != NQ:
        raise StateError(f"q has shape {q.shape}; expected ({NQ},) or ({NQ}, T)")
    left = ~_labels(stance_is_right, q2.shape[1])
    out = q2.copy()
    out[3:5, left] = q2[5:7, left]
    out[5:7, left] = q2[3:5, left]
    return out[:, 0] if single else out


def _toe(stance_toe) -> np.ndarray:
    toe = np.asarray(stance_toe, dtype=float).reshape(-1)
    if toe.shape != (2,) or not np.all(np.isfinite(toe)):
        raise StateError(f"stance toe is {stance_toe!r}; expected finite (x, z) [m]")
    return toe


def _shift_base(x, offset: np.ndarray, name: str) -> np.ndarray:
    arr = np.array(x, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[0] not in (NQ, NX):
        raise StateError(f"{name} has shape {arr.shape}; expected (14,) / (14, T) or (7, ...)")
    arr[:2] += offset.reshape((2,) + (1,) * (arr.ndim - 1))
    return arr


def rebase_reference(x_ref, stance_toe_world) -> np.ndarray:
    """A gait's states (stance toe at the origin) in the world frame of a stance toe at
    ``stance_toe_world`` (x, z) [m]: the toe is added to the base x and z (rows 0, 1).
    x_ref (14,), (14, T+1) or positions (7, ...); returns a new array."""
    return _shift_base(x_ref, _toe(stance_toe_world), "x_ref")


def stance_frame(x, stance_toe_world) -> np.ndarray:
    """The inverse of :func:`rebase_reference`: world states relative to the stance toe."""
    return _shift_base(x, -_toe(stance_toe_world), "x")


def full_state(walker, x_r):
    """x (14,) with the stance toe at the origin from x_r (10,); SX, MX or numbers."""
    angles, rates = x_r[:5], x_r[5:]
    q0 = ca.vertcat(0, 0, angles)
    base = -walker.p_stance(q0)  # the toe at the origin
    q = ca.vertcat(base, angles)
    J = walker.J(q)
    base_rate = -ca.mtimes(J[:, 2:], rates)
    return ca.vertcat(q, base_rate, rates)


def stance_functions(walker):
    """(f_r (x_r, u) -> dx_r/dt, to_full x_r -> x, contact force (x_r, u) -> lam,
    swing toe (x_r) -> [x, z] relative to the stance toe), as casadi.Functions."""
    xr = ca.SX.sym("xr", REDUCED.size)
    u = ca.SX.sym("u", NU)
    x = full_state(walker, xr)
    dx = walker.f(x, u)
    f_r = ca.Function("f_stance", [xr, u], [dx[REDUCED]], ["x", "u"], ["dx"])
    to_full = ca.Function("stance_full", [xr], [x])
    grf = ca.Function("grf_stance", [xr, u], [walker.grf(x, u)])
    swing = ca.Function("swing_toe_stance", [xr], [walker.p_swing(x[:NQ])])
    return f_r, to_full, grf, swing


def reset_map(walker, x_minus):
    """Impact, relabel and re-base to the new stance toe: x_T -> x_0 of the next step.
    Returns (x_plus (14,), impulse (2,) [N s], v_trailing (2,) [m/s]) as numpy arrays
    for a numeric state, as CasADi expressions for a symbolic one."""
    x_plus, impulse, v_trailing = walker.impact(x_minus)
    toe = walker.p_swing(x_minus[:NQ])
    if isinstance(x_plus, ca.DM):
        x_plus = np.array(x_plus).ravel()
        x_plus[:2] -= np.array(toe).ravel()
        return x_plus, np.array(impulse).ravel(), np.array(v_trailing).ravel()
    x_plus = ca.vertcat(x_plus[0] - toe[0], x_plus[1] - toe[1], x_plus[2:])
    return x_plus, impulse, v_trailing
