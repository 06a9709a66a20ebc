"""``xft convert`` and xformtree.jobs.convert: YAML -> USD, USD -> YAML, without losing a transform.

The oracle for every written stage is pxr itself: UsdGeom.XformCache's world matrix of each
prim (transposed from USD's row-vector layout, once, in ``usd_world`` below) must equal the
YAML scene's own world matrices; xformOpOrder tokens and GfMatrix4d values are checked
against values written out by hand; meshes against trimesh's reading of the mesh files.
The CLI runs in-process through click's runner.
"""

from __future__ import annotations

import os
import re
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

pxr = pytest.importorskip("pxr")
from pxr import Gf, Usd, UsdGeom  # noqa: E402

import xformtree  # noqa: E402
from xformtree.errors import XformtreeError  # noqa: E402
from xformtree.jobs.convert import convert  # noqa: E402
from xformtree_cli import main as cli_main  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"
SAMPLE_NAMES = ["robot_arm", "car", "solar_system", "flat"]


def xft(*args: str):
    result = CliRunner().invoke(cli_main.main, list(args), catch_exceptions=False)
    assert "Traceback" not in result.stderr, result.stderr
    return result


def usd_world(stage: Usd.Stage, path: str, time: float | None = None) -> np.ndarray:
    """XformCache's local-to-world matrix of the prim at ``path``, column-vector layout."""
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    prim = stage.GetPrimAtPath(path)
    assert prim.IsValid(), f"no prim at {path}"
    return np.array(UsdGeom.XformCache(code).GetLocalToWorldTransform(prim)).T


def assert_worlds_match(scene, stage, time=None, tol=1e-12) -> None:
    worlds = scene.world(time)
    for i, path in enumerate(scene.paths()):
        np.testing.assert_allclose(
            usd_world(stage, path, time), worlds[i], rtol=0, atol=tol, err_msg=f"{path} t={time}"
        )


def mesh_prim(stage: Usd.Stage, path: str) -> Usd.Prim:
    """The Mesh prim of the frame at ``path``: the prim itself (a leaf) or its ``mesh`` child."""
    prim = stage.GetPrimAtPath(path)
    if prim.IsA(UsdGeom.Mesh):
        return prim
    child = prim.GetChild("mesh")
    assert child.IsValid() and child.IsA(UsdGeom.Mesh), f"{path} has no Mesh prim"
    return child


