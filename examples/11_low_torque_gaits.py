"""Lower-torque gaits for Section VII of the study: the alternative gait set.

The study saturated the torques at +-0.45 and +-0.35 N m, 94 % and 72 % of its gaits'
peak; the shipped gaits need up to 1.3-1.7 N m. This script solves the gait of every
library rise with a 1.5 s step (0.5 m/s, the same step length, so the stairs stay the
same), a torso lean of up to 0.8 rad and |u| <= 0.48 N m (the study's 0.45 N m is 94 %
of it), each from the library's gait down a ladder of torque bounds, and writes the
rises that meet the bound as a gait library (``fivelink/data/gaits_low_torque`` holds
the one this script made; it is not the shipped library). Prints each rise's cost and
peak torque, or where its ladder stopped.

    python examples/11_low_torque_gaits.py [--out DIR] [--heights H ...]

``fivelink compare-io --gait-library DIR --torque-limit 0.45`` then runs the study's
comparison at its own absolute limits.
"""

from __future__ import annotations

import time

from fivelink import GaitLibrary, Walker
from fivelink.gaits.build import HEIGHTS
from fivelink.study.examples import example_parser
from fivelink.study.gait_variants import LOW_TORQUE_BOUND, LOW_TORQUE_SET, build_low_torque_set


def main(argv: list[str] | None = None) -> int:
    parser = example_parser(
        __doc__, __file__, out="out/gaits_low_torque", out_help="library folder to write"
    )
    parser.add_argument(
        "--heights",
        type=float,
        nargs="+",
        default=[0.0] + [s * h for h in HEIGHTS for s in (1, -1)],
        help="signed rises [m] (default: every library rise, up and down, and flat)",
    )
    args = parser.parse_args(argv)

    t0 = time.perf_counter()
    print(f"settings: {LOW_TORQUE_SET}, |u| <= {LOW_TORQUE_BOUND} N m")
    gaits, results = build_low_torque_set(
        Walker(), GaitLibrary.load(), args.heights, out=args.out, log=print
    )
    print("| rise [m] | kept | cost | peak [N m] | ladder stopped at [N m] |")
    print("|---|---|---|---|---|")
    kept = {g.height for g in gaits}
    for h, r in results.items():
        if "error" in r:
            print(f"| {h:+g} | no | - | - | free optimum failed: {r['error']} |")
            continue
        stop = next((t["bound_Nm"] for t in r["tried"] if t["cost"] is None), None)
        print(
            f"| {h:+g} | {'yes' if h in kept else 'no'} | {r['best_cost']:.3f} | "
            f"{r['best_peak_Nm']:.3f} | {'-' if stop is None else stop} |"
        )
    if gaits:
        print(f"wrote {len(gaits)} gaits to {args.out} in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
