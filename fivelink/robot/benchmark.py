"""Size and speed of the symbolic layer's M, RNEA and ABA on the walker, solo12 and
talos_reduced (fixed base and free flyer): SX instruction counts and the time of one
call of the generated C (gcc -O2, median of the C harness of :mod:`codegen`).

Run ``python -m fivelink.robot.benchmark [--no-c] [--json PATH]``; solo12 and
talos_reduced come from example-robot-data (the test extra). docs/symbolic.md has the
figures and how they were taken.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .symbolic import SymbolicModel

__all__ = [
    "ROBOTS",
    "benchmark_models",
    "sx_functions",
    "build_rows",
    "time_rows",
    "measure",
    "main",
]

ROBOTS = (  # the rows of the benchmark, as benchmark_models names them
    "walker",
    "solo12 fixed",
    "solo12 free-flyer",
    "talos_reduced fixed",
    "talos_reduced free-flyer",
)
_URDFS = {
    "solo12": "solo_description/robots/solo12.urdf",
    "talos_reduced": "talos_data/robots/talos_reduced.urdf",
}


def _robots_dir() -> Path:
    for entry in sys.path:
        cand = Path(entry) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if cand.is_dir():
            return cand
    raise ModelError("example-robot-data is not installed (pip install 'fivelink[test]')")


def benchmark_models() -> dict[str, pin.Model]:
    """The benchmark's Pinocchio models by name (see ROBOTS)."""
    from .model import Walker

    out = {"walker": Walker().pin_model}
    root = _robots_dir()
    for name, rel in _URDFS.items():
        path = str(root / rel)
        out[f"{name} fixed"] = pin.buildModelFromUrdf(path)
        out[f"{name} free-flyer"] = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    return out


def sx_functions(sym) -> dict[str, ca.Function]:
    """M(q), RNEA(q, v, a) and (where the layer has it) ABA(q, v, tau) as SX Functions,
    built through the kinematics / mass_matrix / rnea / aba methods of ``sym``."""
    q = ca.SX.sym("q", sym.nq)
    v, a, tau = (ca.SX.sym(n, sym.nv) for n in ("v", "a", "tau"))
    out = {
        "M": ca.Function("M", [q], [sym.mass_matrix(sym.kinematics(q))]),
        "RNEA": ca.Function("RNEA", [q, v, a], [sym.rnea(sym.kinematics(q, v, a))]),
    }
    if hasattr(sym, "aba"):
        out["ABA"] = ca.Function("ABA", [q, v, tau], [sym.aba(sym.kinematics(q, v), tau)])
    return out


def _random_args(fun: ca.Function, model: pin.Model) -> list[np.ndarray]:
    pin.seed(0)
    rng = np.random.default_rng(0)
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    return [q] + [rng.uniform(-1, 1, model.nv) for _ in range(fun.n_in() - 1)]


def build_rows(factory: Callable[[pin.Model], object] = SymbolicModel) -> list[tuple]:
    """(row, Function, model) per robot and function; a row for a refused model."""
    out = []
    for robot, model in benchmark_models().items():
        try:
            sym = factory(model)
        except ModelError as err:  # a layer that refuses the model: a row saying so
            out.append(({"robot": robot, "function": "-", "refused": str(err)[:80]}, None, model))
            continue
        for name, fun in sx_functions(sym).items():
            dense = ca.Function(fun.name(), fun.sx_in(), [ca.densify(fun.call(fun.sx_in())[0])])
            row = {
                "robot": robot,
                "function": name,
                "nq": int(model.nq),
                "nv": int(model.nv),
                "sx_instructions": int(fun.n_instructions()),
                "sx_instructions_dense_out": int(dense.n_instructions()),
            }
            out.append((row, fun, model))
    return out


def time_rows(entries: list[tuple], rounds: int = 5, repeats: int = 5000) -> None:
    """Add the generated C's time per call [ns] to each row: the harness runs every
    function ``repeats`` times per round, the rounds interleave all functions (so load
    from other jobs hits them alike); ``c_ns`` is the smallest of the round medians,
    ``c_ns_spread`` the largest over the smallest."""
    from codegen import compile_solver
    from codegen.harness import time_in_c

    timed = [
        (row, compile_solver(fun, opt_level="-O2"), _random_args(fun, model))
        for row, fun, model in entries
        if fun is not None
    ]
    medians: list[list[float]] = [[] for _ in timed]
    for _ in range(rounds):
        for i, (_, compiled, args) in enumerate(timed):
            stats = time_in_c(compiled, args, repeats=repeats)
            medians[i].append(1e3 * stats["us_median"])
    for (row, _, _), m in zip(timed, medians):
        row["c_ns"] = float(min(m))
        row["c_ns_spread"] = float(max(m) / min(m))


def harness_overhead_ns(rounds: int = 5, repeats: int = 5000) -> float:
    """Time [ns] the C harness reports for a function that copies one number (the
    clock reads and the call itself, included in every c_ns)."""
    from codegen import compile_solver
    from codegen.harness import time_in_c

    x = ca.SX.sym("x")
    compiled = compile_solver(ca.Function("copy", [x], [x]), opt_level="-O2")
    return min(
        1e3 * time_in_c(compiled, [0.5], repeats=repeats)["us_median"] for _ in range(rounds)
    )


def measure(
    factory: Callable[[pin.Model], object] = SymbolicModel,
    with_c: bool = True,
    rounds: int = 5,
    repeats: int = 5000,
) -> list[dict]:
    """One row per robot and function: SX instructions (output as the layer gives it,
    and densified) and, with ``with_c``, the generated C's ns per call."""
    entries = build_rows(factory)
    if with_c:
        time_rows(entries, rounds, repeats)
    return [row for row, _, _ in entries]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--no-c", action="store_true", help="instruction counts only")
    parser.add_argument("--repeats", type=int, default=5000, help="timed calls per round")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved timing rounds")
    parser.add_argument("--json", type=Path, help="write the rows here")
    args = parser.parse_args(argv)
    rows = measure(with_c=not args.no_c, rounds=args.rounds, repeats=args.repeats)
    keys = ["robot", "function", "sx_instructions", "sx_instructions_dense_out"]
    keys += [] if args.no_c else ["c_ns", "c_ns_spread"]
    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    for row in rows:
        if "refused" in row:
            print(f"| {row['robot']} | refused: {row['refused']} |")
            continue
        cells = [f"{row[k]:.3g}" if isinstance(row[k], float) else str(row[k]) for k in keys]
        print("| " + " | ".join(cells) + " |")
    if not args.no_c:
        print(
            f"harness overhead (a function that copies one number): "
            f"{harness_overhead_ns(args.rounds, args.repeats):.0f} ns"
        )
    if args.json:
        doc = {"command": "symbolic-benchmark", "params": vars(args) | {"json": str(args.json)}}
        args.json.write_text(json.dumps(doc | {"metrics": {}, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
