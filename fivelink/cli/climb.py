"""``fivelink climb`` (the main job) and ``fivelink animate`` (replay a run)."""

from __future__ import annotations

import argparse

import numpy as np

from .. import limits
from ..errors import ConfigError
from ..fileio import write_result
from .common import (
    add_solver_options,
    finite_float,
    nonnegative_int,
    positive_int,
    run_settings,
    serve_until_interrupted,
)

__all__ = ["register"]

DEFAULT_RISE_MAX = 0.15
"""[m] largest |rise| of a random staircase unless --rise-max says otherwise"""


def _staircase_rises(args: argparse.Namespace) -> tuple[float, ...]:
    from ..climb.config import DEFAULT_RISES, MAX_STEPS

    if args.random is None and args.rise_max is not None:
        raise ConfigError(f"--rise-max {args.rise_max:g} goes with --random N (random rises)")
    if args.random is not None:
        for option, value in (("--staircase", args.staircase), ("--steps", args.steps)):
            if value is not None:
                raise ConfigError(
                    f"--random {args.random} and {option} both set the rises; give one"
                )
        args.rise_max = DEFAULT_RISE_MAX if args.rise_max is None else args.rise_max
        if not 0 < args.rise_max <= limits.RISE_MAX:
            raise ConfigError(
                f"--rise-max {args.rise_max:g}: valid are rises in (0, {limits.RISE_MAX:g}] m"
            )
        if args.random > MAX_STEPS:
            raise ConfigError(f"--random {args.random}: a climb takes at most {MAX_STEPS} steps")
        rng = np.random.default_rng(args.seed)
        return tuple(float(r) for r in rng.uniform(-args.rise_max, args.rise_max, args.random))
    if args.staircase is not None:
        try:
            rises = [float(v) for v in args.staircase.split(",") if v.strip()]
        except ValueError:
            rises = []
        if not rises:
            raise ConfigError(
                f"--staircase {args.staircase!r}: expected rises in m separated by commas, "
                f"e.g. '0.1,0.1,0,-0.05'"
            )
    else:
        rises = list(DEFAULT_RISES)
    if args.steps is not None:
        if args.steps > MAX_STEPS:
            raise ConfigError(f"--steps {args.steps}: a climb takes at most {MAX_STEPS} steps")
        rises = [rises[i % len(rises)] for i in range(args.steps)]
    return tuple(rises)


def _config(args: argparse.Namespace):
    from ..climb.config import ClimbConfig

    return ClimbConfig(
        rises=_staircase_rises(args),
        preview_s=args.preview,
        transition_gaits=not args.no_transition_gaits,
        replan=args.replan,
        model_error_gain=args.model_error_gain,
        planning=args.planning,
        reveal_deadline_s=args.reveal_deadline,
        last_reveal_deadline_s=args.last_reveal_deadline,
        step_deadline_s=args.step_deadline,
        candidate_spacing=args.candidate_spacing,
        assumed_rise_min=args.assumed_rise_min,
        # random stairs come with their bound, which the planner is told
        rise_bound=args.rise_max if args.random is not None else None,
        mass_estimate=args.mass_estimate,
        plan_codegen=args.plan_codegen,
        **run_settings(args),
    )


def cmd_climb(args: argparse.Namespace) -> int:
    from ..climb import climb, config_params
    from ..climb.report import format_table
    from ..robot.model import default_walker
    from ..viz.figures import plot_climb
    from ..viz.html import write_html
    from ..viz.runs import save_run

    config = _config(args)
    config.check()  # before any work or output
    walker = default_walker()
    rises = ", ".join(f"{r:+.3f}" for r in config.rises)
    print(f"climbing {len(config.rises)} steps, rises [m]: {rises}", flush=True)
    result = climb(config, walker=walker, progress=not args.quiet)
    print(format_table(result.rows, result.metrics))
    stairs = result.staircase.boxes()
    t, q = result.t, result.q_physical
    if args.html:
        print(f"animation: {write_html(walker, t, q, stairs, args.html)}")
    if args.png:
        print(f"plot: {plot_climb(args.png, result, walker)}")
    if args.run:
        print(f"run: {save_run(args.run, t, q, stairs)}")
    if args.json:
        write_result(args.json, "climb", config_params(config), result.metrics, result.rows)
    if args.serve:
        serve_until_interrupted(walker, t, q, stairs, args.host, args.loop)
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from ..robot.model import default_walker
    from ..viz.figures import plot_filmstrip
    from ..viz.html import write_html
    from ..viz.runs import load_run

    walker = default_walker()
    run = load_run(args.run_file)
    t, q, stairs = run.t, run.q, run.stairs
    if args.html:
        print(f"wrote {write_html(walker, t, q, stairs, args.html, loop=args.loop)}")
    if args.png:
        print(f"wrote {plot_filmstrip(walker, t, q, stairs, args.png)}")
    if args.serve or not (args.html or args.png):
        return serve_until_interrupted(walker, t, q, stairs, args.host, args.loop)
    return 0