def write_scene(tmp_path: Path, text: str, name: str = "scene.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


@pytest.fixture
def samples(tmp_path: Path) -> Path:
    """A copy of samples/ (YAML and meshes), so outputs next to them stay in tmp."""
    dest = tmp_path / "samples"
    shutil.copytree(SAMPLES, dest, ignore=shutil.ignore_patterns("assets", "*.py", "*.usd*"))
    return dest


# --------------------------------------------------------------------------------------------
# every sample YAML -> USD: XformCache agrees with the YAML scene


@pytest.mark.parametrize("name", SAMPLE_NAMES)
@pytest.mark.parametrize("ext", [".usda", ".usdc"])
def test_sample_to_usd_world_matrices(samples, tmp_path, name, ext):
    out = tmp_path / f"{name}{ext}"
    r = xft("convert", str(samples / f"{name}.yaml"), str(out))
    assert r.exit_code == 0, r.stderr
    assert r.stdout == ""
    assert f"wrote {out}" in r.stderr
    scene = xformtree.load(samples / f"{name}.yaml")
    stage = Usd.Stage.Open(str(out))
    assert_worlds_match(scene, stage)
    assert UsdGeom.GetStageUpAxis(stage) == scene.up_axis
    assert UsdGeom.GetStageMetersPerUnit(stage) == scene.meters_per_unit
    if ext == ".usdc":
        assert out.read_bytes()[:8] == b"PXR-USDC"
    else:
        assert out.read_text().startswith("#usda 1.0")


def test_every_op_written_in_double(samples, tmp_path):
    out = tmp_path / "arm.usda"
    convert(samples / "robot_arm.yaml", out)
    stage = Usd.Stage.Open(str(out))
    ops = [
        op
        for prim in stage.Traverse()
        if prim.IsA(UsdGeom.Xformable)
        for op in UsdGeom.Xformable(prim).GetOrderedXformOps()
    ]
    # base 2 (translate, rotateXYZ), shoulder and elbow 4 each (translate, pivot, rotateXYZ,
    # !invert!pivot), wrist 1, gripper 5 (translate, about, rotateZ, !invert!about, rotateY)
    assert len(ops) == 16
    assert {op.GetPrecision() for op in ops} == {UsdGeom.XformOp.PrecisionDouble}


def test_solar_system_keyframes_as_time_samples(samples, tmp_path):
    out = tmp_path / "solar.usda"
    convert(samples / "solar_system.yaml", out)
    scene = xformtree.load(samples / "solar_system.yaml")
    stage = Usd.Stage.Open(str(out))
    # Default time: each keyed frame at its first key (docs/reference.md), as USD's default values.
    assert_worlds_match(scene, stage, None)
    # At key times, between keys (SLERP of orient samples, linear translate/pivot), and
    # outside the keys (both clamp).
    for t in (0, 9, 27, 90, 180, 270, 360, 4.5, 13.3, 45, 100.25, 359, -10, 400):
        assert_worlds_match(scene, stage, t, tol=1e-12)
    orbit = UsdGeom.Xformable(stage.GetPrimAtPath("/sun/earth_orbit"))
    (orient,) = orbit.GetOrderedXformOps()
    assert orient.GetOpName() == "xformOp:orient"
    assert orient.GetTimeSamples() == [0, 90, 180, 270, 360]
    assert orient.GetAttr().Get(Usd.TimeCode.Default()) == Gf.Quatd(1, 0, 0, 0)
    moon = UsdGeom.Xformable(stage.GetPrimAtPath("/sun/earth_orbit/earth/moon"))
    assert [op.GetOpName() for op in moon.GetOrderedXformOps()] == [
        "xformOp:translate",
        "xformOp:translate:pivot",
        "xformOp:orient",
        "!invert!xformOp:translate:pivot",
    ]
    assert len(moon.GetOrderedXformOps()[2].GetTimeSamples()) == 41
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, 360)
    # By hand: at t = 4.5 the moon has turned 60 deg about the earth (half of 120 deg in 9
    # days), M = T(10,0,0)·Rz(60)·T(1.5,0,0) below the orbit (still at 0.5·4.5/90·90 deg).
    a = np.radians(4.5)  # earth_orbit: 90 deg per 90 days
    rz = lambda t: np.array(  # noqa: E731
        [[np.cos(t), -np.sin(t), 0, 0], [np.sin(t), np.cos(t), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    )
    tr = lambda x: np.array([[1, 0, 0, x], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])  # noqa: E731
    expected = rz(a) @ tr(10) @ rz(np.radians(60)) @ tr(1.5)
    np.testing.assert_allclose(
        usd_world(stage, "/sun/earth_orbit/earth/moon", 4.5), expected, atol=1e-12
    )


def test_time_option_writes_static_scene(samples, tmp_path):
    out = tmp_path / "solar45.usda"
    r = xft("convert", str(samples / "solar_system.yaml"), str(out), "--time", "45")
    assert r.exit_code == 0, r.stderr
    stage = Usd.Stage.Open(str(out))
    scene = xformtree.load(samples / "solar_system.yaml")
    for prim in stage.Traverse():
        for attr in prim.GetAttributes():
            assert attr.GetNumTimeSamples() == 0, attr.GetPath()
    for i, path in enumerate(scene.paths()):
        np.testing.assert_allclose(usd_world(stage, path), scene.world(45)[i], atol=1e-12)


def test_meshes_are_usd_meshes_with_the_files_points(samples, tmp_path):
    import trimesh

    for name in SAMPLE_NAMES:
        out = tmp_path / f"{name}.usdc"
        convert(samples / f"{name}.yaml", out)
        stage = Usd.Stage.Open(str(out))
        scene = xformtree.load(samples / f"{name}.yaml")
        with_mesh = [f for f in scene.frames if f.mesh is not None]
        assert with_mesh
        for f in with_mesh:
            mesh = UsdGeom.Mesh(mesh_prim(stage, f.path))
            ref = trimesh.load(f.mesh.file, force="mesh", process=False)
            points = np.array(mesh.GetPointsAttr().Get())
            assert points.shape == ref.vertices.shape, f.path
            np.testing.assert_allclose(points, ref.vertices, atol=1e-6, err_msg=f.path)
            assert len(mesh.GetFaceVertexCountsAttr().Get()) == len(ref.faces)
            assert np.array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3).tolist() == (
                ref.faces.tolist()
            )
            assert mesh.GetSubdivisionSchemeAttr().Get() == "none"
            # The Mesh prim's own transform is the frame's (leaf) or the identity (child).
            np.testing.assert_allclose(
                usd_world(stage, str(mesh.GetPath())), scene.world_of(f.path), atol=1e-12
            )
        # Gprims stay leaves (USD's recommendation): no Mesh prim has children but subsets.
        for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
            if prim.IsA(UsdGeom.Mesh):
                assert all(c.GetTypeName() == "GeomSubset" for c in prim.GetChildren()), prim


def test_prototypes_become_instanceable_references(samples, tmp_path):
    out = tmp_path / "car.usda"
    convert(samples / "car.yaml", out)
    stage = Usd.Stage.Open(str(out))
    scene = xformtree.load(samples / "car.yaml")
    for wheel in ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"):
        prim = stage.GetPrimAtPath(f"/car/{wheel}")
        assert prim.IsInstance(), wheel
        assert stage.GetPrimAtPath(f"/car/{wheel}/hub").IsInstanceProxy()
        assert stage.GetPrimAtPath(f"/car/{wheel}/mesh").IsA(UsdGeom.Mesh)
    protos = stage.GetPrototypes()
    assert len(protos) == 1  # one shared prototype for the four wheels
    # The class holding the prototype is abstract: not in the default traversal.
    assert stage.GetPrimAtPath("/prototypes").IsAbstract()
    traversed = {str(p.GetPath()) for p in stage.Traverse(Usd.TraverseInstanceProxies())}
    assert not any(p.startswith("/prototypes") for p in traversed)
    xformables = {
        str(p.GetPath())
        for p in stage.Traverse(Usd.TraverseInstanceProxies())
        if p.IsA(UsdGeom.Xformable) and p.GetName() != "mesh"  # mesh children: not frames
    }
    assert xformables == set(scene.paths())
    assert_worlds_match(scene, stage)


def test_every_op_kind_one_to_one(tmp_path):
    # Each frame exercises one mapping; the YAML reader's world matrices must equal USD's.
    src = write_scene(
        tmp_path,
        """
        frames:
          - name: trs
            translate: [1, 2, 3]
            pivot: [0.5, -1, 2]
            rotate: [10, 20, 30]
            rotate_order: zxy
            scale: [1, 2, 3]
            children:
              - {name: trs_orient, orient: [0.9, 0.1, 0.3, -0.2], scale: 2, pivot: [1, 0, 0]}
              - {name: trs_axis, axis_angle: {axis: [1, 1, 0], angle: 40}}
              - {name: trs_euler, rotate: {euler: [10, 50, -20], seq: ZXZ}}
          - name: ops
            ops:
              - translate: [1, 0, 0]
              - scale: 2
              - rotate_x: 10
              - rotate_y: 20
              - rotate_z: 30
              - rotate_xyz: [1, 2, 3]
              - rotate_xzy: [4, 5, 6]
              - rotate_yxz: [7, 8, 9]
              - rotate_yzx: [10, 11, 12]
              - rotate_zxy: [13, 14, 15]
              - rotate_zyx: [16, 17, 18]
              - euler: {angles: [30, 40, 50], seq: xyz}
              - euler: {angles: [30, 40, 50], seq: ZYX}
              - euler: {angles: [30, 40, 50], seq: sxzy}
              - euler: {angles: [30, 40, 50], seq: ryzx}
              - euler: {angles: [30, 40, 50], seq: zxz}
              - orient: [1, 2, 3, 4]
              - axis_angle: {axis: [0, 0, 2], angle: 90}
              - shear: {xy: 0.5, zx: -0.25}
              - matrix: [[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]]
              - translate: [0, 5, 0]
            children:
              - name: inverted
                ops:
                  - {translate: [1, 2, 3], invert: true}
                  - {rotate_z: 30, invert: true}
                  - {scale: [1, 2, 4], invert: true}
                  - {matrix: [[2, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], invert: true}
                  - {shear: {yz: 0.3}, invert: true}
                  - {euler: {angles: [10, 20, 30], seq: XYZ}, invert: true}
              - name: about
                ops:
                  - translate: [0, 1, 0]
                  - about: [1, 2, 3]
                    ops:
                      - rotate_y: 30
                      - about: [0, 0, 1]
                        ops: [{rotate_x: 45}, {scale: [1, 3, 1]}]
                  - about: [-1, 0, 2]
                    invert: true
                    ops:
                      - rotate_z: 25
                      - {translate: [1, 1, 0], invert: true}
                      - about: [0, 1, 0]
                        ops: [{rotate_x: 15}, {scale: 2}]
        """,
    )
    out = tmp_path / "ops.usda"
    convert(src, out)
    scene = xformtree.load(src)
    stage = Usd.Stage.Open(str(out))
    assert_worlds_match(scene, stage, tol=1e-11)

    def order(path: str) -> list[str]:
        return list(UsdGeom.Xformable(stage.GetPrimAtPath(path)).GetXformOpOrderAttr().Get())

    assert order("/trs") == [
        "xformOp:translate",
        "xformOp:translate:pivot",
        "xformOp:rotateZXY",
        "xformOp:scale",
        "!invert!xformOp:translate:pivot",
    ]
    assert order("/trs/trs_orient") == [
        "xformOp:translate:pivot",
        "xformOp:orient",
        "xformOp:scale",
        "!invert!xformOp:translate:pivot",
    ]
    assert order("/trs/trs_axis") == ["xformOp:orient"]
    assert order("/trs/trs_euler") == ["xformOp:orient"]  # proper Euler: no rotate op equals it
    assert order("/ops") == [
        "xformOp:translate",
        "xformOp:scale",
        "xformOp:rotateX",
        "xformOp:rotateY",
        "xformOp:rotateZ",
        "xformOp:rotateXYZ",
        "xformOp:rotateXZY",
        "xformOp:rotateYXZ",
        "xformOp:rotateYZX",
        "xformOp:rotateZXY",
        "xformOp:rotateZYX",
        "xformOp:rotateXYZ:op2",  # euler xyz (extrinsic: x first) = rotateXYZ
        "xformOp:rotateXYZ:op3",  # euler ZYX (intrinsic z, y', x'') = extrinsic xyz
        "xformOp:rotateXZY:op2",  # sxzy = extrinsic xzy
        "xformOp:rotateXZY:op3",  # ryzx = intrinsic YZX = extrinsic xzy
        "xformOp:orient",  # zxz (proper Euler)
        "xformOp:orient:op2",  # orient
        "xformOp:orient:op3",  # axis_angle
        "xformOp:transform",  # shear
        "xformOp:transform:op2",  # matrix
        "xformOp:translate:op2",
    ]
    ops = {
        op.GetOpName(): op
        for op in UsdGeom.Xformable(stage.GetPrimAtPath("/ops")).GetOrderedXformOps()
    }
    # Angles about X, Y, Z in sequence-independent slots: euler ZYX [30, 40, 50] is 30 about
    # Z, 40 about Y, 50 about X -> rotateXYZ (50, 40, 30).
    assert ops["xformOp:rotateXYZ:op2"].Get() == Gf.Vec3d(30, 40, 50)
    assert ops["xformOp:rotateXYZ:op3"].Get() == Gf.Vec3d(50, 40, 30)
    assert ops["xformOp:rotateXZY:op2"].Get() == Gf.Vec3d(30, 50, 40)
    assert ops["xformOp:scale"].Get() == Gf.Vec3d(2, 2, 2)
    # The matrix op: our rows (translation in the last column) transposed into GfMatrix4d
    # (translation in the last row), exactly once.
    assert ops["xformOp:transform:op2"].Get() == Gf.Matrix4d(
        (0, 1, 0, 0), (-1, 0, 0, 0), (0, 0, 1, 0), (1, 2, 3, 1)
    )
    # shear xy: x += 0.5 y -> column-vector M[0][1] = 0.5 -> GfMatrix4d [1][0] = 0.5.
    m = ops["xformOp:transform"].Get()
    assert m[1][0] == 0.5 and m[0][2] == -0.25 and m[0][1] == 0
    assert order("/ops/inverted") == [
        "!invert!xformOp:translate",
        "!invert!xformOp:rotateZ",
        "!invert!xformOp:scale",
        "!invert!xformOp:transform",
        "!invert!xformOp:transform:op2",
        "!invert!xformOp:rotateZYX",
    ]
    assert order("/ops/about") == [
        "xformOp:translate",
        "xformOp:translate:about",
        "xformOp:rotateY",
        "xformOp:translate:about2",
        "xformOp:rotateX",
        "xformOp:scale",
        "!invert!xformOp:translate:about2",
        "!invert!xformOp:translate:about",
        # inverted about: T(p) · (nested)^-1 · T(-p), the nested ops reversed and inverted
        "xformOp:translate:about3",
        "xformOp:translate:about4",
        "!invert!xformOp:scale:op2",
        "!invert!xformOp:rotateX:op2",
        "!invert!xformOp:translate:about4",
        "xformOp:translate:op2",  # the inverted translate, inverted again
        "!invert!xformOp:rotateZ",
        "!invert!xformOp:translate:about3",
    ]


def test_numbers_round_trip_exactly(tmp_path):
    values = [0.1, 1e-9, 123456.789, -2.5e-300, 1 / 3]
    src = write_scene(
        tmp_path,
        f"""
        frames:
          - name: a
            ops:
              - translate: [{values[0]!r}, {values[1]!r}, {values[2]!r}]
              - rotate_z: {values[4]!r}
              - scale: [{values[3]!r}, 1, 1]
        """,
    )
    out = tmp_path / "n.usdc"
    convert(src, out)
    stage = Usd.Stage.Open(str(out))
    ops = UsdGeom.Xformable(stage.GetPrimAtPath("/a")).GetOrderedXformOps()
    assert tuple(ops[0].Get()) == tuple(values[:3])
    assert ops[1].Get() == values[4]
    assert ops[2].Get()[0] == values[3]


def test_instances_with_own_children_nested_prototypes(tmp_path):
    meshes = tmp_path / "m"
    meshes.mkdir()
    import trimesh

    trimesh.creation.box().export(meshes / "box.obj")
    trimesh.creation.icosphere(subdivisions=1).export(meshes / "ball.ply")
    src = write_scene(
        tmp_path,
        """
        prototypes:
          bolt:
            mesh: m/box.obj
          plate:
            children:
              - {name: b1, instance: bolt, translate: [1, 0, 0]}
              - {name: b2, instance: bolt, translate: [-1, 0, 0], rotate: [0, 0, 90]}
          empty: {}
        frames:
          - name: rig
            rotate: [0, 45, 0]
            children:
              - {name: p1, instance: plate, translate: [0, 1, 0]}
              - name: p2
                instance: plate
                translate: [0, 2, 0]
                mesh: m/ball.ply              # its own mesh: not instanceable
              - name: p3
                instance: plate
                scale: 2
                children:                      # its own child: not instanceable
                  - {name: extra, translate: [0, 0, 5]}
              - {name: e, instance: empty, translate: [3, 0, 0]}
          - {name: lone, parent: /rig/p3, translate: [0, 9, 0]}
        """,
    )
    out = tmp_path / "inst.usda"
    convert(src, out)
    scene = xformtree.load(src)
    stage = Usd.Stage.Open(str(out))
    assert_worlds_match(scene, stage)
    assert stage.GetPrimAtPath("/rig/p1").IsInstance()
    assert not stage.GetPrimAtPath("/rig/p2").IsInstance()
    assert not stage.GetPrimAtPath("/rig/p3").IsInstance()
    assert stage.GetPrimAtPath("/rig/p3/b1").IsInstance()  # the bolt inside, still shared
    assert stage.GetPrimAtPath("/rig/p1/b2/mesh").IsA(UsdGeom.Mesh)
    assert stage.GetPrimAtPath("/rig/p2/mesh").IsA(UsdGeom.Mesh)
    assert not stage.GetPrimAtPath("/rig/p1/mesh").IsValid()
    assert stage.GetPrimAtPath("/rig/p3/extra").IsValid()


# --------------------------------------------------------------------------------------------
# USD -> YAML, and the round trip


def test_yaml_to_yaml_ops_form_keeps_world_matrices(samples, tmp_path):
    for name in SAMPLE_NAMES:
        src = samples / f"{name}.yaml"
        mid = tmp_path / f"{name}.ops.yaml"
        r = xft("convert", str(src), str(mid))
        assert r.exit_code == 0, r.stderr
        text = mid.read_text()
        # The ops form: no TRS key on a frame (keys of keyframes are flow mappings).
        trs = re.findall(
            r"^ *(translate|rotate|rotate_order|orient|axis_angle|scale|pivot):", text, re.M
        )
        assert trs == [], name
        out = tmp_path / f"{name}.usdc"
        convert(mid, out)
        original = xformtree.load(src)
        stage = Usd.Stage.Open(str(out))
        assert_worlds_match(original, stage)  # the oracle sees the ops-form YAML's USD
        if name == "solar_system":
            for t in (4.5, 90, 200):
                assert_worlds_match(original, stage, t)
        again = xformtree.load(mid)
        for f, g in zip(original.frames, again.frames, strict=True):
            assert f.path == g.path
            assert (f.mesh is None) == (g.mesh is None)
            if f.mesh is not None:
                assert os.path.samefile(f.mesh.file, g.mesh.file), f.path


# --------------------------------------------------------------------------------------------
# files: refusals and atomic output


def test_missing_mesh_is_refused_with_its_location(samples, tmp_path):
    out = tmp_path / "check_me.usda"
    r = xft("convert", str(samples / "check_me.yaml"), str(out))
    assert r.exit_code == 1
    assert "check_me.yaml:40:15: " in r.stderr
    assert "missing.obj" in r.stderr and "every mesh file must exist" in r.stderr
    assert not out.exists()
    assert os.listdir(tmp_path) == ["samples"]  # no temporary left either


def test_output_never_the_input(samples, tmp_path):
    src = samples / "robot_arm.yaml"
    before = src.read_bytes()
    for target in (src, samples / "." / "robot_arm.yaml"):
        for flags in ([], ["--overwrite"]):
            r = xft("convert", str(src), str(target), *flags)
            assert r.exit_code == 1
            assert "never overwrites its input" in r.stderr
    link = tmp_path / "link.yaml"
    link.symlink_to(src)
    r = xft("convert", str(link), str(src), "--overwrite")
    assert r.exit_code == 1 and "never overwrites its input" in r.stderr
    assert src.read_bytes() == before


def test_existing_output_refused_unless_overwrite(samples, tmp_path):
    out = tmp_path / "arm.usda"
    out.write_text("old")
    r = xft("convert", str(samples / "robot_arm.yaml"), str(out))
    assert r.exit_code == 1 and "output exists" in r.stderr and "--overwrite" in r.stderr
    assert out.read_text() == "old"
    r = xft("convert", str(samples / "robot_arm.yaml"), str(out), "--skip-existing")
    assert r.exit_code == 0 and "kept" in r.stderr
    assert out.read_text() == "old"
    r = xft("convert", str(samples / "robot_arm.yaml"), str(out), "--overwrite")
    assert r.exit_code == 0, r.stderr
    assert out.read_text().startswith("#usda 1.0")
    r = xft("convert", str(samples / "robot_arm.yaml"), str(out), "--overwrite", "--skip-existing")
    assert r.exit_code == 2


def test_failed_conversion_leaves_old_output_and_no_partial_file(samples, tmp_path):
    (samples / "meshes" / "robot_arm" / "elbow.ply").write_bytes(b"ply\nformat garbage\n")
    out = tmp_path / "arm.usdc"
    out.write_bytes(b"previous")
    r = xft("convert", str(samples / "robot_arm.yaml"), str(out), "--overwrite")
    assert r.exit_code == 1
    assert "elbow.ply" in r.stderr
    assert out.read_bytes() == b"previous"
    assert sorted(os.listdir(tmp_path)) == ["arm.usdc", "samples"]
    fresh = tmp_path / "fresh.usda"
    with pytest.raises(XformtreeError):
        convert(samples / "robot_arm.yaml", fresh)
    assert not fresh.exists()
    assert sorted(os.listdir(tmp_path)) == ["arm.usdc", "samples"]


@pytest.mark.parametrize("out", ["x.obj", "x.usdz", "x"])
def test_unknown_output_format_is_usage(samples, tmp_path, out):
    r = xft("convert", str(samples / "robot_arm.yaml"), str(tmp_path / out))
    assert r.exit_code == 2
    assert "expected .usda, .usdc, .usd, .yaml, .yml" in r.stderr
    assert not (tmp_path / out).exists()


def test_missing_scene_and_bad_scene(tmp_path):
    r = xft("convert", str(tmp_path / "nope.yaml"), str(tmp_path / "o.usda"))
    assert r.exit_code == 1 and "no such file" in r.stderr
    bad = write_scene(tmp_path, "frames:\n  - name: a\n    translate: [1, 2]\n")
    r = xft("convert", str(bad), str(tmp_path / "o.usda"))
    assert r.exit_code == 1 and "scene.yaml:3:" in r.stderr
    assert not (tmp_path / "o.usda").exists()


def test_output_folder_is_created(samples, tmp_path):
    out = tmp_path / "new" / "deeper" / "arm.usda"
    r = xft("convert", str(samples / "robot_arm.yaml"), str(out))
    assert r.exit_code == 0, r.stderr
    assert out.exists()


# --------------------------------------------------------------------------------------------
# the committed sample


def test_committed_robot_arm_usda_is_the_conversion(tmp_path):
    committed = SAMPLES / "robot_arm.usda"
    fresh = tmp_path / "robot_arm.usda"
    convert(SAMPLES / "robot_arm.yaml", fresh)
    assert committed.read_text() == fresh.read_text(), (
        "samples/robot_arm.usda is stale: xft convert samples/robot_arm.yaml "
        "samples/robot_arm.usda --overwrite"
    )
    stage = Usd.Stage.Open(str(committed))
    assert_worlds_match(xformtree.load(SAMPLES / "robot_arm.yaml"), stage)


# --------------------------------------------------------------------------------------------
# the round trip YAML -> USD -> YAML -> USD, and USD -> YAML from stages built here


@pytest.mark.parametrize("name", SAMPLE_NAMES)
def test_round_trip_yaml_usd_yaml_usd(samples, tmp_path, name):
    original = xformtree.load(samples / f"{name}.yaml")
    first, mid, last = tmp_path / "1.usdc", tmp_path / "2.yaml", tmp_path / "3.usda"
    convert(samples / f"{name}.yaml", first)
    r = convert(first, mid)
    assert r.warnings == []
    convert(mid, last)
    stage = Usd.Stage.Open(str(last))
    assert_worlds_match(original, stage, None, tol=1e-12)
    if name == "solar_system":
        for t in (0, 9, 27, 90, 180, 360, 4.5, 13.3, 200.7, -5, 500):
            assert_worlds_match(original, stage, t, tol=1e-12)
    # Every prim of the first stage is in the last, with the same world matrix.
    one = Usd.Stage.Open(str(first))
    for prim in one.Traverse(Usd.TraverseInstanceProxies()):
        if prim.IsA(UsdGeom.Xformable):
            path = str(prim.GetPath())
            np.testing.assert_allclose(
                usd_world(stage, path), usd_world(one, path), atol=1e-12, err_msg=path
            )
            assert stage.GetPrimAtPath(path).IsInstance() == prim.IsInstance(), path
            assert stage.GetPrimAtPath(path).IsA(UsdGeom.Mesh) == prim.IsA(UsdGeom.Mesh), path


def new_stage(path: Path, up: str = "Y") -> Usd.Stage:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, up)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    return stage


