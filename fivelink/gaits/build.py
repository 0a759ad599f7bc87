"""Building the gait library: the gaits by continuation, the transition steps between
every ordered pair, and the summary table (beside the FROST reference where present).

Builds are reproducible: the gait of rise h is defined by its continuation chain (the
flat gait from the cold start, then every library rise of the same direction below
|h| in increasing order, each solved from the previous solution, then h itself), and
:func:`build_library` and :func:`build_gait` run the same IPOPT solves.

Both builds take an ``executor`` (a :class:`concurrent.futures.Executor`; the command
line passes a Dask client's): each gait and each transition is then one task, the two
chains (up, down) run side by side after the flat gait, every transition is independent,
and the results are those of the serial build (the same solves from the same inputs).
IPOPT's solution moves in its last digits (about 5e-9) with the number of threads of
the OpenBLAS inside the casadi wheel, and with whether an earlier solve in the process
ran threaded: the package runs it on one thread from its import on
(:mod:`fivelink.gaits.collocation`), and every build also asks for one
(:func:`one_blas_thread`) in case other code changed it.
"""

from __future__ import annotations

import functools
import json
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, as_completed, wait
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .. import limits
from ..errors import ConfigError, GaitError
from ..robot.model import default_walker
from .gait import Gait, GaitOptions
from .ipopt_settings import casadi_openblas
from .library import GaitLibrary
from .problems import gait_problem, optimize_transition
from .storage import (
    TRANSITION_DIR,
    save_gait,
    shipped_gait_dir,
    transition_file_name,
    transition_key,
    write_index,
    write_library,
)

__all__ = [
    "HEIGHTS",
    "check_out_dir",
    "continuation_chain",
    "build_gait",
    "build_library",
    "build_transitions",
    "one_blas_thread",
    "frost_comparison",
    "format_table",
]

HEIGHTS = (0.04, 0.05, 0.06, 0.075, 0.10, 0.15, 0.20)
"""Stair rises of the library [m] (the study's), each up and down, plus flat ground."""
MATCH_TOL = limits.HEIGHT_TOL
# FROST reference gaits beside this checkout (not part of the package; optional).
_SHARED = Path(__file__).resolve().parents[3] / "shared"
FROST_INDEX = _SHARED / "reference" / "frost_rabbit_stairs" / "index.json"


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Solve with one thread in casadi's OpenBLAS (IPOPT's linear algebra), then restore
    the count: a build then gives the same bits on any machine and worker."""
    lib = casadi_openblas()
    before = lib.openblas_get_num_threads() if lib is not None else None
    if lib is not None:
        lib.openblas_set_num_threads(1)
    try:
        yield
    finally:
        if lib is not None:
            lib.openblas_set_num_threads(before)


def continuation_chain(height: float, heights: Sequence[float] = HEIGHTS) -> list[float]:
    """Signed heights solved in turn to build the gait of `height`: 0 (from the cold
    start), then each rise in `heights` below |height|, with height's sign, then height."""
    height = float(height)
    if abs(height) <= MATCH_TOL:
        return [0.0]
    sign = 1.0 if height > 0 else -1.0
    steps = sorted(float(r) for r in heights if MATCH_TOL < r < abs(height) - MATCH_TOL)
    return [0.0, *(sign * r for r in steps), height]


def build_gait(
    height: float,
    *,
    walker=None,
    heights: Sequence[float] = HEIGHTS,
    options: GaitOptions | None = None,
) -> Gait:
    """The gait of signed rise `height` [m] by its continuation chain (see the module
    docstring); the same procedure :func:`build_library` uses."""
    walker = walker if walker is not None else default_walker()
    problem = gait_problem(walker, options or GaitOptions())
    chain = continuation_chain(height, heights)
    gait = None
    with one_blas_thread():
        for h in chain:
            gait = _solve_step(problem, h, gait, chain)
    return gait


def _solve_step(problem, height: float, previous: Gait | None, chain: Sequence[float]) -> Gait:
    gait = problem.solve(height, previous)
    gait.meta["continuation"] = [h for h in chain if abs(h) < abs(height) - MATCH_TOL]
    return gait