def _add_staircase(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--staircase",
        help="rises [m], one per step, e.g. '0.1,0.1,0,-0.05' "
        "(default: 6 x 0.10 up, a landing, 4 x 0.05 down)",
    )
    p.add_argument("--steps", type=positive_int, help="number of steps (the rises repeat)")
    p.add_argument(
        "--random",
        type=positive_int,
        metavar="N",
        help="N steps of random rises in [-rise-max, rise-max] (seeded)",
    )
    p.add_argument(
        "--rise-max",
        type=finite_float,
        default=None,
        help=f"[m] largest |rise| of --random (default {DEFAULT_RISE_MAX:g}); the planner "
        "is told it (the last candidate rises of a late reveal)",
    )
    p.add_argument(
        "--preview",
        type=finite_float,
        default=None,
        help="[s] a step's rise becomes known this long before its touchdown",
    )


def _add_controller(p: argparse.ArgumentParser) -> None:
    p.add_argument("--N", type=positive_int, default=20, help="horizon (20 samples, 0.1 s)")
    add_solver_options(p)
    p.add_argument("--torque-noise", type=finite_float, default=0.0, help="sigma [N m]")
    p.add_argument("--mass-scale", type=finite_float, default=1.0, help="plant D scaled")
    p.add_argument(
        "--swing-foot-weight",
        type=finite_float,
        default=30.0,
        help="weight of the swing toe's position against its reference path",
    )
    p.add_argument(
        "--no-transition-gaits",
        action="store_true",
        help="at a change of rise, blend the two periodic gaits instead of tracking the "
        "optimized transition step",
    )
    p.add_argument(
        "--replan",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="plan each step (IPOPT, about 1 s) from the walker's own state after the "
        "impact, landing on the planned point (default: with --preview)",
    )
    p.add_argument(
        "--model-error-gain",
        type=finite_float,
        default=None,
        help="per-sample gain of the controller's model-error estimate (offset-free NMPC; "
        "0: off; default 0.2 with re-planning offline, else off)",
    )
    p.add_argument("--seed", type=nonnegative_int, default=0)
    p.add_argument(
        "--planning",
        choices=("realtime", "offline"),
        default="offline",
        help="offline (default): the plant waits while a plan runs; realtime: plans "
        "take effect after their deadline and the plant walks on",
    )
    p.add_argument(
        "--reveal-deadline",
        type=finite_float,
        default=0.10,
        help="[s] deadline of a late-reveal plan for a candidate rise in real time",
    )
    p.add_argument(
        "--last-reveal-deadline",
        type=finite_float,
        default=0.15,
        help="[s] deadline of the late-reveal plan made once the rise is known, in real "
        "time (--reveal-deadline where it would leave the step no node to plan from)",
    )
    p.add_argument(
        "--step-deadline",
        type=finite_float,
        default=0.20,
        help="[s] deadline of a step's plan in real time",
    )
    p.add_argument(
        "--plan-codegen",
        action="store_true",
        help="with --planning realtime: the plans' NLPs call generated C, compiled once "
        "each into the cache before the climb (about a minute each, 11 with a preview)",
    )
    p.add_argument(
        "--mass-estimate",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="real time: estimate the plant's mass-matrix scale online; the plans' start "
        "states are predicted and the plans made on it where it is below the model's "
        "(default: on in real time; refused offline)",
    )
    p.add_argument(
        "--candidate-spacing",
        type=finite_float,
        default=None,
        help="[m] plan late reveals for candidate rises this far apart (in real time "
        "before the rise is known) and interpolate; 0: plan the true rise once known "
        "(default: 0.1 in real time, 0 offline)",
    )
    p.add_argument(
        "--assumed-rise-min",
        type=finite_float,
        default=None,
        help="[m] with --preview: a step whose stair is not seen yet is planned onto the "
        "previous rise, or onto this one where the previous is lower (default: 0.05 in "
        "real time, none offline)",
    )


def _add_outputs(p: argparse.ArgumentParser) -> None:
    p.add_argument("--html", default="climb.html", help="animation file ('' for none)")
    p.add_argument("--png", default="climb.png", help="plot file ('' for none)")
    p.add_argument("--run", help="write the run file for 'fivelink animate'")
    p.add_argument("--serve", action="store_true", help="play it in the browser (meshcat)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--loop", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--json")


def register(sub) -> None:
    """Add ``climb`` and ``animate`` to the command parsers."""
    p = sub.add_parser("climb", help="walk up and down a staircase (the main job)")
    _add_staircase(p)
    _add_controller(p)
    _add_outputs(p)
    p.set_defaults(func=cmd_climb)

    p = sub.add_parser("animate", help="play a run in the browser or export it")
    p.add_argument("run_file", metavar="run", help="a run file (JSON with t, q, stairs)")
    p.add_argument("--html", help="write a self-contained HTML animation")
    p.add_argument("--png", help="write a filmstrip picture")
    p.add_argument("--serve", action="store_true", help="start the meshcat server")
    p.add_argument("--host", default="127.0.0.1", help="server address (default 127.0.0.1)")
    p.add_argument("--loop", action="store_true", help="play in a loop")
    p.set_defaults(func=cmd_animate)
