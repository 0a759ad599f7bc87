"""Disturbance preview (Section VIII, Table IV and Fig 16 of the study).

The controller first tracks the gait of a wrong ("old") stair height; at
t_d = 0.055 s the correct height becomes known, the reference switches to the correct
gait and the dynamics row at the switch carries the jump of the reference (eq 17).
A cost on the swing toe's position (the study's proposed fix) lands the toe on the
correct tread. Prints Table IV, ours beside the study's; the PNG shows the swing toe
height against time for the four old -> correct pairs, with both stair heights.

    python examples/09_preview.py [--out DIR] [--swing-foot-weight W]
"""

from __future__ import annotations

import numpy as np

from fivelink import Walker
from fivelink.study.examples import example_parser
from fivelink.study.tables import format_rows, table4_configs
from fivelink.study.track import track
from fivelink.viz.figures import new_figure, save_figure


def swing_toe_z(walker: Walker, x: np.ndarray) -> np.ndarray:
    """(n,) [m] swing toe height of every column of x (14, n)."""
    return np.array([float(walker.p_swing(x[:7, k])[1]) for k in range(x.shape[1])])


def main(argv: list[str] | None = None) -> int:
    parser = example_parser(__doc__, __file__)
    parser.add_argument(
        "--swing-foot-weight", type=float, default=100.0, help="0: the study's controller"
    )
    args = parser.parse_args(argv)

    walker = Walker()
    configs = table4_configs(swing_foot_weight=args.swing_foot_weight)
    fig, axes = new_figure(2, 2, size=(12.0, 7.5))
    rows = []
    for ax, cfg in zip(axes.ravel(), configs):
        result = track(cfg, walker=walker)
        row = {"height": cfg.height, "direction": cfg.direction, "N": cfg.N}
        rows.append({**row, "old_height": cfg.preview_from, **result.metrics})
        n = result.pre_impact
        t = result.sim.t[:n]
        ax.plot(t, swing_toe_z(walker, result.sim.x[:, :n]), lw=1.5, label="closed loop")
        k = min(n, result.x_ref.shape[1])
        z_ref = swing_toe_z(walker, result.x_ref[:, :k])
        ax.plot(t[:k], z_ref, "--", lw=1.1, label="reference (old gait, then the correct one)")
        ax.axhline(cfg.height, color="tab:green", lw=1.0, label=f"correct stair {cfg.height:g} m")
        old = f"old stair {cfg.preview_from:g} m"
        ax.axhline(cfg.preview_from, color="tab:red", lw=1.0, ls=":", label=old)
        ax.axvline(cfg.t_d, color="0.5", lw=0.8, ls="-.", label=f"t_d = {cfg.t_d:g} s")
        m = result.metrics
        ending = (
            f"touchdown error {1e3 * m['touchdown_error_m']:.2f} mm, {m['failure'] or 'no fall'}"
        )
        ax.set_title(f"{cfg.preview_from:g} m -> {cfg.height:g} m: {ending}", fontsize=10)
        ax.set_ylabel("swing toe z [m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    print(format_rows(rows, "table4"))
    title = f"disturbance preview with a swing-toe cost (weight {args.swing_foot_weight:g})"
    print(f"wrote {save_figure(fig, args.out / '09_preview_table4.png', title=title)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
