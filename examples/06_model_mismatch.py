"""Model mismatch (Section VI-B, Fig 11 of the study).

The plant's mass matrix D and input matrix B are scaled by 0.9 and 1.1 while the
controller keeps the nominal model; TT-NMPC tracks the 0.05 m up gait. Prints the
figures of every case; the PNG shows the position and velocity error norms against
time (the nominal plant for comparison).

    python examples/06_model_mismatch.py [--out DIR] [--N N]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fivelink.study.robustness import robustness_configs
from fivelink.study.track import TrackConfig, track
from fivelink.viz.figures import label_error_axes, new_figure, save_figure

OUT = Path(__file__).resolve().parent / "out"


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
        t, e_q, e_v = result.error_norms()
        style = "-" if label.startswith(("D", "n")) else "--"
        axes[0, 0].semilogy(t[1:], e_q[1:], style, label=label)  # the error is 0 at t = 0
        axes[0, 1].semilogy(t[1:], e_v[1:], style, label=label)
    label_error_axes(axes)
    title = f"TT-NMPC of the 0.05 m up gait, plant D and B scaled, nominal model (N = {args.N})"
    print(f"wrote {save_figure(fig, args.out / '06_model_mismatch.png', title=title)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
