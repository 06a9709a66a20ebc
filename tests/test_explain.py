"""``explain_rotation``: every dialect checked against that dialect's own source.

scipy names against ``Rotation.as_euler``; transformations.py / ROS names against
``transforms3d.euler``; USD rotate/orient ops against ``UsdGeom.XformCache`` and ``Gf``;
glTF against trimesh loading a written .gltf; Maya against the matrices of its transform
node documentation; Blender (not runnable here) against the USD entries its manual says it
equals. Expected values never come from xformtree itself.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import click
import numpy as np
import pytest
import transforms3d.euler as t3d_euler
from scipy.spatial.transform import Rotation

from xformtree.errors import XformtreeError
from xformtree.rotation.dialects import explain_rotation
from xformtree.rotation.registry import Conventions
from xformtree_cli.render.explain import format_explain

AXES12 = ["xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "xyx", "xzx", "yxy", "yzy", "zxz", "zyz"]
SCIPY_NAMES = AXES12 + [a.upper() for a in AXES12]
TF_NAMES = ["s" + a for a in AXES12] + ["r" + a for a in AXES12]
TAIT_BRYAN = ["xyz", "xzy", "yxz", "yzx", "zxy", "zyx"]
USD_NAMES = ["rotate" + a.upper() for a in TAIT_BRYAN]
# Maya's transform node docs: rotateOrder enum xyz=0, yzx=1, zxy=2, xzy=3, yxz=4, zyx=5.
MAYA_ENUM = {"xyz": 0, "yzx": 1, "zxy": 2, "xzy": 3, "yxz": 4, "zyx": 5}

DEG = Conventions(degrees=True)


def _quiet_as_euler(rot: Rotation, seq: str) -> tuple[np.ndarray, bool]:
    """scipy's angles and whether scipy itself reported a gimbal lock."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        angles = rot.as_euler(seq)
    return angles, any("Gimbal lock" in str(w.message) for w in caught)


def _wrapped(a: np.ndarray) -> np.ndarray:
    """Angles mod 2π into (-π, π]: -π and π are the same angle."""
    return np.angle(np.exp(1j * np.asarray(a, dtype=float)))


def _assert_same_angles(got: list[float], want: np.ndarray, msg: str, atol: float = 1e-9) -> None:
    np.testing.assert_allclose(_wrapped(np.subtract(got, want)), 0.0, atol=atol, err_msg=msg)


def _edge_rotations() -> list[tuple[str, Rotation]]:
    """Hand-picked rotations where conventions tend to break."""
    out = [("identity", Rotation.identity())]
    for name, axis in {
        "x": [1, 0, 0],
        "y": [0, 1, 0],
        "z": [0, 0, 1],
        "xy": [1, 1, 0],
        "xyz": [1, 1, 1],
        "skew": [0.3, -0.5, 0.8],
    }.items():
        u = np.asarray(axis, float) / np.linalg.norm(axis)
        out.append((f"180 about {name}", Rotation.from_rotvec(np.pi * u)))
    out.append(("179.99 about skew", Rotation.from_rotvec(np.deg2rad(179.99) * u)))
    out.append(("1e-9 rad about x", Rotation.from_rotvec([1e-9, 0, 0])))
    for seq, angles in [
        ("xyz", [20, 90, 30]),
        ("xyz", [20, -90, 30]),
        ("zyx", [-120, 90, 45]),
        ("yxz", [10, -90, 170]),
        ("XYZ", [35, 90, -60]),
        ("ZXZ", [20, 0, 30]),
        ("zxz", [20, 180, 30]),
        ("yzy", [-150, 180, 40]),
    ]:
        out.append((f"lock {seq} {angles}", Rotation.from_euler(seq, angles, degrees=True)))
    for delta in (1e-5, 1e-6):
        near = [0.4, np.pi / 2 - delta, -1.1]
        out.append((f"near lock xyz -{delta}", Rotation.from_euler("xyz", near)))
        out.append((f"near lock zxz {delta}", Rotation.from_euler("zxz", [0.4, delta, -1.1])))
    return out


RANDOM = [(f"random {i}", r) for i, r in enumerate(Rotation.random(30, random_state=1234))]
CASES = _edge_rotations() + RANDOM


