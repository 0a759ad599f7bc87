"""Every physical bound and margin of the package, in one place, SI units.

Three friction cones nest inside the ground's: the gaits are designed with MU_GAIT, the
controller plans with MU_CONTROL, the steps planned during a climb with MU_PLAN; each
gap to GROUND_FRICTION is the closed loop's slip margin against its model's errors.
Why each value is what it is: docs/decisions.md.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "GROUND_FRICTION",
    "NO_SLIP",
    "MU_GAIT",
    "MU_CONTROL",
    "MU_PLAN",
    "NORMAL_FORCE_MIN_GAIT",
    "NORMAL_FORCE_MIN_CONTROL",
    "NORMAL_FORCE_MIN_PLAN",
    "CONE_TORQUE_MARGIN",
    "SWING_FOOT_X_RATIO",
    "DT",
    "U_MAX",
    "X_MAX",
    "RISE_MAX",
    "HEIGHT_TOL",
    "GAIT_TORQUE_MAX",
    "GAIT_PITCH_RANGE",
    "GAIT_KNEE_RANGE",
    "SWING_CLEARANCE",
    "RISER_CLEARANCE",
    "TREAD_CLEARANCE_PLAN",
    "TREAD_LIFT_RUN",
    "EDGE_MARGIN",
    "EDGE_RAMP",
    "LANDING_WINDOW_MAX",
    "TOUCHDOWN_VZ_MAX",
    "IMPULSE_MIN",
    "MAX_TOE_DRIFT",
    "PLANT_MAX_PITCH",
    "PLANT_MIN_NORMAL_FORCE",
    "PENETRATION_TOL",
    "TREAD_TOL",
    "TOE_SPEED_TOL",
    "SOLO12_TORQUE_MAX",
    "SOLO12_GROUND_FRICTION",
    "SOLO12_MU_CONTROL",
    "SOLO12_NORMAL_FORCE_MIN",
    "SOLO12_DT",
    "SOLO12_RECOVERY_TOL",
    "SOLO12_CONTACT_KP",
    "SOLO12_CONTACT_KD",
]

# ----------------------------------------------------------------- ground and contact
GROUND_FRICTION = 0.6
"""friction coefficient of the plant's ground (stance toe and impact impulse)"""
NO_SLIP = 1e6
"""a ground friction coefficient no force reaches: the study's plant, whose toe never slips"""
MU_GAIT = 0.5
"""friction cone the library gaits are designed with (stance force and impact impulse)"""
MU_CONTROL = 0.5
"""friction cone the tracking controller keeps the predicted stance force in"""
MU_PLAN = 0.35
"""friction cone of the steps planned during a climb (from a measured state, a reveal)"""
NORMAL_FORCE_MIN_GAIT = 20.0
"""[N] least stance normal force of the library gaits"""
NORMAL_FORCE_MIN_CONTROL = 10.0
"""[N] least predicted stance normal force of the tracking controller"""
NORMAL_FORCE_MIN_PLAN = 100.0
"""[N] least stance normal force of the steps planned during a climb (a third of the
walker's weight)"""

SWING_FOOT_X_RATIO = 2.0
"""the climb's controller weighs the swing toe's position along the ground this many
times its height. In real-time climbs that hit a riser with every plan in (tuning seed
1, D x 1.1, noise 0.1) the trailing toe, lifting off the tread below, ran 0.1 m ahead
of the plan's toe at the same hip phase and 25 mm above it: it met the riser 1.4 mm
below its top, where the plan's toe keeps 30 mm above it (the plans' riser clearance).
Weighing where it is along the ground holds the toe to the plan's path over the
riser"""

CONE_TORQUE_MARGIN = 0.2
"""[N m] torque error (Euclidean norm over the four motors) under which the climb's
controller keeps its contact rows: twice the torque noise of the advertised envelope
(0.1 N m per motor). The stance force moves by about 120 N per N m of motor torque, so
the plant's ground (MU 0.6) against the controller's cone (MU_CONTROL 0.5) left a
margin of 15 N at a 150 N normal force, 1.3 standard deviations of the noise's effect:
each sample at the cone's edge slipped with a chance of about 10 %"""

# ----------------------------------------------------------------- the study's bounds
DT = 0.005
"""[s] control period (the study's sampling time)"""
U_MAX = 10.0
"""[N m] motor-side torque bound of the controller and the plant (eq 14)"""
X_MAX = np.array([10.0, 2.0, 1.3, 5.3, 2.3, 5.3, 2.3] + [20.0] * 7)
"""(14,) state bounds |x| <= X_MAX of eq 14 [m, rad, m/s, rad/s]"""
X_MAX.flags.writeable = False

