"""One step of TT-NMPC on a stair (Section V, like Figs 7-8 of the study).

The controller tracks the library gait of a 0.05 m step up with the study's settings
(dt = 5 ms, N = 10, Q = Q_term = I, R = I, the bounds of eq 14) against the true
walker, until the swing toe touches the tread. The PNG shows the joint angles against
the reference, the swing toe's path over the stair, the motor torques, the error
norms and the hip height (Fig 8); the second PNG, the walker's stick figure at ten
instants of the step over the stairs (Fig 7).

    python examples/03_track_step.py [--out DIR] [--N N] [--height M] [--direction up|down]
"""

from __future__ import annotations

from fivelink import Walker
from fivelink.study.examples import example_parser
from fivelink.study.figures import fig_filmstrip
from fivelink.study.track import TrackConfig, padded_reference, track
from fivelink.viz.figures import plot_track

KEYS = (
    "touchdown_error_m",
    "touchdown_x_m",
    "swing_z_at_T_m",
    "pos_err_rms",
    "vel_err_rms",
    "max_bound_violation",
    "min_normal_force_N",
    "solve_ms_median",
    "failed_solves",
    "failure",
)


def main(argv: list[str] | None = None) -> int:
    parser = example_parser(__doc__, __file__, horizon=True)
    parser.add_argument("--height", type=float, default=0.05, help="stair rise [m]")
    parser.add_argument("--direction", choices=("up", "down"), default="up")
    args = parser.parse_args(argv)

    walker = Walker()
    cfg = TrackConfig(height=args.height, direction=args.direction, N=args.N)
    result = track(cfg, walker=walker)
    print(f"TT-NMPC, {args.height:g} m {args.direction}, N = {args.N}")
    for key in KEYS:
        value = result.metrics[key]
        print(f"  {key:<20} {f'{value:.4g}' if isinstance(value, float) else value}")

    n = result.pre_impact  # samples up to the touchdown
    name = f"03_track_step_{args.height:g}_{args.direction}"
    path = args.out / f"{name}.png"
    plot_track(
        path,
        result.sim.t[:n],
        result.sim.x[:, :n],
        result.sim.u[:, : n - 1],
        padded_reference(result.x_ref, n),  # the run may go on past the reference end
        result.u_ref,
        walker,
        result.plant.staircase.boxes(),
        title=f"TT-NMPC, one step {args.height:g} m {args.direction}, N = {args.N}",
    )
    print(f"wrote {path}")
    title = f"the walker over the {args.height:g} m {args.direction} step"
    film = fig_filmstrip(args.out / f"{name}_filmstrip.png", result, walker, title)
    print(f"wrote {film}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
