"""A staircase and how to climb it: the settings of one climb."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

import nmpc

from .. import limits
from ..checks import integer, nonnegative, number, one_of, positive
from ..errors import ConfigError
from ..gaits.problems import LAST_REVEAL_DEADLINE_S, REVEAL_DEADLINE_S, STEP_DEADLINE_S
from ..world.staircase import STEP_LENGTH

__all__ = [
    "ASSUMED_RISE_MIN",
    "ClimbConfig",
    "DEFAULT_RISES",
    "TRANSITIONS",
    "PLANNING",
    "config_params",
]

DEFAULT_RISES = (0.10,) * 6 + (0.0,) + (-0.05,) * 4
"""the main job: 6 steps up of 0.10 m, a landing, 4 steps down of 0.05 m"""
DEFAULT_CANDIDATE_SPACING = 0.1
"""[m] spacing of the candidate rises of a real-time late reveal"""
REVEAL_LANDING_WINDOW = 0.05
"""[m] the late reveals' landing window of a real-time climb. Side by side on held-out
seeds 600-619 x D {0.9, 1.0, 1.1} x noise {0, 0.1}, preview 0.3: 107 -> 114 of 120
climbed (wrong treads 6 -> 1); from the library gaits' states, offline, it makes three
of the four reveals from a step down onto a stair up that are infeasible with a 0.2 s
preview feasible (docs/robustness.md)"""
ASSUMED_RISE_MIN = 0.05
"""[m] a step whose stair is not seen yet is planned onto the previous rise, but no
lower than this, in real time. A swing toe planned for a step down is too low to reach
a stair up revealed late: from the library gaits' states with a 0.2 s preview, IPOPT
proves the reveals from -0.10 m onto +0.10 and +0.15 m infeasible and from -0.05 m onto
+0.15 m too; from +0.05 m every rise in [-0.15, 0.15] m is reachable, at costs of at
most 3.2 (1.9 with a 0.3 s preview; docs/robustness.md)"""
TRANSITIONS = ("blend", "switch")
"""how a previewed rise enters when no late-reveal step can be had"""
PLANNING = ("realtime", "offline")
"""when plans take effect: after their deadline, the plant walking on; or at once, the
plant held while they run"""
MAX_STEPS = 1000
"""most steps of one climb (the work, the run's arrays and its table grow with them)"""
MAX_SAMPLES_PAST = 10_000
"""most samples a step may run past its reference's end"""
REPLAN_MODEL_ERROR_GAIN = 0.2
"""per-sample gain of the model-error estimate of a re-planning offline climb: the plans
start from the walker's own state and land on the planned point, so the estimate's
small drift of the landing point is corrected at every step, and the persistent error
of a plant heavier or lighter than the model is predicted. Off in real time: the
closed loop run ahead for a plan holds the estimate of the moment, and on the nominal
plant its post-impact state then missed the walker's by up to 0.19 (exact without the
estimate; docs/robustness_analysis.md)"""


@dataclass(frozen=True)
class ClimbConfig:
    """A staircase and how to climb it."""

    rises: tuple[float, ...] = DEFAULT_RISES
    """[m] one per step (> 0 up, < 0 down, 0 flat)"""
    tread: float = STEP_LENGTH
    """[m] every tread; the gaits' step length, so every step lands where its gait does"""
    N: int = 20
    """horizon [samples]"""
    dt: float = limits.DT
    """[s] control period"""
    backend: str | None = None
    """NMPC back end (None: the default, Gauss-Newton RTI)"""
    codegen: bool | None = None
    """generated C (None: where it pays)"""
    preview_s: float | None = None
    """[s] each step's rise becomes known this long before its touchdown; None: always"""
    swing_foot_weight: float = 30.0
    """weight of the swing toe against its reference path (stance frame)"""
    swing_foot_x_ratio: float = limits.SWING_FOOT_X_RATIO
    """the swing toe's weight along the ground is this times ``swing_foot_weight`` (its
    height's): a toe ahead of its plan reaches the riser before it is high enough"""
    position_weight: float = 100.0
    """Q = diag(position_weight I_7, velocity_weight I_7)"""
    velocity_weight: float = 1.0
    terminal_cost: str | None = None
    """None: Q_term = Q; "lqr", "tvlqr": see nmpc.TrackingNMPC"""
    cone_torque_margin: float = limits.CONE_TORQUE_MARGIN
    """[N m] the controller's contact rows hold for every torque error of this Euclidean
    norm (:func:`~fivelink.control.stance_nmpc.friction_cone`): a back-off against the
    plant's torque noise; 0: the plain cone"""
    held_torque: bool | None = None
    """the controller keeps the cone also on the new stance toe's force after the
    touchdown, under the torque held through the impact
    (:func:`~fivelink.control.stance_nmpc.touchdown_cone`), as the plans do; None:
    where the steps are re-planned (:attr:`replans`: their touchdowns come from
    wherever the walker is, not from a library step's planned impact)"""
    torque_noise: float = 0.0
    """[N m] sigma of white noise on the applied torques"""
    seed: int = 0
    """seed of the torque noise"""
    mass_scale: float = 1.0
    """the plant's mass matrix is this times the model's"""
    input_scale: float = 1.0
    """the plant's input matrix is this times the model's"""
    phase_indexing: bool = True
    """track the reference sample at the hip's progress, not the clock's"""
    transition_gaits: bool = True
    """at a change of rise, track the transition step T(a -> b) (else blend the gaits)"""
    transition: str = "blend"
    """how a previewed rise enters without a late-reveal step: "blend" or "switch" (eq 17)"""
    failures_in_row: int = 20
    """this many failed solves in a row end the run"""
    start_from: float | None = None
    """[m] start from the first state of this rise's gait (None: the first step's)"""
    extra_samples: int = 100
    """samples past a reference's end (0.5 s) before the run ends with "no touchdown\""""
    replan: bool | None = None
    """plan each step from the walker's own state after the impact; None: with a preview"""
    model_error_gain: float | None = None
    """per-sample gain of the offset-free model-error estimate; 0: off; None:
    REPLAN_MODEL_ERROR_GAIN with re-planning offline, else off"""
    planning: str = "offline"
    """"realtime": plans take effect after their deadline and the plant never waits;
    "offline": the plant is held while a plan runs (the plan is in effect at once)"""
    reveal_deadline_s: float = REVEAL_DEADLINE_S
    """[s] deadline of a late-reveal plan for a candidate rise (real time)"""
    last_reveal_deadline_s: float = LAST_REVEAL_DEADLINE_S
    """[s] deadline of the late-reveal plan made once the rise is known (real time),
    ``reveal_deadline_s`` where it would leave the step no node to plan from"""
    step_deadline_s: float = STEP_DEADLINE_S
    """[s] deadline of a step's plan (real time)"""
    candidate_spacing: float | None = None
    """[m] with a preview: plan the late-reveal step for the rises on a grid of this
    spacing around the walked one (in real time before the rise is known, so the plan
    is ready at the reveal) and interpolate between the two around the true rise; 0:
    plan the true rise itself once known; None: 0.1 in real time, 0 offline"""
    rise_bound: float | None = None
    """[m] the largest |rise| a stair not yet seen may have, as the operator knows the
    staircases (a random staircase's ``rise_max``): the candidate rises end there
    (None: the gait library's range, 0.20 m); without candidates (a spacing of 0) it
    only checks the rises. The candidates nearest the true rise are the ones
    interpolated, and the ends of the range are the hardest plans (most of the
    candidate plans that fail or run late)"""
    reveal_landing_window: float | None = None
    """[m] a late-reveal step may come down this far from its planned landing point,
    either way along the tread (0: on it); the next step is planned from where it
    landed. None: :data:`REVEAL_LANDING_WINDOW` in real time, 0 offline"""
    assumed_rise_min: float | None = None
    """[m] with a preview: until its stair is seen, a step is planned onto the previous
    rise, or onto this one where the previous is lower (never above ``rise_bound``).
    None: :data:`ASSUMED_RISE_MIN` in real time, no floor offline"""
    plan_codegen: bool = False
    """real time: the plans' NLPs call generated C (:attr:`~fivelink.gaits.gait.GaitOptions.
    generated`): each compiled once into the package's cache before the climb (about a
    minute each; a preview climb in real time has 11), then 10-50 % less wall time per
    plan"""
    mass_estimate: bool | None = None
    """real time: estimate the plant's mass-matrix scale online and run the plans'
    predictions and the plans themselves on a model with it where it is below the
    model's (:mod:`~fivelink.climb.mass_estimate`); None: on in real time; refused
    offline (nothing is predicted there)"""

    def check(self) -> None:
        """ConfigError naming the first setting out of its valid range."""
        self._check_staircase()
        self._check_controller()
        self._check_plant()
        if self.preview_s is not None:
            positive(self.preview_s, "preview", "s", ConfigError)
        if self.model_error_gain is not None and not 0 <= number(self.model_error_gain) <= 1:
            raise ConfigError(
                f"model error gain is {self.model_error_gain!r}; it must be a number in [0, 1]"
            )
        one_of(self.transition, "transition", TRANSITIONS, ConfigError)
        one_of(self.planning, "planning", PLANNING, ConfigError)
        if not isinstance(self.plan_codegen, bool):
            raise ConfigError(f"plan_codegen is {self.plan_codegen!r}; valid: True or False")
        if self.held_torque is not None and not isinstance(self.held_torque, bool):
            raise ConfigError(f"held_torque is {self.held_torque!r}; valid: None, True or False")
        if self.plan_codegen and not self.realtime:
            raise ConfigError(
                "plan_codegen is for planning='realtime' (its NLPs are compiled before the "
                "climb); offline the plant waits for the plans, and their NLPs would be "
                "compiled inside the climb"
            )
        positive(self.reveal_deadline_s, "reveal_deadline_s", "s", ConfigError)
        positive(self.last_reveal_deadline_s, "last_reveal_deadline_s", "s", ConfigError)
        window = self.reveal_landing_window
        if window is not None and not 0 <= number(window) <= limits.LANDING_WINDOW_MAX:
            raise ConfigError(
                f"reveal_landing_window is {self.reveal_landing_window!r}; valid: "
                f"[0, {limits.LANDING_WINDOW_MAX:g}] m"
            )
        positive(self.step_deadline_s, "step_deadline_s", "s", ConfigError)
        floor = self.assumed_rise_min
        if floor is not None and not abs(number(floor)) <= limits.RISE_MAX:
            raise ConfigError(
                f"assumed_rise_min is {floor!r}; valid: a rise in "
                f"[{-limits.RISE_MAX:+.2f}, {limits.RISE_MAX:+.2f}] m"
            )
        if self.candidate_spacing is not None:
            nonnegative(self.candidate_spacing, "candidate_spacing", "m", ConfigError)
        self._check_rise_bound()
        if self.mass_estimate and not self.realtime:
            raise ConfigError(
                "mass_estimate is for planning='realtime' (its predictions); offline plans "
                "start from the measured state"
            )
        integer(self.failures_in_row, "failures_in_row", 1, error=ConfigError)
        integer(self.extra_samples, "extra_samples", 0, MAX_SAMPLES_PAST, ConfigError)

    def _check_staircase(self) -> None:
        if isinstance(self.rises, (str, bytes)) or np.ndim(self.rises) != 1:
            raise ConfigError(f"rises is {self.rises!r}; it must be a sequence of signed rises [m]")
        if len(self.rises) == 0:
            raise ConfigError("a staircase needs at least one step")
        if len(self.rises) > MAX_STEPS:
            raise ConfigError(f"{len(self.rises)} steps; a climb takes at most {MAX_STEPS}")
        bound = limits.RISE_MAX + limits.HEIGHT_TOL
        rises = [self.rises] if self.start_from is None else [self.rises, [self.start_from]]
        bad = [r for group in rises for r in group if not abs(number(r)) <= bound]
        if bad:
            raise ConfigError(
                f"rises {bad} are outside the gait library's range "
                f"[{-limits.RISE_MAX:+.2f}, {limits.RISE_MAX:+.2f}] m"
            )
        positive(self.tread, "tread", "m", ConfigError)

    def _check_rise_bound(self) -> None:
        if self.rise_bound is None:
            return
        bound = number(self.rise_bound)
        if not 0 < bound <= limits.RISE_MAX:
            raise ConfigError(
                f"rise_bound is {self.rise_bound!r}; valid: (0, {limits.RISE_MAX:g}] m"
            )
        beyond = [r for r in self.rises if abs(r) > bound + limits.HEIGHT_TOL]
        if beyond:
            raise ConfigError(f"rises {beyond} exceed rise_bound {bound:g} m")

    def _check_controller(self) -> None:
        integer(self.N, "horizon N", 1, limits.MAX_HORIZON, ConfigError)
        positive(self.dt, "dt", "s", ConfigError)
        if self.backend is not None:
            one_of(self.backend, "backend", nmpc.BACKENDS, ConfigError)
        one_of(self.terminal_cost, "terminal_cost", (None, "lqr", "tvlqr"), ConfigError)
        for name in ("swing_foot_weight", "position_weight", "velocity_weight"):
            nonnegative(getattr(self, name), name, "1", ConfigError)
        nonnegative(self.cone_torque_margin, "cone_torque_margin", "N m", ConfigError)
        nonnegative(self.swing_foot_x_ratio, "swing_foot_x_ratio", "1", ConfigError)

    def _check_plant(self) -> None:
        nonnegative(self.torque_noise, "torque noise sigma", "N m", ConfigError)
        integer(self.seed, "seed", 0, error=ConfigError)
        positive(self.mass_scale, "mass_scale", "1", ConfigError)
        positive(self.input_scale, "input_scale", "1", ConfigError)

    @property
    def realtime(self) -> bool:
        """Whether plans run against deadlines while the plant walks on."""
        return self.planning == "realtime"

    @property
    def spacing(self) -> float:
        """[m] the candidate rises' spacing in effect (0: none)."""
        if self.candidate_spacing is None:
            return DEFAULT_CANDIDATE_SPACING if self.realtime else 0.0
        return float(self.candidate_spacing)

    @property
    def landing_window(self) -> float:
        """[m] the late reveals' landing window in effect (0: none)."""
        if self.reveal_landing_window is None:
            return REVEAL_LANDING_WINDOW if self.realtime else 0.0
        return float(self.reveal_landing_window)

    def assumed_rise(self, previous: float) -> float:
        """[m] the rise a step whose stair is not seen yet is planned onto, after a step
        of rise `previous`: the previous one, raised to :attr:`assumed_rise_min` (in
        effect) and capped at ``rise_bound``."""
        floor = self.assumed_rise_min
        if floor is None:
            floor = ASSUMED_RISE_MIN if self.realtime else -np.inf
        assumed = max(float(previous), float(floor))
        if self.rise_bound is not None:  # the previous rise is within it
            assumed = min(assumed, float(self.rise_bound))
        return assumed

    @property
    def estimates_mass(self) -> bool:
        """Whether the predictions run on the estimated mass-matrix scale."""
        return self.realtime if self.mass_estimate is None else bool(self.mass_estimate)

    @property
    def error_gain(self) -> float:
        """The model-error estimate's gain in effect (0: off)."""
        if self.model_error_gain is None:
            return REPLAN_MODEL_ERROR_GAIN if self.replans and not self.realtime else 0.0
        return float(self.model_error_gain)

    @property
    def replans(self) -> bool:
        """Whether each step is planned from the walker's own state after the impact."""
        return self.preview_s is not None if self.replan is None else self.replan

    @property
    def holds_torque(self) -> bool:
        """Whether the controller keeps the cone after the touchdown (``held_torque``)."""
        return self.replans if self.held_torque is None else self.held_torque

    def known_at_start(self, duration: float) -> bool:
        """Whether a step's rise is known when it starts (a preview at least as long as
        the step, `duration` [s])."""
        return self.preview_s is None or self.preview_s >= duration - 1e-9


def config_params(config: ClimbConfig) -> dict:
    """The JSON ``params`` of a climb."""
    d = asdict(config)
    d["rises"] = list(config.rises)
    d["backend"] = d["backend"] or nmpc.DEFAULT_BACKEND
    return d
