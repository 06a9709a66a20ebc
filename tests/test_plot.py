"""``xft plot`` / ``xformtree.plot.figure``: pictures that draw the right thing in the right place.

Expected positions are hand computations from the sample files (written out below) or USD's
UsdGeom.XformCache; they are projected with the camera the picture reports
(``PlotResult.camera``, the projection the drawing used), and the pixels there must have
the axis colours (x red, y green, z blue), the black origin dot, or the mesh's grey. Where
the view fixes the screen directions (``top``, ``front``), the directions are checked
against the hand-written expectation too, so a camera that projects to the wrong place
fails even though drawing and test share it.
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

import xformtree
from xformtree.errors import XformtreeError
from xformtree.plot.figure import (
    animate_scene,
    camera_rotation,
    fit_camera,
    parse_size,
    parse_times,
    parse_view,
    plot_scene,
)
from xformtree.scene.model import Scene

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"
SAMPLE_FILES = sorted(SAMPLES.glob("*.yaml"))
CAR = SAMPLES / "car.yaml"
SOLAR = SAMPLES / "solar_system.yaml"
ARM = SAMPLES / "robot_arm.yaml"
SIZE = (320, 240)

C30, S30 = math.cos(math.radians(30)), math.sin(math.radians(30))


# --- pixel helpers -------------------------------------------------------------------------


def rgb(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def is_red(p):
    return (p[..., 0] > 150) & (p[..., 0] - np.maximum(p[..., 1], p[..., 2]) > 80)


def is_green(p):
    return (p[..., 1] > 110) & (p[..., 1] - np.maximum(p[..., 0], p[..., 2]) > 50)


def is_blue(p):
    return (p[..., 2] > 150) & (p[..., 2] - np.maximum(p[..., 0], p[..., 1]) > 60)


def is_dark(p):
    return p.max(axis=-1) < 90


def is_grey(p):
    spread = p.max(axis=-1) - p.min(axis=-1)
    return (spread < 40) & (p.max(axis=-1) < 238) & (p.max(axis=-1) > 60)


def is_white(p):
    return p.min(axis=-1) > 245


def near(img, xy, test, radius: int = 2) -> bool:
    """Whether any pixel within `radius` of pixel position xy (column, row) passes `test`."""
    c, r = int(math.floor(xy[0])), int(math.floor(xy[1]))
    h, w = img.shape[:2]
    win = img[
        max(r - radius, 0) : min(r + radius + 1, h), max(c - radius, 0) : min(c + radius + 1, w)
    ]
    return bool(win.size and test(win).any())


COLOR_TESTS = {"x": is_red, "y": is_green, "z": is_blue}


def assert_triad(img, camera, origin, axes, length, *, where: str):
    """The dot at `origin`, and each axis's colour along 55-90% of its length; `axes` maps
    "x"/"y"/"z" to world directions (or is a list of the first ones, x first)."""
    origin = np.asarray(origin, float)
    assert near(img, camera.project(origin)[0], is_dark, 1), f"{where}: no origin dot"
    if not isinstance(axes, dict):
        axes = dict(zip("xyz", axes, strict=False))
    for name, direction in axes.items():
        pts = origin + np.outer([0.55, 0.65, 0.75, 0.85, 0.9], length * np.asarray(direction))
        hits = [near(img, px, COLOR_TESTS[name]) for px in camera.project(pts)]
        assert sum(hits) >= 4, f"{where}: axis {name} not drawn where expected ({hits})"


# --- every sample ----------------------------------------------------------------------------


@pytest.mark.parametrize("sample", SAMPLE_FILES, ids=[p.stem for p in SAMPLE_FILES])
def test_every_sample_draws_a_picture_of_the_asked_size(sample, tmp_path):
    scene = xformtree.load(sample)
    # check_me.yaml lacks a mesh file on purpose: only --meshes none can draw it
    missing = any(f.code == "missing-mesh" for f in scene.findings)
    out = tmp_path / "p.png"
    time = 45.0 if sample.name == "solar_system.yaml" else None
    res = plot_scene(scene, out, size=SIZE, time=time, meshes="none" if missing else "wire")
    img = rgb(out)
    assert img.shape == (SIZE[1], SIZE[0], 3)
    assert (~is_white(img)).mean() > 0.005, "almost blank"
    for name, test in COLOR_TESTS.items():
        assert test(img).sum() > 20, f"no {name} axis colour at all"
    assert len(res.shown) == len(scene)
    assert [p.name for p in tmp_path.iterdir()] == ["p.png"], "temporary files left behind"


def test_sizes_are_exact(tmp_path):
    scene = xformtree.load(ARM)
    for w, h in [(333, 251), (64, 480), (1000, 100)]:
        out = tmp_path / f"{w}x{h}.png"
        plot_scene(scene, out, size=(w, h), meshes="none")
        assert Image.open(out).size == (w, h)


def test_svg_output(tmp_path):
    out = tmp_path / "car.svg"
    plot_scene(xformtree.load(CAR), out, meshes="solid")
    root = ET.parse(out).getroot()
    assert root.tag.endswith("svg")
    # 800x600 pixels at 100 dpi = 8 x 6 inches = 576 x 432 points
    assert (root.get("width"), root.get("height")) == ("576pt", "432pt")
    assert len(list(root.iter("{http://www.w3.org/2000/svg}path"))) > 50


# --- right place, right colour ---------------------------------------------------------------

# /car in car.yaml: translate [3, 0, -2], rotate [0, 30, 0] -> W = T(3, 0, -2)·Ry(30°);
# Ry(θ) = [[c, 0, s], [0, 1, 0], [-s, 0, c]], so its columns (the axes) are:
CAR_ORIGIN = (3.0, 0.0, -2.0)
CAR_AXES = ((C30, 0.0, -S30), (0.0, 1.0, 0.0), (S30, 0.0, C30))
CAR_W = np.array([[C30, 0, S30, 3.0], [0, 1, 0, 0], [-S30, 0, C30, -2.0], [0, 0, 0, 1]])


@pytest.mark.parametrize("view", ["iso", "front", "side", "top", "-120,20"])
def test_triad_of_a_known_frame_is_where_it_belongs(view, tmp_path):
    out = tmp_path / "car.png"
    res = plot_scene(
        xformtree.load(CAR), out, frames=["/car"], axes_length=0.8, view=view, size=(400, 300)
    )
    img = rgb(out)
    cam = res.camera
    # the axes not seen end-on: in the top view (Y up) the car's y axis points at the viewer
    names = "xyz"
    axes = {
        n: a
        for n, a in zip(names, CAR_AXES, strict=True)
        if np.linalg.norm(cam.rotation[:2] @ a) > 0.3
    }
    assert list(axes) == (["x", "z"] if view == "top" else ["x", "y", "z"])
    assert_triad(img, cam, CAR_ORIGIN, axes, 0.8, where=view)
    if view == "iso":
        # Ry(-30°) would put the x axis at (c, 0, s): nothing red there
        wrong = np.asarray(CAR_ORIGIN) + np.outer([0.7, 0.85], 0.8 * np.array([C30, 0, S30]))
        assert not any(near(img, px, is_red) for px in cam.project(wrong))


def test_front_view_of_a_y_up_scene(tmp_path):
    """Y up: front = X to the right, Y up the screen (hand expectation, not the camera's)."""
    out = tmp_path / "front.png"
    res = plot_scene(xformtree.load(CAR), out, frames=["/car"], axes_length=0.8, view="front")
    o, x_tip, y_tip = res.camera.project([CAR_ORIGIN, (3.8, 0, -2), (3, 0.8, -2)])
    assert x_tip[0] > o[0] + 10 and abs(x_tip[1] - o[1]) < 1e-6  # +X: right
    assert y_tip[1] < o[1] - 10 and abs(y_tip[0] - o[0]) < 1e-6  # +Y: up (rows grow down)
    img = rgb(out)
    # the car's x axis (c, 0, -s) seen from the front: to the right, length c·L
    assert near(img, o + [0.8 * 0.8 * C30 * res.camera.pixels_per_unit, 0], is_red)
    assert near(img, o - [0, 0.8 * 0.8 * res.camera.pixels_per_unit], is_green)


def test_top_view_of_a_z_up_scene_at_a_time(tmp_path):
    """solar_system.yaml is Z up. At t = 90 the earth's orbit arm is Rz(90°) (its key), so
    the earth, translate (10, 0, 0) under it, is at (0, 10, 0) with x -> +Y, y -> -X, z -> +Z.
    Seen from the top (X right, Y up the screen): red points up, green left."""
    out = tmp_path / "top.png"
    scene = xformtree.load(SOLAR)
    res = plot_scene(
        scene, out, time=90, view="top", frames=["/sun", "/sun/earth_orbit/earth"],
        axes_length=2.0, meshes="none",
    )  # fmt: skip
    img = rgb(out)
    o, x_tip, y_tip = res.camera.project([(0, 10, 0), (0, 12, 0), (-2, 10, 0)])
    assert x_tip[1] < o[1] - 10 and abs(x_tip[0] - o[0]) < 1e-6
    assert y_tip[0] < o[0] - 10 and abs(y_tip[1] - o[1]) < 1e-6
    assert_triad(img, res.camera, (0, 10, 0), [(0, 1, 0), (-1, 0, 0)], 2.0, where="earth")
    sun = res.camera.project([(0, 0, 0)])[0]
    assert near(img, sun, is_dark, 1)
    # at t = 0 the earth is at (10, 0, 0) instead
    res0 = plot_scene(scene, out, time=0, view="top", frames=["/sun", "/sun/earth_orbit/earth"],
                      axes_length=2.0, meshes="none")  # fmt: skip
    img0 = rgb(out)
    assert_triad(img0, res0.camera, (10, 0, 0), [(1, 0, 0), (0, 1, 0)], 2.0, where="t=0")


def test_up_axis_points_up_the_screen():
    for az, el in [parse_view("iso"), (-60, 30), (10, -20), (170, 45)]:
        for up, vec in [("Y", (0, 1, 0)), ("Z", (0, 0, 1))]:
            r = camera_rotation(az, el, up)
            assert abs(r[0] @ vec) < 1e-12, "up is not vertical on the screen"
            assert r[1] @ vec > 0.5, f"up points down ({up}, {az}, {el})"
            np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(r) > 0
    # Y up, top view: X to the right, -Z up the screen, +Y towards the viewer
    np.testing.assert_allclose(camera_rotation(*parse_view("top"), "Y"),
                               [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)  # fmt: skip
    # Z up, front: X right, Z up, viewer at -Y; side: viewer at +X, Y to the right
    np.testing.assert_allclose(camera_rotation(*parse_view("front"), "Z"),
                               [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(camera_rotation(*parse_view("side"), "Z"),
                               [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-12)  # fmt: skip


def test_fit_camera_has_equal_scales_and_contains_the_points():
    rot = camera_rotation(-45, 30, "Z")
    pts = np.array([[0, 0, 0], [10, 0, 0], [0, 1, 0], [0, 0, 3]], float)
    cam = fit_camera(rot, pts, (400, 100))
    ppu_x = 400 / (cam.xlim[1] - cam.xlim[0])
    ppu_y = 100 / (cam.ylim[1] - cam.ylim[0])
    assert ppu_x == pytest.approx(ppu_y)
    px = cam.project(pts)
    assert (px[:, 0] >= 0.1 * 400 - 1e-9).all() and (px[:, 0] <= 0.9 * 400 + 1e-9).all()
    assert (px[:, 1] >= 0.1 * 100 - 1e-9).all() and (px[:, 1] <= 0.9 * 100 + 1e-9).all()


def test_meshes_are_drawn_on_their_frames(tmp_path):
    """The body's vertices (read by trimesh, moved by the hand-written W of /car) lie on
    grey wire lines, inside the shaded surface with --meshes solid, and on white without
    meshes."""
    import trimesh

    body = trimesh.load(SAMPLES / "meshes" / "car" / "body.obj", force="mesh")
    world = body.vertices @ CAR_W[:3, :3].T + CAR_W[:3, 3]
    scene = xformtree.load(CAR)
    results = {}
    for mode in ("wire", "solid", "none"):
        out = tmp_path / f"{mode}.png"
        res = plot_scene(scene, out, frames=["/car"], meshes=mode, axes_length=0.3, labels=False)
        results[mode] = (rgb(out), res.camera)
    img, cam = results["wire"]
    px = cam.project(world)
    assert np.mean([near(img, p, is_grey, 1) for p in px]) > 0.9
    img, cam = results["solid"]
    px = cam.project(world)
    assert np.mean([near(img, p, lambda q: ~is_white(q), 1) for p in px]) > 0.9
    centre = cam.project(world.mean(axis=0))[0]  # inside the body: shaded, not white
    assert near(img, centre, is_grey, 0) and not near(img, centre, is_white, 3)
    # without meshes the camera only frames the triad: just no grey wire anywhere (the
    # caption strip at the top and the world axes at the bottom left excepted)
    img, _ = results["none"]
    body = img[16:-90]
    assert is_grey(body).sum() < 40
    assert is_grey(results["wire"][0][16:-90]).sum() > 1000


@pytest.mark.skipif(
    importlib.util.find_spec("xformtree.io.usd.read") is None,
    reason="no USD reader",
)
def test_usd_scene_frames_and_meshes(tmp_path):
    from pxr import Usd, UsdGeom

    usda = SAMPLES / "robot_arm.usda"
    scene = xformtree.load(usda)
    out = tmp_path / "arm.png"
    res = plot_scene(scene, out, axes_length=0.05)
    img = rgb(out)
    stage = Usd.Stage.Open(str(usda))
    cache = UsdGeom.XformCache()
    for path in ("/base", "/base/shoulder", "/base/shoulder/elbow"):
        m = np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(path))).T  # row -> column
        axes = [m[:3, k] / np.linalg.norm(m[:3, k]) for k in range(3)]
        assert_triad(img, res.camera, m[:3, 3], axes, 0.05, where=path)
    assert is_grey(img).sum() > 500, "the stage's meshes are missing"


def test_frames_glob_selects(tmp_path):
    scene = xformtree.load(CAR)
    res = plot_scene(scene, tmp_path / "w.png", frames=["/car/wheel_*"], meshes="none")
    assert [scene.paths()[i] for i in res.shown] == [
        "/car/wheel_fl", "/car/wheel_fr", "/car/wheel_rl", "/car/wheel_rr",
    ]  # fmt: skip


def test_default_axes_length_follows_the_scene_size(tmp_path):
    # robot arm: its parts are tenths of a metre; the solar system: units of 10
    arm = plot_scene(xformtree.load(ARM), tmp_path / "a.png", meshes="none").axes_length
    sol = plot_scene(xformtree.load(SOLAR), tmp_path / "s.png", meshes="none").axes_length
    assert 0.02 < arm < 0.2
    assert 0.3 < sol < 3


# --- animation -------------------------------------------------------------------------------


def test_animated_gif(tmp_path):
    out = tmp_path / "year.gif"
    scene = xformtree.load(SOLAR)
    res = animate_scene(scene, out, times=parse_times("0:90:45"), size=(240, 180),
                        frames=["/sun", "/sun/earth_orbit/earth"], meshes="none")  # fmt: skip
    assert res.times == [0.0, 45.0, 90.0]
    gif = Image.open(out)
    assert gif.n_frames == 3 and gif.size == (240, 180)
    # the earth at (10, 0, 0) in the first picture, at (0, 10, 0) in the last, one camera
    (e0, e90) = res.camera.project([(10, 0, 0), (0, 10, 0)])
    gif.seek(0)
    first = np.asarray(gif.convert("RGB")).astype(int)
    gif.seek(2)
    last = np.asarray(gif.convert("RGB")).astype(int)
    assert near(first, e0, is_dark, 1) and not near(first, e90, is_dark, 2)
    assert near(last, e90, is_dark, 1) and not near(last, e0, is_dark, 2)


def test_animation_needs_times_or_keyframes(tmp_path):
    with pytest.raises(XformtreeError, match="no keyframes"):
        animate_scene(xformtree.load(ARM), tmp_path / "a.gif")


def test_missing_pillow_and_matplotlib_are_clear(tmp_path, monkeypatch):
    scene = xformtree.load(SOLAR)
    monkeypatch.setitem(sys.modules, "PIL", None)
    with pytest.raises(XformtreeError, match="pip install pillow"):
        animate_scene(scene, tmp_path / "a.gif", times=[0, 1])
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(XformtreeError, match=r"pip install 'xformtree\[plot\]'"):
        plot_scene(scene, tmp_path / "a.png")
    assert list(tmp_path.iterdir()) == []


# --- bad input -------------------------------------------------------------------------------


def test_parsers():
    assert parse_view("front") == (-90.0, 0.0)
    assert parse_view(" -60,30 ") == (-60.0, 30.0)
    for bad in ("sideways", "1,2,3", "10,91", "nan,0", ""):
        with pytest.raises(XformtreeError):
            parse_view(bad)
    assert parse_size("800x600") == (800, 600)
    for bad in ("800", "0x10", "800x-1", "10x10", "axb", "9000x100"):
        with pytest.raises(XformtreeError):
            parse_size(bad)
    np.testing.assert_array_equal(parse_times("0:1:0.25"), [0, 0.25, 0.5, 0.75, 1])
    np.testing.assert_array_equal(parse_times("0:0.3:0.1"), [0, 0.1, 0.2, 0.30000000000000004])
    for bad in ("0:1", "0:1:0", "1:0:1", "a:b:c", "0:1e9:1e-3"):
        with pytest.raises(XformtreeError):
            parse_times(bad)


def test_library_errors(tmp_path):
    scene = xformtree.load(ARM)
    with pytest.raises(XformtreeError, match="does not exist"):
        plot_scene(scene, tmp_path / "no" / "such" / "a.png")
    with pytest.raises(XformtreeError, match="unknown view"):
        plot_scene(scene, tmp_path / "a.png", view="diagonal")
    with pytest.raises(XformtreeError, match="no frame"):
        plot_scene(scene, tmp_path / "a.png", frames=["/nothing"])
    with pytest.raises(XformtreeError, match=r"\.png or \.svg"):
        plot_scene(scene, tmp_path / "a.jpg")
    empty = Scene([], np.zeros((0, 4, 4)))
    with pytest.raises(XformtreeError, match="no frames"):
        plot_scene(empty, tmp_path / "a.png")
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def cli(monkeypatch):
    """Invoke ``xft`` in-process (click's runner), through the root group's error handling."""
    from xformtree_cli import main as cli_main

    def run(*args: str):
        return CliRunner().invoke(cli_main.main, list(args))

    return run


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--view", "diagonal"], 2, "unknown view 'diagonal'"),
        (["--size", "800"], 2, "expected WxH"),
        (["--axes-length", "0"], 2, "expected a finite number > 0"),
        (["--meshes", "shaded"], 2, "'shaded' is not one of"),
        (["-o", "{tmp}/a.gif"], 2, "a .gif needs --animate"),
        (["--animate"], 2, ".gif"),
        (["--times", "0:1:1"], 2, "--times needs --animate"),
        (["-o", "{tmp}/a.gif", "--animate", "--time", "3"], 2, "--time draws one picture"),
        (["-o", "{tmp}/a.gif", "--animate", "--times", "0:1"], 2, "expected A:B:STEP"),
        (["-o", "{tmp}/missing/a.png"], 1, "missing: output folder does not exist"),
        (["--frames", "/nope/*"], 1, "no frame matches '/nope/*'"),
        (["-o", "{tmp}/a.gif", "--animate"], 1, "no keyframes"),
    ],
)
def test_cli_bad_input(cli, tmp_path, args, code, message):
    if "-o" not in args:
        args = ["-o", "{tmp}/a.png", *args]
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    res = cli("plot", str(ARM), *args)
    assert res.exit_code == code, res.output
    assert message in res.stderr
    assert "Traceback" not in res.stderr
    assert res.stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_cli_missing_mesh_is_an_error_unless_meshes_none(cli, tmp_path):
    out = tmp_path / "c.png"
    res = cli("plot", str(SAMPLES / "check_me.yaml"), "-o", str(out))
    assert res.exit_code == 1
    assert "check_me.yaml:40:15: mesh file not found: meshes/check_me/missing.obj" in res.stderr
    assert not out.exists()
    res = cli("plot", str(SAMPLES / "check_me.yaml"), "-o", str(out), "--meshes", "none")
    assert res.exit_code == 0, res.stderr
    assert "warning: " in res.stderr and out.exists()


def test_cli_empty_scene(cli, tmp_path):
    scene = tmp_path / "empty.yaml"
    scene.write_text("frames: []\n")
    res = cli("plot", str(scene), "-o", str(tmp_path / "e.png"))
    assert res.exit_code == 1
    assert "empty.yaml: the scene has no frames: nothing to plot" in res.stderr


# --- the console script, in a real process ---------------------------------------------------

XFT = str(Path(sys.executable).with_name("xft"))


def xft(*args: str) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        [XFT, *args], capture_output=True, text=True, timeout=120,
        cwd=ROOT,
    )  # fmt: skip
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


