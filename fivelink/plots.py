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


def plot_track(path, t, x, u, x_ref, u_ref, walker, stair_boxes=(), title: str = "") -> Path:
    """One tracked step: joint angles against the reference, the swing toe's path
    over the stairs, and the motor torques. x (14, n), u (4, n-1), references as long."""
    fig, axes = new_figure(3, 3, size=(13.0, 9.0))
    names = ["pitch", "q1 stance", "q2 stance", "q1 swing", "q2 swing"]
    n = x.shape[1]
    for i, name in enumerate(names):
        ax = axes.ravel()[i]
        ax.plot(t, x[2 + i], color=CLOSED_LOOP, lw=1.4, label="closed loop")
        ax.plot(t, x_ref[2 + i, :n], color=REFERENCE, lw=1.1, ls="--", label="reference")
        ax.set_ylabel(f"{name} [rad]")
        ax.grid(alpha=0.3)
    axes.ravel()[0].legend(fontsize=8)
    ax = axes.ravel()[5]
    toe = np.array([np.array(walker.p_swing(x[:7, k])).ravel() for k in range(n)]).T
    toe_ref = np.array([np.array(walker.p_swing(x_ref[:7, k])).ravel() for k in range(n)]).T
    for x0, x1, top in stair_boxes:
        ax.fill_between([x0, x1], [top - 0.3, top - 0.3], [top, top], color="0.8", lw=0)
    ax.plot(toe[0], toe[1], color=CLOSED_LOOP, lw=1.4)
    ax.plot(toe_ref[0], toe_ref[1], color=REFERENCE, lw=1.1, ls="--")
    ax.set_xlabel("swing toe x [m]")
    ax.set_ylabel("swing toe z [m]")
    ax.set_ylim(min(toe[1].min(), toe_ref[1].min()) - 0.05, max(toe[1].max(), 0.0) + 0.05)
    ax.grid(alpha=0.3)
    ax = axes.ravel()[6]
    torque_names = ["hip stance", "knee stance", "hip swing", "knee swing"]
    for j in range(u.shape[0]):
        line = ax.step(t[: u.shape[1]], u[j], where="post", lw=1.0, label=torque_names[j])
        n_ref = min(u_ref.shape[1], u.shape[1])
        ax.step(
            t[:n_ref], u_ref[j, :n_ref], where="post", lw=0.8, ls="--", color=line[0].get_color()
        )
    ax.set_ylabel("motor torque [N m] (dashed: reference)")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    ax = axes.ravel()[7]
    err_q = np.linalg.norm(x[:7] - x_ref[:7, :n], axis=0)
    err_v = np.linalg.norm(x[7:] - x_ref[7:, :n], axis=0)
    ax.semilogy(t, np.maximum(err_q, 1e-9), color=CLOSED_LOOP, label="|q - q_ref|")
    ax.semilogy(t, np.maximum(err_v, 1e-9), color="tab:orange", label="|dq - dq_ref|")
    ax.set_ylabel("error norm [rad, m; rad/s, m/s]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes.ravel()[8]
    ax.plot(t, x[1], color=CLOSED_LOOP, lw=1.4)
    ax.plot(t, x_ref[1, :n], color=REFERENCE, lw=1.1, ls="--")
    ax.set_ylabel("hip z [m]")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def plot_table(path, rows, table: str, title: str | None = None) -> Path:
    """Bar charts of a table's swing-toe height error at the reference end (the
    study's column; the touchdown itself is located exactly) and tracking errors."""
    fig, axes = new_figure(1, 2, size=(12.0, 4.0))
    labels = []
    for r in rows:
        label = f"{r['height']:g}{'↑' if r['direction'] == 'up' else '↓'}"
        if table == "table3":
            label = f"N={r['N']}"
        if table == "table4":
            label = f"{r['old_height']:g}→{r['height']:g}"
        labels.append(label)
    idx = np.arange(len(rows))
    axes[0, 0].bar(idx, [1e3 * r["step_end_error_m"] for r in rows], color=CLOSED_LOOP)
    axes[0, 0].set_ylabel("swing toe height error at t = T [mm]")
    axes[0, 1].bar(idx - 0.2, [r["pos_err_rms"] for r in rows], 0.4, label="pos rms [rad, m]")
    axes[0, 1].bar(idx + 0.2, [r["vel_err_rms"] for r in rows], 0.4, label="vel rms [rad/s, m/s]")
    axes[0, 1].set_ylabel("tracking error (RMS of the per-sample 2-norm)")
    axes[0, 1].legend(fontsize=8)
    for ax in axes[0]:
        ax.set_xticks(idx, labels, rotation=45, fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(
        title
        or {
            "table2": "Table II: every stair",
            "table3": "Table III: horizon",
            "table4": "Table IV: disturbance preview",
        }.get(table, table)
    )
    return save_figure(fig, path)


def plot_climb(path, result, walker) -> Path:
    """A climb: joint angles (physical legs) and both toes' heights over the treads."""
    t, q = result.t, result.q_physical
    fig, axes = new_figure(3, 1, size=(12.0, 9.0))
    ax = axes[0, 0]
    for i, name in zip(range(3, 7), ["q1 right", "q2 right", "q1 left", "q2 left"]):
        ax.plot(t, q[i], lw=1.1, label=name)
    ax.plot(t, q[2], lw=1.1, color="k", label="pitch")
    ax.set_ylabel("angle [rad]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8, ncol=5)
    ax.grid(alpha=0.3)
    ax = axes[1, 0]
    toes = {"right_toe": [], "left_toe": []}
    model = walker.pin_model
    import pinocchio as pin

    data = model.createData()
    for k in range(q.shape[1]):
        q_pin = np.zeros(7)
        q_pin[walker.perm] = q[:, k]
        pin.framesForwardKinematics(model, data, q_pin)
        for name in toes:
            toes[name].append(data.oMf[model.getFrameId(name)].translation[[0, 2]])
    right, left = np.array(toes["right_toe"]).T, np.array(toes["left_toe"]).T
    ax.plot(t, right[1], color="tab:blue", label="right toe z")
    ax.plot(t, left[1], color="tab:orange", label="left toe z")
    for row in result.rows:
        ax.axhline(row["touchdown_z_m"], color="0.75", lw=0.8, ls=":")
    ax.set_ylabel("toe height [m]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[2, 0]
    floor = min(top for _, _, top in result.staircase.boxes()) - 0.1
    for x0, x1, top in result.staircase.boxes():
        ax.fill_between([x0, x1], [floor, floor], [top, top], color="0.82", lw=0)
    ax.plot(right[0], right[1], color="tab:blue", lw=1.0, label="right toe")
    ax.plot(left[0], left[1], color="tab:orange", lw=1.0, label="left toe")
    ax.plot(q[0], q[1], color="k", lw=1.0, label="hip")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    m = result.metrics
    fig.suptitle(
        f"climb: {m['steps_completed']}/{m['steps_planned']} steps, "
        f"failure: {m['failure'] or 'none'}"
    )
    return save_figure(fig, path)
