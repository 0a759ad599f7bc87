"""solo12 on four feet recovering from a push of its base (a 3D robot under NMPC).

The standing quadruped's base is pushed to 0.5 m/s; a regulator NMPC (N = 20, 10 ms,
generated C) on a single rigid body with a quaternion state plans the four foot forces
inside a friction pyramid, the joint torques that make them are applied to the full
rigid-body model on its held feet. Prints the recovery and contact figures and writes
a plot of the base's distance from its standing position and the foot forces.

    python examples/12_solo12_balance.py [--out DIR] [--push 0.5] [--direction x]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fivelink.quadruped import BalanceConfig, balance

OUT = Path(__file__).resolve().parent / "out"


def plot(run, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    # the push is a velocity: at t = 0 the base is where it stands
    err = np.linalg.norm(run.q[:3] - run.q[:3, :1], axis=0)
    ax1.plot(run.t, 100 * err)
    ax1.axhline(1.0, ls="--", c="k", lw=0.8)
    ax1.set_ylabel("base from standing [cm]")
    f = run.contacts.forces
    for i, name in enumerate(("FL", "FR", "HL", "HR")):
        ax2.plot(run.contacts.t, f[:, i, 2], label=f"{name} f_z")
        ax2.plot(run.contacts.t, np.hypot(f[:, i, 0], f[:, i, 1]), ls=":", label=f"{name} |f_t|")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("foot force [N]")
    ax2.legend(ncol=4, fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="output folder (examples/out/)")
    parser.add_argument("--push", type=float, default=0.5, help="base speed at t = 0 [m/s]")
    parser.add_argument("--direction", choices=("x", "y", "z"), default="x")
    args = parser.parse_args(argv)
    run = balance(BalanceConfig(push=args.push, direction=args.direction))
    keys = ("base_err_max_m", "base_err_1s_m", "recovery_time_s", "max_friction_ratio")
    keys += ("min_normal_force_N", "slip_samples", "solve_ms_median", "generated")
    for key in keys:
        print(f"{key:<22} {run.metrics[key]}")
    path = args.out / "12_solo12_balance.png"
    plot(run, path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
