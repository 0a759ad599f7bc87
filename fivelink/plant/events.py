"""What the hybrid plant reports: touchdowns, failures, and the thresholds of its checks."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import limits
from ..checks import finite, positive

__all__ = ["FAILURE_CAUSES", "FailureLimits", "Failure", "Touchdown"]

FAILURE_CAUSES = (
    "torso pitch",
    "stance toe lift-off",
    "stance toe slip",
    "swing toe hit riser",
    "swing toe in stair",
    "wrong tread",
    "trailing toe not lifting",
    "impulse not compressive",
    "impact slip",
    "new stance toe moving",
    "state not finite",
    "input not finite",
)
"""Every :attr:`Failure.cause` the plant reports."""


@dataclass(frozen=True)
class FailureLimits:
    """Thresholds of the failure checks of a :class:`HybridPlant`."""

    max_pitch: float = limits.PLANT_MAX_PITCH
    """[rad] largest |torso pitch| (86 degrees, the torso nearly horizontal)"""
    min_normal_force: float = limits.PLANT_MIN_NORMAL_FORCE
    """[N] the stance normal force must stay above this"""
    friction: float = limits.GROUND_FRICTION
    """friction coefficient mu: |lam_x| <= mu lam_z, also for the impact impulse"""
    penetration_tol: float = limits.PENETRATION_TOL
    """[m] how far the swing toe may be below its tread before a touchdown is armed"""
    arm_rise: float = 5e-3
    """[m] rise of the swing toe above its start that arms the touchdown"""
    arm_time: float = 0.1
    """[s] stance time that arms the touchdown"""
    tread_tol: float = limits.TREAD_TOL
    """[m] a touchdown on a surface farther than this from the step's tread height is
    on the wrong tread"""
    toe_speed_tol: float = limits.TOE_SPEED_TOL
    """[m/s] largest speed of the new stance toe right after an impact"""

    def __post_init__(self) -> None:
        for name, unit in (
            ("max_pitch", "rad"),
            ("friction", "1"),
            ("penetration_tol", "m"),
            ("arm_rise", "m"),
            ("arm_time", "s"),
            ("tread_tol", "m"),
            ("toe_speed_tol", "m/s"),
        ):
            object.__setattr__(self, name, positive(getattr(self, name), name, unit))
        object.__setattr__(
            self, "min_normal_force", finite(self.min_normal_force, "min_normal_force", "N")
        )


@dataclass(frozen=True)
class Failure:
    """Why and when a :class:`HybridPlant` stopped."""

    cause: str
    """one of :data:`FAILURE_CAUSES`"""
    time: float
    """[s] plant time of the failure (to a substep, or the event time for impacts)"""
    detail: str
    """the offending values, in words"""
    state: np.ndarray = field(repr=False)
    """(14,) the state the plant stays at"""


@dataclass(frozen=True)
class Touchdown:
    """One impact of the swing toe on a tread."""

    time: float
    """[s] located touchdown time"""
    step: int
    """index of the staircase step the toe was meant to land on"""
    x_minus: np.ndarray
    """(14,) state just before the impact (world frame, old labels)"""
    x_plus: np.ndarray
    """(14,) state just after the impact, relabelled (the new stance leg is "right")"""
    impulse: np.ndarray
    """(2,) [N s] impulse on the touchdown toe (x, z)"""
    v_trailing: np.ndarray
    """(2,) [m/s] velocity of the old stance toe right after the impact"""
    toe: np.ndarray
    """(2,) [m] world position of the touchdown toe, the new stance toe"""
    toe_velocity: np.ndarray
    """(2,) [m/s] velocity of the swing toe just before the impact"""
    target_z: float
    """[m] tread height of step ``step``"""
    surface_z: float
    """[m] surface height under the toe (target_z unless on the wrong tread)"""
    touchdown_error_m: float
    """[m] |toe z - target_z|"""
    landing_offset_m: float
    """[m] toe x minus the x of step ``step``'s landing point"""
    guard_m: float
    """[m] toe z - surface_z at the located time (the event location's residual)"""
    new_stance_toe_speed: float
    """[m/s] |J(q+) dq+|, the new stance toe's speed after the impact (0 in theory)"""
    stance_duration: float
    """[s] length of the stance that ended"""
    min_normal_force_N: float
    """[N] smallest stance normal force over that stance"""
    max_friction_ratio: float
    """largest |lam_x| / lam_z over that stance"""
    stance_is_right_physical: bool
    """whether the new stance leg is the physical right leg"""
