"""Gaits as files: one ``.npz`` per gait (arrays, height, metadata as JSON) and an
``index.json`` per folder; file names; the content keys that tell a stored step from a
stale one; the user cache of steps computed on demand."""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
import warnings
import zipfile
from collections.abc import Sequence
from dataclasses import asdict
from importlib import resources
from pathlib import Path

import numpy as np

from .. import limits
from ..cache import touch
from ..errors import FiveLinkError, StorageError
from ..fileio import atomic_write, cache_dir, json_default, write_text
from .gait import Gait
from .ipopt_settings import STEP_PLAN_WARM_START_OPTIONS, WARM_START_OPTIONS
from .problems import PLAN_HELD_TORQUE, REVEAL_TAIL_SCALE, transition_options

__all__ = [
    "INDEX_NAME",
    "TRANSITION_DIR",
    "REVEAL_DIR",
    "shipped_gait_dir",
    "gait_file_name",
    "transition_file_name",
    "save_gait",
    "load_gait",
    "write_library",
    "write_index",
    "transition_key",
    "state_transition_key",
    "reveal_key",
    "gait_key",
    "user_cache",
    "cached",
    "store",
]

INDEX_NAME = "index.json"
TRANSITION_DIR = "transitions"
"""subfolder of a library (and of the user cache) with its transition steps"""
REVEAL_DIR = "reveals"
"""subfolder of the user cache with the late-reveal steps"""
_ARRAYS = ("t", "x", "u", "x_mid", "u_mid", "dx", "lam", "bezier")
_GAIT_FILE = re.compile(r"^(flat|(up|down)_\d+\.\d{3})\.npz$")


def shipped_gait_dir() -> Path:
    """The folder of the gaits shipped with the package."""
    return Path(str(resources.files("fivelink") / "data" / "gaits"))


def gait_file_name(height: float) -> str:
    """File name of the gait of signed rise `height` [m]: flat.npz, up_0.050.npz, ..."""
    if abs(height) < limits.HEIGHT_TOL:
        return "flat.npz"
    return f"{'up' if height > 0 else 'down'}_{abs(height):.3f}.npz"


def transition_file_name(before: float, after: float) -> str:
    """File name of the transition from rise `before` to rise `after` [m]:
    up_0.100_to_flat.npz, ..."""
    return f"{gait_file_name(before)[:-4]}_to_{gait_file_name(after)}"


# ------------------------------------------------------------------ files
def _file_digest(height, meta: str, arrays: dict) -> str:
    """SHA-256 of what a gait file holds (recorded at write time, checked at load)."""
    digest = hashlib.sha256(repr(float(height)).encode())
    digest.update(meta.encode())
    for name in _ARRAYS:
        digest.update(np.ascontiguousarray(arrays[name], dtype=float).tobytes())
    return digest.hexdigest()


def save_gait(gait: Gait, path: str | Path) -> None:
    """Write a gait as .npz (arrays, height, metadata as JSON, content digest),
    atomically."""
    arrays = {name: getattr(gait, name) for name in _ARRAYS}
    meta = json.dumps(gait.meta, default=json_default)
    digest = _file_digest(gait.height, meta, arrays)

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(
                fh,
                height=np.array(gait.height),
                meta=np.array(meta),
                digest=np.array(digest),
                **arrays,
            )

    atomic_write(path, write)