@pytest.fixture(scope="module")
def reports() -> list[tuple[str, np.ndarray, dict]]:
    """(case id, active matrix from scipy, report of that matrix given as input)."""
    out = []
    for name, rot in CASES:
        m = rot.as_matrix()
        out.append((name, m, explain_rotation(m.ravel(), "matrix", DEG)))
    return out


# --- scipy --------------------------------------------------------------------------------


def test_scipy_names_are_the_24(reports: list) -> None:
    _, _, rep = reports[0]
    assert list(rep["dialects"]["scipy"]["euler"]) == SCIPY_NAMES


def test_scipy_entries_equal_as_euler(reports: list) -> None:
    for case, m, rep in reports:
        rot = Rotation.from_matrix(m)
        for name, entry in rep["dialects"]["scipy"]["euler"].items():
            want, scipy_locked = _quiet_as_euler(rot, name)
            msg = f"case={case} seq={name}"
            _assert_same_angles(entry["radians"], want, msg, atol=1e-8)
            _assert_same_angles(np.deg2rad(entry["degrees"]), want, msg, atol=1e-8)
            # the same lock flag as scipy's own "Gimbal lock detected" warning
            assert entry["gimbal_lock"] == scipy_locked, msg


# --- transformations.py / transforms3d / ROS tf ----------------------------------------------


def test_transforms3d_reads_r_names_as_intrinsic_in_letter_order() -> None:
    """The claim docs/dialects.md makes, checked on transforms3d directly (hand matrices)."""
    a, b, c = 0.3, -0.7, 1.9

    def rx(t: float) -> np.ndarray:
        return np.array([[1, 0, 0], [0, math.cos(t), -math.sin(t)], [0, math.sin(t), math.cos(t)]])

    def ry(t: float) -> np.ndarray:
        return np.array([[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]])

    def rz(t: float) -> np.ndarray:
        return np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])

    # 'rzyx': a about z, then b about the new y, then c about the newest x = Rz(a)·Ry(b)·Rx(c)
    np.testing.assert_allclose(t3d_euler.euler2mat(a, b, c, "rzyx"), rz(a) @ ry(b) @ rx(c))
    # 'sxyz': a about fixed x first, then b about y, then c about z = Rz(c)·Ry(b)·Rx(a)
    np.testing.assert_allclose(t3d_euler.euler2mat(a, b, c, "sxyz"), rz(c) @ ry(b) @ rx(a))
    # so 'rzyx' (a, b, c) == scipy 'ZYX' (a, b, c), 'sxyz' == scipy 'xyz'
    np.testing.assert_allclose(
        t3d_euler.euler2mat(a, b, c, "rzyx"), Rotation.from_euler("ZYX", [a, b, c]).as_matrix()
    )


def test_transforms3d_entries_equal_mat2euler(reports: list) -> None:
    for case, m, rep in reports:
        entries = rep["dialects"]["transformations"]["euler"]
        assert list(entries) == TF_NAMES
        for name, entry in entries.items():
            msg = f"case={case} axes={name}"
            got = entry["radians"]
            # whatever the triple, transforms3d must rebuild the input rotation from it
            np.testing.assert_allclose(t3d_euler.euler2mat(*got, axes=name), m, atol=1e-9,
                                       err_msg=msg)  # fmt: skip
            want = np.array(t3d_euler.mat2euler(m, axes=name))
            proper = name[1] == name[3]
            # transforms3d's own lock test: cos (Tait-Bryan) or sin (proper) of the middle
            # angle below 4·eps; xformtree's (scipy's): within 1e-7 rad of the singularity
            t3d_locked = (abs(math.sin(want[1])) if proper else abs(math.cos(want[1]))) < 1e-12
            if entry["gimbal_lock"] != t3d_locked:
                # locked for one library only (a middle angle within 1e-7 rad of the lock):
                # only the middle angle is well defined there
                _assert_same_angles([got[1]], want[1:2], msg, atol=1e-7)
            else:
                _assert_same_angles(got, want, msg, atol=1e-8)


