"""The options of a tracked step, which every experiment's command shares: the parser's
options, the TrackConfig they make, and the JSON params a table's rows share."""

from __future__ import annotations

import argparse

from .. import limits
from .common import (
    add_output_options,
    add_solver_options,
    finite_float,
    nonnegative_int,
    positive_int,
    run_settings,
)

__all__ = [
    "add_track_options",
    "add_ground_option",
    "add_contact_option",
    "track_config",
    "shared_params",
]


def track_config(args: argparse.Namespace, **overrides):
    from ..study.track import TrackConfig

    cfg = dict(
        height=getattr(args, "height", 0.05),
        direction=getattr(args, "direction", "up"),
        input_scale=getattr(args, "input_scale", 1.0),
        start_from=getattr(args, "start_from", None),
        torque_limit=args.torque_limit,
        slack=getattr(args, "slack", False),
        contact_constraints=not args.no_contact_constraints,
        ground_friction=args.ground_friction,
        coordinates=args.coordinates,
        **{k: v for k, v in run_settings(args).items() if v is not None},
    )
    if getattr(args, "recover", False):
        from ..study.robustness import RECOVER_WEIGHTS

        cfg.update(
            recover=True, position_weight=RECOVER_WEIGHTS[0], velocity_weight=RECOVER_WEIGHTS[1]
        )
    cfg.update(overrides)
    return TrackConfig(**cfg)


def shared_params(configs) -> dict:
    """The JSON params of a table or sweep: the settings every row shares; a setting
    that differs between rows is in each row, not here."""
    from ..study.track import config_params

    all_params = [config_params(c) for c in configs]
    return {k: v for k, v in all_params[0].items() if all(p[k] == v for p in all_params)}


def add_track_options(
    p: argparse.ArgumentParser,
    single: bool,
    horizon: bool = True,
    swing: float = 0.0,
    scales: bool = True,
    noise: bool = True,
    slack: bool = True,
    ground: bool = True,
) -> None:
    """The options of a tracked step. ``horizon``, ``scales`` (plant D and B), ``noise``
    (torque noise and its seed), ``slack``, ``ground`` (the plant's friction): False for
    a command that sets them itself (it then has no such option to be ignored)."""
    if single:
        _add_stair_options(p)
    if horizon:  # Table III sets the horizon itself
        p.add_argument("--N", type=positive_int, default=10, help="horizon (study: 10)")
    add_solver_options(p)
    p.add_argument(
        "--coordinates",
        choices=("stance", "full"),
        default="stance",
        help="the controller's state: the 10 stance coordinates (default) or all 14 (the study's)",
    )
    if scales:
        p.add_argument("--mass-scale", type=finite_float, default=1.0, help="plant D scaled")
        p.add_argument("--input-scale", type=finite_float, default=1.0, help="plant B scaled")
    else:
        p.set_defaults(mass_scale=1.0, input_scale=1.0)
    if noise:
        p.add_argument("--torque-noise", type=finite_float, default=0.0, help="sigma [N m]")
        p.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the noise")
    else:
        p.set_defaults(torque_noise=0.0)
    p.add_argument("--torque-limit", type=finite_float, default=None, help="±limit [N m]")
    if ground:
        add_ground_option(p)
    else:
        p.set_defaults(ground_friction=limits.GROUND_FRICTION)
    if slack:
        p.add_argument("--slack", action="store_true", help="soft state bounds (L1 slacks)")
    p.add_argument(
        "--swing-foot-weight",
        type=finite_float,
        default=swing,
        help=f"weight of the swing-toe position cost (default {swing:g}; 0: none, the study's)",
    )
    add_contact_option(p)
    add_output_options(p)


def _add_stair_options(p: argparse.ArgumentParser) -> None:
    """The stair of a single step and where its walker starts."""
    p.add_argument("--height", type=finite_float, default=0.05, help="stair rise [m]")
    p.add_argument("--direction", choices=("up", "down"), default="up")
    p.add_argument(
        "--start-from",
        type=finite_float,
        default=None,
        help="start from the first state of the gait of this rise [m]",
    )
    p.add_argument(
        "--recover",
        action="store_true",
        help="with --start-from: track the transition step from that gait onto this "
        "one (Q weights 100 on positions, 30 on rates)",
    )


def add_ground_option(p: argparse.ArgumentParser) -> None:
    """--ground-friction: the plant's friction coefficient."""
    p.add_argument(
        "--ground-friction",
        type=finite_float,
        default=limits.GROUND_FRICTION,
        help=f"the plant's friction coefficient ({limits.NO_SLIP:g}: the study's ground, no slip)",
    )


def add_contact_option(p: argparse.ArgumentParser) -> None:
    """--no-contact-constraints: the controller without the friction-cone rows."""
    p.add_argument(
        "--no-contact-constraints",
        action="store_true",
        help="the study's NMPC: no friction cone on the predicted stance force",
    )