def load_gait(path: str | Path, require_digest: bool = False) -> Gait:
    """Read a gait written by :func:`save_gait`. StorageError when the file cannot be
    read, or its content does not match the digest recorded in it (a file without a
    digest, as the shipped ones, passes unless ``require_digest``)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in _ARRAYS}
            height = float(data["height"])
            meta_text = str(data["meta"])
            recorded = str(data["digest"]) if "digest" in data.files else None
        meta = json.loads(meta_text)
        gait = Gait(height=height, meta=meta, **arrays)
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, FiveLinkError) as err:
        raise StorageError(f"gait file '{path}' cannot be read: {err}") from None
    if recorded is None and require_digest:
        raise StorageError(f"gait file '{path}' has no content digest")
    if recorded is not None and recorded != _file_digest(height, meta_text, arrays):
        raise StorageError(f"gait file '{path}' does not match its content digest")
    return gait


_INDEX_KEYS = (
    "status",
    "iterations",
    "solve_s",
    "cost",
    "max_abs_u",
    "step_length_m",
    "duration_s",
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
)


def _index_row(gait: Gait) -> dict:
    row = {"file": gait_file_name(gait.height), "height": gait.height, "direction": gait.direction}
    row.update({key: gait.meta.get(key) for key in _INDEX_KEYS})
    return row


def write_index(folder: str | Path, index: dict) -> Path:
    """Write a folder's index.json atomically."""
    text = json.dumps(index, indent=1, default=json_default) + "\n"
    return write_text(Path(folder) / INDEX_NAME, text)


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
    index_path = write_index(out_dir, index)
    for stale in out_dir.iterdir():
        if _GAIT_FILE.match(stale.name) and stale.name not in names:
            stale.unlink()
    return index_path


# ------------------------------------------------------------------ keys
def _digest_gait(digest, gait: Gait) -> None:
    for name in _ARRAYS:
        digest.update(np.ascontiguousarray(getattr(gait, name), dtype=float).tobytes())


def transition_key(before: Gait, after: Gait) -> str:
    """SHA-256 of what a transition step depends on: the two gaits' arrays and the
    transition options. A stored transition whose key differs from its gaits' is stale."""
    digest = hashlib.sha256()
    _digest_gait(digest, before)
    _digest_gait(digest, after)
    digest.update(_options_json(transition_options(after)))
    return digest.hexdigest()


# options fields added after the shipped library's keys were computed, with the value
# every one of those keys was computed with: left out of a key at that value, so that
# the stored keys stay valid, and in it otherwise
_LATER_FIELDS = {
    "stair_curvature": True,
    "max_wall_s": math.inf,
    "tread_clearance": 0.0,
    "accept_violation": 0.0,
    "landing_window": 0.0,
    "landing_weight": 0.0,
}


# options fields that change how a step is computed, not what it is: never in a key
_HOW_FIELDS = ("generated",)


def _options_json(options) -> bytes:
    """The options as a key holds them (see _LATER_FIELDS and _HOW_FIELDS)."""
    fields = asdict(options)
    for name, value in _LATER_FIELDS.items():
        if fields.get(name) == value:
            del fields[name]
    for name in _HOW_FIELDS:
        fields.pop(name, None)
    return json.dumps(fields, sort_keys=True).encode()


def _plan_digest(digest, options) -> None:
    """Add what a plan during a climb is built with: its options, the held torque, and
    IPOPT's warm-start settings (a plan against a deadline is solved with them, and a
    warm start can end in another local optimum)."""
    digest.update(_options_json(options))
    digest.update(repr(PLAN_HELD_TORQUE).encode())
    digest.update(json.dumps(WARM_START_OPTIONS, sort_keys=True).encode())
    digest.update(json.dumps(STEP_PLAN_WARM_START_OPTIONS, sort_keys=True).encode())


def state_transition_key(
    before: Gait,
    after: Gait,
    start: np.ndarray,
    shift: float,
    reset_weight: float,
    options,
    guess: Gait | None = None,
    mass_scale: float = 1.0,
) -> str:
    """SHA-256 of a step planned from the state `start` (its bytes), with the stance toe
    `shift` [m] past its landing point, towards `after` with that reset weight (and
    the options it is solved with), from the initial guess
    `guess` when one is given (a warm start can end in another local optimum), on the
    walker with its mass matrix scaled by `mass_scale`."""
    digest = hashlib.sha256(transition_key(before, after).encode())
    digest.update(np.ascontiguousarray(start, dtype=float).tobytes())
    digest.update(repr((float(shift), reset_weight)).encode())
    _plan_digest(digest, options)
    _scale_digest(digest, mass_scale)
    if guess is not None:
        for array in (guess.x, guess.u, guess.x_mid, guess.u_mid, guess.bezier):
            digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
    return digest.hexdigest()


