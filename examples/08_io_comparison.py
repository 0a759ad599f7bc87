"""TT-NMPC against input-output linearization (Section VII, Fig 14 of the study).

Both controllers track the 0.05 m up gait with the motor torques saturated at
+-0.45 and +-0.35 N m: TT-NMPC with soft state bounds (the study's proposed slack
variables), and the input-output linearizing controller on the gait's virtual
constraints (outputs = the four actuated joints, Kp = 100, Kd = 20). Prints the
figures of ``fivelink compare-io`` for both; the PNG shows the actuated joint errors
against time, one panel per controller and torque limit.

    python examples/08_io_comparison.py [--out DIR] [--limits U ...]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

import nmpc
from fivelink import GaitLibrary, Walker
from fivelink.control import IOController
from fivelink.limits import DT, X_MAX
from fivelink.plant import HybridPlant
from fivelink.study.track import EXTRA_SAMPLES, TrackConfig, TrackResult, track, track_metrics
from fivelink.viz.figures import new_figure, save_figure
from fivelink.world import Staircase

OUT = Path(__file__).resolve().parent / "out"
JOINTS = ("q1 stance", "q2 stance", "q1 swing", "q2 swing")


def track_io(cfg: TrackConfig, walker: Walker, library: GaitLibrary) -> TrackResult:
    """The input-output linearizing controller on the step of ``cfg`` (its torque limit)."""
    gait = library.get(cfg.height, cfg.direction)
    x_ref, u_ref = gait.sample(cfg.dt)
    io = IOController(walker, gait, torque_limit=cfg.torque_limit, dt=cfg.dt)
    lim = cfg.torque_limit
    plant = HybridPlant(
        walker, cfg.dt, Staircase.from_rises([cfg.signed_height]), u_min=-lim, u_max=lim
    )

    def stop(x, k):
        return "touchdown" if plant.last_event is not None else plant.stop_on_failure(x, k)

    steps = u_ref.shape[1] + EXTRA_SAMPLES
    sim = nmpc.simulate(io, plant, x_ref[:, 0], steps, stop=stop)
    result = TrackResult(cfg, sim, x_ref, u_ref, plant)
    result.metrics = track_metrics(result, walker)
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="output folder (examples/out/)")
    parser.add_argument(
        "--limits", type=float, nargs="+", default=[0.45, 0.35], help="torque limits [N m]"
    )
    args = parser.parse_args(argv)

    walker, library = Walker(), GaitLibrary.load()
    base = TrackConfig(slack=True)
    fig, axes = new_figure(len(args.limits), 2, size=(12.0, 3.2 * len(args.limits) + 0.8))
    print("| limit [N m] | controller | joint err rms [rad] | joint err max [rad] | ", end="")
    print("state bound viol | samples | failure |")
    print("|---|---|---|---|---|---|---|")
    for row, limit in enumerate(args.limits):
        cfg = replace(base, torque_limit=limit)
        runs = {
            "TT-NMPC": track(cfg, walker=walker),
            "I/O linearization": track_io(cfg, walker, library),
        }
        for col, (name, result) in enumerate(runs.items()):
            t, err = result.errors()
            err = err[3:7]  # the actuated joints
            norms = np.linalg.norm(err, axis=0)
            n = result.pre_impact
            viol = nmpc.metrics.bound_violation(result.sim.x[:, :n], -X_MAX, X_MAX)
            failure = result.metrics["failure"]
            print(
                f"| {limit:g} | {name} | {np.sqrt(np.mean(norms**2)):.4f} | {norms.max():.4f} | "
                f"{viol:.3g} | {n} | {failure or '-'} |"
            )
            ax = axes[row, col]
            for i, joint in enumerate(JOINTS):
                ax.plot(t, err[i], lw=1.2, label=joint)
            ending = f"fell at {t[-1]:.2f} s: {failure}" if failure else "touchdown"
            ax.set_title(f"{name}, |u| <= {limit:g} N m ({ending})", fontsize=10)
            ax.set_ylabel("q_a - q_a,ref [rad]")
            ax.grid(alpha=0.3)
    u_peak = float(np.max(np.abs(library.get(0.05, "up").sample(DT)[1])))
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    t_end = max(ax.get_xlim()[1] for ax in axes.ravel())
    for pair in axes:  # both controllers of a torque limit on one scale
        lo, hi = min(ax.get_ylim()[0] for ax in pair), max(ax.get_ylim()[1] for ax in pair)
        for ax in pair:
            ax.set_ylim(lo, hi)
            ax.set_xlim(0.0, t_end)
    axes[0, 0].legend(fontsize=8)
    title = f"0.05 m up, torques saturated (the gait's reference torque peaks at {u_peak:.2f} N m)"
    print(f"wrote {save_figure(fig, args.out / '08_io_comparison.png', title=title)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