def check_out_dir(out_dir: str | Path | None, name: str) -> None:
    """Refuse an output folder that is a regular file before any gait is solved."""
    if out_dir is not None and Path(out_dir).exists() and not Path(out_dir).is_dir():
        raise ConfigError(f"{name} {str(out_dir)!r} is a file; give a folder (new or existing)")


def build_library(
    heights: Sequence[float] | None = None,
    out_dir: str | Path | None = None,
    progress: bool | Callable[[int, int, Gait], None] = True,
    *,
    walker=None,
    options: GaitOptions | None = None,
    executor: Executor | None = None,
) -> list[Gait]:
    """Build the flat gait and the gait of every rise in `heights` (default
    :data:`HEIGHTS`), up and down, by continuation, and write them with their index
    to out_dir (None: the package's shipped folder).

    progress: True prints a progress bar to stderr and the summary table to stdout;
    a callable is called as progress(done, total, gait) after each gait; False is
    silent. executor: run each gait as a task there (the shipped walker; see the module
    docstring). Returns the gaits, flat first, then up and down by increasing rise.
    """
    rises = sorted({float(h) for h in (HEIGHTS if heights is None else heights)})
    bad = [h for h in rises if not (np.isfinite(h) and h > 0)]
    if bad:
        raise ConfigError(f"library heights must be rises > 0 [m]; got {bad}")
    too_high = [h for h in rises if h > limits.RISE_MAX + limits.HEIGHT_TOL]
    if too_high:
        raise ConfigError(
            f"library heights {too_high} [m] are beyond the rises the gait NLP is built "
            f"for; valid are rises in (0, {limits.RISE_MAX:g}] m"
        )
    check_out_dir(out_dir, "out_dir")
    _check_executor(executor, walker)
    total = 1 + 2 * len(rises)
    report = _progress_bar if progress is True else (progress or None)
    t_start = time.perf_counter()
    built: list[Gait] = []

    def done(gait: Gait) -> None:
        built.append(gait)
        if report:
            report(len(built), total, gait)

    if executor is None:
        walker = walker if walker is not None else default_walker()
        with one_blas_thread():
            gaits = _chains_serial(gait_problem(walker, options or GaitOptions()), rises, done)
    else:
        gaits = _chains_on(executor, rises, options, done)
    write_library(gaits, shipped_gait_dir() if out_dir is None else out_dir)
    if progress is True:
        sys.stderr.write(f"\n{total} gaits in {time.perf_counter() - t_start:.1f} s\n")
        print(format_table(gaits))
    return gaits


def _check_executor(executor: Executor | None, walker) -> None:
    if executor is not None and walker is not None:
        raise ConfigError("a build on an executor uses the shipped walker: pass walker=None")


def _chains_serial(problem, rises: list[float], done: Callable[[Gait], None]) -> list[Gait]:
    """The flat gait, then the up chain, then the down chain, in this process."""
    flat = _solve_step(problem, 0.0, None, [0.0])
    done(flat)
    gaits = [flat]
    for sign in (1.0, -1.0):
        previous = flat
        for rise in rises:
            height = sign * rise
            previous = _solve_step(problem, height, previous, continuation_chain(height, rises))
            gaits.append(previous)
            done(previous)
    return gaits


def _gait_task(height: float, previous: Gait | None, chain: list[float], options) -> Gait:
    """One gait of a continuation chain, on a worker (the shipped walker)."""
    problem = gait_problem(default_walker(), options or GaitOptions())
    with one_blas_thread():
        return _solve_step(problem, height, previous, chain)


def _chains_on(executor: Executor, rises: list[float], options, done) -> list[Gait]:
    """The same gaits as :func:`_chains_serial`, one task each: the flat gait, then the
    two chains side by side, each gait submitted when the one it starts from is done."""

    def submit(height: float, previous: Gait | None) -> Future:
        chain = continuation_chain(height, rises)
        return executor.submit(_gait_task, height, previous, chain, options)

    flat = submit(0.0, None).result()
    done(flat)
    chains: dict[float, list[Gait]] = {1.0: [], -1.0: []}
    running = {submit(sign * rises[0], flat): sign for sign in chains} if rises else {}
    try:
        while running:
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                sign = running.pop(future)
                gait = future.result()
                chains[sign].append(gait)
                done(gait)
                if len(chains[sign]) < len(rises):
                    running[submit(sign * rises[len(chains[sign])], gait)] = sign
    finally:
        for future in running:
            future.cancel()
    return [flat, *chains[1.0], *chains[-1.0]]


