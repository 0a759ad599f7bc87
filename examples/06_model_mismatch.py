"""Model mismatch (Section VI-B, Fig 11 of the study).

The plant's mass matrix D and input matrix B are scaled by 0.9 and 1.1 while the
controller keeps the nominal model; TT-NMPC tracks the 0.05 m up gait. Prints the
figures of every case; the PNG shows the position and velocity error norms against
time (the nominal plant for comparison).

    python examples/06_model_mismatch.py [--out DIR] [--N N]
"""

from __future__ import annotations

from fivelink.study.examples import example_parser
from fivelink.study.figures import fig_error_norms
from fivelink.study.robustness import robustness_configs
from fivelink.study.track import TrackConfig, track


def main(argv: list[str] | None = None) -> int:
    args = example_parser(__doc__, __file__, horizon=True).parse_args(argv)
    base = TrackConfig(N=args.N)
    plants = [(label, c) for label, c in robustness_configs(base) if label[0] in "DB"]
    print("| plant | pos rms | vel rms | touchdown err [mm] | z at T [m] | failure |")
    print("|---|---|---|---|---|---|")
    curves = []
    for label, cfg in [("nominal plant", base), *plants]:
        result = track(cfg)
        m = result.metrics
        print(
            f"| {label} | {m['pos_err_rms']:.4f} | {m['vel_err_rms']:.4f} | "
            f"{1e3 * m['touchdown_error_m']:.2f} | {m['swing_z_at_T_m']:+.4f} | "
            f"{m['failure'] or '-'} |"
        )
        style = {"ls": "-" if label.startswith(("D", "n")) else "--"}  # D solid, B dashed
        curves.append((label, *result.error_norms(), style))
    png = fig_error_norms(
        args.out / "06_model_mismatch.png",
        curves,
        f"TT-NMPC of the 0.05 m up gait, plant D and B scaled, nominal model (N = {args.N})",
        log=True,
    )
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
