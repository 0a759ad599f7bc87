"""Every experiment of the study, in the study's setup and in ours, written as one report.

:func:`run_study` runs the cart-pole validation (Table I, Figs 2-3), one tracked step
(Figs 7-8), Tables II-IV, the walker's R-NMPC, the perturbed starts (Figs 9-10), the
model mismatch (Fig 11), the torque noise (Fig 12), the I/O comparison at the study's
two torque limits relative to the gait's peak torque (Figs 13-14), the lower-torque
gaits and the natural-swing measurement; it writes ``study.md`` (each table with the
study's numbers beside ours, the setup of each row named, a sentence on what agrees and
what does not), ``study.json`` (every row) and one PNG per figure into a folder.
``quick``: a subset of every experiment that runs in a few minutes.

One module per group of sections: ``validation`` (the cart-pole), ``steps`` (Tables
II-IV, Figs 7-8), ``regulation`` (the walker's R-NMPC), ``perturbations`` (Figs 9-12),
``saturation`` (the I/O comparison), ``variants`` (gaits made with other settings);
``context`` holds the plan and what the sections share, ``run`` the run and its files.
"""

from ..gait_variants import LOW_TORQUE_DIR
from .context import FULL, QUICK, Plan
from .run import SECTIONS, StudyRun, run_study, stderr_log, write_study

__all__ = [
    "Plan",
    "FULL",
    "QUICK",
    "StudyRun",
    "run_study",
    "write_study",
    "stderr_log",
    "SECTIONS",
    "LOW_TORQUE_DIR",
]
