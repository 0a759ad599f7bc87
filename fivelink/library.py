"""The gait library: build the stair gaits, save them, load them, look them up by rise.

The shipped library (``fivelink/data/gaits/``) holds one step for flat ground and for
each rise in :data:`HEIGHTS`, up and down: one ``.npz`` per gait and an ``index.json``
with each gait's figures.

Builds are reproducible: the gait of rise h is defined by its continuation chain,
the flat gait from :func:`~fivelink.gait.cold_start_guess`, then every library rise of
the same direction below |h| in increasing order, each solved from the previous
solution, then h itself (:func:`continuation_chain`). :func:`build_library` walks those
chains in one pass, :func:`build_gait` walks one; both give the same IPOPT runs, so a
rebuild reproduces a shipped gait. The chain is stored in each gait's metadata.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, replace
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import GaitError, GaitLibraryError
from .gait import (
    REVEAL_RESET_WEIGHT,
    REVEAL_TAIL_SCALE,
    Gait,
    GaitOptions,
    gait_problem,
    optimize_reveal,
    optimize_transition,
    reveal_node,
    transition_options,
)

__all__ = [
    "HEIGHTS",
    "GaitLibrary",
    "build_library",
    "build_gait",
    "continuation_chain",
    "format_table",
    "frost_comparison",
    "save_gait",
    "load_gait",
    "shipped_gait_dir",
    "build_transitions",
    "transition_file_name",
    "transition_key",
    "reveal_key",
    "gait_key",
]

HEIGHTS = (0.04, 0.05, 0.06, 0.075, 0.10, 0.15, 0.20)
"""Stair rises of the library [m] (the study's), each up and down, plus flat ground."""
MATCH_TOL = 1e-9  # [m] two heights closer than this are the same stair
INDEX_NAME = "index.json"
_ARRAYS = ("t", "x", "u", "x_mid", "u_mid", "dx", "lam", "bezier")
_GAIT_FILE = re.compile(r"^(flat|(up|down)_\d+\.\d{3})\.npz$")
TRANSITION_DIR = "transitions"  # subfolder of a library with its transition steps
REVEAL_DIR = "reveals"  # subfolder of the user cache with the late-reveal steps
DIRECTIONS = ("up", "down", "flat")

# FROST reference gaits beside this checkout (not part of the package; optional).
FROST_INDEX = (
    Path(__file__).resolve().parents[2]
    / "shared"
    / "reference"
    / "frost_rabbit_stairs"
    / INDEX_NAME
)


def shipped_gait_dir() -> Path:
    """The folder of the gaits shipped with the package."""
    return Path(str(resources.files("fivelink") / "data" / "gaits"))


def gait_file_name(height: float) -> str:
    """File name of the gait of signed rise `height` [m]: flat.npz, up_0.050.npz, ..."""
    if abs(height) < MATCH_TOL:
        return "flat.npz"
    return f"{'up' if height > 0 else 'down'}_{abs(height):.3f}.npz"


def transition_file_name(before: float, after: float) -> str:
    """File name of the transition from rise `before` to rise `after` [m]:
    up_0.100_to_flat.npz, ..."""
    return f"{gait_file_name(before)[:-4]}_to_{gait_file_name(after)}"


def _digest_gait(digest, gait: Gait) -> None:
    for name in _ARRAYS:
        digest.update(np.ascontiguousarray(getattr(gait, name), dtype=float).tobytes())


def transition_key(before: Gait, after: Gait) -> str:
    """SHA-256 of what a transition step depends on: the two gaits' arrays and the
    transition options. A stored transition whose key differs from its gaits' is stale."""
    digest = hashlib.sha256()
    _digest_gait(digest, before)
    _digest_gait(digest, after)
    digest.update(json.dumps(asdict(transition_options(after)), sort_keys=True).encode())
    return digest.hexdigest()


REPLAN_MU_DESIGN = 0.35
"""Design friction coefficient of the steps planned during a climb (from a measured
state, or after a late reveal); the library gaits' is 0.5, the ground's 0.6. With 0.4
(and 100 N) 3 of 20 random staircases with the plant's D x 1.1 and torque noise 0.1
slipped (seeds 10, 11, 15), with 0.35 none; with 0.3 some reveals are infeasible."""
REPLAN_NORMAL_FORCE_MIN = 100.0
"""Least stance normal force [N] of the steps planned during a climb (a third of the
walker's weight; the library gaits': 20 N). With the plant's D 10 % above the model's
and torque noise 0.1 N m, random staircases with a 0.3 s preview (seeds 0-4, 40 steps)
completed 14 steps with the library's margins (every run ended in a slip), 24 with
mu 0.4 alone (3 of 5 runs slipped), and all 40 with mu 0.4 and 100 N."""


def replan_options(after: Gait) -> GaitOptions:
    """Options of a step planned during a climb towards the gait `after`: its
    transition options with :data:`REPLAN_MU_DESIGN` and
    :data:`REPLAN_NORMAL_FORCE_MIN`, for a margin against the model's errors."""
    return replace(
        transition_options(after),
        mu_design=REPLAN_MU_DESIGN,
        normal_force_min=REPLAN_NORMAL_FORCE_MIN,
    )


REPLAN_HELD_TORQUE = True
"""Steps planned during a climb keep the new stance toe's force in the design cone
under the touchdown torque held through the impact (see
:class:`~fivelink.gait.TransitionProblem`): with the plant's D 10 % above the model's,
most slips of a re-planning climb came in the sample of the impact without it."""


def _replan_digest(digest, after: Gait) -> None:
    """Add what a step planned during a climb towards `after` is built with."""
    digest.update(json.dumps(asdict(replan_options(after)), sort_keys=True).encode())
    digest.update(repr(REPLAN_HELD_TORQUE).encode())


def _finite_state(x, what: str) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=float)
    if x.shape != (14,) or not np.all(np.isfinite(x)):
        raise GaitLibraryError(f"{what} needs a finite start state (14,), got {x}")
    return x