def test_tf_quaternions_against_transforms3d_and_ros_docs() -> None:
    # ROS tf.transformations docstring: quaternion_from_euler(1, 2, 3, 'ryxz') ==
    # [0.310622, -0.718287, 0.444435, 0.435953] (x, y, z, w); transforms3d gives w first.
    m = t3d_euler.euler2mat(1, 2, 3, "ryxz")
    d = explain_rotation(m.ravel(), "matrix", DEG)["dialects"]["transformations"]
    np.testing.assert_allclose(
        d["ros_quaternion_xyzw"], [0.310622, -0.718287, 0.444435, 0.435953], atol=1e-6
    )
    np.testing.assert_allclose(d["quaternion_wxyz"], t3d_euler.euler2quat(1, 2, 3, "ryxz"))
    # the middle angle 2 is beyond 90°: Tait-Bryan (a, b, c) is also (a + π, π − b, c + π)
    np.testing.assert_allclose(d["euler"]["ryxz"]["radians"], [1 - np.pi, np.pi - 2, 3 - np.pi])


# --- USD ----------------------------------------------------------------------------------


def test_usd_rotate_and_orient_ops_rebuild_the_rotation(reports: list) -> None:
    from pxr import Gf, Usd, UsdGeom

    stage = Usd.Stage.CreateInMemory()
    add = {
        name: getattr(UsdGeom.Xformable, f"Add{name[0].upper()}{name[1:]}Op") for name in USD_NAMES
    }
    expected: dict[str, tuple[str, np.ndarray]] = {}
    for n, (case, m, rep) in enumerate(reports):
        usd = rep["dialects"]["usd"]
        assert list(usd["euler"]) == USD_NAMES
        for k, (name, entry) in enumerate(usd["euler"].items()):
            xf = UsdGeom.Xform.Define(stage, f"/c{n}_{k}")
            add[name](xf, UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*entry["degrees"]))
            expected[f"/c{n}_{k}"] = (f"case={case} op={name}", m)
        xf = UsdGeom.Xform.Define(stage, f"/c{n}_orient")
        w, x, y, z = usd["orient_wxyz"]
        xf.AddOrientOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Quatd(w, Gf.Vec3d(x, y, z)))
        expected[f"/c{n}_orient"] = (f"case={case} op=orient", m)
    cache = UsdGeom.XformCache()
    for path, (msg, m) in expected.items():
        usd_rows = np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(path)))
        # GfMatrix4d is row-vector: its transpose is our column-vector matrix
        np.testing.assert_allclose(usd_rows[:3, :3].T, m, atol=1e-9, err_msg=msg)


def test_usd_gf_quaternion_and_axis_angle(reports: list) -> None:
    from pxr import Gf

    for case, m, rep in reports:
        w, x, y, z = rep["quaternion"]["wxyz"]
        rot = Gf.Rotation(Gf.Quatd(w, Gf.Vec3d(x, y, z)))
        np.testing.assert_allclose(np.array(Gf.Matrix3d(rot)).T, m, atol=1e-9, err_msg=case)
        aa = rep["axis_angle"]
        rot = Gf.Rotation(Gf.Vec3d(*aa["axis"]), aa["angle_degrees"])
        np.testing.assert_allclose(np.array(Gf.Matrix3d(rot)).T, m, atol=1e-9, err_msg=case)
        # GfRotation's own quaternion of the matrix is ours up to sign (q and -q)
        uq = Gf.Matrix3d(*m.T.ravel()).ExtractRotation().GetQuat()
        theirs = np.array([uq.GetReal(), *uq.GetImaginary()])
        ours = np.array([w, x, y, z])
        assert min(np.abs(theirs - ours).max(), np.abs(theirs + ours).max()) < 1e-9, case


# --- glTF ---------------------------------------------------------------------------------


def test_gltf_node_rotation_loads_as_the_rotation(reports: list, tmp_path: Path) -> None:
    import trimesh

    nodes = [
        {"name": f"n{n}", "rotation": rep["dialects"]["gltf"]["rotation"]}
        for n, (_, _, rep) in enumerate(reports)
    ]
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
    }
    path = tmp_path / "rotations.gltf"
    path.write_text(json.dumps(doc))
    scene = trimesh.load(path, force="scene")
    for n, (case, m, rep) in enumerate(reports):
        xyzw = rep["dialects"]["gltf"]["rotation"]
        assert xyzw == rep["quaternion"]["xyzw"], case
        matrix, _ = scene.graph.get(f"n{n}")
        np.testing.assert_allclose(matrix[:3, :3], m, atol=1e-9, err_msg=case)


# --- Maya and Blender -----------------------------------------------------------------------


