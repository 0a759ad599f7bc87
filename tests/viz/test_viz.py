"""The browser animation and the filmstrip: the drawing is the model, the HTML page is one
self-contained file written atomically, a headless browser shows robot and stairs, the
live server listens on loopback only and stops when closed."""

from __future__ import annotations

import colorsys
import json
import os
import re
import shutil
import subprocess
import time
import urllib.error
import urllib.request
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from fivelink import StateError, ViewerError, fileio
from fivelink.robot import coordinates
from fivelink.viz import figures, runs, server
from fivelink.viz import html as page
from fivelink.viz import scene as viewer

# A single-stance pose (stance toe at the origin) from the 0.05 m stair gait, rounded.
Q0 = np.array([-0.4423, 0.6366, 0.1178, 2.1660, 0.5013, 3.0865, 0.7103])
STAIRS = [(0.25, 0.65, 0.05), (0.65, 1.05, 0.10)]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="no Chromium executable on PATH (Debian: apt-get install -y chromium)",
)


def swing_run(duration: float = 1.0, n: int = 41) -> tuple[np.ndarray, np.ndarray]:
    """The walker on its right leg swinging the left leg forward, knee bent mid-swing."""
    t = np.linspace(0.0, duration, n)
    s = t / duration
    q = np.tile(Q0[:, None], (1, n))
    q[5] = Q0[5] + (2.3 - Q0[5]) * s
    q[6] = Q0[6] + 0.6 * np.sin(np.pi * s)
    return t, q