def assert_yaml_matches_usd(yaml_path: Path, stage: Usd.Stage, times=(None,), tol=1e-12):
    """The YAML scene (read by the YAML reader) has each xformable prim of the stage, with
    XformCache's world matrix."""
    scene = xformtree.load(yaml_path)
    for t in times:
        for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
            if not prim.IsA(UsdGeom.Xformable):
                continue
            path = str(prim.GetPath())
            np.testing.assert_allclose(
                scene.world_of(path, t),
                usd_world(stage, path, t),
                rtol=0,
                atol=tol,
                err_msg=f"{path} t={t}",
            )
    return scene


def test_usd_to_yaml_one_op_per_xform_op(tmp_path):
    src = tmp_path / "ops.usda"
    stage = new_stage(src)
    a = UsdGeom.Xform.Define(stage, "/a")
    a.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    a.AddTranslateOp(opSuffix="pivot").Set(Gf.Vec3d(0.5, 0, -1))
    a.AddRotateXYZOp(UsdGeom.XformOp.PrecisionFloat).Set(Gf.Vec3f(10, 20, 30))
    a.AddScaleOp().Set(Gf.Vec3d(1, 2, 3))
    a.AddTranslateOp(opSuffix="pivot", isInverseOp=True)
    b = UsdGeom.Xform.Define(stage, "/a/b")
    b.AddTransformOp().Set(Gf.Matrix4d((1, 0, 0, 0), (0.3, 1, 0, 0), (0, 0, 1, 0), (4, 5, 6, 1)))
    b.GetPrim().CreateAttribute("xformOp:rotateZ", pxr.Sdf.ValueTypeNames.Half).Set(45)
    b.AddRotateZOp(UsdGeom.XformOp.PrecisionHalf, isInverseOp=True)
    b.AddOrientOp().Set(Gf.Quatf(0.5, 0.5, 0.5, 0.5))
    stage.GetRootLayer().Save()
    out = tmp_path / "ops.yaml"
    r = xft("convert", str(src), str(out))
    assert r.exit_code == 0, r.stderr
    text = out.read_text()
    assert "- translate: [1, 2, 3]  # xformOp:translate\n" in text
    assert "- translate: [0.5, 0, -1]  # xformOp:translate:pivot\n" in text
    assert "- rotate_xyz: [10, 20, 30]  # xformOp:rotateXYZ\n" in text
    assert "- translate: [0.5, 0, -1]  # !invert!xformOp:translate:pivot\n" in text
    # the transform op in rows for column vectors: USD's translation row is our last column
    assert "- matrix: [[1, 0.3, 0, 4], [0, 1, 0, 5], [0, 0, 1, 6], [0, 0, 0, 1]]" in text
    assert "- rotate_z: 45  # !invert!xformOp:rotateZ\n" in text
    assert text.count("invert: true") == 2
    assert_yaml_matches_usd(out, stage, tol=1e-6)  # float and half ops: USD's own rounding


