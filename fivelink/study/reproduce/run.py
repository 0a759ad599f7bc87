"""A run of the study: every section of the plan in order, the report's markdown and
JSON written beside its figures."""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ...fileio import json_default, write_text
from ...gaits.library import default_library
from ...robot.model import default_walker
from ..report import Section
from ..setups import SETUPS, setups
from . import perturbations, regulation, saturation, steps, validation, variants
from .context import FIGURES, FULL, QUICK, Context

__all__ = ["StudyRun", "SECTIONS", "run_study", "write_study", "stderr_log"]


@dataclass
class StudyRun:
    """A run of the study: its sections, in order."""

    setups: list[str]
    plan: str
    sections: list[Section] = field(default_factory=list)
    seconds: float = 0.0

    def markdown(self, command: str) -> str:
        return _header(self, command) + "\n" + "\n".join(s.markdown() for s in self.sections)

    def as_json(self) -> dict:
        return {
            "command": "study",
            "params": {"setups": self.setups, "plan": self.plan},
            "metrics": {
                "seconds": self.seconds,
                "section_seconds": {s.key: s.seconds for s in self.sections},
            },
            "rows": [{"section": s.key, **r} for s in self.sections for r in s.rows],
        }


SECTIONS = (
    "cartpole",
    "table2",
    "step",
    "table3",
    "table4",
    "regulate",
    "robustness",
    "noise",
    "io",
    "low_torque",
    "io_low_torque",
    "natural_swing",
)
"""the report's sections, in order"""
BUILDERS = {
    "cartpole": validation.cartpole,
    "table2": steps.table2,
    "step": steps.step_figures,
    "table3": steps.table3,
    "table4": steps.table4,
    "regulate": regulation.regulation,
    "robustness": perturbations.robustness,
    "noise": perturbations.noise,
    "io": saturation.io,
    "low_torque": variants.low_torque,
    "io_low_torque": saturation.io_low_torque,
    "natural_swing": variants.natural_swing,
}
"""the function that runs and writes each section: Context -> Section, a tuple of
Sections, or None (nothing to report)"""


def run_study(
    out: str | Path,
    which: str = "both",
    quick: bool = False,
    log: Callable[[str], None] | None = None,
    only: tuple | None = None,
) -> StudyRun:
    """Run every experiment of the study in the setups of ``which`` ("study", "ours",
    "both") and write the report, its JSON and its figures into the folder ``out``.
    ``only``: a subset of :data:`SECTIONS` (for tests)."""
    chosen = setups(which)
    plan = QUICK if quick else FULL
    out = Path(out)
    (out / FIGURES).mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()

    def say(text: str) -> None:
        if log:
            log(f"[{time.perf_counter() - t_start:6.0f} s] {text}")

    ctx = Context(chosen, plan, out, say, default_walker(), default_library())
    run = StudyRun([s.name for s in chosen], plan.name)
    for key in SECTIONS:
        if only is not None and key not in only:
            continue
        t0 = time.perf_counter()
        made = BUILDERS[key](ctx)
        made = made if isinstance(made, tuple) else (made,)
        for sec in made:
            if sec is None:
                continue
            sec.seconds = time.perf_counter() - t0
            run.sections.append(sec)
        say(f"{key} done in {time.perf_counter() - t0:.0f} s")
    run.seconds = time.perf_counter() - t_start
    return run


def write_study(run: StudyRun, out: str | Path, command: str) -> tuple[Path, Path]:
    """study.md and study.json of a run, in ``out``."""
    out = Path(out)
    md = write_text(out / "study.md", run.markdown(command))
    js = write_text(out / "study.json", json.dumps(run.as_json(), indent=1, default=json_default))
    return md, js


def _header(run: StudyRun, command: str) -> str:
    lines = [
        "# The study, reproduced",
        "",
        'Every experiment of "Trajectory Tracking Nonlinear Model Predictive Control for '
        'Stair Climbing of a Planar Five Link Walker" (the study; its parameters in '
        "`paper.md` of the reference material), run by",
        "",
        f"    {command}",
        "",
        f"({run.plan} run, {run.seconds / 60:.1f} min on this machine). Each row names its setup:",
        "",
    ]
    for name in run.setups:
        lines.append(f"- **{name}**: {SETUPS[name].description}.")
    lines += [
        "",
        "What neither setup reproduces: the study's gaits (FROST, made without Coriolis "
        "terms and with a reset map that is not impact-consistent; both setups track "
        "our collocation gaits of the full model), its model without Coriolis terms, and "
        "its error norms (matrix 2-norms of a mis-sliced error matrix: we print the "
        "spectral norm of the 7 x T error matrix beside our RMS). The plant is the hybrid "
        "walker of the full model in every row (RK4, 10 substeps, touchdowns located).",
        "",
        "The study's setup from the single commands: `fivelink track|table2|table3|table4|"
        "robustness|noise --solver ipopt --coordinates full --no-contact-constraints "
        "--ground-friction 1e6 --swing-foot-weight 0` (`noise`: `--grounds 1e6` for the "
        "ground), `fivelink regulate --terminal-cost "
        "none --N 10 --solver ipopt --no-contact-constraints --ground-friction 1e6`, "
        "`fivelink compare-io --torque-limit-fraction 0.72 --hard-state-bounds` (with the "
        "same controller flags), `fivelink cartpole --solver ipopt --integrator euler`.",
        "",
        "Figure numbers are the study's: Figs 2-3 cart-pole, 7 stick figure, 8 one step, "
        "9-10 perturbed starts, 11 model mismatch, 12 torque noise, 13-14 the I/O "
        "comparison at the two torque limits.",
        "",
        "| section | wall time [s] |",
        "|---|---|",
    ]
    lines += [f"| {s.title} | {s.seconds:.0f} |" for s in run.sections]
    return "\n".join(lines) + "\n"


def stderr_log(text: str) -> None:
    """Progress lines on stderr."""
    print(text, file=sys.stderr, flush=True)
