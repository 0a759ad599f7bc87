"""The cart-pole validation of the study (Section III, Table I, Figs 2-3).

R-NMPC drives the cart-pole from x0 to a set point; TT-NMPC then tracks that
closed-loop trajectory from a perturbed initial state, with the same parameters.

The controller predicts with RK4 (one step per 5 ms sample) by default, not the
study's forward Euler: the plant is integrated accurately (RK4, 10 substeps), and with
Euler predictions the closed loop leaves the velocity bounds by 2.4e-4 rad/s where the
controller believes it sits on them; RK4 predictions make the bounds hold on the true
plant (violation below 1e-6). ``integrator="euler"`` reproduces the study's choice.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import nmpc

from .. import limits
from ..checks import integer, one_of, positive
from ..errors import ConfigError
from ..fileio import codegen_options
from ..robot.model import CartPole

__all__ = [
    "TABLE_I",
    "EXAMPLES",
    "PERTURBATION",
    "CartPoleSetting",
    "CartPoleRun",
    "regulator",
    "plant",
    "regulate",
    "track",
    "plot_run",
]

TABLE_I = {
    "dt": limits.DT,  # [s]
    "N": 200,
    "Q": np.diag([10.0, 1.0, 0.01, 0.01]),
    "R": np.array([[0.1]]),
    "x_min": np.array([-np.inf, 3 * np.pi / 4, -2.0, -0.5]),
    "x_max": np.array([np.inf, 5 * np.pi / 4, 2.0, 0.5]),
    "u_min": np.array([-10.0]),  # [N]
    "u_max": np.array([10.0]),
}
EXAMPLES = {
    1: {"x0": np.array([0.0, np.pi, 0.0, 0.0]), "x_set": np.array([2.0, np.pi, 0.0, 0.0])},
    2: {
        "x0": np.array([0.5, np.pi + 0.4, 0.2, -0.1]),
        "x_set": np.array([0.0, np.pi, 0.0, 0.0]),
    },
}
# Perturbation of the tracking runs' initial state: 10 cm of cart, 0.05 rad of pole (towards
# upright: example 2 starts on the dtheta bound, leaning away would be infeasible).
PERTURBATION = np.array([0.1, -0.05, 0.0, 0.0])
MAX_DURATION = 3600.0
"""[s] longest simulated run"""
SATURATION_TOL = 1e-3  # a signal within this of its bound counts as saturated


@dataclass(frozen=True)
class CartPoleSetting:
    """How a cart-pole run is set up (Table I's by default)."""

    example: int = 1
    """1 or 2 (Table I)"""
    duration: float = 10.0
    """[s] simulated time of the regulation (tracking runs as long as its reference)"""
    backend: str | None = None
    """NMPC back end (None: the default)"""
    codegen: bool | None = None
    """generated C (None: where it pays)"""
    integrator: str = "rk4"
    """the controller's discretization: "rk4", or "euler" (the study's)"""
    N: int = 200
    """horizon (Table I: 200)"""
    solver_options: dict | None = None
    """options of the back end (see nmpc.solvers)"""

    def __post_init__(self) -> None:
        one_of(self.example, "example", tuple(EXAMPLES), ConfigError)
        positive(self.duration, "duration", "s", ConfigError)
        dt = TABLE_I["dt"]
        if not dt <= self.duration <= MAX_DURATION:
            raise ConfigError(
                f"duration is {self.duration} s; valid: one sample ({dt:g} s) to {MAX_DURATION:g} s"
            )
        one_of(self.integrator, "integrator", nmpc.ocp.INTEGRATORS, ConfigError)
        integer(self.N, "horizon N", 1, 1000, ConfigError)
        if self.backend is not None:
            one_of(self.backend, "backend", nmpc.BACKENDS, ConfigError)

    def controller_options(self) -> dict:
        """The options of the controller of Table I with this setting."""
        p = TABLE_I
        return dict(
            Q_term=p["Q"],
            x_min=p["x_min"],
            x_max=p["x_max"],
            u_min=p["u_min"],
            u_max=p["u_max"],
            backend=self.backend or nmpc.DEFAULT_BACKEND,
            codegen=self.codegen,
            integrator=self.integrator,
            N=self.N,
            solver_options=self.solver_options,
            codegen_options=codegen_options(),
        )


TABLE_I_SETTING = CartPoleSetting()


@dataclass
class CartPoleRun:
    """One closed-loop cart-pole run."""

    mode: str  # "regulate" or "track"
    example: int
    sim: nmpc.SimulationResult
    x_ref: np.ndarray  # (4, T+1) reference (set point repeated for regulation)
    u_ref: np.ndarray  # (1, T)
    metrics: dict = field(default_factory=dict)
    generated: bool = False


def regulator(setting: CartPoleSetting = TABLE_I_SETTING) -> nmpc.RegulatorNMPC:
    """The R-NMPC of Table I for the setting's example, with its set point."""
    ex = _example(setting.example)
    p = TABLE_I
    return nmpc.RegulatorNMPC(
        CartPole().f,
        4,
        1,
        p["dt"],
        Q=p["Q"],
        R=p["R"],
        x_set=ex["x_set"],
        u_set=[0.0],
        **setting.controller_options(),
    )


def plant() -> nmpc.Plant:
    """The true cart-pole: RK4 with 10 substeps per period, the force saturated."""
    p = TABLE_I
    return nmpc.Plant(CartPole().f, p["dt"], substeps=10, u_min=p["u_min"], u_max=p["u_max"])


def _metrics(run: CartPoleRun) -> dict:
    p = TABLE_I
    m = nmpc.tracking_metrics(
        run.sim,
        run.x_ref,
        {"pos": slice(0, 2), "vel": slice(2, 4)},
        (p["x_min"], p["x_max"]),
        (p["u_min"], p["u_max"]),
    ).as_dict()
    x, u = run.sim.x, run.sim.u
    saturated = []
    for i, name in ((2, "dx"), (3, "dtheta")):
        if np.max(np.abs(x[i])) >= p["x_max"][i] - SATURATION_TOL:
            saturated.append(name)
    if np.max(np.abs(u)) >= p["u_max"][0] - SATURATION_TOL:
        saturated.append("force")
    m["saturated"] = saturated
    m["initial_error"] = float(np.linalg.norm(x[:, 0] - run.x_ref[:, 0]))
    return m


def regulate(setting: CartPoleSetting = TABLE_I_SETTING, progress: bool = False) -> CartPoleRun:
    """R-NMPC (eq 3) of an example of Table I for ``setting.duration`` seconds."""
    ex = _example(setting.example)
    ctl = regulator(setting)
    steps = int(round(setting.duration / TABLE_I["dt"]))
    sim = nmpc.simulate(ctl, plant(), ex["x0"], steps, progress=progress)
    x_ref = np.repeat(ex["x_set"][:, None], sim.x.shape[1], axis=1)
    u_ref = np.zeros((1, sim.u.shape[1]))
    run = CartPoleRun("regulate", setting.example, sim, x_ref, u_ref, generated=ctl.generated)
    run.metrics = _metrics(run)
    return run


def track(
    setting: CartPoleSetting = TABLE_I_SETTING,
    reference: CartPoleRun | None = None,
    perturbation=PERTURBATION,
    progress: bool = False,
) -> CartPoleRun:
    """TT-NMPC of the R-NMPC closed loop of an example (``reference``, None: run it),
    from a start perturbed by ``perturbation`` (4,)."""
    if reference is None:
        reference = regulate(setting, progress)
    p = TABLE_I
    x_ref, u_ref = reference.sim.x, reference.sim.u
    ctl = nmpc.TrackingNMPC(
        CartPole().f,
        4,
        1,
        p["dt"],
        Q=p["Q"],
        R=p["R"],
        x_ref=x_ref,
        u_ref=u_ref,
        **setting.controller_options(),
    )
    x0 = x_ref[:, 0] + np.asarray(perturbation, float)
    sim = nmpc.simulate(ctl, plant(), x0, u_ref.shape[1], progress=progress)
    run = CartPoleRun("track", setting.example, sim, x_ref, u_ref, generated=ctl.generated)
    run.metrics = _metrics(run)
    return run


def _example(example: int) -> dict:
    if example not in EXAMPLES:
        raise ConfigError(f"unknown cart-pole example {example}; valid: 1, 2")
    return EXAMPLES[example]


def plot_run(run: CartPoleRun, path) -> None:
    """Fig 2 (regulation) or Fig 3 (tracking) of the study."""
    from ..viz.figures import plot_states_inputs

    cp = CartPole()
    p = TABLE_I
    label = "set point" if run.mode == "regulate" else "reference"
    plot_states_inputs(
        path,
        run.sim.t,
        run.sim.x,
        run.sim.u,
        ["x [m]", "theta [rad]", "dx [m/s]", "dtheta [rad/s]"],
        [f"{cp.input_names[0]} [N]"],
        x_ref=run.x_ref,
        u_ref=run.u_ref if run.mode == "track" else None,
        x_bounds=(p["x_min"], p["x_max"]),
        u_bounds=(p["u_min"], p["u_max"]),
        title=f"cart-pole {'R' if run.mode == 'regulate' else 'TT'}-NMPC, example {run.example}",
        reference_label=label,
    )