def test_usd_scopes_become_identity_frames(tmp_path):
    src = tmp_path / "scope.usda"
    stage = new_stage(src)
    UsdGeom.Xform.Define(stage, "/root").AddTranslateOp().Set(Gf.Vec3d(1, 0, 0))
    UsdGeom.Scope.Define(stage, "/root/Looks")
    UsdGeom.Scope.Define(stage, "/root/Looks/Deeper")
    geo = UsdGeom.Xform.Define(stage, "/root/Looks/Deeper/geo")
    geo.AddRotateYOp().Set(90)
    UsdGeom.Xform.Define(stage, "/root/Looks/Deeper/other").AddScaleOp().Set(Gf.Vec3d(2, 2, 2))
    stage.GetRootLayer().Save()
    out = tmp_path / "scope.yaml"
    convert(src, out)
    scene = assert_yaml_matches_usd(out, stage)
    assert scene.paths() == [
        "/root",
        "/root/Looks",
        "/root/Looks/Deeper",
        "/root/Looks/Deeper/geo",
        "/root/Looks/Deeper/other",
    ]
    assert out.read_text().count("# Scope prim: not xformable in USD") == 2


def test_reset_xform_stack_under_a_static_parent(tmp_path):
    src = tmp_path / "reset.usda"
    stage = new_stage(src)
    a = UsdGeom.Xform.Define(stage, "/a")
    a.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    a.AddRotateZOp().Set(30)
    a.AddScaleOp().Set(Gf.Vec3d(2, 1, 1))
    b = UsdGeom.Xform.Define(stage, "/a/b")
    b.SetResetXformStack(True)
    b.AddTranslateOp().Set(Gf.Vec3d(5, 0, 0))
    UsdGeom.Xform.Define(stage, "/a/b/c").AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    stage.GetRootLayer().Save()
    out = tmp_path / "reset.yaml"
    r = convert(src, out)
    assert any("!resetXformStack!" in w for w in r.warnings)
    scene = assert_yaml_matches_usd(out, stage)
    # By hand: USD ignores the parent, so /a/b is T(5, 0, 0) and /a/b/c T(5, 1, 0).
    np.testing.assert_allclose(scene.world_of("/a/b/c")[:3, 3], [5, 1, 0], atol=1e-12)
    np.testing.assert_allclose(scene.world_of("/a/b")[:3, :3], np.eye(3), atol=1e-12)


