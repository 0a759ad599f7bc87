"""matplotlib (Agg) figures of the study; every figure is written atomically."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["save_figure", "plot_states_inputs", "new_figure"]

CLOSED_LOOP = "tab:blue"
REFERENCE = "tab:green"
BOUND = "tab:red"


def new_figure(rows: int, cols: int, size=(10.0, 7.0)):
    """A Figure (no pyplot state) and its axes array."""
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def save_figure(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write the figure to path (format from the suffix), atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _bound_lines(ax, t, lo, hi) -> None:
    for b in (lo, hi):
        if np.isfinite(b):
            ax.axhline(b, color=BOUND, lw=1.0, ls="--")


def plot_states_inputs(
    path: str | Path,
    t: np.ndarray,
    x: np.ndarray,
    u: np.ndarray,
    state_names: Sequence[str],
    input_names: Sequence[str],
    x_ref: np.ndarray | None = None,
    u_ref: np.ndarray | None = None,
    x_bounds=None,
    u_bounds=None,
    title: str = "",
    reference_label: str = "reference",
) -> Path:
    """Every state and input against time: closed loop (blue), reference or set point
    (green), bounds (red), like Figs 2-3 of the study. x (nx, T+1), u (nu, T)."""
    nx, nu = x.shape[0], u.shape[0]
    n = nx + nu
    cols = 2 if n > 4 else 1
    rows = int(np.ceil(n / cols))
    fig, axes = new_figure(rows, cols, size=(11.0, 2.0 * rows + 1.0))
    flat = axes.ravel()
    for i in range(nx):
        ax = flat[i]
        ax.plot(t, x[i], color=CLOSED_LOOP, lw=1.4, label="closed loop")
        if x_ref is not None:
            ax.plot(
                t[: x_ref.shape[1]],
                x_ref[i, : t.size],
                color=REFERENCE,
                lw=1.2,
                label=reference_label,
            )
        if x_bounds is not None:
            _bound_lines(ax, t, x_bounds[0][i], x_bounds[1][i])
        ax.set_ylabel(state_names[i])
    for j in range(nu):
        ax = flat[nx + j]
        ax.step(t[:-1], u[j], where="post", color=CLOSED_LOOP, lw=1.2, label="closed loop")
        if u_ref is not None:
            ax.step(
                t[:-1],
                u_ref[j, : t.size - 1],
                where="post",
                color=REFERENCE,
                lw=1.0,
                label=reference_label,
            )
        if u_bounds is not None:
            _bound_lines(ax, t, np.ravel(u_bounds[0])[j], np.ravel(u_bounds[1])[j])
        ax.set_ylabel(input_names[j])
    for ax in flat[n:]:
        ax.set_visible(False)
    for ax in flat[:n]:
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    flat[0].legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)
