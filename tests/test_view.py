"""``xft view``: the page in a real headless Chromium.

World matrices come from pxr's UsdGeom.XformCache (USD scene) or are written by hand (an
animated YAML scene); the test projects them through the page's camera and looks for the
exact axis colours (x red, y green, z blue) in a screenshot where the axes must be. The
panel a click opens is read back and compared with XformCache and scipy.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from view_browser import SKIP_REASON, chromium, console_errors, page_status, project, screenshot
from xformtree import load
from xformtree.view import view_html
from xformtree.view.payload import view_payload

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
XFT = Path(sys.executable).with_name("xft")
COLOURS = {0: (255, 0, 0), 1: (0, 255, 0), 2: (0, 0, 255)}

needs_chromium = pytest.mark.skipif(chromium() is None, reason=SKIP_REASON)


def write_page(scene: Path, out: Path, *args: str) -> Path:
    proc = subprocess.run(
        [str(XFT), "view", str(scene), "-o", str(out), *args], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    return out


def xform_cache_worlds(usd: Path) -> dict[str, np.ndarray]:
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(usd))
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    out = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Xformable):
            out[str(prim.GetPath())] = np.array(cache.GetLocalToWorldTransform(prim)).T
    return out


def axis_segments(worlds: dict[str, np.ndarray], length: float) -> dict[str, np.ndarray]:
    """Per frame: origin and the three axis tips (4, 3), axes normalized to ``length``."""
    out = {}
    for path, m in worlds.items():
        cols = m[:3, :3].T  # rows: the frame's x, y, z axes in world
        tips = m[:3, 3] + length * cols / np.linalg.norm(cols, axis=1, keepdims=True)
        out[path] = np.vstack([m[:3, 3], tips])
    return out


def colour_found(img: np.ndarray, p0: np.ndarray, p1: np.ndarray, rgb: tuple[int, ...]) -> bool:
    """Is the exact colour within 2 px of the segment p0-p1 (its outer 65%)?"""
    h, w, _ = img.shape
    for f in np.linspace(0.35, 0.95, 9):
        x, y = np.round(p0 + f * (p1 - p0)).astype(int)
        patch = img[max(0, y - 2) : min(h, y + 3), max(0, x - 2) : min(w, x + 3)]
        if (patch == rgb).all(axis=2).any():
            return True
    return False


def check_axes_in_picture(img: np.ndarray, status: dict, segments: dict[str, np.ndarray]):
    hits, tried = {0: 0, 1: 0, 2: 0}, {0: 0, 1: 0, 2: 0}
    for seg in segments.values():
        px = project(status["camera"], status["viewport"], seg)
        for a in range(3):
            if np.linalg.norm(px[a + 1] - px[0]) < 6:  # seen end-on: too short to check
                continue
            tried[a] += 1
            hits[a] += colour_found(img, px[0], px[a + 1], COLOURS[a])
    for a in range(3):
        assert tried[a] >= 1
        assert hits[a] >= 0.8 * tried[a], f"axis {a}: {hits[a]} of {tried[a]} found"
    # A negative control: the corner of the picture is background.
    assert tuple(img[status["viewport"][1] - 3, 3]) not in COLOURS.values()


@needs_chromium
def test_usd_scene_renders_axes_where_xform_cache_puts_them(tmp_path):
    usd = SAMPLES / "robot_arm.usda"
    page = write_page(usd, tmp_path / "robot.html")
    status, stderr = page_status(page)
    assert status["ready"] and status["errors"] == [], status["errors"]
    assert console_errors(stderr) == []
    worlds = xform_cache_worlds(usd)
    assert status["frames"] == len(worlds)
    img = screenshot(page, tmp_path / "robot.png")
    assert status["viewport"] == [900, 600]
    check_axes_in_picture(img, status, axis_segments(worlds, status["axis_length"]))


def _numbers(block: str) -> np.ndarray:
    return np.array([float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", block)])


@needs_chromium
def test_click_shows_local_and_world_matrices(tmp_path):
    from pxr import Usd, UsdGeom

    usd = SAMPLES / "robot_arm.usda"
    page = write_page(usd, tmp_path / "robot.html")
    status, _ = page_status(page)
    worlds = xform_cache_worlds(usd)
    target = "/base/shoulder/elbow"
    x, y = project(status["camera"], status["viewport"], worlds[target][None, :3, 3])[0]
    clicked, _ = page_status(page, f"click={x:.1f},{y:.1f}")
    assert clicked["errors"] == []
    assert clicked["selected"] == target
    panel = clicked["panel"]
    local_text = panel.split("local matrix")[1].split("world matrix")[0]
    world_text = panel.split("world matrix")[1].split("world decomposition")[0]
    decomp = panel.split("world decomposition (M = T·R·S)")[1]
    stage = Usd.Stage.Open(str(usd))
    local = np.array(
        UsdGeom.Xformable(stage.GetPrimAtPath(target)).GetLocalTransformation(
            Usd.TimeCode.Default()
        )
    ).T
    np.testing.assert_allclose(_numbers(local_text).reshape(4, 4), local, atol=1e-6)
    np.testing.assert_allclose(_numbers(world_text).reshape(4, 4), worlds[target], atol=1e-6)
    lines = {ln.split()[0]: ln for ln in decomp.strip().splitlines()}
    w = worlds[target]
    np.testing.assert_allclose(_numbers(lines["translate"])[-3:], w[:3, 3], atol=1e-6)
    quat = Rotation.from_matrix(w[:3, :3]).as_quat()[[3, 0, 1, 2]]
    quat *= np.sign(quat[0]) or 1
    np.testing.assert_allclose(_numbers(lines["quat"].split("wxyz")[1]), quat, atol=1e-6)
    euler = Rotation.from_matrix(w[:3, :3]).as_euler("xyz", degrees=True)
    np.testing.assert_allclose(_numbers(lines["euler"].split("xyz")[1])[:3], euler, atol=1e-5)
    # A click on empty background selects nothing.
    empty, _ = page_status(page, "click=3,590")
    assert empty["selected"] is None and empty["panel"] is None


ANIMATED = """\
frames:
  - name: cart
    keyframes:
      - {time: 0, translate: [0, 0, 0], orient: [1, 0, 0, 0]}
      - {time: 10, translate: [4, 0, 0], orient: [0, 0, 0, 1]}
  - name: mast
    parent: cart
    translate: [0, 1, 0]
  - name: flag
    parent: mast
    translate: [0.5, 1, 0]