def test_reset_xform_stack_under_an_animated_parent_needs_time(tmp_path):
    src = tmp_path / "reset_anim.usda"
    stage = new_stage(src)
    t = UsdGeom.Xform.Define(stage, "/a").AddTranslateOp()
    t.Set(Gf.Vec3d(0, 0, 0), 0)
    t.Set(Gf.Vec3d(10, 0, 0), 10)
    b = UsdGeom.Xform.Define(stage, "/a/b")
    b.SetResetXformStack(True)
    b.AddTranslateOp().Set(Gf.Vec3d(5, 0, 0))
    stage.GetRootLayer().Save()
    r = xft("convert", str(src), str(tmp_path / "x.yaml"))
    assert r.exit_code == 1
    assert "/a/b" in r.stderr and "--time" in r.stderr
    assert not (tmp_path / "x.yaml").exists()
    r = xft("convert", str(src), str(tmp_path / "x.yaml"), "--time", "4")
    assert r.exit_code == 0, r.stderr
    assert_yaml_matches_usd(tmp_path / "x.yaml", stage, times=(4,))  # static: any time = 4
    scene = xformtree.load(tmp_path / "x.yaml")
    np.testing.assert_allclose(scene.world_of("/a")[:3, 3], [4, 0, 0], atol=1e-12)


