"""The run live in the browser from a meshcat server bound to one address.

meshcat 0.3's own server binds its web port on every network interface whatever URL it
prints, so :func:`serve` starts meshcat's server code in a process of its own whose web
server listens on ``host`` only (127.0.0.1 by default) and whose command socket (ZeroMQ)
listens on 127.0.0.1 only. ``Visualizer.close()`` stops that process; it is also
stopped when the Python process exits.
"""

from __future__ import annotations

import atexit
import functools
import ipaddress
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import warnings
import webbrowser
from collections.abc import Sequence

from ..errors import ViewerError
from ..robot.model import Walker
from ._meshcat import ViewerWindow, ZMQWebSocketBridge, meshcat, umsgpack
from .runs import check_fps, check_stairs, check_trajectory
from .scene import LATERAL_OFFSET, CameraView, Frames, WalkerScene, _check_camera, _follows

__all__ = ["serve", "check_host"]


def check_host(host: str) -> str:
    """The address a server may listen on: an IP address or a name that resolves;
    ViewerError naming it otherwise."""
    try:
        ipaddress.ip_address(host)
        return host
    except ValueError:
        pass
    try:
        socket.getaddrinfo(host, None)
    except (socket.gaierror, UnicodeError) as err:
        raise ViewerError(
            f"host {host!r} is neither an IP address nor a name that resolves ({err}); "
            f"use 127.0.0.1 for this machine only"
        ) from None
    return host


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


def _die_with(parent: int) -> None:
    """End this process when the process ``parent`` ends, however it ends (SIGKILL
    included): the kernel's parent-death signal where there is one (Linux), and a
    watch on the parent's pid everywhere."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent ended before the signal was armed
        os._exit(0)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(0)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def _run_meshcat_server(web_host: str, parent: int | None = None) -> None:
    """Body of the server process: meshcat's server, web port bound to ``web_host`` only,
    command socket on 127.0.0.1 only, ending with its ``parent``. Prints ``zmq_url=``
    and ``web_url=`` lines."""
    if parent is not None:
        _die_with(parent)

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
        "import sys; from fivelink.viz.server import _run_meshcat_server; "
        "_run_meshcat_server(sys.argv[1], int(sys.argv[2]))"
    )
    stderr = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", code, host, str(os.getpid())],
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
                raise ViewerError(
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
                raise ViewerError(
                    f"the meshcat server process ended (exit code {self._proc.returncode})"
                )
            if timeout is not None and waited >= timeout:
                raise ViewerError(f"the meshcat server did not answer within {timeout:g} s")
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
    t, q = check_trajectory(t, q, walker.q_names)
    fps = check_fps(fps)
    camera = _check_camera(camera)
    treads = check_stairs(stairs)
    check_host(host)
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
