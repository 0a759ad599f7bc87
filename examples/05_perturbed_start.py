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

from fivelink.study.examples import example_parser
from fivelink.study.figures import fig_error_norms
from fivelink.study.robustness import convergence, robustness_configs
from fivelink.study.track import TrackConfig, reference, track


def main(argv: list[str] | None = None) -> int:
    args = example_parser(__doc__, __file__, horizon=True).parse_args(argv)
    base = TrackConfig(N=args.N)
    starts = [(label, c) for label, c in robustness_configs(base) if label.startswith("start")]
    x_gait = reference(base)[0]  # the 0.05 m gait
    print("| start | initial err | touchdown-state err | ratio | touchdown err [mm] | failure |")
    print("|---|---|---|---|---|---|")
    curves = []
    for label, cfg in [("nominal start", base), *starts]:
        result = track(cfg)
        c, m = convergence(result), result.metrics
        ratio = "-" if c["error_ratio"] is None else f"{c['error_ratio']:.3f}"  # no start error
        print(
            f"| {label} | {c['initial_error']:.4f} | {c['touchdown_state_error']:.4f} | "
            f"{ratio} | {1e3 * m['touchdown_error_m']:.2f} | {m['failure'] or '-'} |"
        )
        name = label if cfg.start_from is None else f"from the {cfg.start_from:g} m gait's start"
        name += ", transition step" if cfg.recover else ""
        curves.append((name, *result.error_norms(x_gait), {}))
    png = fig_error_norms(
        args.out / "05_perturbed_start.png",
        curves,
        f"TT-NMPC of the 0.05 m up gait from perturbed starts (N = {args.N})",
        reference="gait",
        log=True,
    )
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