def _maya_rotation(x: float, y: float, z: float, order: str) -> np.ndarray:
    """Maya's transform node docs (row vectors, p' = p * M): R = RX * RY * RZ for xyz, the
    factors reordered by rotateOrder. Returned transposed, as a column-vector matrix."""
    sx, cx = math.sin(x), math.cos(x)
    sy, cy = math.sin(y), math.cos(y)
    sz, cz = math.sin(z), math.cos(z)
    rows = {
        "x": np.array([[1, 0, 0], [0, cx, sx], [0, -sx, cx]]),
        "y": np.array([[cy, 0, -sy], [0, 1, 0], [sy, 0, cy]]),
        "z": np.array([[cz, sz, 0], [-sz, cz, 0], [0, 0, 1]]),
    }
    r = rows[order[0]] @ rows[order[1]] @ rows[order[2]]
    return r.T


def test_maya_entries_against_the_maya_matrix_formula(reports: list) -> None:
    for case, m, rep in reports:
        maya = rep["dialects"]["maya"]["euler"]
        assert list(maya) == TAIT_BRYAN
        for order, entry in maya.items():
            assert entry["rotateOrder"] == MAYA_ENUM[order]
            got = _maya_rotation(*entry["radians"], order)
            np.testing.assert_allclose(got, m, atol=1e-9, err_msg=f"case={case} order={order}")


def test_blender_and_maya_equal_usd_of_the_same_order(reports: list) -> None:
    for case, _, rep in reports:
        d = rep["dialects"]
        for axes in TAIT_BRYAN:
            usd = d["usd"]["euler"]["rotate" + axes.upper()]
            for entry in (d["maya"]["euler"][axes], d["blender"]["euler"][axes.upper()]):
                assert entry["degrees"] == usd["degrees"], f"case={case} order={axes}"
                assert entry["radians"] == usd["radians"], f"case={case} order={axes}"
        assert d["blender"]["rotation_quaternion"] == rep["quaternion"]["wxyz"]
        aa = rep["axis_angle"]
        assert d["blender"]["rotation_axis_angle"] == [aa["angle_radians"], *aa["axis"]]


def test_usd_value_is_angles_about_xyz_not_sequence_order() -> None:
    """By hand: rotateZYX [x, y, z] = Rx(x)·Ry(y)·Rz(z) (z first), so for Rx(10°)·Ry(20°)·Rz(30°)
    rotateZYX is [10, 20, 30] while scipy's 'zyx' (sequence order) is [30, 20, 10]."""
    c, s = math.cos, math.sin
    t = np.deg2rad([10, 20, 30])
    rx = np.array([[1, 0, 0], [0, c(t[0]), -s(t[0])], [0, s(t[0]), c(t[0])]])
    ry = np.array([[c(t[1]), 0, s(t[1])], [0, 1, 0], [-s(t[1]), 0, c(t[1])]])
    rz = np.array([[c(t[2]), -s(t[2]), 0], [s(t[2]), c(t[2]), 0], [0, 0, 1]])
    rep = explain_rotation((rx @ ry @ rz).ravel(), "matrix", DEG)
    np.testing.assert_allclose(
        rep["dialects"]["usd"]["euler"]["rotateZYX"]["degrees"], [10, 20, 30]
    )
    np.testing.assert_allclose(rep["dialects"]["blender"]["euler"]["ZYX"]["degrees"], [10, 20, 30])
    np.testing.assert_allclose(rep["dialects"]["scipy"]["euler"]["zyx"]["degrees"], [30, 20, 10])
    np.testing.assert_allclose(rep["dialects"]["scipy"]["euler"]["XYZ"]["degrees"], [10, 20, 30])


# --- the common representations and the input readings -----------------------------------


