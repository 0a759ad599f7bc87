"""Run files and the checks of what the viewer is given.

A trajectory is ``t`` (T,) [s] and ``q`` (7, T) in the walker's coordinates with
*physical* leg labels (row 3 is always the physical right hip;
:func:`fivelink.robot.coordinates.physical_labels` converts single-stance labels).
Stairs are treads ``(x_start [m], x_end [m], z_top [m])``. A run file (``fivelink
animate RUN.json``) is a JSON object ``{"format": "fivelink-run", "version": 1,
"labels": "physical", "q_names": [...], "t": [...], "q": [[...] x 7], "stairs":
[[x_start, x_end, z_top], ...]}`` in SI units, on its own or under the key ``"run"``
of a command's result object.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..checks import positive
from ..errors import StateError
from ..fileio import write_bytes
from ..robot.model import Walker

__all__ = ["Run", "save_run", "load_run", "check_trajectory", "check_stairs", "check_fps"]


def check_trajectory(
    t, q, q_names: Sequence[str] = Walker.q_names
) -> tuple[np.ndarray, np.ndarray]:
    """t (T,) [s] non-decreasing and q (len(q_names), T), finite, as float arrays;
    StateError naming the bad value."""
    try:
        t = np.asarray(t, dtype=float)
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise StateError("t and q must be numeric arrays: t (T,) [s], q (7, T)") from None
    if t.ndim != 1:
        raise StateError(f"t has shape {t.shape}; expected (T,) sample times [s]")
    if t.size == 0:
        raise StateError("t is empty; a trajectory needs at least one sample")
    expected = (len(q_names), t.size)
    if q.shape != expected:
        hint = (
            "; pass q.T (q is (7, T), one column per sample)" if q.shape == expected[::-1] else ""
        )
        raise StateError(
            f"q has shape {q.shape}; expected {expected} = ({', '.join(q_names)}) x T samples{hint}"
        )
    bad_t = np.flatnonzero(~np.isfinite(t))
    if bad_t.size:
        k = int(bad_t[0])
        raise StateError(f"t[{k}] is {t[k]}; every sample time must be finite")
    bad_q = np.argwhere(~np.isfinite(q))
    if bad_q.size:
        i, k = (int(v) for v in bad_q[0])
        raise StateError(
            f"q[{i}, {k}] ({q_names[i]}) at t = {t[k]:g} s is {q[i, k]}; every entry must be finite"
        )
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        k = int(back[0]) + 1
        raise StateError(
            f"t decreases at sample {k}: t[{k - 1}] = {t[k - 1]:g} s, t[{k}] = {t[k]:g} s; "
            f"sample times must be non-decreasing"
        )
    return t, q


def check_stairs(stairs) -> np.ndarray:
    """Treads as an (n, 3) array [x_start, x_end, z_top] [m], sorted by x_start."""
    rows = []
    for i, tread in enumerate(stairs):
        try:
            row = np.asarray(tread, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            row = np.array([])
        if row.size != 3:
            raise StateError(
                f"stairs[{i}] = {tread!r}; each tread is (x_start [m], x_end [m], z_top [m])"
            )
        if not np.all(np.isfinite(row)):
            raise StateError(f"stairs[{i}] = {tuple(row)} has a non-finite entry")
        if row[1] <= row[0]:
            raise StateError(
                f"stairs[{i}] has x_end = {row[1]:g} m <= x_start = {row[0]:g} m; "
                f"a tread runs from x_start to a larger x_end"
            )
        rows.append(row)
    if not rows:
        return np.zeros((0, 3))
    treads = np.array(rows)
    order = np.argsort(treads[:, 0], kind="stable")
    for a, b in zip(order[:-1], order[1:]):
        if treads[b, 0] < treads[a, 1] - 1e-9:
            raise StateError(
                f"stairs[{a}] (x {treads[a, 0]:g} to {treads[a, 1]:g} m) and stairs[{b}] "
                f"(x {treads[b, 0]:g} to {treads[b, 1]:g} m) overlap"
            )
    return treads[order]


def check_fps(fps) -> float:
    """Frames per second as a float > 0; StateError naming a bad value."""
    return positive(fps, "fps", "frames/s")


RUN_FORMAT = "fivelink-run"
RUN_VERSION = 1


@dataclass(frozen=True)
class Run:
    """A walker run to animate."""

    t: np.ndarray
    """(T,) [s] sample times, non-decreasing"""
    q: np.ndarray
    """(7, T) [m, rad] configurations, physical leg labels"""
    stairs: list[tuple[float, float, float]]
    """treads (x_start [m], x_end [m], z_top [m])"""


def save_run(
    path: str | Path,
    t,
    q,
    stairs: Sequence[tuple[float, float, float]],
) -> Path:
    """Write a run file (JSON, format in the module docstring) atomically; returns the path.

    t (T,) [s], q (7, T) physical leg labels, stairs treads (x_start, x_end, z_top) [m],
    checked as for :func:`write_html`.
    """
    t, q = check_trajectory(t, q)
    treads = check_stairs(stairs)
    doc = {
        "format": RUN_FORMAT,
        "version": RUN_VERSION,
        "labels": "physical",
        "q_names": list(Walker.q_names),
        "t": t.tolist(),
        "q": q.tolist(),
        "stairs": treads.tolist(),
    }
    return write_bytes(Path(path), (json.dumps(doc, indent=1) + "\n").encode())


def load_run(path: str | Path) -> Run:
    """Read a run file written by :func:`save_run`, or the ``"run"`` entry of a result
    object. StateError names the file and the missing or bad entry."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise StateError(f"run file not found: '{path}'") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise StateError(f"run file '{path}' is not readable JSON: {err}") from None
    if isinstance(doc, dict) and isinstance(doc.get("run"), dict):
        doc = doc["run"]
    if not isinstance(doc, dict) or doc.get("format") != RUN_FORMAT:
        raise StateError(
            f"'{path}' is not a run file: expected an object with \"format\": "
            f'"{RUN_FORMAT}" (on its own or under the key "run")'
        )
    missing = [key for key in ("t", "q", "stairs") if key not in doc]
    if missing:
        raise StateError(f"run file '{path}' has no {', '.join(map(repr, missing))}")
    if doc.get("version") != RUN_VERSION:
        raise StateError(
            f"run file '{path}' has version {doc.get('version')!r}; this reader knows "
            f"version {RUN_VERSION}"
        )
    if doc.get("labels", "physical") != "physical":
        raise StateError(
            f"run file '{path}' has labels {doc.get('labels')!r}; expected 'physical' "
            f"(convert with fivelink.robot.coordinates.physical_labels before saving)"
        )
    names = doc.get("q_names", list(Walker.q_names))
    if list(names) != list(Walker.q_names):
        raise StateError(f"run file '{path}' has q_names {names}; expected {list(Walker.q_names)}")
    try:
        t, q = check_trajectory(doc["t"], doc["q"])
        treads = check_stairs(doc["stairs"])
    except StateError as err:
        raise StateError(f"run file '{path}': {err}") from None
    return Run(t=t, q=q, stairs=[tuple(float(v) for v in row) for row in treads])