def _solve_transition(walker, before: Gait, after: Gait, key: str) -> Gait:
    gait = optimize_transition(walker, before, after)
    gait.meta["key"] = key
    return gait


def _transition_task(before: Gait, after: Gait, key: str) -> Gait:
    """One transition step, on a worker (the shipped walker)."""
    with one_blas_thread():
        return _solve_transition(default_walker(), before, after, key)


Outcome = Gait | GaitError


def _outcomes(pairs, executor: Executor | None, solve) -> Iterator[tuple[int, Outcome]]:
    """(index of the pair, its transition or the GaitError of its optimization), in
    pair order in this process (by ``solve``), as they finish on an executor."""
    if executor is None:
        for i, (a, b) in enumerate(pairs):
            try:
                with one_blas_thread():
                    gait = solve(a, b)
                    gait.meta["key"] = transition_key(a, b)
            except GaitError as exc:
                yield i, exc
            else:
                yield i, gait
        return
    futures = {
        executor.submit(_transition_task, a, b, transition_key(a, b)): i
        for i, (a, b) in enumerate(pairs)
    }
    try:
        for future in as_completed(futures):
            try:
                yield futures[future], future.result()
            except GaitError as exc:
                yield futures[future], exc
    finally:
        for future in futures:
            future.cancel()


def _transition_row(a: Gait, b: Gait, outcome: Outcome) -> dict:
    row = {"from_m": a.height, "to_m": b.height, "file": transition_file_name(a.height, b.height)}
    if isinstance(outcome, GaitError):
        row.update(status=str(outcome), file=None)
        return row
    m = outcome.meta
    row.update(
        status=m["status"],
        iterations=m["iterations"],
        solve_s=round(m["solve_s"], 3),
        cost=m["cost"],
        max_abs_u=m["max_abs_u"],
        reset_error=m["reset_error"],
    )
    return row


def build_transitions(
    library: GaitLibrary,
    out_dir: str | Path | None = None,
    progress: bool = True,
    *,
    walker=None,
    executor: Executor | None = None,
    solve: Callable[[Gait, Gait], Gait] | None = None,
) -> dict[tuple[float, float], Gait]:
    """The transition step between every ordered pair of different gaits of `library`,
    written to out_dir (None: the library's own transitions folder) with an index.json
    of their figures. A pair whose optimization fails is listed in the index with its
    IPOPT status and left out. executor: run each transition as a task there (the
    shipped walker). solve: the function that optimizes one transition (before, after)
    instead of the library's NLP, e.g. a variant's (serial only). Returns
    {(before, after): gait}, in pair order."""
    _check_executor(executor, walker)
    if solve is not None and executor is not None:
        raise ConfigError("a transition solver of its own runs serially: pass executor=None")
    walker = walker if walker is not None or executor is not None else default_walker()
    folder = Path(out_dir) if out_dir is not None else Path(library.path) / TRANSITION_DIR
    gaits = list(library)
    pairs = [(a, b) for a in gaits for b in gaits if a is not b]
    rows: list[dict | None] = [None] * len(pairs)
    solved: dict[int, Gait] = {}
    t_start = time.perf_counter()
    if solve is None:
        solve = functools.partial(optimize_transition, walker)
    for n, (i, outcome) in enumerate(_outcomes(pairs, executor, solve), 1):
        a, b = pairs[i]
        rows[i] = row = _transition_row(a, b, outcome)
        if row["file"] is not None:
            save_gait(outcome, folder / row["file"])
            solved[i] = outcome
        if progress:
            sys.stderr.write(
                f"\r{n:3d}/{len(pairs)} transitions  {a.height:+.3f} -> {b.height:+.3f} m  "
                f"{row['status'][:40]:<40}"
            )
            sys.stderr.flush()
    index = {
        "description": "transition steps T(a -> b) between the library's gaits",
        "transitions": rows,
    }
    write_index(folder, index)
    if progress:
        failed = sum(r["file"] is None for r in rows)
        sys.stderr.write(
            f"\n{len(solved)} transitions in {time.perf_counter() - t_start:.1f} s, "
            f"{failed} failed\n"
        )
    return {(pairs[i][0].height, pairs[i][1].height): solved[i] for i in sorted(solved)}