def test_matrix_quaternion_axis_angle_against_scipy(reports: list) -> None:
    for case, m, rep in reports:
        rot = Rotation.from_matrix(m)
        np.testing.assert_allclose(rep["matrix"]["active"], m, atol=1e-12, err_msg=case)
        np.testing.assert_allclose(rep["matrix"]["passive"], m.T, atol=1e-12, err_msg=case)
        xyzw = rot.as_quat(canonical=True)
        np.testing.assert_allclose(rep["quaternion"]["xyzw"], xyzw, atol=1e-12, err_msg=case)
        np.testing.assert_allclose(rep["quaternion"]["wxyz"], np.roll(xyzw, 1), atol=1e-12)
        assert rep["quaternion"]["wxyz"][0] >= 0
        assert "input_non_canonical" not in rep["quaternion"]
        rv = rot.as_rotvec()
        aa = rep["axis_angle"]
        angle = np.linalg.norm(rv)
        assert aa["angle_radians"] == pytest.approx(angle, abs=1e-12), case
        assert aa["angle_degrees"] == pytest.approx(np.rad2deg(angle), abs=1e-10), case
        if 1e-6 < angle < np.pi - 1e-6:  # else the axis sign (or the axis) is not unique
            np.testing.assert_allclose(rep["rotvec"]["radians"], rv, atol=1e-12, err_msg=case)
        np.testing.assert_allclose(
            Rotation.from_rotvec(rep["rotvec"]["radians"]).as_matrix(), m, atol=1e-12
        )
        np.testing.assert_allclose(np.deg2rad(rep["rotvec"]["degrees"]), rep["rotvec"]["radians"])


@pytest.mark.parametrize(
    ("src", "values", "conv", "expected"),
    [
        ("euler", [30, 45, 60], Conventions(seq="ZYX", degrees=True),
         Rotation.from_euler("ZYX", [30, 45, 60], degrees=True)),
        ("euler", [0.1, -0.2, 2.5], Conventions(seq="zxz"),
         Rotation.from_euler("zxz", [0.1, -0.2, 2.5])),
        ("euler", [0.1, -0.2, 2.5], Conventions(seq="rzyx"),
         Rotation.from_euler("ZYX", [0.1, -0.2, 2.5])),
        ("euler", [10, 20, 30], Conventions(seq="XYZ", extrinsic=True, degrees=True),
         Rotation.from_euler("xyz", [10, 20, 30], degrees=True)),
        ("quat", [0, 0, 0.7071067811865476, 0.7071067811865476], Conventions(xyzw=True),
         Rotation.from_euler("z", 90, degrees=True)),
        ("quat", [0.7071067811865476, 0, 0.7071067811865476, 0], Conventions(),
         Rotation.from_euler("y", 90, degrees=True)),
        ("axis-angle", [0, 0, 2, 90], DEG, Rotation.from_euler("z", 90, degrees=True)),
        ("axis-angle", [1, 0, 0, math.pi / 3], Conventions(),
         Rotation.from_euler("x", 60, degrees=True)),
        ("rotvec", [0, 45, 0], DEG, Rotation.from_euler("y", 45, degrees=True)),
        ("rotvec", [0, 0, 0], DEG, Rotation.identity()),
        # SPEC: a passive Rz is [[c, s], [-s, c]]: the transpose of the active one
        ("matrix", [0.5, math.sqrt(3) / 2, 0, -math.sqrt(3) / 2, 0.5, 0, 0, 0, 1],
         Conventions(passive=True), Rotation.from_euler("z", 60, degrees=True)),
    ],
)  # fmt: skip
def test_input_readings(src: str, values: list, conv: Conventions, expected: Rotation) -> None:
    rep = explain_rotation(np.array(values, dtype=float), src, conv)
    np.testing.assert_allclose(rep["matrix"]["active"], expected.as_matrix(), atol=1e-12)
    assert rep["input"]["representation"] == src
    assert rep["input"]["values"] == [float(v) for v in values]
    assert rep["input"]["interpretation"]
    assert rep["warnings"] == [] or all("gimbal" in w or "180" in w for w in rep["warnings"])


def test_euler_input_interpretation_names_the_frame() -> None:
    rep = explain_rotation(np.array([30.0, 45, 60]), "euler", Conventions(seq="ZYX", degrees=True))
    text = rep["input"]["interpretation"]
    assert "intrinsic" in text and "Rz(30°)·Ry(45°)·Rx(60°)" in text
    rep = explain_rotation(np.array([30.0, 45, 60]), "euler", Conventions(seq="xyz", degrees=True))
    text = rep["input"]["interpretation"]
    assert "extrinsic" in text and "Rz(60°)·Ry(45°)·Rx(30°)" in text


