"""The ``fivelink`` command."""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from .errors import FiveLinkError

__all__ = ["main", "write_json"]

# A nominal single-stance pose: the first state of the FROST 0.05 m gait, rounded.
NOMINAL_Q = np.array([-0.4423, 0.6366, 0.1178, 2.1660, 0.5013, 3.0865, 0.7103])


def write_json(path: str | Path, command: str, params: dict, metrics: dict, rows=None) -> None:
    """Write the stable JSON result object atomically (temporary name, then rename)."""
    doc = {"command": command, "params": params, "metrics": metrics, "rows": rows or []}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(doc, fh, indent=2, default=_json_default)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


# ------------------------------------------------------------------------- commands
def cmd_info(args: argparse.Namespace) -> int:
    from .model import CartPole, Walker

    walker = Walker() if args.urdf is None else Walker.from_urdf(args.urdf)
    print(f"Walker: {walker.pin_model.name}  ({walker.urdf_path})")
    print("  link            mass [kg]")
    for link, mass in walker.masses().items():
        print(f"  {link:<15} {mass:8.2f}")
    print(f"  total mass      {walker.total_mass:8.2f}")
    print(f"  q  = [{', '.join(walker.q_names)}]   (nq = nv = {walker.nv})")
    print(f"  u  = [{', '.join(walker.input_names)}]   gear ratio {walker.gear_ratio[0]:g}")
    print(f"  reflected rotor inertia on each actuated joint: {walker.armature[3]:.3f} kg m^2")
    q = NOMINAL_Q
    p_st = np.array(walker.p_stance(q)).ravel()
    p_sw = np.array(walker.p_swing(q)).ravel()
    print(f"  nominal pose q = {np.array2string(q, precision=4)}")
    print(f"    stance toe ({walker.stance_frame}) at x = {p_st[0]:+.4f} m, z = {p_st[1]:+.4f} m")
    print(f"    swing toe  ({walker.swing_frame}) at x = {p_sw[0]:+.4f} m, z = {p_sw[1]:+.4f} m")
    counts = walker.node_counts()
    print("  SX instructions: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    cp = CartPole()
    print(f"CartPole: {cp.pin_model.name}  ({cp.urdf_path})")
    print("  " + ", ".join(f"{k} {v:g} kg" for k, v in cp.masses().items()))
    print(f"  pole length l = {cp.pole_length:g} m, theta = pi upright")
    print(f"  q = [{', '.join(cp.q_names)}], u = [{', '.join(cp.input_names)}]")
    if args.json:
        write_json(
            args.json,
            "info",
            {"urdf": str(walker.urdf_path)},
            {
                "masses_kg": walker.masses(),
                "total_mass_kg": walker.total_mass,
                "q_names": list(walker.q_names),
                "nominal_q": q,
                "stance_toe_m": p_st,
                "swing_toe_m": p_sw,
                "sx_instructions": counts,
            },
        )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fivelink",
        description="Nonlinear MPC of the planar five-link walker (RABBIT) on stairs.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="print the walker and cart-pole models")
    p.add_argument("--urdf", help="a walker URDF other than the shipped one")
    p.add_argument("--json", help="write the summary as JSON to this path")
    p.set_defaults(func=cmd_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except FiveLinkError as err:
        print(f"fivelink {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
