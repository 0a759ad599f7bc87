"""The gait library: gaits by stair rise, and the steps between them, computed on demand.

:class:`GaitLibrary` holds one periodic gait per rise (the shipped library: flat
ground and the study's rises up and down) and looks up or computes, memoized in the
process and cached on disk by content key: the gait of any rise in its range, the
transition step T(a -> b), the step planned from a measured state, the late-reveal step.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable, Iterable, Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import limits
from ..errors import GaitLibraryError, StateError
from ..robot.coordinates import NX
from ..robot.model import default_walker
from .gait import Gait, GaitOptions, blend_gaits
from .problems import (
    PLAN_HELD_TORQUE,
    REVEAL_RESET_WEIGHT,
    gait_problem,
    optimize_reveal,
    optimize_transition,
    plan_options,
    reveal_node,
    step_plan_options,
)
from .storage import (
    INDEX_NAME,
    REVEAL_DIR,
    TRANSITION_DIR,
    cached,
    gait_file_name,
    gait_key,
    load_gait,
    reveal_key,
    shipped_gait_dir,
    state_transition_key,
    store,
    transition_file_name,
    transition_key,
    user_cache,
)

__all__ = ["GaitLibrary", "DIRECTIONS", "default_library"]

DIRECTIONS = ("up", "down", "flat")
MATCH_TOL = limits.HEIGHT_TOL
SHIFT_TOL = 1e-3
"""[m] a stance toe this close to where the walked step assumed needs no late-reveal
solve to land on the planned point"""


def nearer_guess(
    initial: Gait | None, walked: Gait, t_r: float, start: np.ndarray | None
) -> Gait | None:
    """`initial` when its state at the reveal, `t_r` [s] into the step, is nearer the
    walker's state there, `start` (14,; None: the walked step's), than the walked
    step's own (largest difference over the coordinates, rad or m and their rates);
    else None, for the walked step blended onto the new stair's gait. A reveal's last
    solution onto the same stair is the closer guess when the walker came to the
    reveal as it did then, and a poor one when it came another way (a step planned
    from another start): on 130 warm-started candidate reveals of six climbs (seeds
    1000, 1001 and 1006-1009, D x 0.9 and 1.1, noise 0.1), IPOPT from the last solution
    needed more than 30 iterations (about what the reveal deadline allows) 28 times,
    from the blend never more than 22; with this choice never more than 22 either, a
    mean of 12.3 iterations against the blend's 13.1."""
    if initial is None:
        return None
    walked_at = walked.state_at(t_r)
    at = walked_at if start is None else start
    gap_initial = np.abs(initial.state_at(t_r) - at).max()
    gap_walked = np.abs(walked_at - at).max()
    return initial if gap_initial < gap_walked else None


