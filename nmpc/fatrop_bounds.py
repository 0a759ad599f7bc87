"""Bounds handed to FATROP that keep its problem structure from one sample to the next.

CasADi's FATROP interface leaves out of FATROP's problem every row and variable whose
bounds are both infinite, so the stage sizes FATROP is built for depend on the bounds.
The shrinking horizon releases the state bounds and path rows of the stages past the
reference end (``OCP.variable_bounds``, ``OCP.row_bounds`` with ``live``): every
sample of that half of a run changes the sizes, and CasADi then destroys and creates
the FATROP solver again inside the solve (measured at N = 100: about 3 ms per solve, a
third of it). Here an entry that is an inequality in the nominal bounds and released
by the data keeps a finite upper bound far outside the nominal range
(:data:`RELEASE_FACTOR` times its largest nominal bound magnitude, at least
RELEASE_FACTOR), so FATROP keeps one structure; the released entry stays free in
effect (its bound is never reached: the nominal range is where the motion lives).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .ocp import OCP

__all__ = ["RELEASE_FACTOR", "StructureKeepingBounds"]

RELEASE_FACTOR = 1e3
"""far bound of a released entry / its largest nominal bound magnitude (at least 1).
Far bounds measured at N = 100 (five-link, state bounds 1.3-20): 1e2 and 1e4 as cheap
as each other (4 iterations in the shrinking half), 1e6 adds an iteration on a third
of those solves, 1e20 makes FATROP take 17-26 iterations (its bound multipliers start
at 1 whatever the distance); this factor puts them at 1.3e3-2e4."""


def _far_bounds(lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """Per entry, the far upper bound it keeps when released (NaN for an entry that
    is no nominal inequality: free, or an equality)."""
    inequality = (lb != ub) & (np.isfinite(lb) | np.isfinite(ub))
    scale = np.maximum(
        np.where(np.isfinite(lb), np.abs(lb), 0.0), np.where(np.isfinite(ub), np.abs(ub), 0.0)
    )
    return np.where(inequality, RELEASE_FACTOR * np.maximum(scale, 1.0), np.nan)


class StructureKeepingBounds:
    """The nominal inequalities of an OCP and the far bounds their releases keep."""

    def __init__(self, ocp: OCP):
        lbx, ubx = ocp.variable_bounds()
        lbg, ubg = ocp.row_bounds()
        self._far_x = _far_bounds(lbx, ubx)
        self._far_g = _far_bounds(lbg, ubg)

    @staticmethod
    def _keep(far: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
        released = np.isfinite(far) & np.isneginf(lb) & np.isposinf(ub)
        return np.where(released, far, ub) if released.any() else ub

    def apply(self, lbx, ubx, lbg, ubg) -> tuple:
        """(lbx, ubx, lbg, ubg) with every released nominal inequality's upper bound
        replaced by its far bound (the other entries as given)."""
        return (
            lbx,
            self._keep(self._far_x, lbx, ubx),
            lbg,
            self._keep(self._far_g, lbg, ubg),
        )
