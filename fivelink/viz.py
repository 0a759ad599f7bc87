"""The walker on its stairs in the browser (meshcat) and as a matplotlib filmstrip.

One mechanism for both browser paths: a :class:`WalkerScene` draws the stairs and the
robot into a ``meshcat.Visualizer`` and poses it, then the scene is either exported as
one self-contained HTML page (:func:`write_html`) or shown live from a meshcat server
(:func:`serve`).

The drawing is the model: every link is the cylinder of its URDF ``<visual>`` (radius,
length, colour read with Pinocchio's visual model), placed by Pinocchio forward
kinematics; the toes are small spheres at the ``right_toe`` / ``left_toe`` frames. The
model is planar (both legs in the plane y = 0); the drawing moves the right leg
``lateral_offset`` towards the camera (-y) and the left leg as far away (+y), so that
both legs stay visible from the side. The x and z of every placement are Pinocchio's.

Trajectories are ``t`` (T,) [s] and ``q`` (7, T) in the walker's coordinates
[x, z, pitch, q1_right, q2_right, q1_left, q2_left] with *physical* leg labels: row 3 is
always the physical right hip. A controller that relabels the legs at every impact
(its "right" is the stance leg) gives single-stance labels; :func:`physical_labels`
converts them. Stairs are treads ``(x_start [m], x_end [m], z_top [m])``, each drawn as
a box from a common floor level up to ``z_top``; the floor at z = 0 runs up to the
first tread, and a landing at the last tread's height runs on past the last one.

Camera (``camera=``): ``"fit"`` is a fixed side view (from -y, x to the right, z up) of
the sagittal plane that holds the whole run; ``"follow"`` keeps a closer side view
centred on the walker (the view moves with the centre of the drawn walker, averaged
over ``FOLLOW_SMOOTHING``);
``"auto"`` (default) fits when the whole run fits at a distance of at most
``FIT_MAX_DISTANCE`` and follows otherwise. meshcat 0.3's orbit controls always look
at the world origin, so the camera stays put and the drawn content is shifted to put
the view's target there. The view can still be turned and zoomed with the mouse.

Live view: meshcat 0.3's own server binds its web port on every network interface
whatever URL it prints, so :func:`serve` starts meshcat's server code in a process of
its own whose web server listens on ``host`` only (127.0.0.1 by default) and whose
command socket (ZeroMQ) listens on 127.0.0.1 only. ``Visualizer.close()`` stops that
process; it is also stopped when the Python process exits.

Run files (``fivelink animate RUN.json``): :func:`save_run` / :func:`load_run`, a JSON
object ``{"format": "fivelink-run", "version": 1, "labels": "physical", "q_names":
[...], "t": [...], "q": [[...] x 7], "stairs": [[x_start, x_end, z_top], ...]}`` in SI
units, either on its own or under the key ``"run"`` of a command's result object.
"""

from __future__ import annotations

import atexit
import base64
import functools
import io
import ipaddress
import json
import math
import os
import secrets
import subprocess
import sys
import tempfile
import time
import warnings
import webbrowser
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import umsgpack