def files_in(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# ------------------------------------------------------------------------ the HTML page
def test_write_html_is_one_self_contained_file(walker, tmp_path):
    t, q = swing_run()
    out = tmp_path / "pages" / "run.html"
    assert page.write_html(walker, t, q, STAIRS, out, fps=30) == out
    assert files_in(out.parent) == ["run.html"]  # no temporary file left
    html = out.read_text()
    assert 0.5e6 < len(html) < 3e6  # the viewer's JavaScript (~0.85 MB) plus the scene
    # nothing to fetch: no external scripts, styles or images; drawing commands are data:
    assert not re.search(r"<script[^>]*\bsrc\s*=", html)
    assert not re.search(r"<link[^>]*\bhref\s*=", html)
    assert not re.search(r"<img[^>]*\bsrc\s*=\s*[\"'](?!data:)", html)
    commands = page.html_commands(html)
    assert len(commands) > 10
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert anim["options"]["play"] is True
    clips = {a["path"].rsplit("/", 1)[-1]: a["clip"] for a in anim["animations"]}
    expected = {"torso_0", "right_thigh_0", "right_shin_0", "left_thigh_0", "left_shin_0"}
    assert expected | {"right_toe", "left_toe"} == set(clips)
    n_frames = 31  # 1 s at 30 frames/s, both ends included
    for clip in clips.values():
        assert clip["fps"] == 30
        assert all(len(track["keys"]) == n_frames for track in clip["tracks"])
    # the animation carries the model: the left toe's last key is Pinocchio's swing toe
    position = next(tr for tr in clips["left_toe"]["tracks"] if tr["name"] == ".position")
    x, y, z = position["keys"][-1]["value"]
    toe = np.array(walker.p_swing(q[:, -1])).ravel()
    np.testing.assert_allclose([x, z], toe, atol=1e-9)
    assert y == pytest.approx(viewer.LATERAL_OFFSET)


def test_write_html_replaces_atomically(walker, tmp_path, monkeypatch):
    t, q = swing_run(n=5)
    out = tmp_path / "run.html"
    out.write_text("old page")
    page.write_html(walker, t, q, STAIRS, out)
    assert out.read_text().lstrip().startswith("<!DOCTYPE html>")
    assert files_in(tmp_path) == ["run.html"]

    def broken_replace(src, dst):
        raise OSError("disk full")

    out.write_text("old page")
    monkeypatch.setattr(fileio.os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        page.write_html(walker, t, q, STAIRS, out)
    assert out.read_text() == "old page"  # the old file is whole,
    assert files_in(tmp_path) == ["run.html"]  # and the temporary one is gone


def test_empty_stairs_draw_a_flat_floor(walker, tmp_path):
    t, q = swing_run(n=5)
    page.write_html(walker, t, q, [], tmp_path / "flat.html")
    commands = page.html_commands((tmp_path / "flat.html").read_text())
    stairs = [c["path"] for c in commands if c["type"] == "set_object" and "/stairs/" in c["path"]]
    assert stairs == ["/meshcat/run/stairs/floor"]


def test_stair_boxes_share_one_floor_level():
    treads = runs.check_stairs([(0.65, 1.05, 0.10), (0.25, 0.65, 0.05)])  # any order
    boxes = viewer.stair_boxes(treads, (-0.5, 2.0))
    assert [b.name for b in boxes] == ["floor", "tread_0", "tread_1", "landing"]
    assert {b.z_bottom for b in boxes} == {-viewer.FLOOR_THICKNESS}
    assert [b.z_top for b in boxes] == [0.0, 0.05, 0.10, 0.10]
    assert boxes[0].x_end == boxes[1].x_start == 0.25
    assert boxes[-1].x_start == 1.05
    assert boxes[0].x_start < -0.5 and boxes[-1].x_end > 2.0
    descending = viewer.stair_boxes(runs.check_stairs([(0.3, 0.7, -0.2)]), (0.0, 1.0))
    assert {b.z_bottom for b in descending} == {-0.2 - viewer.FLOOR_THICKNESS}


# ------------------------------------------------------------------------ the drawing is the model
def test_drawing_is_the_model(walker):
    """Sizes and colours are the URDF's; placements are Pinocchio's (toes = p_stance,
    p_swing of the symbolic model, cylinder ends = joints), legs off the plane by the
    stated offset."""
    root = ET.parse(walker.urdf_path).getroot()
    colours = {m.get("name"): m.find("color").get("rgba") for m in root.findall("material")}
    scene = viewer.WalkerScene(walker, STAIRS, page.offline_visualizer())
    links = {link.name: link for link in scene.visuals.links}
    for link_xml in root.findall("link"):
        cylinder = link_xml.find("visual/geometry/cylinder")
        if cylinder is None:
            continue
        link = links[link_xml.get("name") + "_0"]
        assert link.shape == "Cylinder"
        np.testing.assert_allclose(
            link.size, [float(cylinder.get("length")), float(cylinder.get("radius"))]
        )
        rgba = colours[link_xml.find("visual/material").get("name")].split()
        np.testing.assert_allclose(link.rgba, [float(c) for c in rgba], atol=1e-6)

    rng = np.random.default_rng(3)
    lo = np.array([-1.0, 0.3, -1.0, 1.5, -0.5, 1.5, -0.5])
    hi = np.array([1.0, 1.0, 1.0, 4.5, 2.0, 4.5, 2.0])
    for _ in range(5):
        q = rng.uniform(lo, hi)
        transforms = scene.transforms(q)
        points = scene.visuals.sagittal_points(q)
        stance = np.array(walker.p_stance(q)).ravel()
        swing = np.array(walker.p_swing(q)).ravel()
        np.testing.assert_allclose(transforms["right_toe"][[0, 2], 3], stance, atol=1e-12)
        np.testing.assert_allclose(transforms["left_toe"][[0, 2], 3], swing, atol=1e-12)
        assert transforms["right_toe"][1, 3] == pytest.approx(-viewer.LATERAL_OFFSET)
        assert transforms["left_toe"][1, 3] == pytest.approx(viewer.LATERAL_OFFSET)
        # the shin runs from the knee to the toe; the thigh from the hip to the knee
        for side, toe in (("right", stance), ("left", swing)):
            thigh, shin = points[f"{side}_thigh_0"], points[f"{side}_shin_0"]
            np.testing.assert_allclose(thigh[0], q[:2], atol=1e-12)
            np.testing.assert_allclose(thigh[1], shin[0], atol=1e-12)
            np.testing.assert_allclose(shin[1], toe, atol=1e-12)
        # meshcat's cylinder axis (its y) is drawn along the link's z axis
        torso = transforms["torso_0"]
        pitch = q[2]
        np.testing.assert_allclose(torso[:3, 1], [np.sin(pitch), 0.0, np.cos(pitch)], atol=1e-12)


def test_camera_fit_holds_the_run_and_long_runs_are_followed(walker):
    t, q = swing_run()
    frames = viewer.resample(t, q, 30.0)
    scene = viewer.WalkerScene(walker, STAIRS, page.offline_visualizer())
    (view,) = viewer.plan_camera(scene.visuals, frames, scene.treads, "auto")
    tan_half = np.tan(np.radians(viewer.CAMERA_FOV_DEG) / 2)
    x_min, x_max, z_min, z_max = scene.visuals.bounds(frames.q)
    assert abs(x_max - view.target[0]) < view.distance * tan_half * viewer.ASSUMED_ASPECT
    assert abs(x_min - view.target[0]) < view.distance * tan_half * viewer.ASSUMED_ASPECT
    assert abs(z_max - view.target[2]) < view.distance * tan_half
    assert abs(z_min - view.target[2]) < view.distance * tan_half

    long_q = q.copy()
    long_q[0] += np.linspace(0.0, 8.0, t.size)  # 8 m of travel: too far to fit
    long_frames = viewer.resample(t, long_q, 30.0)
    views = viewer.plan_camera(scene.visuals, long_frames, scene.treads, "auto")
    assert len(views) == long_frames.times.size
    assert views[-1].target[0] - views[0].target[0] > 6.0
    anim = scene.animation(long_frames, views)
    assert any(path.lower() == "/meshcat/run" for path in anim.clips)  # the view moves


def test_resample_keeps_both_ends_and_repeated_times():
    t = np.array([0.0, 0.5, 0.5, 1.05])  # an impact: two samples at one time
    q = np.tile(np.arange(7.0)[:, None], (1, 4)) + t
    frames = viewer.resample(t, q, 10.0)
    assert frames.times[0] == 0.0 and frames.times[-1] == 1.05
    assert np.all(np.diff(frames.times) > 0)
    np.testing.assert_allclose(frames.q[:, -1], q[:, -1])
    single = viewer.resample(t[:1], q[:, :1], 30.0)
    assert single.q.shape == (7, 1)


# ------------------------------------------------------------------------ labels
def test_physical_labels_swap_the_legs_where_the_left_leg_stands(walker):
    rng = np.random.default_rng(0)
    q_coord = rng.uniform(-1, 1, (7, 6))
    stance_is_right = np.array([True, True, False, False, True, False])
    q_phys = coordinates.physical_labels(q_coord, stance_is_right)
    for k, right in enumerate(stance_is_right):
        expected = q_coord[:, k] if right else walker.relabel_matrix @ q_coord[:, k]
        np.testing.assert_array_equal(q_phys[:, k], expected)
    np.testing.assert_array_equal(coordinates.physical_labels(q_phys, stance_is_right), q_coord)
    np.testing.assert_array_equal(coordinates.physical_labels(q_coord, [1, 1, 0, 0, 1, 0]), q_phys)
    with pytest.raises(StateError, match=r"stance_is_right has shape \(5,\); expected \(6,\)"):
        coordinates.physical_labels(q_coord, stance_is_right[:5])
    with pytest.raises(StateError, match="booleans"):
        coordinates.physical_labels(q_coord, [0, 1, 2, 0, 1, 0])
    with pytest.raises(StateError, match=r"q has shape \(6, 7\); expected \(7,\) or \(7, T\)"):
        coordinates.physical_labels(q_coord.T, stance_is_right)


# ------------------------------------------------------------------------ bad input
def _bad(t=None, q=None, stairs=None, **kwargs):
    """(t, q, stairs), kwargs of a good short run with the given parts replaced."""
    t_good, q_good = swing_run(n=5)
    t = t_good if t is None else t
    q = q_good if q is None else q
    return (t, q, STAIRS if stairs is None else stairs), kwargs


def _with_nan(index):
    _, q = swing_run(n=5)
    q[index] = np.nan
    return q


@pytest.mark.parametrize(
    "args, kwargs, message",
    [
        (*_bad(t=np.zeros((5, 1))), r"t has shape \(5, 1\); expected \(T,\)"),
        (*_bad(t=np.array([]), q=np.zeros((7, 0))), r"t is empty"),
        (*_bad(q=np.zeros((6, 5))), r"q has shape \(6, 5\); expected \(7, 5\)"),
        (*_bad(q=np.zeros((5, 7))), r"q has shape \(5, 7\).*pass q\.T"),
        (*_bad(q=_with_nan((3, 2))), r"q\[3, 2\] \(q1_right\) at t = 0.5 s is nan"),
        (*_bad(t=np.array([0.0, 0.1, np.inf, 0.3, 0.4])), r"t\[2\] is inf"),
        (*_bad(t=np.array([0.0, 0.2, 0.1, 0.3, 0.4])), r"t decreases at sample 2"),
        (*_bad(stairs=[(0.0, 0.5)]), r"stairs\[0\] = \(0.0, 0.5\); each tread is"),
        (*_bad(stairs=[(0.5, 0.5, 0.1)]), r"stairs\[0\] has x_end = 0.5 m <= x_start"),
        (*_bad(stairs=[(0.0, 0.5, np.nan)]), r"stairs\[0\] .* non-finite"),
        (*_bad(stairs=[(0.0, 0.5, 0.1), (0.4, 0.9, 0.2)]), r"stairs\[0\] .* stairs\[1\] .*overlap"),
        (*_bad(fps=0.0), r"fps is 0.0; it must be a finite number > 0 \[frames/s\]"),
        (*_bad(camera="top"), r"camera 'top' is not a camera mode; modes: auto, fit, follow"),
    ],
)
def test_bad_input_names_the_bad_value(walker, tmp_path, args, kwargs, message):
    out = tmp_path / "run.html"
    with pytest.raises(StateError, match=message):
        page.write_html(walker, *args, out, **kwargs)
    assert files_in(tmp_path) == []


# ------------------------------------------------------------------------ run files
def test_run_file_round_trip(walker, tmp_path):
    t, q = swing_run(n=7)
    path = runs.save_run(tmp_path / "run.json", t, q, STAIRS)
    assert files_in(tmp_path) == ["run.json"]
    run = runs.load_run(path)
    np.testing.assert_array_equal(run.t, t)
    np.testing.assert_array_equal(run.q, q)
    assert run.stairs == STAIRS
    doc = json.loads(path.read_text())
    assert doc["format"] == "fivelink-run" and doc["labels"] == "physical"
    assert doc["q_names"] == list(walker.q_names)
    # the same object under "run" of a command's result object
    result = {"command": "climb", "params": {}, "metrics": {}, "rows": [], "run": doc}
    (tmp_path / "result.json").write_text(json.dumps(result))
    np.testing.assert_array_equal(runs.load_run(tmp_path / "result.json").q, q)


def test_run_file_errors_name_the_file(tmp_path):
    with pytest.raises(StateError, match=r"run file not found: .*nope.json"):
        runs.load_run(tmp_path / "nope.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(StateError, match=r"bad.json' is not readable JSON"):
        runs.load_run(tmp_path / "bad.json")
    (tmp_path / "other.json").write_text('{"command": "info"}')
    with pytest.raises(StateError, match=r"other.json' is not a run file"):
        runs.load_run(tmp_path / "other.json")
    (tmp_path / "short.json").write_text('{"format": "fivelink-run", "version": 1, "t": []}')
    with pytest.raises(StateError, match=r"short.json' has no 'q', 'stairs'"):
        runs.load_run(tmp_path / "short.json")
    doc = {"format": "fivelink-run", "version": 1, "t": [0, 1], "q": [[0, 0]] * 6, "stairs": []}
    (tmp_path / "rows.json").write_text(json.dumps(doc))
    with pytest.raises(StateError, match=r"rows.json': q has shape \(6, 2\); expected \(7, 2\)"):
        runs.load_run(tmp_path / "rows.json")


# ------------------------------------------------------------------------ filmstrip
def colour_mask(rgb: np.ndarray, target, hue_tol=10.0, sat_tol=0.1) -> np.ndarray:
    """Pixels (H, W, 3) in [0, 1] of the target colour's hue and saturation, any shade:
    the lights change a surface's brightness, not its hue."""
    from PIL import Image

    hsv = np.asarray(Image.fromarray((rgb * 255).astype(np.uint8)).convert("HSV")) / 255.0
    h, s, _ = colorsys.rgb_to_hsv(*target[:3])
    hue_diff = np.abs((hsv[..., 0] - h + 0.5) % 1.0 - 0.5) * 360.0
    return (hue_diff < hue_tol) & (np.abs(hsv[..., 1] - s) < sat_tol) & (hsv[..., 2] > 0.2)


def read_png(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB")) / 255.0


RIGHT_RGB, LEFT_RGB = (0.20, 0.40, 0.80), (0.90, 0.50, 0.15)  # the URDF materials


def test_filmstrip_png(walker, tmp_path):
    t, q = swing_run()
    out = figures.plot_filmstrip(walker, t, q, STAIRS, tmp_path / "strip.png", n_frames=6)
    assert files_in(tmp_path) == ["strip.png"]
    image = read_png(out)
    assert image.shape[0] > 300 and image.shape[1] > 600
    assert colour_mask(image, RIGHT_RGB).sum() > 200
    assert colour_mask(image, LEFT_RGB).sum() > 200
    assert colour_mask(image, viewer.STAIR_RGB).sum() > 200
    with pytest.raises(StateError, match="n_frames is 0; it must be a positive integer"):
        figures.plot_filmstrip(walker, t, q, STAIRS, tmp_path / "none.png", n_frames=0)
    with pytest.raises(StateError, match=r"'\.xyz' is not an image format"):
        figures.plot_filmstrip(walker, t, q, STAIRS, tmp_path / "strip.xyz")
    assert files_in(tmp_path) == ["strip.png"]


# ------------------------------------------------------------------------ headless browser
def _start_chromium(page: str, png: Path, profile: Path) -> subprocess.Popen:
    """Headless Chromium on a page (file path or URL), writing png after 3 s of virtual
    time (however slow the machine, the page's scripts, and for the live view the
    scene arriving over its WebSocket, get that long; a real-time --timeout let a
    loaded machine shoot the live view before the robot arrived)."""
    url = page if page.startswith("http") else Path(page).resolve().as_uri()
    command = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        "--window-size=1000,700",
        "--virtual-time-budget=3000",
        f"--screenshot={png}",
        url,
    ]
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def screenshot(page: str, png: Path, workdir: Path, attempts: int = 3, timeout: float = 40.0):
    """Render page to png with headless Chromium. Chromium is done when it exits or
    when its PNG has kept its size for 1 s (with a live WebSocket it can write the
    PNG and never exit). Headless Chromium now and then hangs before it draws anything
    (seen here under load, and reported for --virtual-time-budget): a run that has not
    finished in `timeout` s is killed and started again with a fresh profile."""
    for attempt in range(attempts):
        png.unlink(missing_ok=True)
        proc = _start_chromium(page, png, workdir / f"profile_{png.stem}_{attempt}")
        deadline, size, since = time.monotonic() + timeout, -1, time.monotonic()
        while proc.poll() is None and time.monotonic() < deadline:
            current = png.stat().st_size if png.exists() else -1
            if current != size:
                size, since = current, time.monotonic()
            elif size > 0 and time.monotonic() - since >= 1.0:
                break
            time.sleep(0.1)
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        if png.exists() and png.stat().st_size > 0:
            return
    raise AssertionError(f"headless Chromium drew nothing for {page} in {attempts} runs")


def colour_counts(png: Path) -> dict[str, int]:
    image = read_png(png)
    return {
        "right": int(colour_mask(image, RIGHT_RGB).sum()),
        "left": int(colour_mask(image, LEFT_RGB).sum()),
        "stairs": int(colour_mask(image, viewer.STAIR_RGB).sum()),
    }


@pytest.mark.browser
@needs_chromium
def test_headless_chromium_shows_robot_and_stairs(walker, tmp_path):
    """The page draws both legs and the stairs; two control pages (stairs without robot,
    robot without stairs) show that the check sees what is drawn, not the background."""
    t, q = swing_run()
    full = page.write_html(walker, t, q, STAIRS, tmp_path / "full.html")
    no_stairs = page.write_html(walker, t, q, [], tmp_path / "no_stairs.html")
    vis = page.offline_visualizer()
    scene = viewer.WalkerScene(walker, STAIRS, vis)
    scene.show_run(t, q, 30.0, "auto")
    scene.robot.delete()
    no_robot = page.export_html(vis, tmp_path / "no_robot.html")

    pages = {"full": full, "no_stairs": no_stairs, "no_robot": no_robot}
    for name, written in pages.items():
        screenshot(str(written), tmp_path / f"{name}.png", tmp_path)
    counts = {name: colour_counts(tmp_path / f"{name}.png") for name in pages}

    full = counts["full"]
    assert full["right"] > 1000 and full["left"] > 500 and full["stairs"] > 5000, counts
    # a few anti-aliased edge pixels may blend into a colour: allow 1 % of the real count
    assert counts["no_robot"]["right"] < 0.01 * full["right"], counts
    assert counts["no_robot"]["left"] < 0.01 * full["left"], counts
    assert counts["no_robot"]["stairs"] > 0.9 * full["stairs"], counts
    assert counts["no_stairs"]["stairs"] < 0.01 * full["stairs"], counts
    assert counts["no_stairs"]["right"] > 0.9 * full["right"], counts


# ------------------------------------------------------------------------ live server
def listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp*) listening on a TCP port."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            address, port_hex = fields[1].rsplit(":", 1)
            if int(port_hex, 16) == port and fields[3] == "0A":  # 0A = LISTEN
                found.add(address)
    return found


def get(url: str) -> tuple[int, str]:
    with urllib.request.urlopen(url, timeout=5) as response:
        return response.status, response.read().decode("utf-8", errors="replace")


def test_serve_listens_on_loopback_and_stops_on_close(walker, capsys):
    t, q = swing_run(n=5)
    vis = server.serve(walker, t, q, STAIRS, realtime=False)
    try:
        url = vis.url()
        match = re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", url)
        assert match, url
        assert url in capsys.readouterr().out  # the URL is printed
        status, body = get(url)
        assert status == 200 and "<html" in body.lower() and "MeshCat" in body
        if os.path.exists("/proc/net/tcp"):
            assert listening_addresses(int(match.group(1))) == {"0100007F"}  # 127.0.0.1 only
        proc = vis.window.server_proc
        assert proc.poll() is None
    finally:
        vis.close()
    assert proc.poll() is not None
    with pytest.raises((urllib.error.URLError, ConnectionError)):
        get(url)
    vis.close()  # closing twice is harmless


def test_serve_realtime_plays_the_run_then_returns(walker):
    t, q = swing_run(duration=0.4, n=9)
    start = time.monotonic()
    vis = server.serve(walker, t, q, STAIRS, realtime=True, fps=20)
    try:
        assert time.monotonic() - start >= 0.4  # played at the run's own pace
        assert get(vis.url())[0] == 200
    finally:
        vis.close()


def test_ctrl_c_during_playback_stops_the_server(walker, monkeypatch, capsys):
    started = []
    start_server = server._start_server

    def recording_start(host):
        started.append(start_server(host))
        return started[-1]

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(server, "_start_server", recording_start)
    monkeypatch.setattr(server, "_stream", interrupted)
    t, q = swing_run(n=5)
    with pytest.raises(KeyboardInterrupt):
        server.serve(walker, t, q, STAIRS, realtime=True, loop=True)
    ((proc, _, _),) = started
    assert proc.poll() is not None
    assert "meshcat server" in capsys.readouterr().out


def test_a_dead_server_raises_instead_of_hanging(walker):
    t, q = swing_run(n=5)
    vis = server.serve(walker, t, q, STAIRS, realtime=False)
    try:
        vis.window.server_proc.kill()
        vis.window.server_proc.wait()
        with pytest.raises(ViewerError, match="meshcat server process ended"):
            vis["walker"].set_transform(np.eye(4))
    finally:
        vis.close()


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.20", "::", "walker.example.org"])
def test_non_loopback_host_warns(host):
    with pytest.warns(UserWarning, match="reachable from the network"):
        server._warn_if_exposed(host)


@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.0.2", "::1", "localhost"])
def test_loopback_host_does_not_warn(host, recwarn):
    server._warn_if_exposed(host)
    assert not recwarn.list


@pytest.mark.browser
@needs_chromium
def test_headless_chromium_shows_the_live_view(walker, tmp_path):
    t, q = swing_run()
    vis = server.serve(walker, t, q, STAIRS, realtime=False)
    try:
        screenshot(vis.url(), tmp_path / "live.png", tmp_path)
    finally:
        vis.close()
    counts = colour_counts(tmp_path / "live.png")
    assert counts["right"] > 1000 and counts["left"] > 500 and counts["stairs"] > 5000, counts
