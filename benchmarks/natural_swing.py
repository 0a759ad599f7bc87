"""The climb with the natural-swing gait set beside the shipped library: the same
staircases (library rises, known at each step's start), nominal and with the plant's D
scaled 1.1 plus torque noise 0.1 N m, and the figures a climb reports.

    python benchmarks/natural_swing.py --library DIR --json natural_swing.json

DIR: a natural-swing library folder (built when missing, about 10 min:
:func:`fivelink.study.gait_variants.natural_swing_library`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from fivelink.climb import ClimbConfig, climb
from fivelink.fileio import write_text
from fivelink.gaits.library import GaitLibrary, default_library
from fivelink.robot.model import default_walker
from fivelink.study.gait_variants import natural_swing_library

STAIRCASES = {
    "default (6 x +0.10, landing, 4 x -0.05)": (0.10,) * 6 + (0.0,) + (-0.05,) * 4,
    "4 x +0.15, landing, 4 x -0.15": (0.15,) * 4 + (0.0,) + (-0.15,) * 4,
    "3 x +0.20, landing, 3 x -0.20": (0.20,) * 3 + (0.0,) + (-0.20,) * 3,
    "mixed library rises": (0.04, 0.075, -0.06, 0.05, -0.10, 0.20, 0.0, -0.20, 0.06, -0.04),
}
PERTURBED = {"mass_scale": 1.1, "torque_noise": 0.1}
SEEDS = range(5)


def _figures(result) -> dict:
    m, rows, dt = result.metrics, result.rows, result.config.dt
    offsets = [abs(r["landing_offset_m"]) for r in rows]
    return {
        "steps": f"{m['steps_completed']}/{m['steps_planned']}",
        "failure": m["failure"],
        "landing_offset_mm_max": 1e3 * max(offsets) if offsets else None,
        "max_friction_ratio": m["max_friction_ratio"],
        "min_normal_force_N": m["min_normal_force_N"],
        "peak_torque_Nm": float(np.abs(result.u).max()),
        "torque_cost_per_step": float((result.u**2).sum() * dt / max(len(rows), 1)),
        "solve_ms_median": m["solve_ms_median"],
    }


def run(libraries: dict) -> list[dict]:
    rows = []
    for stairs, rises in STAIRCASES.items():
        cases = [("nominal", {}, 0)] + [("D x 1.1, noise 0.1", PERTURBED, s) for s in SEEDS]
        for plant, extra, seed in cases:
            config = ClimbConfig(rises=rises, seed=seed, **extra)
            for name, lib in libraries.items():
                t0 = time.perf_counter()
                row = {"staircase": stairs, "plant": plant, "seed": seed, "library": name}
                row.update(_figures(climb(config, library=lib)), wall_s=time.perf_counter() - t0)
                rows.append(row)
                print(json.dumps(row), flush=True)
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--library", type=Path, required=True, help="natural-swing library folder")
    p.add_argument("--json", type=Path, help="write the rows here")
    args = p.parse_args(argv)
    if not (args.library / "index.json").is_file():
        print(f"building the natural-swing library in {args.library}", file=sys.stderr)
        natural_swing_library(default_walker(), default_library(), args.library, log=print)
    libraries = {"shipped": default_library(), "natural swing": GaitLibrary.load(args.library)}
    rows = run(libraries)
    if args.json:
        write_text(args.json, json.dumps({"rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
