"""The run as one self-contained HTML page (meshcat's static export): opens with no server.

meshcat's own server logic (scene tree, static page) runs in process without sockets,
so the exported page is the one a running meshcat server would give.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Sequence
from pathlib import Path

from ..errors import ViewerError
from ..fileio import write_bytes
from ..robot.model import Walker
from ._meshcat import SceneTree, ViewerWindow, ZMQWebSocketBridge, meshcat, umsgpack
from .scene import LATERAL_OFFSET, WalkerScene

__all__ = ["offline_visualizer", "export_html", "write_html", "html_commands"]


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
            raise ViewerError(f"meshcat scene rejected {data['type']}: {reply.decode()}")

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
    return write_bytes(Path(path), vis.static_html().encode("utf-8"))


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