# ----------------------------------------------------------------- the gait library
RISE_MAX = 0.20
"""[m] largest |stair rise| the gait library covers (the study's range)"""
HEIGHT_TOL = 1e-9
"""[m] two stair heights closer than this are the same stair"""
GAIT_TORQUE_MAX = 100.0
"""[N m] motor torque bound of the gait NLP (wide: the controller's U_MAX binds)"""
GAIT_PITCH_RANGE = (-0.1, 0.45)
"""[rad] torso pitch of the gaits: upright, some forward lean (> 0)"""
GAIT_KNEE_RANGE = (0.1, 2.0)
"""[rad] both knees of the gaits: no hyperextension, away from the straight leg"""
SWING_CLEARANCE = 0.10
"""[m] swing-toe height above the stance toe at mid-step"""
RISER_CLEARANCE = 0.03
"""[m] height the swing toe keeps above the higher tread over each riser"""
TREAD_CLEARANCE_PLAN = 0.03
"""[m] height a step planned during a climb keeps its swing toe above the tread the
toe lifted off from. Without it the plans' toe skims that tread: of 123 real-time
step plans the lowest 15 came within 8-20 mm of it (the median 30 mm) 0.20-0.34 s
after lift-off, and a heavier plant's sagging swing leg then touched down there (4 of
the 5 "wrong tread" failures of seeds 0-19 at D x 1.1, noise 0.1)"""
TREAD_LIFT_RUN = (0.02, 0.08)
"""[m] where that clearance starts past the lift-off point, and the ramp it takes to
reach its full height (the toe lifts about 30 mm in its first 0.05-0.10 m)"""
EDGE_MARGIN = 0.02
"""[m] how far the gaits' stair bound carries each tread past its edge"""
EDGE_RAMP = 0.02
"""[m] width of the ramp that takes that bound down to the lower tread"""
LANDING_WINDOW_MAX = 0.075
"""[m] largest landing window of a planned step (half the nose setback of 0.15 m, so
that a toe that came down at its end stands 0.075 m past its riser, where the next
step's plan still finds the stair behind it)"""
TOUCHDOWN_VZ_MAX = -0.05
"""[m/s] largest vertical swing-toe velocity at touchdown (it must come down)"""
IMPULSE_MIN = 1.0
"""[N s] least normal impact impulse of a gait"""
MAX_TOE_DRIFT = 1e-3
"""[m] bound on the collocation drift of the pinned stance toe (a safety, inactive)"""

# ----------------------------------------------------------------- plant failures
PLANT_MAX_PITCH = 1.5
"""[rad] largest |torso pitch| before the plant reports a fall"""
PLANT_MIN_NORMAL_FORCE = 0.0
"""[N] the stance normal force must stay above this (else: lift-off)"""
PENETRATION_TOL = 1e-3
"""[m] how far the swing toe may be below its tread before a touchdown is armed"""
TREAD_TOL = 1e-3
"""[m] a touchdown farther than this from the step's tread height is on a wrong tread"""
TOE_SPEED_TOL = 1e-6
"""[m/s] largest speed of the new stance toe right after an impact"""

# ----------------------------------------------------------------- solo12 standing
SOLO12_TORQUE_MAX = 2.7
"""[N m] joint torque bound of solo12's actuators, where the plant saturates the
torque: 0.025 N m/A motors at 12 A through a 9:1 reduction (Grimminger et al., RA-L
2020)"""
SOLO12_GROUND_FRICTION = 0.6
"""friction coefficient of the ground solo12's feet are checked against: a force with
|f_t| > mu f_n (circular cone) would slip"""
SOLO12_MU_CONTROL = 0.5
"""friction cone of the balance controller: the pyramid |f_x|, |f_y| <= mu / sqrt(2)
f_n inscribed in the circular cone of this mu, itself inside the ground's"""
SOLO12_NORMAL_FORCE_MIN = 1.0
"""[N] least normal force the balance controller plans for each foot (standing, each
carries about 6 N of solo12's 24.5 N)"""
SOLO12_DT = 0.01
"""[s] control period of the solo12 balance controller"""
SOLO12_RECOVERY_TOL = 0.01
"""[m] distance of the base from its standing position within which a push counts as
recovered"""
SOLO12_CONTACT_KP = 400.0
"""[1/s^2] Baumgarte stiffness holding the simulated feet at their anchors (a drift
of the integration decays in about 0.1 s)"""
SOLO12_CONTACT_KD = 40.0
"""[1/s] Baumgarte damping of the feet (critical for SOLO12_CONTACT_KP)"""

# ----------------------------------------------------------------- controllers
MAX_HORIZON = 1000
"""longest NMPC horizon [samples] (the NLP and its generated code grow with it)"""
