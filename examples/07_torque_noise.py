"""Torque noise (Section VI-C, Fig 12 of the study).

White noise N(0, sigma^2) is added to every applied motor torque, sigma = 0.1 and
0.5 N m, for a few noise seeds; TT-NMPC tracks the 0.05 m up gait. Prints the mean and
standard deviation over the seeds of the tracking errors and of the swing toe's
height error at the reference end, |z(T) - h| (as ``fivelink noise`` does); the PNG
shows the position and velocity error norms against time, mean +- one standard
deviation over the seeds, the noise-free run for comparison.

    python examples/07_torque_noise.py [--out DIR] [--N N] [--seeds K] [--sigmas S ...]
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from fivelink.study.examples import example_parser
from fivelink.study.noise import NOISE_KEYS
from fivelink.study.track import TrackConfig, track
from fivelink.viz.figures import label_error_axes, new_figure, save_figure


def stacked(series: list[np.ndarray]) -> np.ndarray:
    """Runs of different lengths (they touch down at different times) as rows, NaN-padded."""
    out = np.full((len(series), max(s.size for s in series)), np.nan)
    for i, s in enumerate(series):
        out[i, : s.size] = s
    return out


def main(argv: list[str] | None = None) -> int:
    parser = example_parser(__doc__, __file__, horizon=True)
    parser.add_argument("--seeds", type=int, default=3, help="noise seeds per sigma")
    parser.add_argument("--sigmas", type=float, nargs="+", default=[0.1, 0.5], help="[N m]")
    args = parser.parse_args(argv)

    base = TrackConfig(N=args.N)
    fig, axes = new_figure(1, 2, size=(12.0, 4.5))
    t, e_q, e_v = track(base).error_norms()
    axes[0, 0].semilogy(t[1:], e_q[1:], color="k", lw=1.0, label="no noise")
    axes[0, 1].semilogy(t[1:], e_v[1:], color="k", lw=1.0, label="no noise")
    print("| sigma [N m] | seeds | falls | pos rms | vel rms | abs(z(T) - h) [mm] |")
    print("|---|---|---|---|---|---|")
    for sigma, color in zip(args.sigmas, ("tab:blue", "tab:orange", "tab:green", "tab:red")):
        runs = [track(replace(base, torque_noise=sigma, seed=s)) for s in range(args.seeds)]
        m = {key: np.array([r.metrics[key] for r in runs]) for key in NOISE_KEYS}
        causes = [r.metrics["failure"] for r in runs if r.metrics["failure"] is not None]
        falls = f"{len(causes)} ({', '.join(sorted(set(causes)))})" if causes else "0"
        print(
            f"| {sigma:g} | {args.seeds} | {falls} | "
            f"{m['pos_err_rms'].mean():.4f} ± {m['pos_err_rms'].std():.4f} | "
            f"{m['vel_err_rms'].mean():.4f} ± {m['vel_err_rms'].std():.4f} | "
            f"{1e3 * m['step_end_error_m'].mean():.2f} ± {1e3 * m['step_end_error_m'].std():.2f} |"
        )
        norms = [r.error_norms() for r in runs]
        t = max((n[0] for n in norms), key=len)
        for ax, k in ((axes[0, 0], 1), (axes[0, 1], 2)):
            e = stacked([n[k] for n in norms])
            mean, std = np.nanmean(e, axis=0), np.nanstd(e, axis=0)
            ax.semilogy(t[1:], mean[1:], color=color, label=f"sigma = {sigma:g} N m, mean ± std")
            low = np.maximum(mean - std, 0.1 * mean)  # a log axis cannot show <= 0
            ax.fill_between(t[1:], low[1:], (mean + std)[1:], color=color, alpha=0.25, lw=0)
    label_error_axes(axes)
    title = f"TT-NMPC of the 0.05 m up gait with torque noise: mean ± std over {args.seeds} seeds"
    print(f"wrote {save_figure(fig, args.out / '07_torque_noise.png', title=title)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
