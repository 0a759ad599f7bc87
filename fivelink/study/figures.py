"""The study's figures, drawn from our runs (one or both setups on each figure).

Numbering (the study's): Fig 2 cart-pole R-NMPC, Fig 3 cart-pole TT-NMPC, Fig 7 the
walker's stick figure over a step, Fig 8 one tracked step, Figs 9-10 the perturbed
starts (first state of the 0.04 and of the 0.06 m gait), Fig 11 model mismatch, Fig 12
torque noise, Figs 13-14 the I/O comparison at the two torque limits. The preview
experiment's figure (Table IV) and the walker's R-NMPC have no number here.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..viz.figures import (
    BOUND,
    REFERENCE,
    label_error_axes,
    new_figure,
    plot_filmstrip,
    save_figure,
)

__all__ = [
    "SETUP_STYLE",
    "fig_cartpole",
    "fig_filmstrip",
    "fig_track",
    "fig_error_norms",
    "fig_noise",
    "fig_io",
    "fig_preview",
    "fig_regulate",
]

SETUP_STYLE = {
    "study": {"color": "tab:purple", "ls": "--"},
    "ours": {"color": "tab:blue", "ls": "-"},
}
"""line colour and style of each setup"""
JOINTS = ("q1 stance", "q2 stance", "q1 swing", "q2 swing")
JOINT_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
DASHES = ("-", "--", ":", "-.")


def _style(name: str, i: int = 0) -> dict:
    return SETUP_STYLE.get(name, {"color": f"C{i}", "ls": DASHES[i % len(DASHES)]})


def fig_cartpole(path, runs: dict, title: str) -> Path:
    """Figs 2-3: the cart-pole's states and force against time, one column per
    example, one line per setup, the set point or reference and the bounds.
    ``runs``: {setup name: {example: CartPoleRun}}."""
    from .cartpole import TABLE_I

    examples = sorted({e for by_example in runs.values() for e in by_example})
    names = ["x [m]", "theta [rad]", "dx [m/s]", "dtheta [rad/s]", "force [N]"]
    fig, axes = new_figure(5, len(examples), size=(5.5 * len(examples) + 1.0, 11.0))
    lo = np.r_[TABLE_I["x_min"], TABLE_I["u_min"]]
    hi = np.r_[TABLE_I["x_max"], TABLE_I["u_max"]]
    for col, example in enumerate(examples):
        drawn_ref = False
        for i, (setup, by_example) in enumerate(runs.items()):
            run = by_example.get(example)
            if run is None:
                continue
            st = _style(setup, i)
            t = run.sim.t
            for row in range(4):
                axes[row, col].plot(t, run.sim.x[row], lw=1.3, label=setup, **st)
            axes[4, col].step(t[:-1], run.sim.u[0], where="post", lw=1.1, **st)
            if not drawn_ref:
                label = "set point" if run.mode == "regulate" else "reference"
                for row in range(4):
                    n = min(t.size, run.x_ref.shape[1])
                    axes[row, col].plot(
                        t[:n], run.x_ref[row, :n], color=REFERENCE, lw=1.0, ls="--", label=label
                    )
                drawn_ref = True
        for row in range(5):
            ax = axes[row, col]
            for b in (lo[row], hi[row]):
                if np.isfinite(b):
                    ax.axhline(b, color=BOUND, lw=0.9, ls="--")
            ax.set_ylabel(names[row])
            ax.grid(alpha=0.3)
        axes[0, col].set_title(f"example {example}")
        axes[-1, col].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    return save_figure(fig, path, title=title)


def fig_filmstrip(path, result, walker, title: str, n_frames: int = 10) -> Path:
    """Fig 7: the walker's stick figure at ``n_frames`` instants of a tracked step,
    over its stairs (a TrackResult, up to its touchdown)."""
    n = result.pre_impact
    stairs = list(result.plant.staircase.boxes())
    return plot_filmstrip(
        walker, result.sim.t[:n], result.sim.x[:7, :n], stairs, path, n_frames, title=title
    )


def fig_track(path, results: dict, walker, title: str) -> Path:
    """Fig 8: one tracked step, every setup on it: pitch and joint angles against the
    reference, the swing toe's path over the stair, the error norms and the torques
    (``results``: {setup name: TrackResult})."""
    fig, axes = new_figure(3, 3, size=(13.0, 9.5))
    flat = axes.ravel()
    names = ["pitch", "q1 stance", "q2 stance", "q1 swing", "q2 swing"]
    first = next(iter(results.values()))
    n_ref = first.x_ref.shape[1]
    t_ref = np.arange(n_ref) * first.config.dt
    for i, name in enumerate(names):
        ax = flat[i]
        ax.plot(t_ref, first.x_ref[2 + i], color=REFERENCE, lw=1.0, ls="--", label="reference")
        ax.set_ylabel(f"{name} [rad]")
    toe_ref = np.array([np.array(walker.p_swing(first.x_ref[:7, k])).ravel() for k in range(n_ref)])
    for x0, x1, top in first.plant.staircase.boxes():
        flat[5].fill_between([x0, x1], [top - 0.3] * 2, [top] * 2, color="0.85", lw=0)
    flat[5].plot(toe_ref[:, 0], toe_ref[:, 1], color=REFERENCE, lw=1.0, ls="--")
    for j, (setup, result) in enumerate(results.items()):
        st = _style(setup, j)
        n = result.pre_impact
        t, x = result.sim.t[:n], result.sim.x[:, :n]
        for i in range(5):
            flat[i].plot(t, x[2 + i], lw=1.2, label=setup, **st)
        toe = np.array([np.array(walker.p_swing(x[:7, k])).ravel() for k in range(n)])
        flat[5].plot(toe[:, 0], toe[:, 1], lw=1.2, **st)
        _, pos, vel = result.error_norms()
        flat[6].semilogy(t, np.maximum(pos, 1e-9), lw=1.2, label=f"{setup} |q - q_ref|", **st)
        flat[6].semilogy(
            t,
            np.maximum(vel, 1e-9),
            lw=1.0,
            color=st["color"],
            ls=":",
            label=f"{setup} |dq - dq_ref|",
        )
        u = result.sim.u[:, : n - 1]
        for k in range(4):
            flat[7 + (j % 2)].step(
                t[:-1], u[k], where="post", lw=1.0, color=JOINT_COLOURS[k], label=JOINTS[k]
            )
        m = result.u_ref.shape[1]
        for k in range(4):
            flat[7 + (j % 2)].step(
                t_ref[:m], result.u_ref[k], where="post", lw=0.8, ls="--", color=JOINT_COLOURS[k]
            )
        flat[7 + (j % 2)].set_title(f"torques, {setup} (dashed: reference)", fontsize=9)
    flat[5].set_xlabel("swing toe x [m]")
    flat[5].set_ylabel("swing toe z [m]")
    flat[6].set_ylabel("error norm")
    flat[6].legend(fontsize=7)
    for ax in flat[7:]:
        ax.set_ylabel("motor torque [N m]")
    flat[7].legend(fontsize=7, ncol=2)
    flat[0].legend(fontsize=8)
    for ax in flat:
        ax.grid(alpha=0.3)
    for ax in flat[[0, 1, 2, 3, 4, 6, 7, 8]]:
        ax.set_xlabel("t [s]")
    if len(results) < 2:
        flat[8].set_visible(False)
    return save_figure(fig, path, title=title)


def fig_error_norms(
    path, curves: Sequence[tuple], title: str, reference: str = "ref", log: bool = False
) -> Path:
    """Figs 9-11: position and rate error norms against time, one line per run.
    ``curves``: (label, t (n,), |q - q_ref| (n,), |dq - dq_ref| (n,), style dict).
    ``log``: on log axes, from the second sample (a start on the reference has no
    error to show at t = 0)."""
    fig, axes = new_figure(1, 2, size=(12.0, 4.5))
    first = 1 if log else 0
    for label, t, pos, vel, style in curves:
        for ax, err in ((axes[0, 0], pos), (axes[0, 1], vel)):
            ax.plot(t[first:], err[first:], lw=1.2, label=label, **style)
            if log:
                ax.set_yscale("log")
    label_error_axes(axes, reference)
    return save_figure(fig, path, title=title)


def fig_noise(path, series: dict, title: str) -> Path:
    """Fig 12: mean and one standard deviation of the error norms over the seeds, one
    band per setup and sigma. ``series``: {setup name: [NoiseSeries]}."""
    fig, axes = new_figure(1, 2, size=(12.0, 4.5))
    i = 0
    for setup, rows in series.items():
        for row in rows:
            n = min(len(t) for t in row.t)
            t = row.t[0][:n]
            colour = f"C{i}"
            i += 1
            ground = "no slip" if row.ground_friction >= 1e5 else f"mu {row.ground_friction:g}"
            label = f"sigma {row.torque_noise:g} N m, {ground}"
            label = f"{setup}, {label}" if setup else label
            for ax, values in ((axes[0, 0], row.pos), (axes[0, 1], row.vel)):
                stack = np.array([v[:n] for v in values])
                mean, std = stack.mean(axis=0), stack.std(axis=0)
                ax.plot(t, mean, color=colour, lw=1.2, label=label)
                ax.fill_between(t, mean - std, mean + std, color=colour, alpha=0.2, lw=0)
    label_error_axes(axes)
    return save_figure(fig, path, title=title)


def fig_io(path, comparisons: dict, title: str) -> Path:
    """Figs 13-14: the actuated joints' errors and the torques against time, one column
    per controller (TT-NMPC of each setup, then the I/O controller).
    ``comparisons``: {label of the NMPC's setting: IOComparison} at the same torque
    limit (the I/O column is the first comparison's)."""
    columns = []
    for label, comp in comparisons.items():
        columns.append((f"TT-NMPC, {label}", comp.nmpc, comp.torque_limit))
    label, comp = next(iter(comparisons.items()))
    columns.append((f"I/O linearization ({label})", comp.io, comp.torque_limit))
    fig, axes = new_figure(2, len(columns), size=(4.6 * len(columns) + 1.0, 7.0))
    for col, (name, result, limit) in enumerate(columns):
        t, err = result.errors()
        n = result.pre_impact
        ax = axes[0, col]
        for k in range(4):
            ax.plot(t, err[3 + k], lw=1.1, color=JOINT_COLOURS[k], label=JOINTS[k])
        failure = result.metrics["failure"]
        end = f"stopped at {t[-1]:.2f} s: {failure}" if failure else f"touchdown {t[-1]:.2f} s"
        ax.set_title(f"{name}\n{end}", fontsize=9)
        ax.set_ylabel("q_a - q_a,ref [rad]")
        ax = axes[1, col]
        for k in range(4):
            ax.step(t[:-1], result.sim.u[k, : n - 1], where="post", lw=1.0, color=JOINT_COLOURS[k])
        for b in (-limit, limit):
            ax.axhline(b, color=BOUND, lw=0.9, ls="--")
        ax.set_ylabel("motor torque [N m]")
        ax.set_xlabel("t [s]")
    for pair in (axes[0], axes[1]):
        lo = min(ax.get_ylim()[0] for ax in pair)
        hi = max(ax.get_ylim()[1] for ax in pair)
        for ax in pair:
            ax.set_ylim(lo, hi)
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    return save_figure(fig, path, title=title)


def fig_preview(path, results: dict, walker, title: str) -> Path:
    """Table IV: the swing toe's height against time for each old -> correct pair,
    every setup, with both stair heights. ``results``: {setup: {(old, new): TrackResult}}."""
    pairs = sorted({p for by_pair in results.values() for p in by_pair}, key=str)
    fig, axes = new_figure(1, len(pairs), size=(3.6 * len(pairs) + 1.0, 3.8))
    for col, pair in enumerate(pairs):
        ax = axes[0, col]
        old, new = pair
        ax.axhline(old, color="0.6", lw=0.9, ls=":", label=f"old stair {old:g} m")
        ax.axhline(new, color="k", lw=0.9, ls="--", label=f"correct stair {new:g} m")
        for i, (setup, by_pair) in enumerate(results.items()):
            result = by_pair.get(pair)
            if result is None:
                continue
            n = result.pre_impact
            z = [float(walker.p_swing(result.sim.x[:7, k])[1]) for k in range(n)]
            ax.plot(result.sim.t[:n], z, lw=1.2, label=setup, **_style(setup, i))
        ax.set_title(f"{old:g} -> {new:g} m", fontsize=10)
        ax.set_xlabel("t [s]")
        ax.set_ylim(min(old, new) - 0.08, max(old, new) + 0.15)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("swing toe z [m]")
    axes[0, 0].legend(fontsize=7)
    return save_figure(fig, path, title=title)


def fig_regulate(path, results: dict, title: str) -> Path:
    """The walker's R-NMPC: distance to the set point against time, one line per run
    (``results``: {label: RegulateResult})."""
    fig, axes = new_figure(1, 1, size=(8.0, 4.0))
    ax = axes[0, 0]
    for i, (label, res) in enumerate(results.items()):
        err = np.linalg.norm(res.sim.x - res.x_set[:, None], axis=0)
        ax.semilogy(res.sim.t, np.maximum(err, 1e-9), lw=1.2, label=label, color=f"C{i}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|x - x_set|")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path, title=title)
