"""The main demo: the walker climbs a staircase through impacts (``fivelink climb``).

TT-NMPC tracks, step after step, the library gait of each step's rise; at every
touchdown the plant applies the impact and relabels the legs, and the controller moves
on to the next step's gait. The default staircase is the command's: 6 steps up of
0.10 m, a landing, 4 steps down of 0.05 m. Prints one row per step and writes an
animation that opens in any browser (climb.html), the joint angles and toe paths
(climb.png) and a filmstrip of the walker on the stairs (climb_filmstrip.png).

    python examples/10_climb.py [--out DIR] [--staircase 0.1,0.1,0,-0.05] [--preview S]
"""

from __future__ import annotations

import argparse

from fivelink import Walker
from fivelink.climb import DEFAULT_RISES, ClimbConfig, climb
from fivelink.climb.report import format_table
from fivelink.study.examples import example_parser
from fivelink.viz import write_html
from fivelink.viz.figures import plot_climb, plot_filmstrip


def rises(text: str) -> tuple[float, ...]:
    """'0.1,0.1,0,-0.05' -> (0.1, 0.1, 0.0, -0.05) [m]"""
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected rises in m separated by commas, e.g. '0.1,0.1,0,-0.05': {text!r}"
        ) from None


def main(argv: list[str] | None = None) -> int:
    parser = example_parser(__doc__, __file__)
    parser.add_argument(
        "--staircase", type=rises, default=DEFAULT_RISES, help="rises [m], one per step"
    )
    parser.add_argument(
        "--preview", type=float, default=None, help="[s] a rise is known this long before touchdown"
    )
    parser.add_argument("--N", type=int, default=10, help="horizon")
    parser.add_argument("--frames", type=int, default=25, help="poses in the filmstrip")
    args = parser.parse_args(argv)

    walker = Walker()
    config = ClimbConfig(rises=args.staircase, N=args.N, preview_s=args.preview)
    steps = ", ".join(f"{r:+.2f}" for r in config.rises)
    print(f"climbing {len(config.rises)} steps, rises [m]: {steps}")
    result = climb(config, walker=walker, progress=True)

    print(format_table(result.rows, result.metrics))
    m = result.metrics

    t, q, stairs = result.t, result.q_physical, result.staircase.boxes()
    print(f"wrote {write_html(walker, t, q, stairs, args.out / 'climb.html')}")
    print(f"wrote {plot_climb(args.out / 'climb.png', result, walker)}")
    title = f"{m['steps_completed']}/{m['steps_planned']} steps, failure: {m['failure'] or 'none'}"
    film = plot_filmstrip(
        walker, t, q, stairs, args.out / "climb_filmstrip.png", args.frames, title=title
    )
    print(f"wrote {film}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
