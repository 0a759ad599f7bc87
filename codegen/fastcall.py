"""Calling a casadi.Function from Python with little overhead.

A plain call converts every argument to a DM and allocates the function's work
vectors each time (about 0.3 ms for the walker's RTI step, as much as the step
itself). ``FastCall`` keeps preallocated NumPy buffers bound to a
``Function.buffer()``: a call copies the inputs in, runs the function and returns
views of the outputs.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["FastCall"]


class FastCall:
    """fun's dense inputs in, dense outputs out (NumPy, column-major nonzeros)."""

    def __init__(self, fun: ca.Function):
        for i in range(fun.n_in()):
            if not fun.sparsity_in(i).is_dense():
                raise ValueError(
                    f"FastCall needs dense inputs; input {i} of {fun.name()} is sparse"
                )
        self.fun = fun
        self._buffer, self._trigger = fun.buffer()
        self._inputs = [np.zeros(fun.nnz_in(i)) for i in range(fun.n_in())]
        self._outputs = [np.zeros(fun.nnz_out(i)) for i in range(fun.n_out())]
        for i, arr in enumerate(self._inputs):
            self._buffer.set_arg(i, memoryview(arr))
        for i, arr in enumerate(self._outputs):
            self._buffer.set_res(i, memoryview(arr))

    def __call__(self, *args) -> list[np.ndarray]:
        """The outputs (copies) of fun at args."""
        return [out.copy() for out in self.views(*args)]

    def views(self, *args) -> list[np.ndarray]:
        """The outputs of fun at args as views of the output buffers: valid until the
        next call (copy what must outlive it)."""
        for dst, src in zip(self._inputs, args):
            if type(src) is np.ndarray and src.dtype == np.float64 and src.ndim == 1:
                np.copyto(dst, src)  # the common case: a flat float vector
            else:
                np.copyto(dst, np.ravel(np.asarray(src, dtype=float), order="F"))
        self._trigger()
        status = self._buffer.ret()
        if status != 0:
            raise RuntimeError(
                f"{self.fun.name()} returned {status} (evaluation failed): {self.diagnosis()}"
            )
        return self._outputs

    def diagnosis(self) -> str:
        """What the inputs of the last call say about a failure: the first input that
        holds a NaN (name and entry), or that none does."""
        for i, arr in enumerate(self._inputs):
            bad = np.flatnonzero(np.isnan(arr))
            if bad.size:
                return f"input {self.fun.name_in(i)!r} has NaN at entry {int(bad[0])}" + (
                    f" (and {bad.size - 1} more)" if bad.size > 1 else ""
                )
        return "no input holds a NaN"