def test_non_canonical_quaternion_input_is_kept_and_flipped() -> None:
    rep = explain_rotation(np.array([-0.5, 0.5, 0.5, 0.5]), "quat", Conventions())
    q = rep["quaternion"]
    assert q["wxyz"] == [0.5, -0.5, -0.5, -0.5]
    assert q["input_non_canonical"] == {
        "wxyz": [-0.5, 0.5, 0.5, 0.5],
        "xyzw": [0.5, 0.5, 0.5, -0.5],
    }
    # 120° about -(1, 1, 1)/√3, by hand: (w, v) = (cos 60°, -sin 60°·(1, 1, 1)/√3)
    assert rep["axis_angle"]["angle_degrees"] == pytest.approx(120)
    np.testing.assert_allclose(rep["axis_angle"]["axis"], -np.ones(3) / math.sqrt(3))
    rep = explain_rotation(np.array([0.5, 0.5, 0.5, 0.5]), "quat", Conventions())
    assert "input_non_canonical" not in rep["quaternion"]


# --- warnings -----------------------------------------------------------------------------


def test_gimbal_lock_warning_lists_the_locked_sequences_in_every_dialect() -> None:
    rot = Rotation.from_euler("xyz", [10, 90, 30], degrees=True)
    rep = explain_rotation(rot.as_matrix().ravel(), "matrix", DEG)
    locked = {n for n, e in rep["dialects"]["scipy"]["euler"].items() if e["gimbal_lock"]}
    # scipy's own warning decides which of its names are locked
    assert locked == {n for n in SCIPY_NAMES if _quiet_as_euler(rot, n)[1]}
    # a rotation about y by 90° after x: the xyz family (middle axis y) is locked: by hand,
    # xyz / ZYX (middle y), and no proper sequence (no middle angle at 0 or 180)
    assert locked == {"xyz", "ZYX"}
    (warning,) = [w for w in rep["warnings"] if "gimbal" in w]
    for name in ["scipy xyz, ZYX", "sxyz, rzyx", "USD rotateXYZ", "Maya xyz", "Blender XYZ"]:
        assert name in warning
    assert "third angle" in warning
    entry = rep["dialects"]["scipy"]["euler"]["xyz"]
    assert entry["degrees"][2] == 0.0 and entry["gimbal_lock"] and entry["near_gimbal_lock"]


def test_near_gimbal_lock_is_warned_without_locking() -> None:
    rep = explain_rotation(np.array([10, 89.95, 30]), "euler", DEG)
    entry = rep["dialects"]["scipy"]["euler"]["xyz"]
    assert entry["near_gimbal_lock"] and not entry["gimbal_lock"]
    np.testing.assert_allclose(entry["degrees"], [10, 89.95, 30])
    assert any("near gimbal lock" in w and "rotateXYZ" in w for w in rep["warnings"])
    assert not any("at the lock itself" in w for w in rep["warnings"])
    rep = explain_rotation(np.array([10, 89.5, 30]), "euler", DEG)
    assert not any("gimbal" in w for w in rep["warnings"])


def test_near_180_warns_about_the_axis_sign() -> None:
    for angle in (180.0, 179.95):
        rep = explain_rotation(np.array([0, 0, 1, angle]), "axis-angle", DEG)
        assert any("180°" in w and "axis sign" in w for w in rep["warnings"]), angle
    rep = explain_rotation(np.array([0, 0, 1, 179.5]), "axis-angle", DEG)
    assert not any("axis sign" in w for w in rep["warnings"])


def test_unnormalized_quaternion_is_normalized_and_warned() -> None:
    rep = explain_rotation(np.array([0, 0, 2, 0]), "quat", Conventions(xyzw=True))
    assert rep["quaternion"]["wxyz"] == [0.0, 0.0, 0.0, 1.0]  # 180° about z
    assert any("not normalized" in w and "|q| = 2" in w for w in rep["warnings"])
    rep = explain_rotation(np.array([1 + 1e-9, 0, 0, 0]), "quat", Conventions())
    assert not any("normalized" in w for w in rep["warnings"])


def test_non_orthonormal_matrix_explains_the_nearest_rotation() -> None:
    rz30 = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    rep = explain_rotation((1.01 * rz30).ravel(), "matrix", DEG)
    # a scaled rotation's nearest rotation is the rotation itself (polar decomposition)
    np.testing.assert_allclose(rep["matrix"]["active"], rz30, atol=1e-12)
    assert any("not orthonormal" in w and "nearest rotation" in w for w in rep["warnings"])
    assert rep["input"]["orthonormal_error"] == pytest.approx(1.01**2 - 1)
    rep = explain_rotation(rz30.ravel(), "matrix", DEG)
    assert not any("orthonormal" in w for w in rep["warnings"])


