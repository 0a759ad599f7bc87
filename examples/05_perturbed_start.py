"""Perturbed initial condition (Section VI-A, Figs 9-10 of the study).

TT-NMPC on the 0.05 m up stair starting from the first state of the 0.04 m and of
the 0.06 m up gaits (and, for comparison, from the gait's own first state): tracking
the 0.05 m gait, as the study did, and tracking the transition step from the start
gait onto it. Prints the initial and touchdown-state errors (against the 0.05 m
gait); the PNG shows the position and velocity error norms to the 0.05 m gait against
time for every run.

    python examples/05_perturbed_start.py [--out DIR] [--N N]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fivelink.study.robustness import convergence, robustness_configs
from fivelink.study.track import TrackConfig, reference, track
from fivelink.viz.figures import label_error_axes, new_figure, save_figure

OUT = Path(__file__).resolve().parent / "out"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="output folder (examples/out/)")
    parser.add_argument("--N", type=int, default=10, help="horizon (study: 10)")
    args = parser.parse_args(argv)

    base = TrackConfig(N=args.N)
    cases = [("nominal start", base)] + [
        (label, cfg) for label, cfg in robustness_configs(base) if label.startswith("start")
    ]
    x_gait = reference(base)[0]  # the 0.05 m gait
    fig, axes = new_figure(1, 2, size=(12.0, 4.5))
    print("| start | initial err | touchdown-state err | ratio | touchdown err [mm] | failure |")
    print("|---|---|---|---|---|---|")
    for label, cfg in cases:
        result = track(cfg)
        c, m = convergence(result), result.metrics
        ratio = "-" if c["error_ratio"] is None else f"{c['error_ratio']:.3f}"  # no start error
        print(
            f"| {label} | {c['initial_error']:.4f} | {c['touchdown_state_error']:.4f} | "
            f"{ratio} | {1e3 * m['touchdown_error_m']:.2f} | {m['failure'] or '-'} |"
        )
        t, e_q, e_v = result.error_norms(x_gait)
        name = label if cfg.start_from is None else f"from the {cfg.start_from:g} m gait's start"
        name += ", transition step" if cfg.recover else ""
        axes[0, 0].semilogy(t[1:], e_q[1:], label=name)  # the nominal start's error is 0 at t = 0
        axes[0, 1].semilogy(t[1:], e_v[1:], label=name)
    label_error_axes(axes, "gait")
    title = f"TT-NMPC of the 0.05 m up gait from perturbed starts (N = {args.N})"
    print(f"wrote {save_figure(fig, args.out / '05_perturbed_start.png', title=title)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