def reveal_key(
    before: Gait,
    after: Gait,
    node: int,
    reset_weight: float | None,
    options,
    start: np.ndarray | None = None,
    shift: float | None = None,
    mass_scale: float = 1.0,
) -> str:
    """SHA-256 of what a late-reveal step depends on: its transition key, its options
    (:func:`~fivelink.gaits.problems.plan_options`), the reveal node, the reset weight,
    the stance toe's shift (None: the walked step's), the mass scale of the model it is
    planned on, and the walker's state at the reveal when the step starts from it."""
    digest = hashlib.sha256(transition_key(before, after).encode())
    _plan_digest(digest, options)
    _scale_digest(digest, mass_scale)
    shift = before.meta.get("shift_m", 0.0) if shift is None else float(shift)
    digest.update(json.dumps([int(node), reset_weight, REVEAL_TAIL_SCALE, shift]).encode())
    key = digest.hexdigest()
    if start is None:
        return key
    start = np.ascontiguousarray(start, dtype=float)
    return hashlib.sha256((key + start.tobytes().hex()).encode()).hexdigest()


def _scale_digest(digest, mass_scale: float) -> None:
    """The model's mass scale into a plan's key (nothing at 1: the keys of plans on the
    walker's own model are those they had before the scale was a parameter)."""
    if float(mass_scale) != 1.0:
        digest.update(repr(("mass_scale", float(mass_scale))).encode())


def gait_key(start: Gait, height: float) -> str:
    """SHA-256 of what a gait computed on demand depends on: the library gait it is
    solved from (arrays and options) and its rise."""
    digest = hashlib.sha256()
    _digest_gait(digest, start)
    digest.update(json.dumps(start.meta.get("options", {}), sort_keys=True).encode())
    digest.update(repr(float(height)).encode())
    return digest.hexdigest()


# ------------------------------------------------------------------ user cache
def user_cache(kind: str, name: str) -> Path | None:
    """Where a step computed on demand is kept: file `name` in subfolder `kind` of the
    package's private cache folder (:func:`fivelink.fileio.cache_dir`); None, with a
    warning, when that folder cannot be used (the step is then kept in memory only)."""
    from codegen import CodegenError

    try:
        folder = cache_dir() / kind
        folder.mkdir(mode=0o700, exist_ok=True)  # not the umask's mode, as for the root
        return folder / name
    except (CodegenError, OSError) as err:
        warnings.warn(
            f"steps computed on demand are not cached on disk: {err}", RuntimeWarning, stacklevel=3
        )
        return None


def cached(path: Path | None, key: str) -> Gait | None:
    """The gait stored at path when it is sound and its key matches, else None; a
    damaged file is removed with a warning when it is in the package's cache (it is
    then computed again), left in place with a warning when it is a library's own."""
    if path is None or not path.is_file():
        return None
    ours = _in_user_cache(path)
    try:
        stored = load_gait(path, require_digest=ours)
    except StorageError as err:
        if not ours:  # a library's own file: the user's, never removed here
            warnings.warn(f"{err}; not used (it is computed instead)", RuntimeWarning, stacklevel=3)
            return None
        warnings.warn(f"{err}; removed, it will be computed again", RuntimeWarning, stacklevel=3)
        path.unlink(missing_ok=True)
        return None
    if stored.meta.get("key") != key:
        return None
    if ours:
        touch(path)  # a use: pruning keeps it longer
    return stored


def _in_user_cache(path: Path) -> bool:
    """Whether path lies in the package's own cache (where every file has a digest)."""
    try:
        return path.resolve().is_relative_to(cache_dir().resolve())
    except Exception:  # a cache folder that cannot be made: not one of its files
        return False


def store(gait: Gait, path: Path | None) -> None:
    """Save a computed gait; without a cache file (None) or in a read-only cache it is
    kept in memory only, with a note."""
    if path is None:
        return
    try:
        save_gait(gait, path)
    except OSError as exc:
        sys.stderr.write(f"gait not cached at '{path}' ({exc})\n")