def test_reflection_is_said_not_to_be_a_rotation() -> None:
    mirror_z = np.diag([1.0, 1.0, -1.0])
    rep = explain_rotation(mirror_z.ravel(), "matrix", DEG)
    (w,) = [w for w in rep["warnings"] if "det =" in w]
    assert "reflection" in w and "not a rotation" in w and "R = −M" in w
    # −M = diag(-1, -1, 1): 180° about z, by hand
    np.testing.assert_allclose(rep["matrix"]["active"], np.diag([-1.0, -1.0, 1.0]), atol=1e-15)
    assert rep["quaternion"]["wxyz"] == [0.0, 0.0, 0.0, 1.0]
    assert rep["input"]["det"] == pytest.approx(-1.0)


@pytest.mark.parametrize(
    ("src", "values", "conv"),
    [
        ("matrix", np.zeros(9), DEG),
        ("matrix", [1, 0, 0, 0, 1, 0, 0, 0, 0], DEG),
        ("quat", [0, 0, 0, 0], DEG),
        ("quat", [1, 0, float("nan"), 0], DEG),
        ("axis-angle", [0, 0, 0, 30], DEG),
        ("euler", [1, 2], DEG),
        ("spin", [1, 2, 3], DEG),
    ],
)
def test_invalid_inputs_are_errors(src: str, values: list, conv: Conventions) -> None:
    with pytest.raises(XformtreeError):
        explain_rotation(np.asarray(values, dtype=float), src, conv)


# --- rendering ------------------------------------------------------------------------------


def test_report_is_json_and_json_output_is_the_report(reports: list) -> None:
    for case, _, rep in reports[:12]:
        text = format_explain(rep, "json", 6)
        assert json.loads(text) == json.loads(json.dumps(rep, allow_nan=False)), case
        assert json.loads(text)["convention"]["vectors"] == "column"


SECTIONS = [
    "Input",
    "Conventions",
    "Rotation matrix",
    "Quaternion",
    "Axis-angle and rotation vector",
    "Euler angles in sequence order",
    "Euler angles about X, Y, Z",
    "Per application",
    "Warnings",
]


def test_text_output_has_sections_and_rounds() -> None:
    rep = explain_rotation(np.array([0, 90, 0]), "euler", DEG)
    text = format_explain(rep, "text", 6)
    lines = text.splitlines()
    for section in SECTIONS:
        assert section in lines or any(ln.startswith(section + " ") for ln in lines), section
    assert "0.707107" in text and "1.570796" in text and "-0 " not in text
    assert "0.71" in format_explain(rep, "text", 2) and "0.707107" not in format_explain(
        rep, "text", 2
    )
    row = next(ln for ln in lines if ln.split()[:2] == ["rotateXYZ", "xyz"])
    assert row.split()[:4] == ["rotateXYZ", "xyz", "(0)", "XYZ"]
    assert row.split()[4:10] == ["0", "90", "0", "0", "1.570796", "0"] and "lock" in row
    with pytest.raises(click.UsageError):
        format_explain(rep, "csv", 6)


# --- the command line (xft rot explain) ----------------------------------------------------

XFT = Path(sys.executable).with_name("xft")


def _xft(*args: str) -> subprocess.CompletedProcess[str]:
    exe = str(XFT) if XFT.exists() else shutil.which("xft")
    assert exe, "the xft console script is not installed"
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=60)


def test_cli_json_matches_explain_rotation() -> None:
    proc = _xft("rot", "explain", "euler", "30", "45", "60", "--order", "ZYX", "--format", "json")
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    want = explain_rotation(np.array([30.0, 45, 60]), "euler", Conventions(seq="ZYX", degrees=True))
    assert got == json.loads(json.dumps(want))


def test_cli_text_has_the_sections_and_negative_values_work() -> None:
    proc = _xft("rot", "explain", "matrix", "1", "0", "0", "0", "1", "0", "0", "0", "-1")
    assert proc.returncode == 0, proc.stderr
    for section in SECTIONS:
        assert section in proc.stdout, section
    assert "reflection" in proc.stdout
