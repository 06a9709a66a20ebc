"""``xformtree.vector`` and ``xft vec``: references are hand values written here, scipy's
Rotation (frames) and trimesh.transformations (points and directions through a 4x4)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh.transformations as tt
from scipy.spatial.transform import Rotation

from xformtree import vector as v
from xformtree.errors import XformtreeError

XFT = Path(sys.executable).with_name("xft")
RNG = np.random.default_rng(7)


def xft(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    out = subprocess.run(
        [str(XFT), *args], input=stdin, capture_output=True, text=True, timeout=60, check=False
    )
    assert "Traceback" not in out.stderr, out.stderr
    return out


# --- library -----------------------------------------------------------------------------


def test_dot_cross_norm_hand_values():
    a, b = [1.0, 2.0, 3.0], [-4.0, 5.0, 6.0]
    assert v.vec_dot(a, b) == 1 * -4 + 2 * 5 + 3 * 6
    np.testing.assert_array_equal(
        v.vec_cross(a, b), [2 * 6 - 3 * 5, 3 * -4 - 1 * 6, 1 * 5 - 2 * -4]
    )
    np.testing.assert_array_equal(v.vec_cross([1, 0, 0], [0, 1, 0]), [0, 0, 1])  # right-handed
    assert v.vec_norm([3.0, 4.0, 12.0]) == 13.0
    # No overflow or underflow of the squares.
    assert v.vec_norm([3e300, 4e300, 0]) == pytest.approx(5e300, rel=1e-15)
    assert v.vec_norm([3e-300, 4e-300, 0]) == pytest.approx(5e-300, rel=1e-15)
    np.testing.assert_allclose(v.vec_normalize([0, 3, 4]), [0, 0.6, 0.8], rtol=0, atol=1e-16)


def test_stacks_broadcast():
    a = RNG.normal(size=(50, 3))
    b = RNG.normal(size=(50, 3))
    np.testing.assert_allclose(
        v.vec_dot(a, b), [float(x @ y) for x, y in zip(a, b, strict=True)], rtol=1e-13
    )
    np.testing.assert_allclose(
        v.vec_cross(a, b),
        [[x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]]
         for x, y in zip(a, b, strict=True)],
        atol=1e-13,
    )  # fmt: skip
    n = v.vec_normalize(a)
    np.testing.assert_allclose(np.sqrt((n**2).sum(axis=1)), 1.0, rtol=1e-15)


def test_angle_accurate_near_zero_and_pi():
    assert v.vec_angle([1, 0, 0], [1, 1, 0], degrees=True) == pytest.approx(45.0, abs=1e-12)
    assert v.vec_angle([1, 0, 0], [0, 0, 2], degrees=True) == pytest.approx(90.0, abs=1e-12)
    assert v.vec_angle([1, 0, 0], [-3, 0, 0]) == pytest.approx(math.pi, abs=1e-15)
    # 1e-9 rad: arccos of the dot product would return 0 (cos(1e-9) rounds to 1).
    eps = 1e-9
    assert v.vec_angle([1, 0, 0], [math.cos(eps), math.sin(eps), 0]) == pytest.approx(eps, rel=1e-9)
    near_pi = v.vec_angle([1, 0, 0], [-math.cos(eps), math.sin(eps), 0])
    assert near_pi == pytest.approx(math.pi - eps, abs=1e-15)
    a, b = RNG.normal(size=(100, 3)), RNG.normal(size=(100, 3))
    ref = [
        math.degrees(math.acos(float(x @ y) / (np.linalg.norm(x) * np.linalg.norm(y))))
        for x, y in zip(a, b, strict=True)
    ]
    np.testing.assert_allclose(v.vec_angle(a, b, degrees=True), ref, atol=1e-6)


def test_direction_cosines():
    cos, ang = v.direction_cosines([1, 1, 0], degrees=True)
    np.testing.assert_allclose(cos, [math.sqrt(0.5), math.sqrt(0.5), 0], atol=1e-16)
    np.testing.assert_allclose(ang, [45, 45, 90], atol=1e-12)
    cos, _ = v.direction_cosines(RNG.normal(size=(20, 3)))
    np.testing.assert_allclose((cos**2).sum(axis=1), 1.0, rtol=1e-15)


def test_frame_matrix_against_scipy():
    rots = Rotation.random(30, random_state=3)
    m = rots.as_matrix()
    got = v.matrix_from_axes(m[:, :, 0], m[:, :, 1], m[:, :, 2])
    np.testing.assert_allclose(got, m, atol=1e-15)
    # The matrix maps the frame's unit x to its X axis.
    np.testing.assert_allclose(got @ [1, 0, 0], m[:, :, 0], atol=1e-15)


@pytest.mark.parametrize(
    ("axes", "words"),
    [
        (([1, 0, 0], [0, 1, 0], [0, 0, -1]), "left-handed"),
        (([1, 0, 0], [0, 2, 0], [0, 0, 1]), "not orthonormal"),
        (([1, 0, 0], [0.01, 1, 0], [0, 0, 1]), "not orthonormal"),
    ],
)
def test_frame_refused(axes, words):
    with pytest.raises(XformtreeError, match=words):
        v.matrix_from_axes(*axes)


def test_apply_against_trimesh():
    m = tt.compose_matrix(scale=[1, 2, 3], angles=[0.3, -0.2, 1.1], translate=[4, -5, 6])
    p = RNG.normal(size=(200, 3))
    np.testing.assert_allclose(v.apply_matrix(m, p), tt.transform_points(p, m), atol=1e-12)
    np.testing.assert_allclose(
        v.apply_matrix(m, p, points=False), tt.transform_points(p, m, translate=False), atol=1e-12
    )


def test_bad_inputs_located():
    with pytest.raises(XformtreeError, match="zero length") as e:
        v.vec_normalize([[1, 0, 0], [0, 0, 0]])
    assert e.value.index == 1
    with pytest.raises(XformtreeError, match="not finite") as e:
        v.vec_dot([[1, 0, 0], [1, 2, 3], [np.nan, 0, 0]], np.ones((3, 3)))
    assert e.value.index == 2
    with pytest.raises(XformtreeError, match=r"shape \(\.\.\., 3\)"):
        v.vec_norm([1, 2])
    with pytest.raises(XformtreeError, match="last row"):
        v.apply_matrix(np.ones((4, 4)), [1, 2, 3])
    with pytest.raises(XformtreeError, match="zero length"):
        v.vec_angle([1, 0, 0], [0, 0, 0])


# --- CLI ---------------------------------------------------------------------------------


def test_cli_arguments():
    assert xft("vec", "cross", "1,0,0", "0,1,0").stdout == "0 0 1\n"
    assert xft("vec", "dot", "1", "2", "3", "-4", "5", "6").stdout == "24\n"
    assert xft("vec", "angle", "1,0,0", "1,1,0").stdout == "45\n"
    out = json.loads(xft("vec", "angle", "1,0,0", "0,1,0", "--radians", "--format", "json").stdout)
    assert out["angle_rad"] == math.pi / 2 and out["convention"]["angles"] == "radians"
    assert xft("vec", "norm", "3", "4", "12").stdout == "13\n"
    assert xft("vec", "normalize", "0,3,4").stdout == "0 0.6 0.8\n"
    assert xft("vec", "cosines", "1,1,0").stdout == "0.707107 0.707107 0 45 45 90\n"


def test_cli_frame_and_apply():
    # Rz(90°): X' = y, Y' = -x; the matrix has them as columns.
    r = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    out = xft("vec", "cosines", "--frame", "0,1,0", "-1,0,0", "0,0,1", "--format", "json")
    np.testing.assert_allclose(json.loads(out.stdout)["matrix"], r, atol=1e-15)
    bad = xft("vec", "cosines", "--frame", "0,1,0", "1,0,0", "0,0,1")
    assert bad.returncode == 1 and "left-handed" in bad.stderr
    m = "1,0,0,5,0,1,0,0,0,0,1,0,0,0,0,1"
    assert xft("vec", "apply", m, "1,2,3").stdout == "6 2 3\n"
    assert xft("vec", "apply", m, "1,2,3", "--directions").stdout == "1 2 3\n"
    proj = xft("vec", "apply", "1,0,0,0,0,1,0,0,0,0,1,0,0,0,1,0", "--points", stdin="1 2 3\n")
    assert proj.returncode == 1 and "last row" in proj.stderr and proj.stdout == ""


def test_cli_stream_formats_and_errors():
    rows = RNG.normal(size=(1000, 6))
    text = "".join(" ".join(repr(float(x)) for x in r) + "\n" for r in rows)
    out = xft("vec", "cross", "--format", "csv", stdin=text)
    assert out.returncode == 0
    lines = out.stdout.splitlines()
    assert lines[0] == "x,y,z"
    got = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    np.testing.assert_array_equal(got, np.cross(rows[:, :3], rows[:, 3:]))
    js = xft("vec", "dot", "--format", "json", stdin="1 0 0 2 0 0\n0 1 0 0 3 0\n")
    assert [json.loads(ln)["dot"] for ln in js.stdout.splitlines()] == [2.0, 3.0]
    bad = xft("vec", "normalize", stdin="1 2 3\n# note\n0 0 0\n4 5 6\n")
    assert bad.returncode == 1
    assert bad.stdout.count("\n") == 1  # the good row before the bad one is out
    assert bad.stderr.strip().startswith("xformtree: error: <stdin>:3:")
    short = xft("vec", "dot", stdin="1 2 3\n")
    assert short.returncode == 1 and "<stdin>:1" in short.stderr


def test_cli_usage_errors():
    assert xft("vec", "dot", "1", "2", "3").returncode == 2
    assert xft("vec", "norm", "1", "x", "3").returncode == 2
    assert xft("vec", "norm", "1", "2", "3", "--bogus").returncode == 2
