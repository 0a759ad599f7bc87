"""Spatial algebra on CasADi SX, built entry by entry so that SX folds what it can.

Conventions (Pinocchio's): spatial motion and force vectors are 6-vectors
[linear; angular] (SX (6, k) for k vectors at once); a transform (R, p) maps child
coordinates to parent ones, x_parent = R x_child + p. Numeric model data enter as SX
constants. The helpers multiply and add scalar by scalar: products with a constant 0
vanish, constant factors are folded, the sign of a constant factor or of a negation is
folded into an addition or a subtraction, so that no SX node is made for a structural
zero and as few negations as possible appear. Symmetric results (inertias) are built
from one triangle, so mirrored entries are the same SX node.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

__all__ = [
    "ZERO_TOL",
    "Transform",
    "RigidInertia",
    "const",
    "lincomb",
    "dot",
    "matvec",
    "matTvec",
    "matmul",
    "cross",
    "motion_cross",
    "force_cross",
    "sym_add",
    "sym_rotate",
    "sym6_transform",
]

ZERO_TOL = 1e-14  # numeric model coefficients below this magnitude are exact zeros


# ------------------------------------------------------------------------- scalars
def const(M) -> ca.SX:
    """A numeric array as a dense SX of constants, entries below ZERO_TOL made 0."""
    arr = np.array(M, dtype=float, copy=True)
    arr[np.abs(arr) < ZERO_TOL] = 0.0
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    return ca.SX(ca.DM(arr))


def _split(x: ca.SX) -> tuple[float, ca.SX | None]:
    """x = c * e with c a number: (c, e), e None for a constant, e the operand of a
    negation with c = -1, otherwise (1, x)."""
    if x.is_constant():
        return float(x), None
    if x.is_op(ca.OP_NEG):
        return -1.0, x.dep(0)
    return 1.0, x


def _term(a: ca.SX, b: ca.SX | None = None) -> tuple[float, ca.SX | None] | None:
    """The product a * b as (coefficient, expression), None when it is zero."""
    ca_, ea = _split(a)
    if b is None:
        cb, eb = 1.0, None
    else:
        cb, eb = _split(b)
    c = ca_ * cb
    if c == 0.0:
        return None
    if ea is None:
        return c, eb
    if eb is None:
        return c, ea
    return c, ea * eb


def _scaled(c: float, e: ca.SX | None) -> ca.SX:
    if e is None:
        return ca.SX(c)
    if c == 1.0:
        return e
    if c == -1.0:
        return -e
    return c * e


def _sum(terms: Sequence[tuple[float, ca.SX | None]]) -> ca.SX:
    """Sum of c * e over the terms, positive terms first, constants folded."""
    k = sum(c for c, e in terms if e is None)
    pos = [(c, e) for c, e in terms if e is not None and c > 0]
    neg = [(-c, e) for c, e in terms if e is not None and c < 0]
    if not pos and not neg:
        return ca.SX(k)
    if pos:
        acc = _scaled(*pos[0])
        rest_pos = pos[1:]
    else:  # all negative: fold the first sign into its factor
        acc = _scaled(-neg[0][0], neg[0][1])
        neg = neg[1:]
        rest_pos = []
    for c, e in rest_pos:
        acc = acc + _scaled(c, e)
    for c, e in neg:
        acc = acc - _scaled(c, e)
    if k != 0.0:
        acc = k + acc
    return acc


def lincomb(pairs: Sequence[tuple]) -> ca.SX:
    """Sum of a * b over pairs of SX scalars (b may be None for the scalar a alone)."""
    terms = []
    for pair in pairs:
        t = _term(*pair)
        if t is not None:
            terms.append(t)
    return _sum(terms)


def dot(a: ca.SX, b: ca.SX) -> ca.SX:
    """a^T b for two column vectors of equal length."""
    return lincomb([(a[i], b[i]) for i in range(a.shape[0])])


def _cols(fun, x: ca.SX) -> ca.SX:
    return ca.horzcat(*[fun(x[:, j]) for j in range(x.shape[1])])


def matvec(A: ca.SX, x: ca.SX) -> ca.SX:
    """A x for A (n, m) and x (m, k)."""
    if x.shape[1] != 1:
        return _cols(lambda c: matvec(A, c), x)
    return ca.vertcat(
        *[lincomb([(A[i, j], x[j]) for j in range(A.shape[1])]) for i in range(A.shape[0])]
    )


def matTvec(A: ca.SX, x: ca.SX) -> ca.SX:
    """A^T x for A (m, n) and x (m, k)."""
    if x.shape[1] != 1:
        return _cols(lambda c: matTvec(A, c), x)
    return ca.vertcat(
        *[lincomb([(A[j, i], x[j]) for j in range(A.shape[0])]) for i in range(A.shape[1])]
    )


def matmul(A: ca.SX, B: ca.SX) -> ca.SX:
    """A B, entry by entry."""
    return matvec(A, B)


def cross(a: ca.SX, b: ca.SX) -> ca.SX:
    """a x b for a (3, 1) and b (3, k), or a (3, k) and b (3, 1), column by column."""
    if b.shape[1] != 1:
        return _cols(lambda c: cross(a, c), b)
    if a.shape[1] != 1:
        return _cols(lambda c: cross(c, b), a)
    return ca.vertcat(
        lincomb([(a[1], b[2]), (-a[2], b[1])]),
        lincomb([(a[2], b[0]), (-a[0], b[2])]),
        lincomb([(a[0], b[1]), (-a[1], b[0])]),
    )


def motion_cross(v: ca.SX, m: ca.SX) -> ca.SX:
    """v x m for a motion v (6, 1) and motions m (6, k)."""
    vl, w = v[:3], v[3:]
    ml, mw = m[:3, :], m[3:, :]
    return ca.vertcat(cross(w, ml) + cross(vl, mw), cross(w, mw))


def force_cross(v: ca.SX, f: ca.SX) -> ca.SX:
    """v x* f for a motion v (6, 1) and forces f (6, k)."""
    vl, w = v[:3], v[3:]
    fl, n = f[:3, :], f[3:, :]
    return ca.vertcat(cross(w, fl), cross(w, n) + cross(vl, fl))


# ------------------------------------------------------------------- transforms
@dataclass
class Transform:
    """An SE(3) element (R, p), x_parent = R x_child + p; None means identity / zero.

    R is SX (3, 3) (constants for a placement, cos/sin or quaternion entries for a
    joint), p SX (3, 1) [m]. ``axis`` = (i, c, s) marks R as the rotation about the
    coordinate axis e_i by the angle of unit (c, s) = (cos, sin) (a revolute joint's),
    so that symmetric matrices rotate by the double angle (about half the products).
    """

    R: ca.SX | None = None
    p: ca.SX | None = None
    axis: tuple[int, ca.SX, ca.SX] | None = None
    _double: tuple[ca.SX, ca.SX] | None = field(default=None, repr=False, compare=False)

    def _rot(self, x: ca.SX) -> ca.SX:
        return x if self.R is None else matvec(self.R, x)

    def _rot_inv(self, x: ca.SX) -> ca.SX:
        return x if self.R is None else matTvec(self.R, x)

    def act_motion(self, m: ca.SX) -> ca.SX:
        """Child -> parent coordinates of motions (6, k): w' = R w, v' = R v + p x w'."""
        w = self._rot(m[3:, :])
        v = self._rot(m[:3, :])
        if self.p is not None:
            v = v + cross(self.p, w)
        return ca.vertcat(v, w)

    def inv_act_motion(self, m: ca.SX) -> ca.SX:
        """Parent -> child coordinates of motions: w' = R^T w, v' = R^T (v - p x w)."""
        v, w = m[:3, :], m[3:, :]
        if self.p is not None:
            v = v - cross(self.p, w)
        return ca.vertcat(self._rot_inv(v), self._rot_inv(w))

    def act_force(self, f: ca.SX) -> ca.SX:
        """Child -> parent coordinates of forces (6, k): f' = R f, n' = R n + p x f'."""
        fl = self._rot(f[:3, :])
        n = self._rot(f[3:, :])
        if self.p is not None:
            n = n + cross(self.p, fl)
        return ca.vertcat(fl, n)

    def inv_act_force(self, f: ca.SX) -> ca.SX:
        """Parent -> child coordinates of forces: f' = R^T f, n' = R^T (n - p x f)."""
        fl, n = f[:3, :], f[3:, :]
        if self.p is not None:
            n = n - cross(self.p, fl)
        return ca.vertcat(self._rot_inv(fl), self._rot_inv(n))

    def act_point(self, x: ca.SX) -> ca.SX:
        """Child -> parent coordinates of a point (3, 1) [m]."""
        y = self._rot(x)
        return y if self.p is None else y + self.p

    def rotate_sym(self, S: ca.SX) -> ca.SX:
        """R S R^T for a symmetric S (3, 3) (mirrored entries the same node)."""
        if self.R is None:
            return S
        if self.axis is None:
            return sym_rotate(self.R, S)
        i, c, s = self.axis
        j, k = (i + 1) % 3, (i + 2) % 3  # R's (j, k) block is [[c, -s], [s, c]]
        if self._double is None:
            self._double = (c * c - s * s, 2 * (c * s))  # cos, sin of the double angle
        C2, S2 = self._double
        a, b, d = S[j, j], S[j, k], S[k, k]
        avg, dif = 0.5 * (a + d), 0.5 * (a - d)
        t = lincomb([(dif, C2), (-b, S2)])
        up = {
            (i, i): S[i, i],
            (min(i, j), max(i, j)): lincomb([(c, S[i, j]), (-s, S[i, k])]),
            (min(i, k), max(i, k)): lincomb([(s, S[i, j]), (c, S[i, k])]),
            (min(j, k), max(j, k)): lincomb([(dif, S2), (b, C2)]),
            (j, j): avg + t,
            (k, k): avg - t,
        }
        return _sym_from_upper(up)

    def compose(self, other: Transform) -> Transform:
        """self * other: first other (child -> middle), then self (middle -> parent)."""
        if self.R is None:
            R = other.R
        elif other.R is None:
            R = self.R
        else:
            R = matmul(self.R, other.R)
        if other.p is None:
            p = self.p
        else:
            p = self.act_point(other.p)
        return Transform(R, p)

    def matrix_R(self) -> ca.SX:
        return ca.SX.eye(3) if self.R is None else self.R

    def vector_p(self) -> ca.SX:
        return ca.SX.zeros(3, 1) if self.p is None else self.p


# ---------------------------------------------------------------- symmetric 3x3
def _sym_from_upper(entries: dict) -> ca.SX:
    """3x3 SX from its upper triangle {(i, j): value, i <= j}; mirrored entries shared."""
    rows = []
    for i in range(3):
        rows.append(ca.horzcat(*[entries[(min(i, j), max(i, j))] for j in range(3)]))
    return ca.vertcat(*rows)


def sym_add(A: ca.SX, B: ca.SX) -> ca.SX:
    """A + B for symmetric 3x3 (or 6x6) SX, from the upper triangle."""
    n = A.shape[0]
    out = ca.SX(n, n)
    for i in range(n):
        for j in range(i, n):
            e = A[i, j] + B[i, j]
            out[i, j] = e
            if i != j:
                out[j, i] = e
    return out


def sym_rotate(R: ca.SX | None, S: ca.SX) -> ca.SX:
    """R S R^T for a symmetric S (3, 3), from the upper triangle."""
    if R is None:
        return S
    T = matmul(R, S)
    up = {}
    for i in range(3):
        for j in range(i, 3):
            up[(i, j)] = lincomb([(T[i, k], R[j, k]) for k in range(3)])
    return _sym_from_upper(up)


def _skew_times(p: ca.SX, M: ca.SX) -> ca.SX:
    """[p]x M for p (3, 1) and M (3, k)."""
    return cross(p, M)


def _times_skew(M: ca.SX, p: ca.SX) -> ca.SX:
    """M [p]x for M (k, 3): row r of the result is -(p x M[r, :]^T)^T = (M_r x p)^T."""
    rows = [cross(M[r, :].T, p).T for r in range(M.shape[0])]
    return ca.vertcat(*rows)


# ---------------------------------------------------------------- rigid inertia
@dataclass(frozen=True)
class RigidInertia:
    """Spatial inertia of a rigid body (or a sum of them) about a frame's origin.

    m [kg] a number (a composite has a known mass), h = m c (3, 1) [kg m] the first
    moment, I (3, 3) [kg m^2] the rotational inertia about the frame origin (symmetric;
    mirrored entries are the same node). As a 6x6 map of motion (v, w) to force:
    [[m 1, -[h]x], [[h]x, I]]. The same fields hold the time derivative of an inertia
    (m = 0 then). A single body's inertia also keeps its COM ``c`` (3, 1) [m] and its
    rotational inertia about the COM ``I_c`` (3, 3), for :meth:`body_force`.
    """

    m: float
    h: ca.SX
    I: ca.SX  # noqa: E741 (the usual name of a rotational inertia)
    c: ca.SX | None = None
    I_c: ca.SX | None = None

    @staticmethod
    def from_pinocchio(mass: float, com: np.ndarray, inertia_com: np.ndarray) -> RigidInertia:
        """From Pinocchio's (mass [kg], lever [m], inertia about the COM [kg m^2])."""
        c = np.asarray(com, dtype=float).reshape(3)
        cx = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
        I_o = np.asarray(inertia_com, dtype=float) - mass * cx @ cx
        scale = max(np.abs(I_o).max(), 1.0)
        I_o = np.where(np.abs(I_o) < ZERO_TOL * scale, 0.0, I_o)
        I_o = 0.5 * (I_o + I_o.T)
        up = {(i, j): ca.SX(float(I_o[i, j])) for i in range(3) for j in range(i, 3)}
        I_g = np.asarray(inertia_com, dtype=float)
        I_g = 0.5 * (I_g + I_g.T)
        I_g = np.where(np.abs(I_g) < ZERO_TOL * scale, 0.0, I_g)
        up_g = {(i, j): ca.SX(float(I_g[i, j])) for i in range(3) for j in range(i, 3)}
        return RigidInertia(
            float(mass), const(mass * c), _sym_from_upper(up), const(c), _sym_from_upper(up_g)
        )

    def body_force(self, a: ca.SX, v: ca.SX) -> ca.SX:
        """Y a + v x* (Y v) (6, 1): the force that moves the body with velocity v (6, 1)
        and acceleration a (6, 1), its frame's coordinates (the RNEA's body force).

        With the COM known, Newton-Euler at the COM costs fewer products than the two
        6x6 inertia products: f = m a_c with a_c = a_lin + alpha x c + w x (v_lin + w x c)
        the COM's classical acceleration, n = I_c alpha + w x I_c w + c x f.
        """
        if self.c is None:
            return self.apply(a) + force_cross(v, self.apply(v))
        al, alpha, vl, w = a[:3], a[3:], v[:3], v[3:]
        c = self.c
        v_c = vl + cross(w, c)
        acc_c = al + cross(alpha, c) + cross(w, v_c)
        f = self.m * acc_c
        n = matvec(self.I_c, alpha) + cross(w, matvec(self.I_c, w)) + cross(c, f)
        return ca.vertcat(f, n)

    def apply(self, mot: ca.SX) -> ca.SX:
        """Force (6, k) of motions (6, k): (m v + w x h, h x v + I w)."""
        v, w = mot[:3, :], mot[3:, :]
        lin = cross(w, self.h)
        if self.m != 0.0:
            lin = self.m * v + lin
        ang = cross(self.h, v) + matvec(self.I, w)
        return ca.vertcat(lin, ang)

    def rotated(self, X: Transform) -> RigidInertia:
        """Axes rotated by X.R (child axes -> parent axes), origin kept."""
        if X.R is None:
            return self
        return RigidInertia(self.m, matvec(X.R, self.h), X.rotate_sym(self.I))

    def translated(self, p: ca.SX | None) -> RigidInertia:
        """Origin moved: the old origin sits at p [m] in the new frame (same axes).

        I' = I - m [p]x[p]x - (p h^T + h p^T) + 2 (p . h) 1, h' = h + m p; on the
        diagonal the last two terms are 2 sum_{k != i} p_k h_k.
        """
        if p is None:
            return self
        m, h, J = self.m, self.h, self.I
        t = [None if _split(p[k])[0] == 0.0 else 2 * p[k] * h[k] for k in range(3)]
        up = {}
        for i in range(3):
            for j in range(i, 3):
                pp = m * ((dot(p, p) if i == j else 0.0) - p[i] * p[j])  # -m [p]x[p]x
                terms = [(J[i, j], None), (pp, None)]
                if i == j:
                    terms += [(t[k], None) for k in range(3) if k != i and t[k] is not None]
                else:
                    terms += [(-p[i], h[j]), (-h[i], p[j])]
                up[(i, j)] = lincomb(terms)
        h_new = h if m == 0.0 else h + m * p
        return RigidInertia(m, h_new, _sym_from_upper(up))

    def transformed(self, X: Transform) -> RigidInertia:
        """Child -> parent: rotate by X.R, then move the origin by X.p."""
        return self.rotated(X).translated(X.p)

    def __add__(self, other: RigidInertia) -> RigidInertia:
        return RigidInertia(self.m + other.m, self.h + other.h, sym_add(self.I, other.I))

    def scaled(self, s: float) -> RigidInertia:
        """s times this inertia (for the halves of the Coriolis factorization)."""
        up = {(i, j): s * self.I[i, j] for i in range(3) for j in range(i, 3)}
        return RigidInertia(s * self.m, s * self.h, _sym_from_upper(up))

    def matrix(self) -> ca.SX:
        """The 6x6 SX matrix [[m 1, -[h]x], [[h]x, I]] (each entry of -h one node)."""
        h = self.h
        n = [-h[0], -h[1], -h[2]]
        hx = ca.vertcat(
            ca.horzcat(0, n[2], h[1]), ca.horzcat(h[2], 0, n[0]), ca.horzcat(n[1], h[0], 0)
        )
        mhx = ca.vertcat(
            ca.horzcat(0, h[2], n[1]), ca.horzcat(n[2], 0, h[0]), ca.horzcat(h[1], n[0], 0)
        )
        top = ca.horzcat(self.m * ca.SX.eye(3), mhx)
        return ca.vertcat(top, ca.horzcat(hx, self.I))

    def variation(self, v: ca.SX) -> RigidInertia:
        """(v x*) Y - Y (v x): the rate of this inertia for a body moving with v.

        It is again of rigid-inertia form with zero mass: dh = m v_lin + w x h,
        dI = [w]x I - I [w]x - (v_lin h^T + h v_lin^T) + 2 (v_lin . h) 1.
        """
        vl, w = v[:3], v[3:]
        dh = cross(w, self.h)
        if self.m != 0.0:
            dh = self.m * vl + dh
        G = _skew_times(w, self.I)  # [w]x I; I [w]x = -(G^T)
        vdh = dot(vl, self.h)
        up = {}
        for i in range(3):
            for j in range(i, 3):
                terms = [(G[i, j], None), (G[j, i], None), (-vl[i], self.h[j])]
                terms.append((-self.h[i], vl[j]))
                if i == j:
                    terms.append((2.0 * vdh, None))
                up[(i, j)] = lincomb(terms)
        return RigidInertia(0.0, dh, _sym_from_upper(up))


# ------------------------------------------------------------- symmetric 6x6
def sym6_transform(X: Transform, M: ca.SX) -> ca.SX:
    """X^* M X^-1 for a symmetric 6x6 SX M = [[A, B], [B^T, C]] (motion -> force map,
    e.g. an articulated inertia), child -> parent coordinates.

    Rotation: A, B, C -> R A R^T, R B R^T, R C R^T. Translation by p:
    B' = B - A [p]x, C' = C + G + G^T + [p]x A [p]x with G = [p]x B'.
    """
    A, B, C = M[:3, :3], M[:3, 3:], M[3:, 3:]
    if X.R is not None:
        R = X.R
        A = X.rotate_sym(A)
        C = X.rotate_sym(C)
        B = matmul(matmul(R, B), R.T)
    if X.p is not None:
        p = X.p
        E = _times_skew(A, p)  # A [p]x
        B = B - E
        G = _skew_times(p, B)  # [p]x B'
        K = _skew_times(p, E)  # [p]x A [p]x (symmetric)
        up = {}
        for i in range(3):
            for j in range(i, 3):
                up[(i, j)] = lincomb(
                    [(C[i, j], None), (G[i, j], None), (G[j, i], None), (K[i, j], None)]
                )
        C = _sym_from_upper(up)
    top = ca.horzcat(A, B)
    return ca.vertcat(top, ca.horzcat(B.T, C))