def reveal_key(before: Gait, after: Gait, node: int, reset_weight: float | None) -> str:
    """SHA-256 of what a late-reveal step depends on: its transition key, its options
    (:func:`replan_options`), the reveal node and the reset weight."""
    digest = hashlib.sha256(transition_key(before, after).encode())
    _replan_digest(digest, after)
    shift = before.meta.get("shift_m", 0.0)
    digest.update(json.dumps([int(node), reset_weight, REVEAL_TAIL_SCALE, shift]).encode())
    return digest.hexdigest()


def gait_key(start: Gait, height: float) -> str:
    """SHA-256 of what a gait computed on demand depends on: the library gait it is
    solved from (arrays and options) and its rise."""
    digest = hashlib.sha256()
    _digest_gait(digest, start)
    digest.update(json.dumps(start.meta.get("options", {}), sort_keys=True).encode())
    digest.update(repr(float(height)).encode())
    return digest.hexdigest()


def _user_cache_dir(kind: str = TRANSITION_DIR) -> Path:
    """Where gaits and transitions computed on demand are kept: subfolder `kind` of the
    package's private cache folder (:func:`codegen.cache_dir`: $FIVELINK_CACHE, else
    $XDG_CACHE_HOME/fivelink, else ~/.cache/fivelink)."""
    from codegen import cache_dir

    return cache_dir() / kind


def _cached(path: Path, key: str) -> Gait | None:
    """The gait stored at path when its key matches, else None."""
    if path.is_file():
        stored = load_gait(path)
        if stored.meta.get("key") == key:
            return stored
    return None


def _store(gait: Gait, path: Path) -> None:
    try:
        save_gait(gait, path)
    except OSError as exc:  # a read-only home: keep it in memory only
        sys.stderr.write(f"gait not cached at '{path}' ({exc})\n")


