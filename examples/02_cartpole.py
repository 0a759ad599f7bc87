"""The cart-pole validation of the study (Section III, Table I, Figs 2-3).

R-NMPC drives the cart-pole of Table I from each example's initial state to its set
point (Fig 2); TT-NMPC then tracks each of those closed-loop trajectories from a
perturbed initial state with the same weights and bounds (Fig 3). One PNG per run:
every state and the force against time, the set point or reference, the bounds.

    python examples/02_cartpole.py [--out DIR] [--duration S] [--N N]
"""

from __future__ import annotations

from fivelink.study import cartpole as cps
from fivelink.study.examples import example_parser


def main(argv: list[str] | None = None) -> int:
    parser = example_parser(__doc__, __file__)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    parser.add_argument("--N", type=int, default=cps.TABLE_I["N"], help="horizon (Table I: 200)")
    args = parser.parse_args(argv)

    lines = []
    for example in (1, 2):
        setting = cps.CartPoleSetting(example=example, duration=args.duration, N=args.N)
        regulated = cps.regulate(setting)
        tracked = cps.track(setting, reference=regulated)
        for run, fig in ((regulated, "fig2"), (tracked, "fig3")):
            path = args.out / f"02_cartpole_{fig}_{run.mode}_example{example}.png"
            cps.plot_run(run, path)
            print(f"wrote {path}")
            m = run.metrics
            lines.append(
                f"| {example} | {run.mode} | {m['initial_error']:.3f} | {m['final_error']:.2e} | "
                f"{m['max_bound_violation']:.1e} | {', '.join(m['saturated']) or '-'} | "
                f"{m['solve_ms_median']:.2f} |"
            )
    print("| example | mode | initial err | final err | bound viol | saturated | solve ms |")
    print("|---|---|---|---|---|---|---|")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
