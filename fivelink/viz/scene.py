"""The walker on its stairs in a meshcat scene: the drawing, the frames, the camera.

The drawing is the model: every link is the cylinder of its URDF ``<visual>`` (radius,
length, colour read with Pinocchio's visual model), placed by Pinocchio forward
kinematics; the toes are small spheres at the ``right_toe`` / ``left_toe`` frames. The
model is planar; the drawing moves the right leg ``lateral_offset`` towards the camera
(-y) and the left leg as far away (+y), so both legs stay visible from the side. Each
tread is a box from a common floor level up to its top; a floor at z = 0 runs up to
the first tread and a landing at the last tread's height runs on past the last one.

Camera (``camera=``): ``"fit"`` is a fixed side view that holds the whole run;
``"follow"`` a closer side view centred on the walker (smoothed over
``FOLLOW_SMOOTHING``); ``"auto"`` (default) fits when the run fits at a distance of at
most ``FIT_MAX_DISTANCE`` and follows otherwise. meshcat 0.3's orbit controls always
look at the world origin, so the camera stays put and the drawn content is shifted to
put the view's target there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ModelError, StateError
from ..robot.model import Walker
from ._meshcat import Animation, meshcat, mg, mtf
from .runs import check_fps, check_stairs, check_trajectory

__all__ = [
    "CAMERA_MODES",
    "LATERAL_OFFSET",
    "WalkerScene",
    "WalkerVisuals",
    "LinkVisual",
    "StairBox",
    "stair_boxes",
    "Frames",
    "resample",
    "CameraView",
    "plan_camera",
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


def _check_camera(camera: str) -> str:
    if camera not in CAMERA_MODES:
        raise StateError(
            f"camera {camera!r} is not a camera mode; modes: {', '.join(CAMERA_MODES)}"
        )
    return camera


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


class WalkerVisuals:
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


def follow_views(visuals: WalkerVisuals, frames: Frames) -> list[CameraView]:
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
    visuals: WalkerVisuals, frames: Frames, treads: np.ndarray, camera: str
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
        self.treads = check_stairs(stairs)
        self.vis = vis
        self.visuals = WalkerVisuals(walker, lateral_offset)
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
        t, q = check_trajectory(t, q, self.walker.q_names)
        fps = check_fps(fps)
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