"""


def hand_worlds(t: float) -> dict[str, np.ndarray]:
    """The scene above by hand: the cart slides along x and turns about z by 18°·t."""
    a = np.radians(180.0 * t / 10)
    c, s = np.cos(a), np.sin(a)
    cart = np.array([[c, -s, 0, 0.4 * t], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    mast = cart @ np.array([[1, 0, 0, 0], [0, 1, 0, 1], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    flag = mast @ np.array([[1, 0, 0, 0.5], [0, 1, 0, 1], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    return {"/cart": cart, "/cart/mast": mast, "/cart/mast/flag": flag}


@needs_chromium
def test_time_slider_moves_the_frames(tmp_path):
    scene = tmp_path / "cart.yaml"
    scene.write_text(ANIMATED)
    page = write_page(scene, tmp_path / "cart.html", "--samples", "11")
    for k in (0, 4, 10):
        status, stderr = page_status(page, f"sample={k}")
        assert status["errors"] == [] and console_errors(stderr) == []
        assert status["sample"] == k and status["time"] == pytest.approx(k)
        worlds = hand_worlds(float(k))
        got = {p["path"]: p["origin"] for p in status["probe"]}
        ref = project(status["camera"], status["viewport"],
                      np.array([w[:3, 3] for w in worlds.values()]))  # fmt: skip
        np.testing.assert_allclose([got[p] for p in worlds], ref, atol=0.5)
        img = screenshot(page, tmp_path / f"cart{k}.png", f"sample={k}")
        check_axes_in_picture(img, status, axis_segments(worlds, status["axis_length"]))


# --- the page itself (no browser) ---------------------------------------------------------


def paths_of(payload: dict) -> list[str]:
    """Paths as the page joins them: the parent's path, a slash, the name."""
    out: list[str] = []
    for name, parent in zip(payload["names"], payload["parents"], strict=True):
        out.append((out[parent] if parent >= 0 else "") + "/" + name)
    return out


def test_payload_uses_only_the_scene_api():
    """The YAML and USD robot arms give the same page data for the frames they share (the
    USD stage has mesh prims as frames too): no reader is special."""
    import base64

    a, _ = view_payload(load(SAMPLES / "robot_arm.yaml"), meshes=False)
    b, _ = view_payload(load(SAMPLES / "robot_arm.usda"), meshes=False)
    wa = np.frombuffer(base64.b64decode(a["world"]), "<f8").reshape(-1, 4, 4)
    wb = np.frombuffer(base64.b64decode(b["world"]), "<f8").reshape(-1, 4, 4)
    paths_a, paths_b = paths_of(a), paths_of(b)
    assert paths_a == load(SAMPLES / "robot_arm.yaml").paths()
    assert paths_b == load(SAMPLES / "robot_arm.usda").paths()
    shared = [p for p in paths_a if p in paths_b]
    assert len(shared) == len(paths_a) == 5
    for p in shared:
        i, j = paths_a.index(p), paths_b.index(p)
        np.testing.assert_allclose(wa[i], wb[j], atol=1e-9, err_msg=p)
    assert a["animation"] == {} and a["times"] is None


def test_page_is_self_contained(tmp_path):
    page, warnings = view_html(load(SAMPLES / "robot_arm.yaml"))
    assert warnings == []
    assert "http://" not in page.split('id="xft-three"')[0]
    assert not re.search(r"<script[^>]*\ssrc=", page)  # nothing loaded from elsewhere
    assert page.count("</script>") == 3  # three.js, the data, the viewer: none ends early
    data = page.split('id="xft-data" type="application/json">')[1].split("</script>")[0]
    import json

    assert len(json.loads(data)["meshes"]) == 5


def test_animated_payload_samples_the_time_range(tmp_path):
    scene = tmp_path / "cart.yaml"
    scene.write_text(ANIMATED)
    data, _ = view_payload(load(scene), samples=6)
    assert data["times"] == pytest.approx([0, 2, 4, 6, 8, 10])
    assert data["animation"]["moving"] == [0, 1, 2]


def test_cli_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("frames: 3\n")
    proc = subprocess.run(
        [str(XFT), "view", str(bad), "-o", str(tmp_path / "x.html")], capture_output=True, text=True
    )
    assert proc.returncode == 1 and proc.stderr.startswith(f"xformtree: error: {bad}:1:")
    assert not (tmp_path / "x.html").exists()
    empty = tmp_path / "empty.yaml"
    empty.write_text("frames: []\n")
    proc = subprocess.run(
        [str(XFT), "view", str(empty), "-o", str(tmp_path / "e.html")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 1 and "nothing to view" in proc.stderr
    scene = tmp_path / "cart.yaml"
    scene.write_text(ANIMATED)
    proc = subprocess.run([str(XFT), "view", str(scene), "-o", str(scene)], capture_output=True)
    assert proc.returncode == 1 and b"never overwrites its inputs" in proc.stderr
    assert scene.read_text() == ANIMATED