# ------------------------------------------------------------------ files
def _atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Write through a temporary file in the same folder, then rename over `path`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o644)  # mkstemp makes the file private; gait files are data
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def save_gait(gait: Gait, path: str | Path) -> None:
    """Write a gait as .npz (arrays, height, metadata as JSON), atomically."""
    arrays = {name: getattr(gait, name) for name in _ARRAYS}
    meta = json.dumps(gait.meta, default=_json_default)

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, height=np.array(gait.height), meta=np.array(meta), **arrays)

    _atomic_write(Path(path), write)


def load_gait(path: str | Path) -> Gait:
    """Read a gait written by :func:`save_gait`."""
    with np.load(Path(path), allow_pickle=False) as data:
        arrays = {name: data[name] for name in _ARRAYS}
        height = float(data["height"])
        meta = json.loads(str(data["meta"]))
    return Gait(height=height, meta=meta, **arrays)


def _index_row(gait: Gait) -> dict:
    m = gait.meta
    row = {
        "file": gait_file_name(gait.height),
        "height": gait.height,
        "direction": gait.direction,
        "status": m.get("status"),
        "iterations": m.get("iterations"),
        "solve_s": m.get("solve_s"),
        "cost": m.get("cost"),
        "max_abs_u": m.get("max_abs_u"),
        "step_length_m": m.get("step_length_m"),
        "duration_s": m.get("duration_s"),
    }
    for key in (
        "touchdown_z_m",
        "max_toe_drift_m",
        "reset_error",
        "min_normal_force_N",
        "max_friction_ratio",
        "impulse_friction_ratio",
        "pitch_range_rad",
        "knee_range_rad",
        "hip_z_max_m",
        "continuation",
    ):
        row[key] = m.get(key)
    return row


