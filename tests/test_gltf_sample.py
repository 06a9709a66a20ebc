"""samples/crane.gltf: reproduced by samples/make_gltf.py, and its world matrices at the
authored pose and along its animation equal values computed by hand here."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import xformtree

SAMPLES = Path(__file__).parent.parent / "samples"
CRANE = SAMPLES / "crane.gltf"


def ry(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def tr(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = x, y, z
    return m


def test_the_script_reproduces_the_sample() -> None:
    spec = importlib.util.spec_from_file_location("make_gltf", SAMPLES / "make_gltf.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.text() == CRANE.read_text()


def hook_world(jib_deg: float, trolley_x: float, hook_y: float) -> np.ndarray:
    return tr(10, 0, -5) @ tr(0, 20, 0) @ ry(jib_deg) @ tr(trolley_x, -0.6, 0) @ tr(0, hook_y, 0)


# jib: slerp between 90° keys every 2 s; trolley: Hermite with zero tangents between
# x = 2 (t=0), 9 (t=4), 2 (t=8), h(s) = 2s³ − 3s² + 1; hook: STEP −1, −7 (t=3), −1 (t=6).
@pytest.mark.parametrize(
    "time, jib, x, y",
    [
        (None, 0.0, 2.0, -1.0),
        (-2.0, 0.0, 2.0, -1.0),
        (1.0, 45.0, 2 + 7 * (1 - (2 * 0.25**3 - 3 * 0.25**2 + 1)), -1.0),
        (3.0, 135.0, 2 + 7 * (1 - (2 * 0.75**3 - 3 * 0.75**2 + 1)), -7.0),
        (5.0, 225.0, 9 * 0.84375 + 2 * 0.15625, -7.0),
        (6.0, 270.0, 5.5, -1.0),
        (9.0, 360.0, 2.0, -1.0),
    ],
)
def test_hook_world_by_hand(time, jib, x, y) -> None:
    scene = xformtree.load(CRANE)
    got = scene.world_of("/crane/tower/jib/trolley/hook", time)
    np.testing.assert_allclose(got, hook_world(jib, x, y), atol=1e-6, err_msg=f"t={time}")


def test_sample_is_check_clean_and_animated() -> None:
    from xformtree.scene.check import check_scene

    assert check_scene(CRANE) == []
    scene = xformtree.load(CRANE)
    assert scene.time_range == (0.0, 8.0)
    assert [f.mesh_source.label for f in scene.frames[1:]] == [
        "mesh 0 (tower)",
        "mesh 1 (jib)",
        "mesh 2 (trolley)",
        "mesh 3 (hook)",
        "mesh 4 (counterweight)",
    ]