def test_animated_trs_prims_become_keyframes(tmp_path):
    src = tmp_path / "anim.usda"
    stage = new_stage(src, "Z")
    spin = UsdGeom.Xform.Define(stage, "/spin")
    t = spin.AddTranslateOp()  # translate and scale ops are double by default
    t.Set(Gf.Vec3d(0, 0, 0), 0)
    t.Set(Gf.Vec3d(10, 0, 0), 10)
    t.Set(Gf.Vec3d(0, 0, 0))  # the default: as the first sample
    p = spin.AddTranslateOp(opSuffix="pivot")
    p.Set(Gf.Vec3d(1, 0, 0))
    r = spin.AddRotateZOp(UsdGeom.XformOp.PrecisionDouble)
    r.Set(0.0)
    r.Set(0.0, 0)
    r.Set(720.0, 10)  # two turns: USD interpolates the angle, 72 deg per unit of time
    r.Set(750.0, 12)
    spin.AddScaleOp().Set(Gf.Vec3d(1, 2, 1))
    spin.AddTranslateOp(opSuffix="pivot", isInverseOp=True)
    arm = UsdGeom.Xform.Define(stage, "/spin/arm")
    o = arm.AddOrientOp(UsdGeom.XformOp.PrecisionDouble)
    o.Set(Gf.Quatd(1, 0, 0, 0), 0)
    o.Set(Gf.Quatd(0, 1, 0, 0), 6)
    o.Set(Gf.Quatd(1, 0, 0, 0))
    stage.GetRootLayer().Save()
    out = tmp_path / "anim.yaml"
    res = convert(src, out)
    assert res.warnings == [] and res.animated_frames == 2
    text = out.read_text()
    assert text.count("keyframes:") == 2
    times = (None, 0, 0.5, 1, 2.5, 3.3, 5, 6, 7.77, 10, 11, 12, 15, -1)
    assert_yaml_matches_usd(out, stage, times=times, tol=1e-12)
    # By hand: at t = 2.5 the angle is 180 deg and the translate (2.5, 0, 0); the pivot
    # (1, 0, 0) turns with it: M = T(2.5,0,0)·T(p)·Rz(180)·S·T(-p).
    m = xformtree.load(out).world_of("/spin", 2.5)
    np.testing.assert_allclose(m[:3, :3], np.diag([-1.0, -2.0, 1.0]), atol=1e-12)
    np.testing.assert_allclose(m[:3, 3], [2.5 + 1 + 1, 0, 0], atol=1e-12)


