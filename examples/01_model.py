"""The two models of the study: the five-link walker (RABBIT) and the cart-pole.

Loads both shipped URDFs, prints the link masses, the mass matrix D(q) at a
single-stance pose, the toe positions, one evaluation of the stance-constrained
dynamics f(x, u) with the ground force, and the cart-pole's D at the upright
position; draws the walker at that pose (a stick figure, PNG).

    python examples/01_model.py [--out DIR]
"""

from __future__ import annotations

import numpy as np

from fivelink import CartPole, Walker
from fivelink.study.examples import example_parser
from fivelink.viz.figures import plot_filmstrip
from fivelink.world import Staircase

# A single-stance pose, the first state of the 0.05 m gait (rounded):
# [x, z, pitch, q1_right, q2_right, q1_left, q2_left] [m, m, rad x 5], right leg in stance.
POSE = np.array([-0.4423, 0.6366, 0.1178, 2.1660, 0.5013, 3.0865, 0.7103])


def _vector(values, names, unit: str) -> str:
    values = np.array(values, dtype=float).ravel()
    return ", ".join(f"{n} {v:+.4f}" for n, v in zip(names, values)) + f" [{unit}]"


def main(argv: list[str] | None = None) -> int:
    parser = example_parser(__doc__, __file__)
    args = parser.parse_args(argv)

    walker = Walker()
    print(f"Walker ({walker.urdf_path.name}), total mass {walker.total_mass:.2f} kg")
    for link, mass in walker.masses().items():
        print(f"  {link:<12} {mass:6.2f} kg")
    print(f"  q = [{', '.join(walker.q_names)}]")
    print(f"  u = [{', '.join(walker.input_names)}] (motor side, gear ratio 50)")

    D = np.array(walker.D(POSE))
    np.set_printoptions(precision=3, suppress=True, linewidth=110)
    print(f"\nD(q) at q = {POSE} (7 x 7, reflected rotor inertia on the actuated joints):")
    print(D)
    eig = np.linalg.eigvalsh(D)
    print(f"  symmetric: {np.allclose(D, D.T)}, eigenvalues {eig.min():.3f} ... {eig.max():.3f}")

    print(f"\nstance toe ({walker.stance_frame}): " + _vector(walker.p_stance(POSE), "xz", "m"))
    print(f"swing toe  ({walker.swing_frame}): " + _vector(walker.p_swing(POSE), "xz", "m"))

    x, u = np.concatenate([POSE, np.zeros(7)]), np.zeros(4)
    dx = np.array(walker.f(x, u)).ravel()
    print("\nf(x, u) at rest, zero torque (stance toe pinned): accelerations")
    print("  " + _vector(dx[7:], walker.q_names, "m/s^2, rad/s^2"))
    print("  ground force on the stance toe: " + _vector(walker.grf(x, u), "xz", "N"))

    cp = CartPole()
    print(f"\nCartPole ({cp.urdf_path.name}): ", end="")
    print(", ".join(f"{k} {v:g} kg" for k, v in cp.masses().items()), end="")
    print(f", pole length l = {cp.pole_length:g} m")
    q_up = np.array([0.0, np.pi])
    print(f"  D(q) upright (theta = pi):\n{np.array(cp.D(q_up))}")
    dx = np.array(cp.f(np.array([0.0, np.pi + 0.1, 0.0, 0.0]), [1.0])).ravel()
    print("  f at theta = pi + 0.1, force 1 N: " + _vector(dx[2:], cp.q_names, "m/s^2, rad/s^2"))

    png = plot_filmstrip(
        walker,
        [0.0],
        POSE[:, None],
        Staircase.from_rises([0.05]).boxes(),
        args.out / "01_model_pose.png",
        n_frames=1,
        title="0.05 m up gait, start pose (right leg in stance)",
    )
    print(f"\nwrote {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