def test_cli_subprocess_png_and_gif(tmp_path):
    png = tmp_path / "arm.png"
    proc = xft("plot", "samples/robot_arm.yaml", "-o", str(png), "--size", "300x200",
               "--view", "front", "--meshes", "solid")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""
    assert f"wrote {png} (300x200, 5 frames, time: default)" in proc.stderr
    assert Image.open(png).size == (300, 200)
    gif = tmp_path / "moon.gif"
    proc = xft("plot", "samples/solar_system.yaml", "-o", str(gif), "--animate",
               "--times", "0:27:9", "--size", "160x120", "--fps", "4")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    im = Image.open(gif)
    assert im.n_frames == 4 and im.size == (160, 120) and im.info["duration"] == 250


def test_importing_plot_does_not_import_matplotlib():
    code = "import sys, xformtree.plot.figure; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "False", out.stderr


def test_dense_scene_short_triads_no_names(tmp_path):
    """1,000 root frames on a 10x10x10 grid one unit apart: the triads stay shorter than
    the spacing (0.06 of the diagonal alone would be 0.94) and are all still drawn."""
    g = np.stack(np.meshgrid(*[np.arange(10.0)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    local = np.tile(np.eye(4), (len(g), 1, 1))
    local[:, :3, 3] = g
    scene = Scene.from_arrays([f"/f{i}" for i in range(len(g))], np.full(len(g), -1), local)
    out = tmp_path / "grid.png"
    res = plot_scene(scene, out, size=SIZE, meshes="none")
    assert 0.2 < res.axes_length < 0.6
    img = rgb(out)
    for test in COLOR_TESTS.values():
        assert test(img).sum() > 100