def test_animated_ops_yaml_cannot_hold_need_time(tmp_path):
    src = tmp_path / "euler.usda"
    stage = new_stage(src)
    x = UsdGeom.Xform.Define(stage, "/x")
    r = x.AddRotateXYZOp()
    r.Set(Gf.Vec3d(0, 0, 0), 0)
    r.Set(Gf.Vec3d(90, 45, 10), 10)
    stage.GetRootLayer().Save()
    out = tmp_path / "euler.yaml"
    res = xft("convert", str(src), str(out))
    assert res.exit_code == 1
    assert f"{src}: /x: time-sampled xformOps" in res.stderr and "--time T" in res.stderr
    assert not out.exists()
    res = xft("convert", str(src), str(out), "--time", "3")
    assert res.exit_code == 0, res.stderr
    assert "keyframes" not in out.read_text()
    scene = xformtree.load(out)
    np.testing.assert_allclose(scene.world_of("/x"), usd_world(stage, "/x", 3), atol=1e-12)


def test_usd_instances_become_prototypes(tmp_path):
    src = tmp_path / "inst.usda"
    stage = new_stage(src)
    stage.CreateClassPrim("/lib")
    proto = UsdGeom.Xform.Define(stage, "/lib/bolt")
    UsdGeom.Xform.Define(stage, "/lib/bolt/head").AddTranslateOp().Set(Gf.Vec3d(0, 0.1, 0))
    cube = UsdGeom.Mesh.Define(stage, "/lib/bolt/head/geom")
    cube.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
    cube.CreateFaceVertexCountsAttr([4])
    cube.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    assert proto
    for k, x in enumerate((1.0, -1.0, 3.0)):
        inst = UsdGeom.Xform.Define(stage, f"/rig/b{k}")
        inst.GetPrim().GetReferences().AddInternalReference("/lib/bolt")
        inst.GetPrim().SetInstanceable(True)
        inst.AddTranslateOp().Set(Gf.Vec3d(x, 0, 0))
    stage.GetRootLayer().Save()
    out = tmp_path / "inst.yaml"
    res = convert(src, out)
    assert res.prototypes == 1 and res.meshes == 1  # the prototype's mesh, exported once
    text = out.read_text()
    assert "prototypes:\n  prototype_1:\n" in text and text.count("instance: prototype_1") == 3
    assert_yaml_matches_usd(out, stage)
    again = tmp_path / "again.usda"
    convert(out, again)
    st2 = Usd.Stage.Open(str(again))
    assert all(st2.GetPrimAtPath(f"/rig/b{k}").IsInstance() for k in range(3))
    assert len(st2.GetPrototypes()) == 1
    for k in range(3):
        path = f"/rig/b{k}/head/geom"
        np.testing.assert_allclose(usd_world(st2, path), usd_world(stage, path), atol=1e-12)


def test_usd_meshes_exported_in_their_own_space(tmp_path):
    src = tmp_path / "mesh.usda"
    stage = new_stage(src)
    x = UsdGeom.Xform.Define(stage, "/x")
    x.AddTranslateOp().Set(Gf.Vec3d(5, 0, 0))
    quad = UsdGeom.Mesh.Define(stage, "/x/quad")
    quad.AddRotateZOp().Set(90)
    pts = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0)]
    quad.CreatePointsAttr(pts)
    quad.CreateFaceVertexCountsAttr([4, 3])
    quad.CreateFaceVertexIndicesAttr([0, 1, 2, 3, 1, 4, 2])
    quad.CreateNormalsAttr([(0, 0, 1)] * 5)
    quad.SetNormalsInterpolation("vertex")
    stage.GetRootLayer().Save()
    out = tmp_path / "m.yaml"
    res = convert(src, out)
    (file,) = res.mesh_files
    assert Path(file) == tmp_path / "m_meshes" / "x" / "quad.usdc"
    assert 'mesh: "m_meshes/x/quad.usdc"' in out.read_text()
    exported = Usd.Stage.Open(file)
    (mesh,) = [UsdGeom.Mesh(p) for p in exported.Traverse() if p.IsA(UsdGeom.Mesh)]
    np.testing.assert_allclose(np.array(mesh.GetPointsAttr().Get()), pts)  # not moved
    assert list(mesh.GetFaceVertexCountsAttr().Get()) == [4, 3]  # polygons kept
    np.testing.assert_allclose(
        usd_world(exported, str(mesh.GetPath())), np.eye(4), atol=0
    )  # the frame's transform stays in the YAML, not in the mesh
    assert_yaml_matches_usd(out, stage)
    # Other formats: triangulated where the format needs it.
    import trimesh

    res = convert(src, tmp_path / "o.yaml", mesh_format="obj")
    (file,) = res.mesh_files
    assert file.endswith("o_meshes/x/quad.obj")
    assert len(trimesh.load(file, force="mesh", process=False).faces) == 3
    # A second conversion to the same name refuses to overwrite the mesh files too.
    r = xft("convert", str(src), str(tmp_path / "m2.yaml"))
    assert r.exit_code == 0
    (tmp_path / "m2.yaml").unlink()
    r = xft("convert", str(src), str(tmp_path / "m2.yaml"))
    assert r.exit_code == 1 and "mesh output exists" in r.stderr
    assert not (tmp_path / "m2.yaml").exists()


def test_mesh_files_removed_when_the_yaml_write_fails(tmp_path, monkeypatch):
    src = tmp_path / "mesh.usda"
    stage = new_stage(src)
    m = UsdGeom.Mesh.Define(stage, "/m")
    m.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    m.CreateFaceVertexCountsAttr([3])
    m.CreateFaceVertexIndicesAttr([0, 1, 2])
    stage.GetRootLayer().Save()
    from xformtree.io.yaml import write as yamlwrite

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(yamlwrite.atomic, "write_bytes", fail)
    with pytest.raises(OSError):
        convert(src, tmp_path / "m.yaml")
    assert not (tmp_path / "m.yaml").exists()
    assert not list((tmp_path / "m_meshes").rglob("*.usdc"))