def _progress_bar(done: int, total: int, gait: Gait) -> None:
    width = 30
    filled = round(width * done / total)
    bar = "#" * filled + "-" * (width - filled)
    label = f"{gait.height:+.3f} m {gait.direction}"
    solve_s = gait.meta.get("solve_s", float("nan"))
    sys.stderr.write(f"\r[{bar}] {done:2d}/{total}  {label:<14} {solve_s:5.2f} s")
    sys.stderr.flush()


def frost_comparison(index_path: str | Path | None = None) -> dict[float, dict] | None:
    """FROST reference figures by signed stair height [m] (ascend > 0, descend < 0)
    from its index.json (default: the reference folder beside this checkout), or None
    when that file does not exist. Each value holds ipopt_iter, ipopt_cpu_s, umax,
    step_length, duration."""
    path = FROST_INDEX if index_path is None else Path(index_path)
    if not path.is_file():
        return None
    out = {}
    for row in json.loads(path.read_text()):
        sign = 1.0 if row["direction"].startswith("asc") else -1.0
        out[sign * float(row["stair_height"])] = {
            key: row.get(key)
            for key in ("ipopt_iter", "ipopt_cpu_s", "umax", "step_length", "duration")
        }
    return out


def _frost_row(frost: dict[float, dict], height: float) -> dict | None:
    for h, row in frost.items():
        if abs(h - height) <= MATCH_TOL:
            return row
    return None


def _range_cell(bounds) -> str:
    if not bounds:
        return "–"
    return f"{bounds[0]:+.3f} to {bounds[1]:+.3f}"


def format_table(gaits: Iterable[Gait], frost_index: str | Path | None = None) -> str:
    """Markdown table of the gaits' figures (solve, cost, torque, step, posture and
    contact margins at the nodes and midpoints); with the FROST reference's umax, IPOPT
    iterations and CPU seconds beside them when its index.json exists."""
    frost = frost_comparison(frost_index)
    head = [
        "height [m]",
        "direction",
        "status",
        "iterations",
        "solve [s]",
        "cost",
        "max \\|u\\| [N m]",
        "step [m]",
        "duration [s]",
        "pitch [rad]",
        "knee [rad]",
        "hip z max [m]",
        "max \\|lam_x\\|/lam_z",
        "min lam_z [N]",
    ]
    if frost is not None:
        head += ["FROST max \\|u\\|", "FROST iterations", "FROST cpu [s]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for gait in gaits:
        m = gait.meta
        cells = [
            f"{abs(gait.height):.3f}",
            gait.direction,
            str(m.get("status", "")),
            str(m.get("iterations", "")),
            f"{m.get('solve_s', float('nan')):.2f}",
            f"{m.get('cost', float('nan')):.4f}",
            f"{m.get('max_abs_u', float('nan')):.3f}",
            f"{m.get('step_length_m', float('nan')):.3f}",
            f"{m.get('duration_s', float('nan')):.2f}",
            _range_cell(m.get("pitch_range_rad")),
            _range_cell(m.get("knee_range_rad")),
            f"{m.get('hip_z_max_m', float('nan')):.3f}",
            f"{m.get('max_friction_ratio', float('nan')):.3f}",
            f"{m.get('min_normal_force_N', float('nan')):.1f}",
        ]
        if frost is not None:
            ref = _frost_row(frost, gait.height)
            if ref is None:
                cells += ["–", "–", "–"]
            else:
                cells += [f"{ref['umax']:.3f}", str(ref["ipopt_iter"]), f"{ref['ipopt_cpu_s']:.2f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
