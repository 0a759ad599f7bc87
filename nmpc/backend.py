"""What every solver back end of :mod:`nmpc.solvers` shares: the raw solution it
returns, its base class, and compiling a Function as C with an in-process fallback."""

from __future__ import annotations

import abc
import math
import re
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .ocp import OCP

if TYPE_CHECKING:
    from .controller import ProblemData

FEAS_TOL = 1e-6  # largest constraint violation accepted as "solved" where no status exists


def all_finite(a: np.ndarray) -> bool:
    """No NaN or inf in a: one reduction, the entrywise test only when the sum is not
    finite (a sum of finite entries can overflow)."""
    return math.isfinite(a.sum()) or bool(np.all(np.isfinite(a)))


@dataclass
class RawSolution:
    """What a back end returns for one solve."""

    w: np.ndarray  # (n_w,) primal solution
    lam_g: np.ndarray | None  # (n_g,) row multipliers (None: the back end keeps none)
    lam_x: np.ndarray | None  # (n_w,) bound multipliers
    status: str
    success: bool
    iterations: int  # -1 when the solver does not report it
    info: dict = field(default_factory=dict)
    violation: float | None = None  # largest row / bound violation, when computed


def _reason(message: str) -> str:
    """The reason in a CasADi error message (without its source locations, call chain
    and the dump of the function's inputs that follows)."""
    lines = []
    for line in message.strip().splitlines():
        if line.startswith("Input "):
            break
        lines.append(line)
    text = " ".join(lines)
    text = re.sub(r"Error in Function::\w+ for \S+ \[\w+\] at\s*", "", text)
    text = re.sub(r"\S+\.(?:cpp|hpp):\d+:\s*", "", text)
    return re.split(r"Function \w+ \(0x", text)[0].strip()[:300]


def _block(sp: ca.Sparsity, N: int) -> ca.Sparsity:
    """The sparsity of one of N equal blocks side by side in sp."""
    width = sp.size2() // N
    return ca.MX.sym("s", sp)[:, :width].sparsity()


def _compile(fun: ca.Function, codegen_options: dict | None, companions=()):
    """The generated-C version of ``fun`` (and of ``companions``, in the same
    library), or None with a warning that says why."""
    from codegen import CodegenError, compile_solver

    try:
        return compile_solver(fun, companions=companions, **(codegen_options or {}))
    except CodegenError as err:
        warnings.warn(
            f"generated C for {fun.name()!r} is not available ({err}); using the in-process solver",
            RuntimeWarning,
            stacklevel=3,
        )
        return None


class _Backend(abc.ABC):
    name = ""

    def __init__(self, ocp: OCP):
        self.ocp = ocp
        self.generated = False
        self.compile_info: list = []

    @abc.abstractmethod
    def solve(self, data: ProblemData) -> RawSolution:
        """One solve from the initial guess of ``data`` (w0, multipliers) with its
        parameters, variable bounds and row bounds."""
