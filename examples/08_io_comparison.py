"""TT-NMPC against input-output linearization (Section VII, Figs 13-14 of the study).

Both controllers track the 0.05 m up gait with the motor torques saturated at a
fraction of the reference's peak torque: 0.94 and 0.72 by default, the study's two
cases (it saturated at +-0.45 and +-0.35 N m, 94 % and 72 % of its gaits' peak; our
gaits need more torque, so the same absolute limits would be a much harsher test,
``--limits 0.45 0.35`` runs them). TT-NMPC runs with soft state bounds (the study's
proposed slack variables; ``--hard-state-bounds`` as the study ran it), the
input-output linearizing controller on the gait's virtual constraints (outputs = the
four actuated joints, Kp = 100, Kd = 20). Prints the figures of
``fivelink compare-io`` for both; one PNG per limit with the actuated joint errors and
the torques against time.

    python examples/08_io_comparison.py [--out DIR] [--fractions F ...] [--limits U ...]
"""

from __future__ import annotations

from fivelink.study.compare_io import STUDY_FRACTIONS, compare_io
from fivelink.study.examples import example_parser
from fivelink.study.figures import fig_io
from fivelink.study.track import TrackConfig


def main(argv: list[str] | None = None) -> int:
    parser = example_parser(__doc__, __file__)
    parser.add_argument(
        "--fractions",
        type=float,
        nargs="*",
        default=list(STUDY_FRACTIONS),
        help="torque limits as fractions of the reference's peak torque",
    )
    parser.add_argument("--limits", type=float, nargs="*", default=[], help="limits [N m]")
    parser.add_argument("--hard-state-bounds", action="store_true", help="the study's NMPC")
    args = parser.parse_args(argv)

    cases = [("fraction", f) for f in args.fractions] + [("limit", u) for u in args.limits]
    print(
        "| limit [N m] | % of peak | controller | joint err rms [rad] | joint err max [rad] ",
        end="",
    )
    print("| state bound viol | failed solves | failure |")
    print("|---|---|---|---|---|---|---|---|")
    for kind, value in cases:
        kw = {"fraction": value} if kind == "fraction" else {"torque_limit": value}
        comp = compare_io(base=TrackConfig(), slack=not args.hard_state_bounds, **kw)
        share = 100 * comp.torque_limit / comp.reference_peak
        for r in comp.rows:
            print(
                f"| {comp.torque_limit:.3f} | {share:.0f} | {r['controller']} | "
                f"{r['joint_err_rms']:.4f} | {r['joint_err_max']:.4f} | "
                f"{r['state_bound_violation']:.3g} | {r['failed_solves']} | "
                f"{r['failure'] or '-'} |"
            )
        path = args.out / f"08_io_comparison_{comp.torque_limit:.3f}.png"
        title = f"0.05 m up, torques at ±{comp.torque_limit:.3f} N m ({share:.0f} % of the peak)"
        print(f"wrote {fig_io(path, {'this run': comp}, title)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