with warnings.catch_warnings():
    # meshcat 0.3's server module imports zmq.eventloop.ioloop, deprecated since pyzmq 17
    warnings.filterwarnings("ignore", message="zmq.eventloop.ioloop", category=DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    import meshcat.transformations as mtf
    from meshcat.animation import Animation
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import ZMQWebSocketBridge
    from meshcat.visualizer import ViewerWindow

from .errors import FiveLinkError, ModelError, StateError
from .robot.model import Walker

__all__ = [
    "CAMERA_MODES",
    "Run",
    "WalkerScene",
    "write_html",
    "offline_visualizer",
    "export_html",
    "html_commands",
    "serve",
    "plot_filmstrip",
    "physical_labels",
    "save_run",
    "load_run",
]

# ------------------------------------------------------------------------ appearance
STAIR_RGB = (0.80, 0.72, 0.56)  # treads: sandstone, warm and unsaturated
FLOOR_RGB = (0.50, 0.52, 0.46)  # floor before the stairs and the landing after them
BACKGROUND_TOP_RGB = (0.97, 0.97, 0.98)
BACKGROUND_BOTTOM_RGB = (0.84, 0.86, 0.89)
TOE_RADIUS = 0.035  # [m], a little wider than the shin (0.025 m)
LATERAL_OFFSET = 0.07  # [m], each leg off the sagittal plane: torso radius + thigh radius
STAIR_DEPTH = 0.5  # [m] in y, centred on the sagittal plane: wider than the walker
FLOOR_THICKNESS = 0.10  # [m] of the slab below the lowest surface
FLOOR_MARGIN = 3.0  # [m] of floor beyond the run at either end

# ------------------------------------------------------------------------ camera
CAMERA_MODES = ("auto", "fit", "follow")
CAMERA_FOV_DEG = 75.0  # meshcat's default perspective camera (vertical field of view)
ASSUMED_ASPECT = 4.0 / 3.0  # width / height of the browser window the fit plans for
FIT_MARGIN = 0.25  # [m] kept free around the run in a fitted view
FOLLOW_HALF_HEIGHT = 1.3  # [m] of the sagittal plane visible above and below the walker
FIT_MAX_DISTANCE = 4.5  # [m]; "auto" follows beyond it (the walker would look too small)
FOLLOW_SMOOTHING = 1.0  # [s] moving-average window of the followed point (about a step)

_LEG_ROOTS = {"right": "q1_right", "left": "q1_left"}
_SUPPORTED_SHAPES = ("Cylinder", "Sphere", "Box")
# meshcat's Cylinder lies along its own y axis; URDF cylinders lie along z: y -> z.
_Y_TO_Z = mtf.rotation_matrix(np.pi / 2, [1.0, 0.0, 0.0])


# ============================================================================ inputs
def _check_trajectory(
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


def _check_stairs(stairs) -> np.ndarray:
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


def _check_positive(value, name: str, unit: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not (math.isfinite(number) and number > 0):
        raise StateError(f"{name} is {value!r}; it must be a positive finite number [{unit}]")
    return number


def _check_camera(camera: str) -> str:
    if camera not in CAMERA_MODES:
        raise StateError(
            f"camera {camera!r} is not a camera mode; modes: {', '.join(CAMERA_MODES)}"
        )
    return camera


def physical_labels(q, stance_is_right) -> np.ndarray:
    """Single-stance coordinates -> physical leg labels.

    A controller that relabels at every impact keeps its stance leg in the "right"
    coordinates (q1_right, q2_right = rows 3, 4) and its swing leg in the "left" ones
    (rows 5, 6). ``stance_is_right`` (T,) bool says, per sample, whether the stance leg
    is the physical right leg. Where it is False the two legs' rows are swapped, so that
    in the result rows 3, 4 always belong to the physical right leg and 5, 6 to the left
    one; the base rows (x, z, pitch) are shared and kept. Per-step labels expand to
    per-sample ones as ``stance_is_right_per_step[step_of_sample]``.

    q (7, T) [m, rad]; returns a new (7, T) array.
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[0] != 7:
        raise StateError(f"q has shape {q.shape}; expected (7, T)")
    labels = np.asarray(stance_is_right)
    if labels.shape != (q.shape[1],):
        raise StateError(
            f"stance_is_right has shape {labels.shape}; expected ({q.shape[1]},), "
            f"one label per column of q"
        )
    if labels.dtype != bool:
        if labels.dtype.kind not in "iuf" or not np.all((labels == 0) | (labels == 1)):
            raise StateError(
                f"stance_is_right must hold booleans (or 0 / 1); got dtype {labels.dtype}"
            )
        labels = labels.astype(bool)
    out = q.copy()
    left = ~labels
    out[3:5, left] = q[5:7, left]
    out[5:7, left] = q[3:5, left]
    return out


# ============================================================================ run files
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
    t, q = _check_trajectory(t, q)
    treads = _check_stairs(stairs)
    doc = {
        "format": RUN_FORMAT,
        "version": RUN_VERSION,
        "labels": "physical",
        "q_names": list(Walker.q_names),
        "t": t.tolist(),
        "q": q.tolist(),
        "stairs": treads.tolist(),
    }
    return _atomic_write(Path(path), (json.dumps(doc, indent=1) + "\n").encode())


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
            f"(convert with fivelink.viz.physical_labels before saving)"
        )
    names = doc.get("q_names", list(Walker.q_names))
    if list(names) != list(Walker.q_names):
        raise StateError(f"run file '{path}' has q_names {names}; expected {list(Walker.q_names)}")
    try:
        t, q = _check_trajectory(doc["t"], doc["q"])
        treads = _check_stairs(doc["stairs"])
    except StateError as err:
        raise StateError(f"run file '{path}': {err}") from None
    return Run(t=t, q=q, stairs=[tuple(float(v) for v in row) for row in treads])


# ============================================================================ files
def _atomic_write(path: Path, data: bytes) -> Path:
    """Write bytes under a temporary name in the target folder, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    # os.open with mode 0o666 lets the umask decide, as for any new file (mkstemp: 0600)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


# ============================================================================ geometry
@dataclass(frozen=True)
class LinkVisual:
    """One URDF visual of the walker, as Pinocchio's visual model reads it."""

    name: str
    """meshcat node name (Pinocchio's geometry name, e.g. ``right_shin_0``)"""
    shape: str
    """``Cylinder``, ``Sphere`` or ``Box``"""
    size: tuple[float, ...]
    """Cylinder (length, radius), Sphere (radius,), Box (x, y, z) [m]"""
    rgba: tuple[float, float, float, float]
    side: str
    """``right``, ``left`` (the leg it belongs to) or ``body``"""
    geometry_index: int


@dataclass(frozen=True)
class ToeMarker:
    """A sphere drawn at a toe frame."""

    name: str
    """frame name (``right_toe``, ``left_toe``)"""
    frame_id: int
    rgba: tuple[float, float, float, float]
    side: str


class _WalkerVisuals:
    """The walker's visuals and toe frames, placed by Pinocchio forward kinematics."""

    def __init__(self, walker: Walker, lateral_offset: float = LATERAL_OFFSET):
        self.walker = walker
        self.model = walker.pin_model
        self.data = pin.Data(self.model)
        self.geom_model = pin.buildGeomFromUrdf(
            self.model, str(walker.urdf_path), pin.GeometryType.VISUAL
        )
        self.geom_data = pin.GeometryData(self.geom_model)
        self.lateral_offset = float(lateral_offset)
        self.links = [
            self._link_visual(i, g) for i, g in enumerate(self.geom_model.geometryObjects)
        ]
        self.toes = self._toe_markers()
        self.elements: dict[str, LinkVisual | ToeMarker] = {
            e.name: e for e in [*self.links, *self.toes]
        }

    def _side(self, joint_id: int) -> str:
        for side, root in _LEG_ROOTS.items():
            if self.model.getJointId(root) in self.model.supports[joint_id]:
                return side
        return "body"

    def _link_visual(self, index: int, geom) -> LinkVisual:
        shape = type(geom.geometry).__name__
        if shape == "Cylinder":
            size = (2.0 * float(geom.geometry.halfLength), float(geom.geometry.radius))
        elif shape == "Sphere":
            size = (float(geom.geometry.radius),)
        elif shape == "Box":
            size = tuple(2.0 * float(v) for v in geom.geometry.halfSide)
        else:
            raise ModelError(
                f"visual {geom.name!r} of '{self.walker.urdf_path}' is a {shape}; "
                f"drawable visuals: {', '.join(_SUPPORTED_SHAPES)}"
            )
        rgba = tuple(float(c) for c in geom.meshColor)
        return LinkVisual(geom.name, shape, size, rgba, self._side(geom.parentJoint), index)

    def _toe_markers(self) -> list[ToeMarker]:
        toes = []
        for name in (self.walker.stance_frame, self.walker.swing_frame):
            frame_id = self.model.getFrameId(name)
            side = self._side(self.model.frames[frame_id].parentJoint)
            rgba = next((v.rgba for v in self.links if v.side == side), (0.2, 0.2, 0.2, 1.0))
            toes.append(ToeMarker(name, frame_id, rgba, side))
        return toes

    def _y_shift(self, side: str) -> float:
        # right leg towards the camera (-y), left leg away from it
        return {"right": -self.lateral_offset, "left": self.lateral_offset}.get(side, 0.0)

    def update(self, q: np.ndarray) -> None:
        """Forward kinematics of q (7,) in our coordinate order."""
        q_pin = np.zeros(self.model.nq)
        q_pin[self.walker.perm] = q
        pin.forwardKinematics(self.model, self.data, q_pin)
        pin.updateFramePlacements(self.model, self.data)
        pin.updateGeometryPlacements(self.model, self.data, self.geom_model, self.geom_data)

    def placements(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World placements (4, 4) of every visual (URDF axes) and toe marker at q."""
        self.update(q)
        out = {}
        for link in self.links:
            placement = self.geom_data.oMg[link.geometry_index].homogeneous.copy()
            placement[1, 3] += self._y_shift(link.side)
            out[link.name] = placement
        for toe in self.toes:
            placement = self.data.oMf[toe.frame_id].homogeneous.copy()
            placement[1, 3] += self._y_shift(toe.side)
            out[toe.name] = placement
        return out

    def sagittal_points(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """(x, z) [m] of the drawn points at q: cylinder ends (2, 2), other visuals'
        and toes' centres (1, 2)."""
        out = {}
        for name, placement in self.placements(q).items():
            element = self.elements[name]
            if isinstance(element, LinkVisual) and element.shape == "Cylinder":
                half = 0.5 * element.size[0]
                ends = placement @ np.array([[0, 0, -half, 1.0], [0, 0, half, 1.0]]).T
                out[name] = ends[[0, 2]].T
            else:
                out[name] = placement[[0, 2], 3][None, :]
        return out

    def bounds(self, q_frames: np.ndarray) -> tuple[float, float, float, float]:
        """(x_min, x_max, z_min, z_max) [m] of the drawing over the columns of q (7, K)."""
        points = np.vstack([np.vstack(list(self.sagittal_points(q).values())) for q in q_frames.T])
        return (*_span(points[:, 0]), *_span(points[:, 1]))


def _span(values: np.ndarray) -> tuple[float, float]:
    return float(np.min(values)), float(np.max(values))


def _hex_color(rgb: Sequence[float]) -> int:
    r, g, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


@dataclass(frozen=True)
class StairBox:
    """One box of the ground: a tread, the floor before the stairs or the landing."""

    name: str
    x_start: float
    """[m]"""
    x_end: float
    """[m]"""
    z_bottom: float
    """[m] common floor level"""
    z_top: float
    """[m]"""
    rgb: tuple[float, float, float]


def stair_boxes(treads: np.ndarray, x_range: tuple[float, float]) -> list[StairBox]:
    """The ground as boxes: floor at z = 0 from before ``x_range`` to the first tread,
    each tread (n, 3), and a landing at the last tread's height beyond ``x_range``.
    Without treads: one flat floor at z = 0 over ``x_range`` (plus margins)."""
    x_lo, x_hi = x_range[0] - FLOOR_MARGIN, x_range[1] + FLOOR_MARGIN
    surfaces = [0.0, *treads[:, 2]] if len(treads) else [0.0]
    z_bottom = min(surfaces) - FLOOR_THICKNESS
    if not len(treads):
        return [StairBox("floor", x_lo, x_hi, z_bottom, 0.0, FLOOR_RGB)]
    boxes = []
    first_start, last_end = treads[0, 0], treads[-1, 1]
    if x_lo < first_start:
        boxes.append(StairBox("floor", x_lo, first_start, z_bottom, 0.0, FLOOR_RGB))
    for i, (x0, x1, z_top) in enumerate(treads):
        boxes.append(StairBox(f"tread_{i}", x0, x1, z_bottom, z_top, STAIR_RGB))
    if x_hi > last_end:
        boxes.append(StairBox("landing", last_end, x_hi, z_bottom, treads[-1, 2], FLOOR_RGB))
    return boxes


# ============================================================================ frames, camera
@dataclass(frozen=True)
class Frames:
    """A trajectory resampled at a fixed frame rate."""

    times: np.ndarray
    """(K,) [s] from the first sample time, 1 / fps apart (the last one clipped to the end)"""
    q: np.ndarray
    """(7, K) [m, rad]"""
    fps: float
    """[1/s]"""


def resample(t: np.ndarray, q: np.ndarray, fps: float) -> Frames:
    """Frames at ``fps`` by linear interpolation; the last frame is the last sample."""
    n_frames = int(math.ceil((t[-1] - t[0]) * fps - 1e-9)) + 1
    times = np.minimum(t[0] + np.arange(n_frames) / fps, t[-1])
    if t.size == 1:
        return Frames(times, q.copy(), fps)
    q_frames = np.vstack([np.interp(times, t, row) for row in q])
    return Frames(times, q_frames, fps)


@dataclass(frozen=True)
class CameraView:
    """A side view: the camera looks along +y at ``target`` from ``distance`` away."""

    target: np.ndarray
    """(3,) [m] point looked at, in the sagittal plane"""
    distance: float
    """[m]"""


def _distance_for(half_width: float, half_height: float) -> float:
    tan_half = math.tan(math.radians(CAMERA_FOV_DEG) / 2)
    return max(half_height / tan_half, half_width / (tan_half * ASSUMED_ASPECT))


def fit_view(bounds: tuple[float, float, float, float]) -> CameraView:
    """The side view that holds ``bounds`` (x_min, x_max, z_min, z_max) [m] plus a margin
    in a window of aspect ``ASSUMED_ASPECT``; never closer than the following view."""
    x_min, x_max, z_min, z_max = bounds
    half_width = 0.5 * (x_max - x_min) + FIT_MARGIN
    half_height = 0.5 * (z_max - z_min) + FIT_MARGIN
    distance = max(_distance_for(half_width, half_height), _distance_for(0, FOLLOW_HALF_HEIGHT))
    target = np.array([0.5 * (x_min + x_max), 0.0, 0.5 * (z_min + z_max)])
    return CameraView(target, distance)


def _moving_average(values: np.ndarray, width: int) -> np.ndarray:
    if width <= 1 or values.size < 2:
        return values.copy()
    padded = np.pad(values, (width // 2, width - 1 - width // 2), mode="edge")
    return np.convolve(padded, np.ones(width) / width, mode="valid")


def follow_views(visuals: _WalkerVisuals, frames: Frames) -> list[CameraView]:
    """One view per frame, centred on the walker's smoothed bounding-box centre."""
    centres = []
    for q in frames.q.T:
        x_min, x_max, z_min, z_max = visuals.bounds(q[:, None])
        centres.append((0.5 * (x_min + x_max), 0.5 * (z_min + z_max)))
    centres = np.array(centres)
    width = max(1, int(round(FOLLOW_SMOOTHING * frames.fps)))
    x = _moving_average(centres[:, 0], width)
    z = _moving_average(centres[:, 1], width)
    distance = _distance_for(0.0, FOLLOW_HALF_HEIGHT)
    return [CameraView(np.array([xk, 0.0, zk]), distance) for xk, zk in zip(x, z)]


def plan_camera(
    visuals: _WalkerVisuals, frames: Frames, treads: np.ndarray, camera: str
) -> list[CameraView]:
    """Camera views for ``camera`` (one of CAMERA_MODES): one view (fit) or one per frame."""
    x_min, x_max, z_min, z_max = visuals.bounds(frames.q)
    under = treads[(treads[:, 1] >= x_min) & (treads[:, 0] <= x_max), 2] if len(treads) else []
    z_min = min([z_min, 0.0, *under])  # show the ground the walker stands on
    fitted = fit_view((x_min, x_max, z_min, z_max))
    if camera == "fit" or (camera == "auto" and fitted.distance <= FIT_MAX_DISTANCE):
        return [fitted]
    return follow_views(visuals, frames)


def _follows(views: Sequence[CameraView], frames: Frames) -> bool:
    """Whether the camera moves: one view per frame (a fitted view is a single one)."""
    return len(views) > 1 and len(views) == frames.times.size


# ============================================================================ scene
class WalkerScene:
    """The walker and its stairs in a meshcat Visualizer.

    ``draw`` puts the objects in; ``set_pose`` / ``set_camera`` change them now;
    ``animation`` builds the meshcat Animation of a resampled run. The same calls serve
    the HTML export and the live server.
    """

    def __init__(
        self,
        walker: Walker,
        stairs: Sequence[tuple[float, float, float]],
        vis: meshcat.Visualizer,
        lateral_offset: float = LATERAL_OFFSET,
    ):
        self.walker = walker
        self.treads = _check_stairs(stairs)
        self.vis = vis
        self.visuals = _WalkerVisuals(walker, lateral_offset)
        # everything drawn hangs below one node that the camera planning shifts
        self.content = vis["run"]
        self.robot = self.content["walker"]
        self.stairs_node = self.content["stairs"]

    def draw(self, x_range: tuple[float, float]) -> None:
        """Background, stairs (floor over ``x_range`` [m] plus margins) and robot."""
        self._draw_background()
        self.draw_stairs(x_range)
        self.draw_robot()

    def _draw_background(self) -> None:
        # meshcat's default background is a blue gradient: too close to the right leg
        self.vis["/Background"].set_property("top_color", list(BACKGROUND_TOP_RGB))
        self.vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM_RGB))
        # the grid lies in z = 0 and would cut through the stairs
        self.vis["/Grid"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)

    def draw_stairs(self, x_range: tuple[float, float]) -> None:
        for box in stair_boxes(self.treads, x_range):
            size = [box.x_end - box.x_start, STAIR_DEPTH, box.z_top - box.z_bottom]
            node = self.stairs_node[box.name]
            node.set_object(mg.Box(size), mg.MeshLambertMaterial(color=_hex_color(box.rgb)))
            centre = [0.5 * (box.x_start + box.x_end), 0.0, 0.5 * (box.z_bottom + box.z_top)]
            node.set_transform(mtf.translation_matrix(centre))

    def draw_robot(self) -> None:
        for link in self.visuals.links:
            material = mg.MeshLambertMaterial(color=_hex_color(link.rgba), opacity=link.rgba[3])
            self.robot[link.name].set_object(_meshcat_geometry(link), material)
        for toe in self.visuals.toes:
            material = mg.MeshLambertMaterial(color=_hex_color(toe.rgba))
            self.robot[toe.name].set_object(mg.Sphere(TOE_RADIUS), material)

    def transforms(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """meshcat node name -> (4, 4) transform of every robot object at q (7,)."""
        out = self.visuals.placements(q)
        for link in self.visuals.links:
            if link.shape == "Cylinder":
                out[link.name] = out[link.name] @ _Y_TO_Z
        return out

    def set_pose(self, q: np.ndarray) -> None:
        for name, transform in self.transforms(q).items():
            self.robot[name].set_transform(transform)

    def set_camera(self, view: CameraView) -> None:
        # meshcat's orbit controls make the camera look at the world origin whatever
        # frame it hangs in, so the content moves to put view.target there. The camera
        # sits in the y-up frame /Cameras/default/rotated, where +z_rotated = -y_world.
        self.vis["/Cameras/default"].set_transform(np.eye(4))
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [0.0, 0.0, float(view.distance)]
        )
        self.content.set_transform(mtf.translation_matrix(-view.target))

    def animation(self, frames: Frames, views: Sequence[CameraView]) -> Animation:
        """The run as a meshcat Animation (frame k at time k / fps); the camera moves
        with it when ``views`` holds one view per frame."""
        anim = Animation(default_framerate=frames.fps)
        follow = _follows(views, frames)
        for k, q in enumerate(frames.q.T):
            with anim.at_frame(self.content, k) as frame:
                for name, transform in self.transforms(q).items():
                    frame["walker"][name].set_transform(transform)
                if follow:
                    frame.set_transform(mtf.translation_matrix(-views[k].target))
        return anim

    def show_run(self, t, q, fps: float, camera: str) -> tuple[Frames, list[CameraView]]:
        """Check the run, draw everything at its first frame; returns frames and views."""
        t, q = _check_trajectory(t, q, self.walker.q_names)
        fps = _check_positive(fps, "fps", "frames/s")
        camera = _check_camera(camera)
        frames = resample(t, q, fps)
        x_min, x_max, _, _ = self.visuals.bounds(frames.q)
        self.draw((x_min, x_max))
        self.set_pose(frames.q[:, 0])
        views = plan_camera(self.visuals, frames, self.treads, camera)
        self.set_camera(views[0])
        return frames, views


def _meshcat_geometry(link: LinkVisual) -> mg.Geometry:
    if link.shape == "Cylinder":
        length, radius = link.size
        return mg.Cylinder(length, radius)
    if link.shape == "Sphere":
        return mg.Sphere(link.size[0])
    return mg.Box(list(link.size))


# ============================================================================ HTML export
class _OfflineBridge(ZMQWebSocketBridge):
    """meshcat's server logic (scene tree, static page) in process, without sockets.

    Requests go straight to the server's own ``handle_zmq``, so the exported page is
    the one a running meshcat server would give, and no port or process is needed.
    """

    def __init__(self):  # the parent's __init__ binds sockets: none are needed here
        self.tree = SceneTree()
        self.websocket_pool = set()
        self.web_url = ""
        self.zmq_socket = self
        self._reply = b""

    def send(self, data: bytes) -> None:  # the reply that would go back over ZeroMQ
        self._reply = data

    def forward_to_websockets(self, frames) -> None:  # no browser is connected
        pass

    def request(self, frames: list[bytes]) -> bytes:
        self.handle_zmq(frames)
        return self._reply


class _OfflineWindow(ViewerWindow):
    """A meshcat ViewerWindow whose server is an in-process :class:`_OfflineBridge`."""

    def __init__(self):  # the parent's __init__ connects to a server
        self.bridge = _OfflineBridge()
        self.server_proc = None
        self.zmq_url = None
        self.web_url = None

    def send(self, command) -> None:
        data = command.lower()
        frames = [data["type"].encode(), data["path"].encode(), umsgpack.packb(data)]
        reply = self.bridge.request(frames)
        if reply != b"ok":
            raise FiveLinkError(f"meshcat scene rejected {data['type']}: {reply.decode()}")

    def get_scene(self) -> str:
        return self.bridge.request([b"get_scene"]).decode("utf-8")

    def close(self) -> None:
        pass


def offline_visualizer() -> meshcat.Visualizer:
    """A meshcat Visualizer with no server (the scene is kept in process); its
    ``static_html()`` gives the self-contained page. Draw into it, then :func:`export_html`."""
    return meshcat.Visualizer(window=_OfflineWindow())


def export_html(vis: meshcat.Visualizer, path: str | Path) -> Path:
    """Write ``vis.static_html()`` to ``path`` atomically; returns the path."""
    return _atomic_write(Path(path), vis.static_html().encode("utf-8"))


def write_html(
    walker: Walker,
    t,
    q,
    stairs: Sequence[tuple[float, float, float]],
    path: str | Path,
    fps: float = 30.0,
    *,
    camera: str = "auto",
    loop: bool = False,
    lateral_offset: float = LATERAL_OFFSET,
) -> Path:
    """Write the run as one self-contained HTML page (meshcat viewer and animation inlined,
    opens with no server), atomically; returns the path.

    t (T,) [s], q (7, T) physical leg labels, stairs treads (x_start, x_end, z_top) [m];
    fps [frames/s] of the animation; ``camera`` one of CAMERA_MODES; ``loop`` repeats the
    playback (otherwise it plays once and holds the last frame; the viewer's
    Animations menu replays it).
    """
    vis = offline_visualizer()
    scene = WalkerScene(walker, stairs, vis, lateral_offset)
    frames, views = scene.show_run(t, q, fps, camera)
    repetitions = math.inf if loop else 1
    vis.set_animation(scene.animation(frames, views), play=True, repetitions=repetitions)
    return export_html(vis, path)


def html_commands(html: str) -> list[dict]:
    """The meshcat commands embedded in an exported page, decoded (for checks)."""
    marker = 'fetch("data:application/octet-binary;base64,'
    commands = []
    for chunk in html.split(marker)[1:]:
        payload = chunk.split('"', 1)[0]
        commands.append(umsgpack.unpackb(base64.b64decode(payload)))
    return commands


# ============================================================================ live view
def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _warn_if_exposed(host: str) -> None:
    if not _is_loopback(host):
        warnings.warn(
            f"the meshcat viewer listens on {host!r}: it is reachable from the network "
            f"(anyone who can reach it sees the scene); use host='127.0.0.1' to keep it local",
            UserWarning,
            stacklevel=3,
        )


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def _run_meshcat_server(web_host: str) -> None:
    """Body of the server process: meshcat's server, web port bound to ``web_host`` only,
    command socket on 127.0.0.1 only. Prints ``zmq_url=`` and ``web_url=`` lines."""

    class Bridge(ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            # meshcat calls app.listen(port): that binds every interface
            app.listen = functools.partial(app.listen, address=web_host)
            return app

    bridge = Bridge(host="127.0.0.1")
    bridge.web_url = f"http://{_url_host(web_host)}:{bridge.fileserver_port}/static/"
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    sys.stdout = open(os.devnull, "w")  # nobody reads the pipe from here on
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


def _start_server(host: str) -> tuple[subprocess.Popen, str, object]:
    """Start the server process; returns (process, zmq_url, its stderr file)."""
    code = (
        "import sys; from fivelink.viz import _run_meshcat_server; _run_meshcat_server(sys.argv[1])"
    )
    stderr = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", code, host],
        stdout=subprocess.PIPE,
        stderr=stderr,
        stdin=subprocess.DEVNULL,
        start_new_session=True,  # Ctrl-C in the terminal reaches us, not the server
    )
    try:
        urls = {}
        while len(urls) < 2:
            line = proc.stdout.readline()
            if not line:
                proc.wait()
                stderr.seek(0)
                tail = stderr.read().decode(errors="replace").strip().splitlines()[-5:]
                raise FiveLinkError(
                    f"the meshcat server on {host!r} exited with code {proc.returncode} "
                    f"before it started: {' | '.join(tail) or 'no message'}"
                )
            key, _, value = line.decode().strip().partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
    except BaseException:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        stderr.close()
        raise
    return proc, urls["zmq_url"], stderr


class _ServerWindow(ViewerWindow):
    """A meshcat ViewerWindow on a server process started here; ``close`` stops it.

    Replies are awaited in short polls that check the server is still running, so a
    server that died raises instead of blocking for ever, and Ctrl-C is seen at once.
    """

    reply_timeout = 10.0  # [s] for every request but ``wait``

    def __init__(self, server_proc: subprocess.Popen, zmq_url: str, server_stderr):
        self._proc = server_proc  # the parent's __init__ already sends a request
        self._server_stderr = server_stderr
        try:
            super().__init__(zmq_url=zmq_url, start_server=False, server_args=[])
        except BaseException:
            self.close()
            raise
        self.server_proc = server_proc
        atexit.register(self.close)

    def connect_zmq(self) -> None:
        # meshcat connects twice while it starts; close the socket it replaces
        if getattr(self, "zmq_socket", None) is not None:
            self.zmq_socket.close(linger=0)
        super().connect_zmq()

    def _receive(self, timeout: float | None) -> bytes:
        waited = 0.0
        while not self.zmq_socket.poll(200):
            waited += 0.2
            if self._proc.poll() is not None:
                raise FiveLinkError(
                    f"the meshcat server process ended (exit code {self._proc.returncode})"
                )
            if timeout is not None and waited >= timeout:
                raise FiveLinkError(f"the meshcat server did not answer within {timeout:g} s")
        return self.zmq_socket.recv()

    def request_web_url(self) -> str:
        self.zmq_socket.send(b"url")
        return self._receive(self.reply_timeout).decode("utf-8")

    def send(self, command) -> None:
        data = command.lower()
        frames = [data["type"].encode(), data["path"].encode(), umsgpack.packb(data)]
        self.zmq_socket.send_multipart(frames)
        self._receive(self.reply_timeout)

    def wait(self) -> str:
        """Block until a browser has the page open."""
        self.zmq_socket.send(b"wait")
        return self._receive(None).decode("utf-8")

    def close(self) -> None:
        """Close the command socket and stop the server process (idempotent)."""
        atexit.unregister(self.close)
        if getattr(self, "zmq_socket", None) is not None:
            self.zmq_socket.close(linger=0)
        proc = self._proc
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()
        self._server_stderr.close()


def _stream(scene: WalkerScene, frames: Frames, views: Sequence[CameraView], loop: bool) -> None:
    """Pose the walker frame by frame at wall-clock pace; frames more than one period
    late are skipped (the last one never) so the playback keeps real time."""
    follow = _follows(views, frames)
    period = 1.0 / frames.fps
    last = frames.times.size - 1
    while True:
        start = time.monotonic()
        for k, q in enumerate(frames.q.T):
            due = start + frames.times[k] - frames.times[0]
            lag = time.monotonic() - due
            if lag < 0:
                time.sleep(-lag)
            elif lag > period and k < last:
                continue
            scene.set_pose(q)
            if follow:
                scene.set_camera(views[k])
        if not loop:
            return
        time.sleep(0.5)  # a short hold on the last frame before the run starts again


def serve(
    walker: Walker,
    t,
    q,
    stairs: Sequence[tuple[float, float, float]],
    host: str = "127.0.0.1",
    loop: bool = False,
    realtime: bool = True,
    open_browser: bool = False,
    *,
    fps: float = 30.0,
    camera: str = "auto",
    lateral_offset: float = LATERAL_OFFSET,
) -> meshcat.Visualizer:
    """Show the run live in the browser from a meshcat server on ``host``; returns the
    Visualizer (``vis.url()`` its address; ``vis.close()`` stops the server).

    The URL is printed. ``realtime=True``: this function poses the walker at the run's
    own pace (frames at ``fps``) and returns after the run, or repeats it until Ctrl-C
    with ``loop=True``; a browser opened later shows the current pose. ``realtime=False``:
    the run goes to the browser as a meshcat animation (played at real time by the
    browser, repeated forever with ``loop=True``, replayable from the viewer's Animations
    menu, also for a browser that connects later) and this function returns at once.
    ``open_browser`` opens the URL and waits for the page to connect before playing.
    A host other than a loopback address warns: the viewer is then reachable from the
    network. Ctrl-C while this function runs stops the server, then propagates.
    """
    t, q = _check_trajectory(t, q, walker.q_names)
    fps = _check_positive(fps, "fps", "frames/s")
    camera = _check_camera(camera)
    treads = _check_stairs(stairs)
    _warn_if_exposed(host)
    proc, zmq_url, server_stderr = _start_server(host)
    vis = meshcat.Visualizer(window=_ServerWindow(proc, zmq_url, server_stderr))
    try:
        scene = WalkerScene(walker, treads, vis, lateral_offset)
        frames, views = scene.show_run(t, q, fps, camera)
        if open_browser:
            if webbrowser.open(vis.url(), new=2):
                vis.wait()
            else:
                warnings.warn(f"no web browser could be opened; open {vis.url()}", stacklevel=2)
        if realtime:
            _stream(scene, frames, views, loop)
        else:
            repetitions = math.inf if loop else 1
            vis.set_animation(scene.animation(frames, views), play=True, repetitions=repetitions)
    except BaseException as err:
        vis.close()
        if isinstance(err, KeyboardInterrupt):
            print(f"stopped; the meshcat server at {vis.url()} is closed", flush=True)
        raise
    return vis


# ============================================================================ filmstrip
def plot_filmstrip(
    walker: Walker,
    t,
    q,
    stairs: Sequence[tuple[float, float, float]],
    path: str | Path,
    n_frames: int = 12,
    *,
    title: str | None = None,
    dpi: int = 150,
) -> Path:
    """Side view (x right, z up) of the walker at ``n_frames`` instants evenly spread over
    the run, drawn over each other on the stairs (earlier poses fainter); written
    atomically, format from the file suffix (png, svg, pdf); returns the path.

    The sticks are the URDF cylinders placed by Pinocchio, in the URDF colours; the legs
    are drawn in the sagittal plane itself (no lateral offset).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t, q = _check_trajectory(t, q, walker.q_names)
    treads = _check_stairs(stairs)
    if isinstance(n_frames, bool) or not isinstance(n_frames, (int, np.integer)) or n_frames < 1:
        raise StateError(f"n_frames is {n_frames!r}; it must be a positive integer")
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    visuals = _WalkerVisuals(walker, lateral_offset=0.0)
    instants = np.linspace(t[0], t[-1], int(n_frames))
    poses = np.vstack([np.interp(instants, t, row) for row in q]) if t.size > 1 else q[:, :1]
    x_min, x_max, z_min, z_max = visuals.bounds(poses)

    fig = Figure(figsize=(min(16.0, max(6.0, 1.6 * (x_max - x_min) + 2.0)), 4.5))
    canvas = FigureCanvasAgg(fig)
    if fmt not in canvas.get_supported_filetypes():
        raise StateError(
            f"file suffix {path.suffix!r} of '{path}' is not an image format; "
            f"formats: {', '.join(sorted(canvas.get_supported_filetypes()))}"
        )
    ax = fig.add_subplot()
    _plot_ground(ax, treads, (x_min, x_max))
    n_poses = poses.shape[1]
    for i, pose in enumerate(poses.T):
        alpha = 1.0 if n_poses == 1 else 0.25 + 0.75 * i / (n_poses - 1)
        _plot_stick_figure(ax, visuals, pose, alpha, layer=i)
    ax.set_aspect("equal")
    ax.set_xlim(x_min - 0.3, x_max + 0.3)
    ax.set_ylim(min(z_min, 0.0, *(treads[:, 2] if len(treads) else [])) - 0.15, z_max + 0.15)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    _plot_legend(ax, visuals)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt, dpi=dpi)
    return _atomic_write(path, buffer.getvalue())


def _plot_ground(ax, treads: np.ndarray, x_range: tuple[float, float]) -> None:
    from matplotlib.patches import Rectangle

    for box in stair_boxes(treads, x_range):
        width, height = box.x_end - box.x_start, box.z_top - box.z_bottom
        rectangle = Rectangle(
            (box.x_start, box.z_bottom), width, height, facecolor=box.rgb, edgecolor="0.35"
        )
        rectangle.set(linewidth=0.6, zorder=1)
        ax.add_patch(rectangle)


_PLOT_DEPTH = {"left": 0, "body": 1, "right": 2}  # seen from -y, the right leg is in front


def _plot_stick_figure(ax, visuals: _WalkerVisuals, q: np.ndarray, alpha: float, layer: int):
    """One pose: cylinders as lines as thick as the links, other visuals and toes as dots;
    a higher ``layer`` draws the whole pose above the lower ones."""
    for name, points in visuals.sagittal_points(q).items():
        element = visuals.elements[name]
        zorder = 10 + 3 * layer + _PLOT_DEPTH[element.side]
        colour = element.rgba[:3]
        if isinstance(element, LinkVisual) and element.shape == "Cylinder":
            width = max(1.0, 60.0 * element.size[1])  # [pt] from the radius [m]
            ax.plot(*points.T, color=colour, lw=width, alpha=alpha, zorder=zorder,
                    solid_capstyle="round")  # fmt: skip
        else:
            ax.plot(*points.T, "o", color=colour, ms=4, alpha=alpha, zorder=zorder)


def _plot_legend(ax, visuals: _WalkerVisuals) -> None:
    from matplotlib.lines import Line2D

    handles = []
    for side, label in (("right", "right leg"), ("left", "left leg"), ("body", "torso")):
        link = next((v for v in visuals.links if v.side == side), None)
        if link is not None:
            handles.append(Line2D([], [], color=link.rgba[:3], lw=3, label=label))
    ax.legend(handles=handles, loc="upper left", fontsize=8, frameon=False)
