"""matplotlib (Agg) figures of the study and the climb, and the walker's filmstrip; every
figure is written atomically."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import StateError
from ..fileio import atomic_write, write_bytes
from ..robot.model import Walker
from .runs import check_stairs, check_trajectory
from .scene import LinkVisual, WalkerVisuals, stair_boxes

__all__ = [
    "label_error_axes",
    "save_figure",
    "new_figure",
    "plot_states_inputs",
    "plot_track",
    "plot_table",
    "plot_climb",
    "plot_filmstrip",
]

CLOSED_LOOP = "tab:blue"
REFERENCE = "tab:green"
BOUND = "tab:red"


MAX_FRAMES = 1000
"""most poses one filmstrip draws"""


def check_image_format(path: str | Path, what: str = "picture") -> str:
    """The image format named by path's suffix (png when it has none); StateError
    listing the formats when matplotlib cannot write it."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    formats = FigureCanvasAgg(Figure()).get_supported_filetypes()
    if fmt not in formats:
        raise StateError(
            f"{what} '{path}': {path.suffix!r} is not an image format; formats: "
            f"{', '.join(sorted(formats))} (png by default)"
        )
    return fmt


def new_figure(rows: int, cols: int, size=(10.0, 7.0)):
    """A Figure (no pyplot state) and its axes array."""
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def save_figure(fig: Figure, path: str | Path, dpi: int = 120, title: str | None = None) -> Path:
    """Write the figure to path (format from the suffix), atomically, with the
    figure title ``title`` when given."""
    if title:
        fig.suptitle(title)
    return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi))


def label_error_axes(axes, reference: str = "ref") -> None:
    """The two panels of error norms against time: positions (left), rates (right)."""
    axes[0, 0].set_ylabel(f"|q - q_{reference}| [m, rad]")
    axes[0, 1].set_ylabel(f"|dq - dq_{reference}| [m/s, rad/s]")
    for ax in axes[0]:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)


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


def plot_filmstrip(
    walker: Walker,
    t,
    q,
    stairs: Sequence[tuple[float, float, float]],
    path: str | Path,
    n_frames: int = 12,
    *,
    title: str | None = None,
    dpi: int = 150,
) -> Path:
    """Side view (x right, z up) of the walker at ``n_frames`` instants evenly spread over
    the run, drawn over each other on the stairs (earlier poses fainter); written
    atomically, format from the file suffix (png, svg, pdf); returns the path.

    The sticks are the URDF cylinders placed by Pinocchio, in the URDF colours; the legs
    are drawn in the sagittal plane itself (no lateral offset).
    """
    t, q = check_trajectory(t, q, walker.q_names)
    treads = check_stairs(stairs)
    valid = isinstance(n_frames, (int, np.integer)) and not isinstance(n_frames, bool)
    if not valid or not 1 <= n_frames <= MAX_FRAMES:
        raise StateError(
            f"n_frames is {n_frames!r}; it must be a positive integer, at most {MAX_FRAMES}"
        )
    path = Path(path)
    fmt = check_image_format(path)
    visuals = WalkerVisuals(walker, lateral_offset=0.0)
    instants = np.linspace(t[0], t[-1], int(n_frames))
    poses = np.vstack([np.interp(instants, t, row) for row in q]) if t.size > 1 else q[:, :1]
    x_min, x_max, z_min, z_max = visuals.bounds(poses)

    fig = Figure(figsize=(min(16.0, max(6.0, 1.6 * (x_max - x_min) + 2.0)), 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    _plot_ground(ax, treads, (x_min, x_max))
    n_poses = poses.shape[1]
    for i, pose in enumerate(poses.T):
        alpha = 1.0 if n_poses == 1 else 0.25 + 0.75 * i / (n_poses - 1)
        _plot_stick_figure(ax, visuals, pose, alpha, layer=i)
    ax.set_aspect("equal")
    ax.set_xlim(x_min - 0.3, x_max + 0.3)
    ax.set_ylim(min(z_min, 0.0, *(treads[:, 2] if len(treads) else [])) - 0.15, z_max + 0.15)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    _plot_legend(ax, visuals)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt, dpi=dpi)
    return write_bytes(path, buffer.getvalue())


def _plot_ground(ax, treads: np.ndarray, x_range: tuple[float, float]) -> None:
    from matplotlib.patches import Rectangle

    for box in stair_boxes(treads, x_range):
        width, height = box.x_end - box.x_start, box.z_top - box.z_bottom
        rectangle = Rectangle(
            (box.x_start, box.z_bottom), width, height, facecolor=box.rgb, edgecolor="0.35"
        )
        rectangle.set(linewidth=0.6, zorder=1)
        ax.add_patch(rectangle)


_PLOT_DEPTH = {"left": 0, "body": 1, "right": 2}  # seen from -y, the right leg is in front


def _plot_stick_figure(ax, visuals: WalkerVisuals, q: np.ndarray, alpha: float, layer: int):
    """One pose: cylinders as lines as thick as the links, other visuals and toes as dots;
    a higher ``layer`` draws the whole pose above the lower ones."""
    for name, points in visuals.sagittal_points(q).items():
        element = visuals.elements[name]
        zorder = 10 + 3 * layer + _PLOT_DEPTH[element.side]
        colour = element.rgba[:3]
        if isinstance(element, LinkVisual) and element.shape == "Cylinder":
            width = max(1.0, 60.0 * element.size[1])  # [pt] from the radius [m]
            ax.plot(*points.T, color=colour, lw=width, alpha=alpha, zorder=zorder,
                    solid_capstyle="round")  # fmt: skip
        else:
            ax.plot(*points.T, "o", color=colour, ms=4, alpha=alpha, zorder=zorder)


def _plot_legend(ax, visuals: WalkerVisuals) -> None:
    from matplotlib.lines import Line2D

    handles = []
    for side, label in (("right", "right leg"), ("left", "left leg"), ("body", "torso")):
        link = next((v for v in visuals.links if v.side == side), None)
        if link is not None:
            handles.append(Line2D([], [], color=link.rgba[:3], lw=3, label=label))
    ax.legend(handles=handles, loc="upper left", fontsize=8, frameon=False)
