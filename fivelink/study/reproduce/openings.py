"""The opening of each section of the report: its title and the paragraph that says what
the section runs, how to read its table and what the study found. The fields in braces
are filled from the run (:func:`open_section`)."""

from __future__ import annotations

from ..report import Section

__all__ = ["OPENINGS", "open_section"]

OPENINGS = {
    "cartpole": (
        "Cart-pole validation (Section III, Table I, Figs 2-3)",
        "R-NMPC drives the cart-pole of Table I from x0 to its set point (Fig 2); TT-NMPC then "
        "tracks that closed loop from a start 10 cm and 0.05 rad off (Fig 3). The study: both "
        "examples stabilize, dx, dtheta and u saturate on the way, and the tracking follows "
        "the references.",
    ),
    "table2": (
        "Table II: one step on every stair (Section V)",
        "One step of TT-NMPC (N = 10, dt = 5 ms, Q = Q_term = I, R = I, the bounds of eq 14) "
        "from the gait's first state on a one-step staircase of its rise. Ours: the RMS over "
        "the step of the per-sample 2-norm of the position (velocity) error, and the spectral "
        "norm of the 7 x T error matrix (the closest to the study's matrix 2-norm, whose "
        "slicing mixed rows and columns); *swing z at T*: the swing toe's height at the "
        "reference's end (the study's column); *touchdown err*: |toe z - stair height| at the "
        "touchdown, located in time. Rows *the study* give its figures.",
    ),
    "step": (
        "One tracked step (Figs 7-8)",
        "The 0.05 m up step of Table II (`fivelink track --filmstrip PNG --plot PNG`).",
    ),
    "table3": (
        "Table III: the horizon (0.05 m up)",
        "The step of Table II on 0.05 m up with N = {horizons}.",
    ),
    "table4": (
        "Table IV: disturbance preview (Section VIII)",
        "The old gait is tracked until t_d = 0.055 s, then the correct one, with the preview "
        "of eq 17 on the dynamics row at t_d. The study's setup has no swing-foot cost (its "
        "failure: the foot misses the stair by 3-95 mm); ours adds the swing-foot cost (the "
        "study's proposed fix) with the weight in the table. The errors are against the "
        "switched reference, which jumps at t_d by the difference of the two gaits: the walker "
        "cannot be on it at once, hence their size.",
    ),
    "regulate": (
        "R-NMPC of the walker (Section V-C)",
        "R-NMPC (eq 3) to a static pose of the 0.05 m up gait (the pose nearest mid-stance "
        "moved onto a static equilibrium), every actuated joint 0.02 rad off at the start, "
        "{seconds:g} s. The study: it failed to reach and hold the set point. Each setup runs "
        "with and without the LQR terminal cost, to show which choice decides.",
    ),
    "perturbed": (
        "Perturbed initial condition (Section VI-A, Figs 9-10)",
        "The 0.05 m up step started from the first state of the 0.04 m and of the 0.06 m gait. "
        "The study tracked the 0.05 m gait and found the error bounded but not converging. "
        "*ratio*: the error to the gait's touchdown state at the located touchdown over the "
        "initial error (2-norm of the 14 states). The rows *transition* (ours) track the "
        "transition step from the start gait onto the 0.05 m gait instead, with Q = diag(100 "
        "I, 30 I).",
    ),
    "mismatch": (
        "Model mismatch (Section VI-B, Fig 11)",
        "The plant's mass matrix D or input matrix B scaled by 0.9 or 1.1; the controller "
        "keeps the nominal model. The paper reports no numbers for this experiment.",
    ),
    "noise": (
        "Torque noise (Section VI-C, Fig 12)",
        "White noise N(0, sigma^2) on every applied torque, sigma = {sigmas} N m, seeds "
        "0-{last_seed}, on the setup's grounds (no slip: the study's; mu 0.6: ours). *friction "
        "needed*: max |lam_x| / lam_z of the stance force. The paper reports no numbers.",
    ),
    "io": (
        "TT-NMPC against I/O linearization, torques saturated (Section VII, Figs 13-14)",
        "Both controllers track the 0.05 m up gait with the torques saturated. The study "
        "saturated at ±0.45 and ±0.35 N m, 94 % and 72 % of its gaits' peak (0.47-0.49 N m); "
        "our gait's reference peaks at {peak:.3f} N m, so the study's regime is the same "
        "fractions of it (`fivelink compare-io --torque-limit-fraction F`); the study's "
        "absolute limits follow (`--torque-limit`). The I/O controller: outputs the four "
        "actuated joints, Kp = 100, Kd = 20. The study's setup runs the NMPC with hard state "
        "bounds (as the study did), ours with soft ones (its proposed slack variables). "
        "*failed solves*: solves that returned no solution (the controller then applies its "
        "last plan); *state bound viol*: largest excursion of the states beyond eq 14's "
        "bounds. The study: at 94 % both track (errors ~1e-3); at 72 % the TT-NMPC finds no "
        "solution that respects the state bounds and the I/O controller violates them.",
    ),
    "low_torque": (
        "Lower-torque gaits (for Section VII)",
        "Our 0.05 m up gait peaks at 1.34 N m where the study's FROST gaits peak at 0.47 (they "
        "leave out the Coriolis terms and use a reset map that is not impact-consistent, so "
        "they are not gaits of our model). Each row solves the 0.05 m up gait with other "
        "settings, from the library's gait: the free optimum's cost (integral of ||u||^2 [N^2 "
        "m^2 s]) and peak torque, then the gait under each torque bound of the ladder (1.2 ... "
        "0.40 N m, each from the previous solution) until IPOPT reports it infeasible: the "
        "lowest bound met and the cost there. A gait fits the study's regime when its peak is "
        "at most 0.48 N m (0.45 N m is then 94 % of it).",
    ),
    "io_low_torque": (
        "Section VII at the study's absolute limits, lower-torque gait",
        "The 0.05 m up gait of the alternative set ({duration:g} s step, reference peak "
        "{peak:.3f} N m) with the study's own limits ±0.45 and ±0.35 N m ({first_share:.0f} % "
        "and {second_share:.0f} % of its peak).",
    ),
    "natural_swing": (
        "Natural swing: the swing toe at most {bound:g} m over the higher tread",
        "A measurement, not adopted: each library gait solved again (from itself) with the "
        "swing toe at most {bound:g} m above the highest tread at every node and midpoint "
        "(`fivelink.study.gait_variants.SwingBoundProblem`), then tracked in our setup (N = "
        "10). Before: the shipped gait; after: the bounded one. Cost: integral of ||u||^2 [N^2 "
        "m^2 s]; swing: the toe's largest height over the highest tread.",
    ),
}
"""section key -> (title, opening paragraph), each a ``str.format`` template"""


def open_section(key: str, **fields) -> Section:
    """The section ``key`` with its title and opening paragraph, ``fields`` filled in."""
    title, intro = OPENINGS[key]
    sec = Section(key, title.format(**fields))
    sec.add(intro.format(**fields))
    return sec