def test_non_unit_orient_kept_as_usd_uses_it(tmp_path):
    src = tmp_path / "q.usda"
    stage = new_stage(src)
    x = UsdGeom.Xform.Define(stage, "/x")
    # |q|² = 0.9997: USD makes it 2·acos(0.707) = 90.03 deg about Z, not the normalized 90
    x.AddOrientOp().Set(Gf.Quatf(0.707, 0, 0, 0.707))
    y = UsdGeom.Xform.Define(stage, "/y")
    o = y.AddOrientOp(UsdGeom.XformOp.PrecisionDouble)
    o.Set(Gf.Quatd(1, 0, 0, 0))
    o.Set(Gf.Quatd(1, 0, 0, 0), 0)
    o.Set(Gf.Quatd(0.707, 0, 0.707, 0), 10)
    stage.GetRootLayer().Save()
    res = convert(src, tmp_path / "q.yaml")
    assert any("/y" in w and "not unit quaternions" in w for w in res.warnings)
    scene = xformtree.load(tmp_path / "q.yaml")
    np.testing.assert_allclose(scene.world_of("/x"), usd_world(stage, "/x"), atol=1e-12)
    c = np.cos(2 * np.arccos(float(np.float32(0.707))))  # by hand: USD's angle
    np.testing.assert_allclose(scene.world_of("/x")[0, 0], c, atol=1e-12)
    assert "(as USD reads |q| != 1)" in (tmp_path / "q.yaml").read_text()
    # keyed: exact at the keys (between them USD slerps the raw values: the warning)
    for t in (0, 10):
        np.testing.assert_allclose(scene.world_of("/y", t), usd_world(stage, "/y", t), atol=1e-12)


def test_usd_names_yaml_cannot_hold_and_usd_to_usd(tmp_path):
    src = tmp_path / "u.usda"
    stage = new_stage(src)
    UsdGeom.Xform.Define(stage, "/caf\u00e9")
    stage.GetRootLayer().Save()
    r = xft("convert", str(src), str(tmp_path / "u.yaml"))
    assert r.exit_code == 1 and "not a YAML frame name" in r.stderr
    r = xft("convert", str(src), str(tmp_path / "u.usdc"))
    assert r.exit_code == 1 and "usdcat" in r.stderr
    assert not (tmp_path / "u.usdc").exists() and not (tmp_path / "u.yaml").exists()


REAL = ROOT / "tests" / "data" / "usd" / "real"
REAL_STAGES = sorted(p for p in REAL.rglob("*") if p.suffix in (".usd", ".usda", ".usdc", ".usdz"))
#: Real stages whose animation YAML keyframes cannot hold exactly, and the op that says so.
NEEDS_TIME = {
    "cubeSbdv_instanced.usda": "xformOp:transform",  # a time-sampled matrix op
    "test.usda": "xformOp:transform:transform1",  # the same
    "testHWFaceCulling.usda": "xformOp:scale, xformOp:rotateY",  # scale before rotate
    "timesamples-none-000.usda": "blocked",  # a value block among the samples
}

#: Real stages with a projective local (the prim), which YAML cannot hold.
PROJECTIVE = {"weird_matrix_transform.usda": "/World/mesh"}


def world_by_path(stage: Usd.Stage, time: float | None) -> dict[str, np.ndarray]:
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    cache = UsdGeom.XformCache(code)
    return {
        str(p.GetPath()): np.array(cache.GetLocalToWorldTransform(p)).T
        for p in stage.Traverse(Usd.TraverseInstanceProxies())
        if p.IsA(UsdGeom.Xformable)
    }


@pytest.mark.parametrize("path", REAL_STAGES, ids=lambda p: p.name)
def test_real_stage_to_yaml_and_back(tmp_path, path):
    """Real public stages (tests/data/usd/SOURCES.md) -> YAML -> USD: XformCache on the
    last stage equals XformCache on the real one, for every xformable prim, at the default
    time and at the sample times; animation YAML cannot hold is refused, and then written
    at one --time."""
    stage = Usd.Stage.Open(str(path))
    times = sorted({t for layer in stage.GetUsedLayers() for t in layer.ListAllTimeSamples()})
    out, back = tmp_path / f"{path.stem}.yaml", tmp_path / f"{path.stem}.usdc"
    if path.name in PROJECTIVE:  # a projective transform op: YAML holds affine locals only
        with pytest.raises(XformtreeError, match="projective") as err:
            convert(path, out)
        assert err.value.prim == PROJECTIVE[path.name] and not out.exists()
        return
    if path.name in NEEDS_TIME:
        with pytest.raises(XformtreeError, match="--time") as err:
            convert(path, out)
        assert NEEDS_TIME[path.name] in str(err.value)
        assert not out.exists()
        checks = [(times[len(times) // 2], None)]  # (time in the real stage, in ours)
        convert(path, out, time=checks[0][0])
    else:
        convert(path, out)
        checks = [(None, None)] + [(t, t) for t in times[:12]]
    convert(out, back)
    ours = Usd.Stage.Open(str(back))
    for t_real, t_ours in checks:
        want, got = world_by_path(stage, t_real), world_by_path(ours, t_ours)
        for prim_path, m in want.items():
            scale = max(1.0, float(np.abs(m).max()))
            np.testing.assert_allclose(
                got[prim_path], m, rtol=0, atol=1e-9 * scale, err_msg=f"{prim_path} t={t_real}"
            )


def test_prototype_class_name_avoids_a_root_frame_of_that_name(tmp_path):
    src = write_scene(
        tmp_path,
        """
        prototypes:
          knob: {children: [{name: tip, translate: [0, 1, 0]}]}
        frames:
          - {name: prototypes, translate: [1, 0, 0]}
          - {name: a, instance: knob, rotate: [0, 0, 90]}
        """,
    )
    out = tmp_path / "p.usda"
    convert(src, out)
    stage = Usd.Stage.Open(str(out))
    assert stage.GetPrimAtPath("/prototypes").IsA(UsdGeom.Xform)  # the frame
    assert stage.GetPrimAtPath("/prototypes_1").IsAbstract()  # the class
    assert stage.GetPrimAtPath("/a").IsInstance()
    assert_worlds_match(xformtree.load(src), stage)
    np.testing.assert_allclose(usd_world(stage, "/a/tip")[:3, 3], [-1, 0, 0], atol=1e-12)


def test_exported_meshes_never_overwrite_an_input_layer(tmp_path):
    # The stage sits where the mesh of its prim /m would be exported: o_meshes/m.usdc.
    folder = tmp_path / "o_meshes"
    folder.mkdir()
    src = folder / "m.usdc"
    stage = new_stage(src)
    m = UsdGeom.Mesh.Define(stage, "/m")
    m.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    m.CreateFaceVertexCountsAttr([3])
    m.CreateFaceVertexIndicesAttr([0, 1, 2])
    stage.GetRootLayer().Save()
    before = src.read_bytes()
    r = xft("convert", str(src), str(tmp_path / "o.yaml"), "--overwrite")
    assert r.exit_code == 1 and "never overwrites its input" in r.stderr
    assert src.read_bytes() == before and not (tmp_path / "o.yaml").exists()