def _finite_state(x, what: str) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=float)
    if x.shape != (NX,) or not np.all(np.isfinite(x)):
        shown = np.array2string(x.ravel(), precision=4, max_line_width=10**6)
        raise StateError(f"{what} needs a finite start state ({NX},), got shape {x.shape}: {shown}")
    return x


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
                f"(build one with `fivelink gaits build --out DIR`)"
            )
        try:
            index = json.loads(index_path.read_text())
            files = [row["file"] for row in index["gaits"]]
        except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as err:
            raise GaitLibraryError(
                f"'{index_path}' is not a gait library's index.json (a JSON object with a "
                f"'gaits' list of {{'file': ...}} rows): {type(err).__name__}: {err}"
            ) from None
        gaits = [load_gait(folder / name) for name in files]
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

    def gait_at(self, height: float, walker=None, solve: bool = True) -> Gait | None:
        """The periodic gait of any signed rise `height` [m] within the library's
        range: the library's own, else optimized (about 1 s) from the nearest library
        gait and cached by :func:`~fivelink.gaits.storage.gait_key` (``solve=False``:
        None instead of optimizing one that is not stored). Raises GaitLibraryError for
        a rise outside the range, GaitError when the optimization fails."""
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
        path = user_cache("gaits", f"{gait_file_name(signed)[:-4]}_{key[:16]}.npz")

        def optimize() -> Gait:
            options = GaitOptions(**start.meta.get("options", {}))
            problem = gait_problem(walker or default_walker(), options)
            gait = problem.solve(signed, start)
            gait.meta["solved_from"] = start.height
            return gait

        return self._memoized(key, [path], optimize if solve else None)

    def transition(
        self, before: float, after: float, walker=None, solve: bool = True
    ) -> Gait | None:
        """The transition step T(a -> b) from the gait of signed rise `before` to that
        of `after` [m]: starts where the gait of a starts, lands on the stair of b, and
        its impact leads to the start of the gait of b (the periodic gait when a = b).
        Looked up in this library's transitions folder, then in the user cache (keyed by
        :func:`~fivelink.gaits.storage.transition_key`, so a rebuilt gait never meets a
        stale transition), else computed (about 1 s) and cached (``solve=False``: None
        instead of computing one). Raises GaitLibraryError for a rise outside the range,
        GaitError when the optimization fails."""
        a, b = self.gait_at(before, walker, solve), self.gait_at(after, walker, solve)
        if a is None or b is None:
            return None
        if a is b:
            return b
        key = transition_key(a, b)
        name = transition_file_name(a.height, b.height)
        candidates = [self.path / TRANSITION_DIR / name] if self.path else []
        candidates.append(user_cache(TRANSITION_DIR, f"{name[:-4]}_{key[:16]}.npz"))
        return self._memoized(
            key,
            candidates,
            (lambda: optimize_transition(walker or default_walker(), a, b)) if solve else None,
        )

    def transition_from(
        self,
        start: np.ndarray,
        before: float,
        after: float,
        shift: float = 0.0,
        walker=None,
        fast: bool = False,
        mass_scale: float = 1.0,
        generated: bool = False,
    ) -> Gait:
        """The step from the state `start` (14,, stance frame) where a step on a
        stair of rise `before` [m] left the walker, with its stance toe `shift` [m] past
        its planned landing point, onto the stair of `after`: it lands on the planned
        point and its impact leads near the start of the gait of `after` (the reset
        error weighted in the cost: landing elsewhere than a step length ahead changes
        the posture at the impact), with the plan margins
        (:func:`~fivelink.gaits.problems.plan_options`). Computed (about 1 s) and cached
        by its key. ``fast``: a plan against a deadline (:func:`~fivelink.gaits.problems.
        plan_options`), warm-started from the stored transition step, with no gait
        optimized for a rise off the library (its seed instead, :meth:`seed`), stopped
        at the deadline of :func:`~fivelink.gaits.deadline.solve_deadline` (its
        iterate kept when nearly feasible, and then not cached). `mass_scale`: planned
        on the walker with its mass matrix scaled by it (an estimate of the plant's).
        ``generated``: the NLP's functions from generated C (the same step).
        Raises StateError for a non-finite start or shift, GaitLibraryError for a rise
        outside the range, GaitError when the optimization fails (or stops at the
        deadline too far from feasible)."""
        a, b = self._periodic(before, walker, fast), self._periodic(after, walker, fast)
        start = _finite_state(start, "a transition")
        if not np.isfinite(shift):
            raise StateError(f"a transition needs a finite shift [m], got {shift}")
        initial = self.transition_guess(before, after) if fast else None
        options = step_plan_options(b, fast, generated)
        key = state_transition_key(
            a, b, start, shift, REVEAL_RESET_WEIGHT, options, initial, mass_scale
        )
        path = user_cache(TRANSITION_DIR, f"state_{key[:16]}_to_{gait_file_name(b.height)}")

        def solve() -> Gait:
            return optimize_transition(
                walker or default_walker(),
                a,
                b,
                initial=initial,
                options=options,
                start=start,
                shift=shift,
                reset_weight=REVEAL_RESET_WEIGHT,
                held_torque=PLAN_HELD_TORQUE,
                warm_start=fast,
                mass_scale=mass_scale,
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
        fast: bool = False,
        shift: float | None = None,
        mass_scale: float = 1.0,
        initial: Gait | None = None,
        generated: bool = False,
        landing_window: float = 0.0,
    ) -> Gait:
        """The late-reveal step: the gait of signed rise `before` (or the step
        `before` itself) walked until the rise `after` [m] becomes known `preview_s` [s]
        before the planned touchdown, then onto the stair of `after`, its impact leading
        near the start of its gait (to ``meta["reset_state"]``); from `start` (14,, the
        walker's own state at the reveal, stance frame) when given. `shift` [m]: how far
        the stance toe stands past its planned landing point, when it is not what the
        walked step was planned with (None: the walked step's ``meta["shift_m"]``); the
        step then lands on the planned point all the same. The walked step itself when
        it already lands on `after` from that shift. Computed (about 0.1 s) and cached by
        :func:`~fivelink.gaits.storage.reveal_key` (``fast``: as for
        :meth:`transition_from`; `mass_scale` too). `initial`: an initial guess for
        IPOPT, e.g. the last late-reveal step onto the same stair from the same node,
        taken when :func:`nearer_guess` prefers it to the walked step blended onto the
        gait of `after`; it moves the iterates, not the problem (the solution to the
        tolerance), so it is not part of the key;
        ``generated`` neither (as for :meth:`transition_from`). Raises ConfigError
        for a preview that is not a late reveal, GaitLibraryError for a rise outside the
        range, GaitError when the optimization fails. `landing_window` [m]: how far
        from the planned landing point it may come down (:func:`~fivelink.gaits.
        problems.plan_options`; in its key)."""
        a = before if isinstance(before, Gait) else self._periodic(before, walker, fast)
        b = self._periodic(after, walker, fast)
        walked_shift = float(a.meta.get("shift_m", 0.0))
        shift = walked_shift if shift is None else float(shift)
        if not np.isfinite(shift):
            raise StateError(f"a reveal needs a finite shift [m], got {shift}")
        if abs(a.height - b.height) <= MATCH_TOL and abs(shift - walked_shift) <= SHIFT_TOL:
            return a
        options = plan_options(b, fast, generated, landing_window)
        node = reveal_node(preview_s, options)
        if start is not None:
            start = _finite_state(start, "a reveal")
        key = reveal_key(a, b, node, reset_weight, options, start, shift, mass_scale)
        t_r = options.duration * node / (options.nodes - 1)
        initial = nearer_guess(initial, a, t_r, start)
        name = f"{transition_file_name(a.height, b.height)[:-4]}_at_{t_r:.3f}s_{key[:16]}.npz"

        def solve() -> Gait:
            return optimize_reveal(
                walker or default_walker(),
                a,
                b,
                preview_s,
                options=options,
                initial=initial,
                reset_weight=reset_weight,
                start=start,
                held_torque=PLAN_HELD_TORQUE,
                warm_start=fast,
                shift=shift,
                mass_scale=mass_scale,
            )

        return self._memoized(key, [user_cache(REVEAL_DIR, name)], solve)

    def transition_guess(self, before: float, after: float) -> Gait | None:
        """A transition step T(a -> b) without optimizing one, as a warm start: the
        stored one, else the bilinear blend of the stored transitions between the
        library rises around a and around b (T(h -> h) is the gait of h); None when
        one of them is not stored. From the predicted state of a climb, a step plan
        started from it took a median of 15.5 IPOPT iterations and none hit the cap,
        against 24 and three of eight at the cap started from the blend of the two
        gaits (8 random pairs of rises in [-0.15, 0.15] m)."""
        stored = self.transition(before, after, solve=False)
        if stored is not None:
            return stored
        (a0, a1, wa), (b0, b1, wb) = self._around(before), self._around(after)
        cells = {(x, y): self.transition(x, y, solve=False) for x in {a0, a1} for y in {b0, b1}}
        if any(cell is None for cell in cells.values()):
            return None

        def mix(first: Gait, second: Gait, w: float) -> Gait:
            if w <= 0.0 or first is second:
                return first
            return second if w >= 1.0 else blend_gaits(first, second, w)

        row0 = mix(cells[a0, b0], cells[a0, b1], wb)
        row1 = mix(cells[a1, b0], cells[a1, b1], wb)
        guess = mix(row0, row1, wa)
        return replace(guess, height=float(after), meta={"blend_of": sorted(cells)})

    def _around(self, height: float) -> tuple[float, float, float]:
        """(lower, upper, weight): the library rises around a signed rise [m] and its
        place between them (a library rise: itself twice, weight 0); the rise is inside
        the range (checked by the lookup before)."""
        signed = self._signed_height(height, None)
        levels = sorted(g.height for g in self._gaits)
        for h in levels:
            if abs(h - signed) <= MATCH_TOL:
                return h, h, 0.0
        hi = next(h for h in levels if h > signed)
        lo = max(h for h in levels if h < signed)
        return lo, hi, (signed - lo) / (hi - lo)

    def seed(self, height: float) -> Gait:
        """A periodic gait of this signed rise [m] without optimizing one: the
        library's, one computed earlier (in this process or the cache), else the blend
        of the two library gaits around it (not a solution of the dynamics: a target
        and a warm start for plans)."""
        gait = self.gait_at(height, solve=False)
        if gait is not None:
            return gait
        lo, hi, weight = self._around(height)
        blend = blend_gaits(self.get(lo), self.get(hi), weight)
        return replace(blend, height=self._signed_height(height, None), meta={"blend_of": [lo, hi]})

    def _periodic(self, height: float, walker, fast: bool) -> Gait:
        return self.seed(height) if fast else self.gait_at(height, walker)

    def _memoized(
        self, key: str, paths: list[Path], solve: Callable[[], Gait] | None
    ) -> Gait | None:
        """The gait of this key: computed earlier in this process, else stored under
        its key at one of `paths`, else solve(), keyed and stored at the last of `paths`
        (solve's errors propagate; a plan stopped at its deadline is returned, neither
        kept nor stored: it is not the solution the key names); None without a
        ``solve``."""
        if key in self._computed:
            return self._computed[key]
        for path in paths:
            gait = cached(path, key)
            if gait is not None:
                break
        else:
            if solve is None:
                return None
            gait = solve()
            if gait.meta.get("stopped"):
                return gait
            gait.meta["key"] = key
            store(gait, paths[-1])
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


@functools.cache
def default_library() -> GaitLibrary:
    """The shipped library, loaded once per process."""
    return GaitLibrary.load()
