"""Gaits made with other settings than the shipped library's, and what they cost: a bound
on the swing toe's height (a natural swing), lower-torque gaits for Section VII.

The shipped gaits lift the swing toe 0.42-0.45 m with the swing knee on its 2.0 rad
bound; the study's FROST gaits lift it 0.27-0.36 m. :class:`SwingBoundProblem` is the
periodic gait NLP with one more row family: at every node and midpoint the swing toe
stays at most ``swing_height_max`` above the highest of the three treads (behind,
stance, ahead). It is a measurement, not the library's NLP: the option lives here so
that the shipped gaits, their options and their content keys stay as they are.

The lower-torque search solves the gait of one rise under a sequence of decreasing
torque bounds (each from the previous solution) and reports the smallest bound IPOPT
can meet, with the cost (integral of ||u||^2) there.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import casadi as ca
import numpy as np

from ..checks import number
from ..errors import ConfigError, GaitError
from ..gaits.gait import Gait, GaitOptions
from ..gaits.library import GaitLibrary
from ..gaits.problems import GaitProblem, TransitionProblem, gait_problem
from ..robot.coordinates import NQ

__all__ = [
    "SwingBoundOptions",
    "SwingBoundProblem",
    "SwingBoundTransitionProblem",
    "natural_swing_library",
    "NATURAL_SWING_M",
    "swing_height",
    "torque_ladder",
    "LADDER",
    "LOW_TORQUE_VARIANTS",
    "LOW_TORQUE_DIR",
    "low_torque_library",
]

LADDER = (1.2, 1.0, 0.8, 0.7, 0.6, 0.55, 0.5, 0.48, 0.45, 0.4)
"""torque bounds [N m] tried in turn by :func:`torque_ladder` (0.48: the bound whose
0.94 is the study's 0.45 N m)"""

LOW_TORQUE_VARIANTS = {
    "library": {},
    "step 1.2 s (0.625 m/s)": {"duration": 1.2, "speed_for_step": True},
    "step 1.5 s (0.5 m/s)": {"duration": 1.5, "speed_for_step": True},
    "speed 0.6 m/s (1.0 s, 0.6 m step)": {"speed": 0.6},
    "pitch <= 1.2 rad": {"pitch_max": 1.2},
    "pitch in [-0.1, 0.12] rad (upright)": {"pitch_max": 0.12},
    "knees >= 0 rad": {"knee_min": 0.0},
    "knee <= 1.2 rad": {"knee_max": 1.2},
    "step 1.5 s, pitch <= 1.2 rad": {"duration": 1.5, "speed_for_step": True, "pitch_max": 1.2},
}
"""the lower-torque gaits searched: GaitOptions changes (``speed_for_step``: the speed
that keeps the library's step length, so that the stairs stay the same; a speed alone
changes the step length, and the gait's stairs with it: a cost figure only, no
staircase of the library's treads fits it)"""


@dataclass(frozen=True)
class SwingBoundOptions(GaitOptions):
    """:class:`GaitOptions` with a bound on the swing toe's height."""

    swing_height_max: float = math.inf
    """largest height [m] of the swing toe above the highest tread, at every node and
    midpoint (inf: no bound, the library's NLP)"""

    def _valid_ranges(self):
        return [
            *super()._valid_ranges(),
            ("swing_height_max", "> 0 m (inf: no bound)", lambda v: v > 0),
        ]


class _SwingBound:
    """The swing toe at most ``options.swing_height_max`` above the highest of the
    treads behind, under and ahead of the stance toe, at every node and midpoint."""

    def _swing_rows(self, v: dict, behind, ahead, shift, rows) -> None:
        super()._swing_rows(v, behind, ahead, shift, rows)
        bound = getattr(self.options, "swing_height_max", math.inf)
        if not math.isfinite(bound):
            return
        K = self.options.nodes - 1
        toe = self._toe_swing_q
        z = ca.horzcat(toe.map(K + 1)(v["x"][:NQ, :]), toe.map(K)(v["x_mid"][:NQ, :]))[1, :]
        top = ca.fmax(ca.fmax(0.0, -behind), ahead)
        rows.add(z - top, -ca.inf, bound)


class SwingBoundProblem(_SwingBound, GaitProblem):
    """The periodic gait NLP with the swing-toe bound."""

    _name = "gait_swing_bound"


class SwingBoundTransitionProblem(_SwingBound, TransitionProblem):
    """The transition step NLP (exact reset) with the swing-toe bound."""

    _name = "transition_swing_bound"


NATURAL_SWING_M = 0.2
"""[m] the natural-swing set's bound on the swing toe over the higher tread"""


def natural_swing_library(walker, library, out, bound=NATURAL_SWING_M, log=None) -> GaitLibrary:
    """The gait library solved again with the swing toe at most ``bound`` [m] over the
    higher tread: each gait from the library's gait of its rise, then every transition
    between them (exact reset) from the blend of its two gaits, both NLPs with the
    bound; written to ``out`` (a gait library folder with its transitions) and loaded."""
    from ..gaits.build import build_transitions
    from ..gaits.problems import transition_options

    gaits = []
    for g in library:
        options = SwingBoundOptions(**g.meta["options"], swing_height_max=bound)
        gaits.append(_solve(walker, options, g.height, g))
        if log:
            log(f"natural swing gait {g.height:+g} m: cost {gaits[-1].meta['cost']:.4f}")
    description = (
        f"RABBIT stair gaits with the swing toe at most {bound:g} m over the higher tread "
        "(a measurement, not the shipped library)"
    )
    _write_variant(gaits, out, description, {"swing_height_max": bound})
    bounded = GaitLibrary.load(out)
    problems: dict = {}

    def solve(before: Gait, after: Gait) -> Gait:
        base = transition_options(after)
        options = SwingBoundOptions(**asdict(base), swing_height_max=bound)
        if options not in problems:
            problems[options] = SwingBoundTransitionProblem(walker, options)
        return problems[options].solve(before, after)

    build_transitions(bounded, Path(out) / "transitions", progress=log is not None, solve=solve)
    return GaitLibrary.load(out)


def swing_height(walker, gait: Gait, samples: int = 401) -> float:
    """[m] the swing toe's largest height above the highest tread (behind: -h, stance:
    0, ahead: h) over the step, on ``samples`` instants of its interpolant."""
    t = np.linspace(0.0, gait.duration, samples)
    q = gait.state_at(t)[:NQ]
    z = np.array(walker.p_swing.map(samples)(q))[1]
    return float(z.max() - max(0.0, abs(gait.height)))


def variant_options(base: GaitOptions, changes: dict) -> GaitOptions:
    """base with ``changes`` (GaitOptions fields; ``speed_for_step``: keep base's step
    length at the new duration)."""
    changes = dict(changes)
    if changes.pop("speed_for_step", False):
        changes["speed"] = base.step_length / number(changes.get("duration", base.duration))
    unknown = sorted(set(changes) - set(SwingBoundOptions.__dataclass_fields__))
    if unknown:
        raise ConfigError(f"unknown gait option(s) {', '.join(unknown)}")
    return replace(base, **changes)


def _solve(walker, options: GaitOptions, height: float, initial: Gait) -> Gait:
    if isinstance(options, SwingBoundOptions):
        return SwingBoundProblem(walker, options).solve(height, initial)
    return gait_problem(walker, options).solve(height, initial)


def torque_ladder(
    walker, start: Gait, options: GaitOptions, ladder=LADDER, stop_below: float = 0.0
) -> dict:
    """The gait of ``start``'s rise with ``options``, solved from ``start``, then under
    each torque bound of ``ladder`` below its peak, each from the previous solution,
    until one is infeasible or the bound falls below ``stop_below`` [N m]: the free
    optimum's cost and peak, every bound tried (cost, or None when infeasible), the
    lowest bound met and the gait there (``best_peak_Nm``, ``best_cost``: that gait's
    peak and cost; the free optimum's when no bound was below its peak). GaitError when
    the free optimum fails."""
    t0 = time.perf_counter()
    free = _solve(walker, options, start.height, start)
    out = {
        "free_cost": free.meta["cost"],
        "free_peak_Nm": free.meta["max_abs_u"],
        "free_pitch_range_rad": free.meta["pitch_range_rad"],
        "free_knee_range_rad": free.meta["knee_range_rad"],
        "swing_height_m": swing_height(walker, free),
        "tried": [],
        "lowest_bound_Nm": None,
        "lowest_cost": None,
    }
    gait, best = free, free
    for bound in ladder:
        if bound >= gait.meta["max_abs_u"] or bound < stop_below:
            continue
        try:
            gait = _solve(walker, replace(options, torque_max=bound), start.height, gait)
        except GaitError as err:
            out["tried"].append({"bound_Nm": bound, "cost": None, "status": err.status})
            break
        best = gait
        out["tried"].append({"bound_Nm": bound, "cost": gait.meta["cost"], "status": "ok"})
        out["lowest_bound_Nm"], out["lowest_cost"] = bound, gait.meta["cost"]
    out["lowest_pitch_range_rad"] = best.meta["pitch_range_rad"]
    out["best_peak_Nm"] = best.meta["max_abs_u"]
    out["best_cost"] = best.meta["cost"]
    out["seconds"] = time.perf_counter() - t0
    out["gait"] = best
    return out


LOW_TORQUE_SET = {"duration": 1.5, "speed_for_step": True, "pitch_max": 0.8}
"""the settings of the alternative gait set: a 1.5 s step (0.5 m/s, the library's step
length) and a torso lean of up to 0.8 rad"""
LOW_TORQUE_BOUND = 0.48
"""[N m] the alternative set's torque bound: the study's 0.45 N m is 94 % of it"""
LOW_TORQUE_DIR = Path(__file__).resolve().parents[1] / "data" / "gaits_low_torque"
"""the alternative gait set of Section VII (not the shipped library)"""


def low_torque_library() -> GaitLibrary | None:
    """The alternative gait set in :data:`LOW_TORQUE_DIR` (None when it is not there)."""
    if not (LOW_TORQUE_DIR / "index.json").is_file():
        return None
    return GaitLibrary.load(LOW_TORQUE_DIR)


def build_low_torque_set(
    walker, library, heights, out=None, changes=LOW_TORQUE_SET, bound=LOW_TORQUE_BOUND, log=None
) -> tuple[list[Gait], dict]:
    """The gaits of ``heights`` (signed rises [m]) with the settings ``changes`` and
    |u| <= ``bound`` [N m], each solved from the library's gait of its rise down the
    torque ladder; a rise whose ladder stops above ``bound`` is left out. Returns (the
    gaits, {rise: ladder result without its gait}); with ``out``, writes them as a gait
    library there (index.json records the settings as ``variant``)."""

    gaits, results = [], {}
    ladder = tuple(b for b in LADDER if b > bound) + (bound,)
    for h in heights:
        start = library.get(h)
        options = variant_options(GaitOptions(**start.meta["options"]), changes)
        try:
            res = torque_ladder(walker, start, options, ladder=ladder, stop_below=bound)
        except GaitError as err:
            results[h] = {"error": str(err)}
            continue
        gait = res.pop("gait")
        results[h] = res
        if res["best_peak_Nm"] <= bound * (1 + 1e-6):  # IPOPT's bound, to its tolerance
            gaits.append(gait)
        if log:
            log(f"{h:+g} m: lowest bound {res['lowest_bound_Nm']}, cost {res['lowest_cost']}")
    if out is not None and gaits:
        description = (
            "RABBIT stair gaits with a lower peak torque (an alternative set for Section VII "
            "of the study, not the shipped library)"
        )
        left_out = {f"{h:+g}": r for h, r in results.items() if h not in [g.height for g in gaits]}
        _write_variant(gaits, out, description, {**changes, "torque_max": bound}, left_out=left_out)
    return gaits, results


def _write_variant(gaits, out, description: str, variant: dict, **extra) -> None:
    """The gaits as a gait library in ``out``, its index.json naming the variant."""
    from ..gaits.storage import write_index, write_library

    index = json.loads(write_library(gaits, out).read_text())
    index.update(description=description, variant=variant, **extra)
    write_index(out, index)