def write_library(gaits: Sequence[Gait], out_dir: str | Path) -> Path:
    """Write the gaits and their index.json into out_dir (atomically, file by file);
    remove gait files of earlier builds that this one does not hold. Returns the index."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = set()
    for gait in gaits:
        name = gait_file_name(gait.height)
        save_gait(gait, out_dir / name)
        names.add(name)
    index = {
        "description": "RABBIT stair gaits: one impact-consistent step per stair rise",
        "heights_m": sorted({round(abs(g.height), 12) for g in gaits if g.height != 0}),
        "options": gaits[0].meta.get("options", {}) if gaits else {},
        "gaits": [_index_row(g) for g in gaits],
    }
    index_path = out_dir / INDEX_NAME

    def write(tmp: Path) -> None:
        tmp.write_text(json.dumps(index, indent=1, default=_json_default) + "\n")

    _atomic_write(index_path, write)
    for stale in out_dir.iterdir():
        if _GAIT_FILE.match(stale.name) and stale.name not in names:
            stale.unlink()
    return index_path


# ------------------------------------------------------------------ library
class GaitLibrary:
    """Gaits by stair rise and direction, loaded from a folder with index.json."""

    def __init__(self, gaits: Iterable[Gait], path: Path | None = None):
        self.path = path
        """folder the gaits were loaded from (None if built in memory)"""
        self._gaits: list[Gait] = sorted(gaits, key=_gait_order)
        self._computed: dict[str, Gait] = {}  # gaits and transitions by their key

    @classmethod
    def load(cls, path: str | Path | None = None) -> GaitLibrary:
        """The library in folder `path` (None: the gaits shipped with the package)."""
        folder = shipped_gait_dir() if path is None else Path(path)
        index_path = folder / INDEX_NAME
        if not index_path.is_file():
            raise GaitLibraryError(
                f"no gait library at '{folder}': {INDEX_NAME} not found "
                f"(build one with fivelink.library.build_library)"
            )
        index = json.loads(index_path.read_text())
        gaits = [load_gait(folder / row["file"]) for row in index["gaits"]]
        return cls(gaits, folder)

    @property
    def heights(self) -> list[float]:
        """Stair rises available [m], sorted (> 0; flat ground is get(0.0))."""
        rises = sorted({abs(g.height) for g in self._gaits if g.direction != "flat"})
        return rises

    def available(self) -> list[tuple[float, str]]:
        """(rise [m], direction) of every gait, flat first, then up, then down."""
        return [(abs(g.height), g.direction) for g in self._gaits]

    def get(self, height: float, direction: str | None = None) -> Gait:
        """The gait of stair rise `height` [m] going `direction`.

        direction "up" or "down": height > 0 is the rise (a signed height that agrees
        with the direction is accepted too); "flat" or height 0: flat ground;
        None: the sign of height decides (> 0 up, < 0 down, 0 flat).
        Raises GaitLibraryError naming the bad value and listing what is available.
        """
        signed = self._signed_height(height, direction)
        for gait in self._gaits:
            if abs(gait.height - signed) <= MATCH_TOL:
                return gait
        want = "flat" if signed == 0 else ("up" if signed > 0 else "down")
        rises = [abs(g.height) for g in self._gaits if g.direction == want]
        listing = ", ".join(f"{r:g}" for r in rises) or "none"
        raise GaitLibraryError(
            f"no {want} gait for stair height {abs(signed):g} m; {want} heights available: "
            f"{listing} m (all heights: {', '.join(f'{h:g}' for h in self.heights)} m, "
            f"directions: {', '.join(self._directions())})"
        )

    def gait_at(self, height: float, walker=None) -> Gait:
        """The periodic gait of any signed rise `height` [m] within the library's
        range: the library's own when it holds it, else optimized (about 1 s) from the
        nearest library gait as initial guess, with that gait's options, and cached
        under ``~/.cache/fivelink/gaits`` by :func:`gait_key`. Raises
        GaitLibraryError for a rise outside the range or when the optimization fails."""
        signed = self._signed_height(height, None)
        for gait in self._gaits:
            if abs(gait.height - signed) <= MATCH_TOL:
                return gait
        levels = [g.height for g in self._gaits]
        if not min(levels) - MATCH_TOL <= signed <= max(levels) + MATCH_TOL:
            raise GaitLibraryError(
                f"stair height {signed:+g} m is outside the gait library's range "
                f"[{min(levels):+g}, {max(levels):+g}] m"
            )
        start = min(self._gaits, key=lambda g: abs(g.height - signed))
        key = gait_key(start, signed)
        path = _user_cache_dir("gaits") / f"{gait_file_name(signed)[:-4]}_{key[:16]}.npz"

        def solve() -> Gait:
            options = GaitOptions(**start.meta.get("options", {}))
            problem = gait_problem(walker or _default_walker(), options)
            gait = problem.solve(signed, start)
            gait.meta["solved_from"] = start.height
            return gait

        return self._memoized(key, [path], solve)

    def transition(self, before: float, after: float, walker=None) -> Gait:
        """The transition step from the gait of signed rise `before` to that of `after`
        [m] (:func:`~fivelink.gait.optimize_transition`): starts where the gait of
        `before` starts, lands on the stair of rise `after`, and its impact leads to
        the start of the gait of `after`. The periodic gait when the two are the same.
        Rises the library does not hold get their gait from :meth:`gait_at`.

        Looked up in this library's transitions folder, then in the user cache
        (``~/.cache/fivelink/transitions``; files keyed by :func:`transition_key`, so a
        rebuilt gait never meets a stale transition); computed (about 1 s) and cached
        when neither holds it. Raises GaitLibraryError for a rise outside the library's
        range or when the optimization fails."""
        a, b = self.gait_at(before, walker), self.gait_at(after, walker)
        if a is b:
            return b
        key = transition_key(a, b)
        name = transition_file_name(a.height, b.height)
        candidates = [self.path / TRANSITION_DIR / name] if self.path else []
        candidates.append(_user_cache_dir() / f"{name[:-4]}_{key[:16]}.npz")
        return self._memoized(
            key, candidates, lambda: optimize_transition(walker or _default_walker(), a, b)
        )

    def transition_from(
        self, start: np.ndarray, before: float, after: float, shift: float = 0.0, walker=None
    ) -> Gait:
        """The transition step from the state `start` (14, stance frame), where a step
        on a stair of rise `before` [m] left the walker (its impact, planned or
        measured), with the stance toe `shift` [m] past its planned landing point, to
        the gait of `after`: lands on the planned point of the stair of `after` and its
        impact leads near the start of that gait (the reset error weighted in the cost
        by :data:`~fivelink.gait.REVEAL_RESET_WEIGHT`: landing elsewhere than a step
        length ahead changes the posture at the impact). Computed on demand (about 1 s) and
        cached under ``~/.cache/fivelink/transitions`` by its key (the start state's
        bytes, the shift and :func:`transition_key`). Raises GaitLibraryError for a
        rise outside the library's range, a non-finite start or shift, or when the
        optimization fails."""
        a, b = self.gait_at(before, walker), self.gait_at(after, walker)
        start = _finite_state(start, "a transition")
        if not np.isfinite(shift):
            raise GaitLibraryError(f"a transition needs a finite shift, got {shift}")
        digest = hashlib.sha256(transition_key(a, b).encode())
        digest.update(start.tobytes())
        digest.update(repr((float(shift), REVEAL_RESET_WEIGHT)).encode())
        _replan_digest(digest, b)
        key = digest.hexdigest()
        path = _user_cache_dir() / f"state_{key[:16]}_to_{gait_file_name(b.height)}"

        def solve() -> Gait:
            return optimize_transition(
                walker or _default_walker(),
                a,
                b,
                options=replan_options(b),
                start=start,
                shift=shift,
                reset_weight=REVEAL_RESET_WEIGHT,
                held_torque=REPLAN_HELD_TORQUE,
            )

        return self._memoized(key, [path], solve)

    def reveal(
        self,
        before: float | Gait,
        after: float,
        preview_s: float,
        walker=None,
        reset_weight: float | None = REVEAL_RESET_WEIGHT,
        start: np.ndarray | None = None,
    ) -> Gait:
        """The late-reveal step (:func:`~fivelink.gait.optimize_reveal`): the gait of
        signed rise `before` (or the step `before` itself, e.g. a transition) walked
        until the rise `after` [m] becomes known `preview_s` [s] before the planned
        touchdown, then onto the stair of `after`, its impact leading near the start of
        the gait of `after` (to ``meta["reset_state"]``). `start` (14,): the walker's
        own state at the reveal (stance frame), which the step then starts from. The walked step itself when
        it already lands on `after`. Computed on demand (about 0.1 s) and cached under
        ``~/.cache/fivelink/reveals`` by :func:`reveal_key`. Raises GaitLibraryError
        for a rise outside the library's range, a preview that is not a late reveal,
        or when the optimization fails."""
        a = before if isinstance(before, Gait) else self.gait_at(before, walker)
        b = self.gait_at(after, walker)
        if abs(a.height - b.height) <= MATCH_TOL:
            return a
        options = replan_options(b)
        try:
            node = reveal_node(preview_s, options)
        except ValueError as exc:
            raise GaitLibraryError(str(exc)) from None
        key = reveal_key(a, b, node, reset_weight)
        if start is not None:
            start = _finite_state(start, "a reveal")
            key = hashlib.sha256((key + start.tobytes().hex()).encode()).hexdigest()
        t_r = options.duration * node / (options.nodes - 1)
        name = f"{transition_file_name(a.height, b.height)[:-4]}_at_{t_r:.3f}s_{key[:16]}.npz"

        def solve() -> Gait:
            return optimize_reveal(
                walker or _default_walker(),
                a,
                b,
                preview_s,
                options=options,
                reset_weight=reset_weight,
                start=start,
                held_torque=REPLAN_HELD_TORQUE,
            )

        return self._memoized(key, [_user_cache_dir(REVEAL_DIR) / name], solve)

    def _memoized(self, key: str, paths: list[Path], solve: Callable[[], Gait]) -> Gait:
        """The gait of this key: computed earlier in this process, else stored under
        its key at one of `paths`, else solve() (its GaitError, or ValueError for bad
        parameters, as GaitLibraryError), keyed and stored at the last of `paths`."""
        if key in self._computed:
            return self._computed[key]
        for path in paths:
            gait = _cached(path, key)
            if gait is not None:
                break
        else:
            try:
                gait = solve()
            except (GaitError, ValueError) as exc:
                raise GaitLibraryError(str(exc)) from exc
            gait.meta["key"] = key
            _store(gait, paths[-1])
        self._computed[key] = gait
        return gait

    def _directions(self) -> list[str]:
        present = {g.direction for g in self._gaits}
        return [d for d in DIRECTIONS if d in present]

    def _signed_height(self, height: float, direction: str | None) -> float:
        try:
            h = float(height)
        except (TypeError, ValueError):
            raise GaitLibraryError(f"stair height must be a number, got {height!r}") from None
        if not np.isfinite(h):
            raise GaitLibraryError(f"stair height must be finite, got {height!r}")
        if direction is None:
            return h
        if direction not in DIRECTIONS:
            raise GaitLibraryError(
                f"unknown direction {direction!r}; directions: {', '.join(DIRECTIONS)} "
                f"(available in this library: {', '.join(self._directions())})"
            )
        if direction == "flat" or abs(h) <= MATCH_TOL:
            if abs(h) > MATCH_TOL:
                raise GaitLibraryError(
                    f"direction 'flat' needs height 0, got {h:g} m; heights for 'up' and "
                    f"'down': {', '.join(f'{r:g}' for r in self.heights)} m"
                )
            return 0.0
        sign = 1.0 if direction == "up" else -1.0
        if h < 0 and direction == "up":
            raise GaitLibraryError(
                f"stair height {h:g} m is negative but direction is 'up': give the rise "
                f"(> 0) with 'up' or 'down'; heights: {', '.join(f'{r:g}' for r in self.heights)}"
            )
        return sign * abs(h)

    def __len__(self) -> int:
        return len(self._gaits)

    def __iter__(self) -> Iterator[Gait]:
        return iter(self._gaits)

    def __repr__(self) -> str:
        where = f" from '{self.path}'" if self.path else ""
        return f"GaitLibrary({len(self)} gaits{where}; rises {self.heights} m up and down)"


def _gait_order(gait: Gait) -> tuple[int, float]:
    return (DIRECTIONS.index(gait.direction) if gait.direction != "flat" else -1, abs(gait.height))


# ------------------------------------------------------------------ building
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
    walker = walker if walker is not None else _default_walker()
    problem = gait_problem(walker, options or GaitOptions())
    chain = continuation_chain(height, heights)
    gait = None
    for h in chain:
        gait = _solve_step(problem, h, gait, chain)
    return gait


def _solve_step(problem, height: float, previous: Gait | None, chain: Sequence[float]) -> Gait:
    gait = problem.solve(height, previous)
    gait.meta["continuation"] = [h for h in chain if abs(h) < abs(height) - MATCH_TOL]
    return gait


def build_library(
    heights: Sequence[float] | None = None,
    out_dir: str | Path | None = None,
    progress: bool | Callable[[int, int, Gait], None] = True,
    *,
    walker=None,
    options: GaitOptions | None = None,
) -> list[Gait]:
    """Build the flat gait and the gait of every rise in `heights` (default
    :data:`HEIGHTS`), up and down, by continuation, and write them with their index
    to out_dir (None: the package's shipped folder).

    progress: True prints a progress bar to stderr and the summary table to stdout;
    a callable is called as progress(done, total, gait) after each gait; False is
    silent. Returns the gaits, flat first, then up and down by increasing rise.
    """
    rises = sorted({float(h) for h in (HEIGHTS if heights is None else heights)})
    bad = [h for h in rises if not (np.isfinite(h) and h > 0)]
    if bad:
        raise ValueError(f"library heights must be rises > 0 [m]; got {bad}")
    walker = walker if walker is not None else _default_walker()
    problem = gait_problem(walker, options or GaitOptions())
    total = 1 + 2 * len(rises)
    report = _progress_bar if progress is True else (progress or None)
    t_start = time.perf_counter()

    gaits: list[Gait] = []
    flat = _solve_step(problem, 0.0, None, [0.0])
    gaits.append(flat)
    if report:
        report(len(gaits), total, flat)
    for sign in (1.0, -1.0):
        previous = flat
        for rise in rises:
            height = sign * rise
            chain = continuation_chain(height, rises)
            previous = _solve_step(problem, height, previous, chain)
            gaits.append(previous)
            if report:
                report(len(gaits), total, previous)

    write_library(gaits, shipped_gait_dir() if out_dir is None else out_dir)
    if progress is True:
        sys.stderr.write(f"\n{total} gaits in {time.perf_counter() - t_start:.1f} s\n")
        print(format_table(gaits))
    return gaits


def _solve_transition(walker, before: Gait, after: Gait, key: str) -> Gait:
    try:
        gait = optimize_transition(walker, before, after)
    except GaitError as exc:
        raise GaitLibraryError(str(exc)) from exc
    gait.meta["key"] = key
    return gait


def build_transitions(
    library: GaitLibrary,
    out_dir: str | Path | None = None,
    progress: bool = True,
    *,
    walker=None,
) -> dict[tuple[float, float], Gait]:
    """The transition step between every ordered pair of different gaits of `library`,
    written to out_dir (None: the library's own transitions folder) with an index.json
    of their figures. A pair whose optimization fails is listed in the index with its
    IPOPT status and left out. Returns {(before, after): gait}."""
    walker = walker if walker is not None else _default_walker()
    folder = Path(out_dir) if out_dir is not None else Path(library.path) / TRANSITION_DIR
    gaits = list(library)
    pairs = [(a, b) for a in gaits for b in gaits if a is not b]
    done: dict[tuple[float, float], Gait] = {}
    rows, t_start = [], time.perf_counter()
    for i, (a, b) in enumerate(pairs, 1):
        row = {
            "from_m": a.height,
            "to_m": b.height,
            "file": transition_file_name(a.height, b.height),
        }
        try:
            gait = _solve_transition(walker, a, b, transition_key(a, b))
        except GaitLibraryError as exc:
            row.update(status=str(exc), file=None)
        else:
            save_gait(gait, folder / row["file"])
            done[(a.height, b.height)] = gait
            m = gait.meta
            row.update(
                status=m["status"],
                iterations=m["iterations"],
                solve_s=round(m["solve_s"], 3),
                cost=m["cost"],
                max_abs_u=m["max_abs_u"],
                reset_error=m["reset_error"],
            )
        rows.append(row)
        if progress:
            sys.stderr.write(
                f"\r{i:3d}/{len(pairs)} transitions  {a.height:+.3f} -> {b.height:+.3f} m  "
                f"{row['status'][:40]:<40}"
            )
            sys.stderr.flush()
    index = {
        "description": "transition steps T(a -> b) between the library's gaits",
        "transitions": rows,
    }

    def write(tmp: Path) -> None:
        tmp.write_text(json.dumps(index, indent=1, default=_json_default) + "\n")

    _atomic_write(folder / INDEX_NAME, write)
    if progress:
        failed = sum(r["file"] is None for r in rows)
        sys.stderr.write(
            f"\n{len(done)} transitions in {time.perf_counter() - t_start:.1f} s, {failed} failed\n"
        )
    return done


def _progress_bar(done: int, total: int, gait: Gait) -> None:
    width = 30
    filled = round(width * done / total)
    bar = "#" * filled + "-" * (width - filled)
    label = f"{gait.height:+.3f} m {gait.direction}"
    solve_s = gait.meta.get("solve_s", float("nan"))
    sys.stderr.write(f"\r[{bar}] {done:2d}/{total}  {label:<14} {solve_s:5.2f} s")
    sys.stderr.flush()


@functools.cache
def _default_walker():
    """One shipped walker per process, so that the NLPs built for it (gait_problem and
    transition_problem keep them per walker) are built once."""
    from .robot.model import Walker

    return Walker()


# ------------------------------------------------------------------ reporting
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
