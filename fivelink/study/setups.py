"""The two setups every experiment of the study runs in: the study's own choices, and
this package's defaults.

``STUDY``: what the study did, wherever this package can do the same: IPOPT (converged,
in process), all 14 states in the controller, no friction rows on the predicted stance
force, a ground whose toe never slips (:data:`~fivelink.limits.NO_SLIP`), forward Euler
predictions (the walker's controllers always predict with Euler; the cart-pole's too in
this setup), no swing-foot cost, no terminal cost beyond Q_term = Q, hard state bounds,
N = 10 for the walker's R-NMPC (the horizon of Section V). What cannot be reproduced:
the study's gaits (FROST, made without Coriolis terms), its model without Coriolis
terms, and its error norms (matrix 2-norms of a mis-sliced error matrix; the spectral
norm of the 7 x T error matrices is printed beside our RMS).

``OURS``: the package's defaults: the Gauss-Newton real-time iteration (HPIPM,
generated C), the 10 stance coordinates, the friction cone on the predicted stance
force, ground friction 0.6, swing-foot weight 100 for the preview experiment, the
LQR terminal cost for the walker's R-NMPC (N = 40), RK4 predictions for the
cart-pole, soft state bounds when the torques saturate (Section VII).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from .. import limits
from ..checks import one_of
from ..errors import ConfigError
from .track import TrackConfig

__all__ = ["Setup", "STUDY", "OURS", "SETUPS", "setups"]


@dataclass(frozen=True)
class Setup:
    """How every experiment of the study is set up."""

    name: str
    """"study" or "ours" (the report's row label)"""
    description: str
    """one line: what the setup is"""
    track: TrackConfig
    """base of every tracked step (stair, horizon and perturbation set per experiment)"""
    table4_swing_weight: float
    """swing-foot weight of the preview experiment (Table IV)"""
    regulate: dict = field(default_factory=dict)
    """keyword arguments of :func:`fivelink.study.regulate.regulate`"""
    cartpole: dict = field(default_factory=dict)
    """fields of :class:`fivelink.study.cartpole.CartPoleSetting`"""
    io_slack: bool = False
    """soft state bounds of the TT-NMPC when the torques saturate (Section VII)"""
    noise_grounds: tuple[float, ...] = (limits.NO_SLIP,)
    """ground friction coefficients of the torque-noise runs"""

    def tracked(self, **changes) -> TrackConfig:
        """The setup's tracked step with ``changes`` (TrackConfig fields)."""
        return replace(self.track, **changes)


STUDY = Setup(
    name="study",
    description=(
        "the study's choices: IPOPT, 14 states, no friction rows, no-slip ground, "
        "Euler, no swing-foot cost, no terminal cost"
    ),
    track=TrackConfig(
        backend="ipopt",
        coordinates="full",
        contact_constraints=False,
        ground_friction=limits.NO_SLIP,
        swing_foot_weight=0.0,
        terminal_cost=None,
        slack=False,
    ),
    table4_swing_weight=0.0,
    regulate=dict(
        N=10,
        terminal="none",
        backend="ipopt",
        contact_constraints=False,
        ground_friction=limits.NO_SLIP,
    ),
    cartpole=dict(backend="ipopt", integrator="euler"),
    io_slack=False,
    noise_grounds=(limits.NO_SLIP,),
)

OURS = Setup(
    name="ours",
    description=(
        "our defaults: RTI (HPIPM, generated C), 10 stance coordinates, friction cone, "
        "ground mu 0.6, swing-foot cost in Table IV, LQR terminal cost, RK4 cart-pole"
    ),
    track=TrackConfig(),
    table4_swing_weight=100.0,
    regulate=dict(N=40, terminal="lqr"),
    cartpole=dict(),
    io_slack=True,
    noise_grounds=(limits.GROUND_FRICTION, limits.NO_SLIP),
)

SETUPS = {"study": STUDY, "ours": OURS}


def setups(which: str) -> list[Setup]:
    """The setups of ``which``: "study", "ours" or "both" (study first)."""
    one_of(which, "setup", ("study", "ours", "both"), ConfigError)
    return [STUDY, OURS] if which == "both" else [SETUPS[which]]
