"""The stairs' geometry in the world frame (x forward, z up).

The walker starts with its stance toe at (0, 0) on the *start tread*, which runs from
the *start riser* at x = -s (s = ``nose_setback``) to step 0's riser at ``first_x``
(default L - s, L the step length) with its top at z = 0. Behind the start riser lies
the *ground behind*, at z = -``start_rise`` (default: minus step 0's rise), where the
swing toe of a gait's initial state stands. Step i has a riser at ``riser_x(i)`` and a
tread from there to the next riser at z_i = rise_0 + ... + rise_i; the last tread runs
on for ever (the landing). The landing point of step i is s past its riser, so with
treads of L every landing point is L after the previous one and every riser s before
it, as the gaits are optimized. The surface is piecewise constant; a riser at x_r is
vertical, and the surface at x_r itself is the tread past it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import finite, positive
from ..errors import StateError

__all__ = ["STEP_LENGTH", "NOSE_SETBACK", "Staircase", "step_profile"]

STEP_LENGTH = 0.75
"""[m] step length L of the library's gaits (1 s at 0.75 m/s), the default tread"""
NOSE_SETBACK = 0.15
"""[m] distance s from a riser to the landing point past it"""


@dataclass(frozen=True)
class Staircase:
    """Steps of (rise [m], tread [m]) in front of the start tread (see the module
    docstring for the exact geometry); flat ground is rise 0.

    Built directly or with :meth:`from_rises`. Invalid values raise
    :class:`~fivelink.errors.StateError` naming them.
    """

    steps: tuple[tuple[float, float], ...]
    """(rise [m] above the previous tread, tread length [m] > 0) of each step"""
    first_x: float = STEP_LENGTH - NOSE_SETBACK
    """[m] x of step 0's riser (> 0: the stance toe at x = 0 is on the start tread)"""
    nose_setback: float = NOSE_SETBACK
    """[m] from each riser to the landing point past it; the start riser is at -this"""
    start_rise: float | None = None
    """[m] rise of the start tread above the ground behind it; None: step 0's rise"""
    step_length: float = STEP_LENGTH
    """[m] spacing of the landing points past the last step"""

    def __post_init__(self) -> None:
        try:
            rows = [tuple(step) for step in self.steps]
        except TypeError:
            raise StateError(
                f"steps is {self.steps!r}; expected a sequence of (rise [m], tread [m])"
            ) from None
        if not rows:
            raise StateError("a staircase needs at least one step (rise [m], tread [m])")
        steps = []
        for i, row in enumerate(rows):
            if len(row) != 2:
                raise StateError(f"steps[{i}] = {row!r}; each step is (rise [m], tread [m])")
            rise = finite(row[0], f"steps[{i}] rise", "m")
            tread = positive(row[1], f"steps[{i}] tread", "m")
            steps.append((rise, tread))
        object.__setattr__(self, "steps", tuple(steps))
        setback = finite(self.nose_setback, "nose_setback", "m")
        if setback < 0:
            raise StateError(f"nose_setback is {self.nose_setback!r}; it must be >= 0 [m]")
        short = [i for i, (_, tread) in enumerate(steps) if tread <= setback]
        if short:
            i = short[0]
            raise StateError(
                f"steps[{i}] tread {steps[i][1]:g} m is not longer than the nose setback "
                f"{setback:g} m: its landing point would lie past its end"
            )
        object.__setattr__(self, "nose_setback", setback)
        object.__setattr__(self, "first_x", positive(self.first_x, "first_x", "m"))
        object.__setattr__(self, "step_length", positive(self.step_length, "step_length", "m"))
        start_rise = steps[0][0] if self.start_rise is None else self.start_rise
        object.__setattr__(self, "start_rise", finite(start_rise, "start_rise", "m"))
        rises = np.array([rise for rise, _ in steps])
        treads = np.array([tread for _, tread in steps])
        risers = self.first_x + np.concatenate([[0.0], np.cumsum(treads[:-1])])
        # edges[k] separates levels[k] (before) from levels[k + 1] (past it)
        object.__setattr__(self, "_edges", np.concatenate([[-setback], risers]))
        object.__setattr__(
            self, "_levels", np.concatenate([[0.0 - self.start_rise, 0.0], np.cumsum(rises)])
        )

    @classmethod
    def from_rises(
        cls,
        rises: Sequence[float],
        tread: float | Sequence[float] = STEP_LENGTH,
        first_x: float | None = None,
        nose_setback: float = NOSE_SETBACK,
        start_rise: float | None = None,
    ) -> Staircase:
        """Steps of the given rises [m] (> 0 up, < 0 down, 0 flat), all with tread
        ``tread`` [m] or one tread per step; ``first_x`` None puts riser 0 at L - s."""
        rises = list(rises)
        try:
            treads = np.broadcast_to(np.asarray(tread, dtype=object), (len(rises),)).tolist()
        except ValueError:
            raise StateError(
                f"tread is {tread!r}; expected one tread length [m] or one per rise "
                f"({len(rises)} rises)"
            ) from None
        if first_x is None:
            first_x = STEP_LENGTH - nose_setback
        return cls(
            steps=tuple(zip(rises, treads)),
            first_x=first_x,
            nose_setback=nose_setback,
            start_rise=start_rise,
        )

    # ---------------------------------------------------------------- per step
    @property
    def n_steps(self) -> int:
        return len(self.steps)

    @property
    def rises(self) -> np.ndarray:
        """(n,) [m] rise of each step"""
        return np.array([rise for rise, _ in self.steps])

    @property
    def heights(self) -> np.ndarray:
        """(n,) [m] tread height z_i of each step"""
        return self._levels[2:].copy()

    @property
    def behind_z(self) -> float:
        """[m] height of the ground behind the start riser"""
        return float(self._levels[0])

    @property
    def start_riser_x(self) -> float:
        """[m] x of the riser behind the start tread (-nose_setback)"""
        return float(self._edges[0])

    def _check_index(self, i: int, beyond: bool) -> int:
        if not isinstance(i, (int, np.integer)) or i < 0 or (not beyond and i >= self.n_steps):
            valid = "0, 1, ..." if beyond else f"0 to {self.n_steps - 1}"
            raise StateError(f"step index {i!r} is not a step of this staircase; valid: {valid}")
        return int(i)

    def rise(self, i: int) -> float:
        """[m] rise of step i; 0 past the last step (the landing is flat)."""
        i = self._check_index(i, beyond=True)
        return self.steps[i][0] if i < self.n_steps else 0.0

    def tread_height(self, i: int) -> float:
        """[m] height of step i's tread; the landing's height past the last step."""
        i = self._check_index(i, beyond=True)
        return float(self._levels[2 + min(i, self.n_steps - 1)])

    def riser_x(self, i: int) -> float:
        """[m] x of step i's riser (i < n_steps)."""
        return float(self._edges[1 + self._check_index(i, beyond=False)])

    def nose(self, i: int) -> np.ndarray:
        """(2,) [m] top corner of step i's riser: its x and the higher of its two treads."""
        i = self._check_index(i, beyond=False)
        return np.array([self._edges[1 + i], max(self._levels[1 + i], self._levels[2 + i])])

    def landing_point(self, i: int) -> np.ndarray:
        """(2,) [m] world position where the swing toe of step i is meant to land:
        nose_setback past step i's riser on its tread; past the last step, step_length
        apart along the landing."""
        i = self._check_index(i, beyond=True)
        last = self.n_steps - 1
        x = self._edges[1 + min(i, last)] + self.nose_setback
        x += max(i - last, 0) * self.step_length
        return np.array([x, self.tread_height(i)])

    # ---------------------------------------------------------------- surface
    def surface(self, x):
        """Surface height [m] under x [m] (a number or an array of any shape)."""
        index = np.searchsorted(self._edges, _positions(x), side="right")
        z = self._levels[index]
        return float(z) if np.ndim(z) == 0 else z

    def risers_between(self, x_a: float, x_b: float) -> list[tuple[float, float]]:
        """(x [m], top [m]) of the risers of non-zero height that a point moving from
        x_a to x_b crosses, in the order it meets them (a binary search: O(log n) for
        n steps, plus the risers crossed)."""
        x_a, x_b = finite(x_a, "x_a", "m"), finite(x_b, "x_b", "m")
        lo, hi = min(x_a, x_b), max(x_a, x_b)
        first = int(np.searchsorted(self._edges, lo, side="right"))
        last = int(np.searchsorted(self._edges, hi, side="right"))
        out = []
        for k in range(first, last):  # the edges with lo < edge <= hi
            before, past = self._levels[k], self._levels[k + 1]
            if before != past:
                out.append((float(self._edges[k]), float(max(before, past))))
        return out if x_b >= x_a else out[::-1]

    def boxes(self, behind_length: float = 1.5) -> list[tuple[float, float, float]]:
        """The stairs for :mod:`fivelink.viz`: treads (x_start, x_end, z_top) [m] in
        order, the ground behind (``behind_length`` [m] of it), the start tread, then
        each step's tread; the viewer carries the last one on as the landing."""
        behind_length = positive(behind_length, "behind_length", "m")
        edges = np.concatenate([[self._edges[0] - behind_length], self._edges])
        ends = np.concatenate([edges[1:], [edges[-1] + self.steps[-1][1]]])
        return [(float(x0), float(x1), float(z)) for x0, x1, z in zip(edges, ends, self._levels)]


def step_profile(
    x,
    height: float,
    step_length: float = STEP_LENGTH,
    nose_setback: float = NOSE_SETBACK,
    from_height: float | None = None,
):
    """Top of the stair boxes [m] under swing-toe positions x [m] in the stance frame
    (stance toe at the origin) of one step: -from_height before the current riser (the
    rise of the step that ended on the stance tread; None: height, as on a uniform
    staircase), 0 on the stance tread, height past the next riser."""
    x = np.asarray(x, dtype=float)
    behind = height if from_height is None else from_height
    return np.where(
        x < -nose_setback, -behind, np.where(x < step_length - nose_setback, 0.0, height)
    )


def _positions(x) -> np.ndarray:
    """x [m] as a float array; StateError naming it when it is not finite numbers (the
    surface under nan would be the top of the last stair)."""
    kind = np.asarray(x).dtype.kind
    positions = np.asarray(x, dtype=float) if kind in "biuf" else None
    if positions is None or not np.all(np.isfinite(positions)):
        raise StateError(f"x is {x!r}; the surface needs finite positions [m]")
    return positions
