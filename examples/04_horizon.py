"""Longer horizons (Table III of the study): N = 10, 30, 50 and 100.

One step of TT-NMPC on 0.05 m up for each horizon. Prints our figures beside the
study's (its error norms are not the same measure: ours are RMS over the step, the
spectral norms of the error matrices beside them) and writes bar charts of the
touchdown and tracking errors per horizon, and a figure of the swing toe's height
error at the reference end t = T (ours and the study's) and of the solve time against N.

    python examples/04_horizon.py [--out DIR] [--horizons N ...]
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from fivelink.limits import DT
from fivelink.study.examples import example_parser
from fivelink.study.tables import STUDY_TABLE_III, format_rows, run_rows, table3_configs
from fivelink.viz.figures import new_figure, plot_table, save_figure


def main(argv: list[str] | None = None) -> int:
    parser = example_parser(__doc__, __file__)
    parser.add_argument(
        "--horizons", type=int, nargs="+", default=None, help="N values (Table III: 10 30 50 100)"
    )
    args = parser.parse_args(argv)

    configs = table3_configs()
    if args.horizons:
        configs = [replace(configs[0], N=n) for n in args.horizons]

    def progress(i, n, row):
        print(f"  {i}/{n}: N = {row['N']}, {row['failure'] or 'ok'}", flush=True)

    rows = run_rows(configs, progress)
    print(format_rows(rows, "table3"))
    path = plot_table(args.out / "04_horizon_table3.png", rows, "table3")
    print(f"wrote {path}")
    print(f"wrote {plot_horizons(args.out / '04_horizon_swing_z_solve_ms.png', rows)}")
    return 0


def plot_horizons(path: Path, rows: list[dict]) -> Path:
    """|swing toe z at T - h| ours vs the study's, and solve times, against N."""
    fig, axes = new_figure(1, 2, size=(11.0, 4.0))
    N = np.array([r["N"] for r in rows])
    h = rows[0]["height"]
    ax = axes[0, 0]
    ax.plot(N, [1e3 * r["step_end_error_m"] for r in rows], "o-", label="ours")
    study = {n: z for n, (_, _, z) in STUDY_TABLE_III.items()}
    n_study = [n for n in N if n in study]
    ax.plot(n_study, [1e3 * abs(study[n] - h) for n in n_study], "s--", label="study")
    for r in rows:
        if r["failure"]:
            xy = (r["N"], 1e3 * r["step_end_error_m"])
            ax.annotate(r["failure"], xy, xytext=(3, 6), textcoords="offset points", fontsize=7)
    ax.set_ylabel(f"|swing toe z(T) - {h:g} m| [mm]")
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    ax.plot(N, [r["solve_ms_median"] for r in rows], "o-", label="median")
    ax.plot(N, [r["solve_ms_p95"] for r in rows], "s--", label="95th percentile")
    ax.axhline(1e3 * DT, color="tab:red", lw=1.0, ls=":", label="sampling period")
    ax.set_ylabel("solve time per sample [ms]")
    ax.legend(fontsize=8)
    for ax in axes[0]:
        ax.set_xlabel("horizon N")
        ax.grid(alpha=0.3)
    fig.suptitle(f"Table III: one step {h:g} m up, horizon N")
    return save_figure(fig, path)


if __name__ == "__main__":
    raise SystemExit(main())
