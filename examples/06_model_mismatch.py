"""Model mismatch (Section VI-B, Fig 12 of the study).

The plant's mass matrix D and input matrix B are scaled by 0.9 and 1.1 while the
controller keeps the nominal model; TT-NMPC tracks the 0.05 m up gait. Prints the
figures of every case; the PNG shows the position and velocity error norms against
time (the nominal plant for comparison).

    python examples/06_model_mismatch.py [--out DIR] [--N N]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fivelink.study.robustness import robustness_configs
from fivelink.study.track import TrackConfig, TrackResult, track
from fivelink.viz.figures import new_figure, save_figure

OUT = Path(__file__).resolve().parent / "out"


def error_norms(result: TrackResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t (n,), |q - q_ref| (n,), |dq - dq_ref| (n,) up to the touchdown."""
    n = result.pre_impact
    pad = max(0, n - result.x_ref.shape[1])
    ref = np.hstack([result.x_ref, np.repeat(result.x_ref[:, -1:], pad, axis=1)])[:, :n]
    err = result.sim.x[:, :n] - ref
    return result.sim.t[:n], np.linalg.norm(err[:7], axis=0), np.linalg.norm(err[7:], axis=0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="output folder (examples/out/)")
    parser.add_argument("--N", type=int, default=10, help="horizon (study: 10)")
    args = parser.parse_args(argv)

    base = TrackConfig(N=args.N)
    cases = [("nominal plant", base)] + [
        (label, cfg) for label, cfg in robustness_configs(base) if label[0] in "DB"
    ]
    fig, axes = new_figure(1, 2, size=(12.0, 4.5))
    print("| plant | pos rms | vel rms | touchdown err [mm] | z at T [m] | failure |")
    print("|---|---|---|---|---|---|")
    for label, cfg in cases:
        result = track(cfg)
        m = result.metrics
        print(
            f"| {label} | {m['pos_err_rms']:.4f} | {m['vel_err_rms']:.4f} | "
            f"{1e3 * m['touchdown_error_m']:.2f} | {m['swing_z_at_T_m']:+.4f} | "
            f"{m['failure'] or '-'} |"
        )
        t, e_q, e_v = error_norms(result)
        style = "-" if label.startswith(("D", "n")) else "--"
        axes[0, 0].semilogy(t[1:], e_q[1:], style, label=label)  # the error is 0 at t = 0
        axes[0, 1].semilogy(t[1:], e_v[1:], style, label=label)
    axes[0, 0].set_ylabel("|q - q_ref| [m, rad]")
    axes[0, 1].set_ylabel("|dq - dq_ref| [m/s, rad/s]")
    for ax in axes[0]:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(
        f"TT-NMPC of the 0.05 m up gait, plant D and B scaled, nominal model (N = {args.N})"
    )
    print(f"wrote {save_figure(fig, args.out / '06_model_mismatch.png')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
