"""USD as it is found, more of it: PointInstancer instances carry their prototype's meshes
and prototypes below their instancer are drawn only through the instances (as USD's
imaging draws them); instancers USD computes no instances for are warnings; ops animated
by value clips follow the clips.

Expected vertices come from pxr: the Mesh prims' points, each prim's world matrix from
UsdGeom.XformCache, ``ComputeInstanceTransformsAtTime`` and the instancer's world, all in
USD's row-vector layout (p' = p · M); the baked files are read back by trimesh.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pxr")
import trimesh  # noqa: E402
from pxr import Gf, Usd, UsdGeom, Vt  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

XFT = Path(sys.executable).with_name("xft")

TRIANGLE = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]


def _mesh(stage: Usd.Stage, path: str, offset: tuple[float, float, float]) -> None:
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr([Gf.Vec3f(*p) for p in TRIANGLE])
    mesh.CreateFaceVertexCountsAttr([3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
    mesh.AddTranslateOp().Set(offset)


@pytest.fixture
def forest(tmp_path: Path) -> Path:
    """/W (translated) / Forest: a PointInstancer of two prototypes below it (under an
    ``over``), one of which holds a nested PointInstancer of a leaf; time-sampled
    positions; a stand-alone mesh /W/Rock outside the instancer."""
    file = tmp_path / "forest.usda"
    stage = Usd.Stage.CreateNew(str(file))
    w = UsdGeom.Xform.Define(stage, "/W")
    w.AddTranslateOp().Set((1.0, 2.0, 3.0))
    pi = UsdGeom.PointInstancer.Define(stage, "/W/Forest")
    pi.AddRotateZOp().Set(30.0)
    stage.OverridePrim("/W/Forest/Protos")
    tree = UsdGeom.Xform.Define(stage, "/W/Forest/Protos/Tree")
    tree.AddTranslateOp().Set((0.0, 0.0, 5.0))
    tree.AddScaleOp().Set((2.0, 2.0, 2.0))
    _mesh(stage, "/W/Forest/Protos/Tree/Trunk", (0.0, 1.0, 0.0))
    leaves = UsdGeom.PointInstancer.Define(stage, "/W/Forest/Protos/Tree/Leaves")
    _mesh(stage, "/W/Forest/Protos/Tree/Leaves/Leaf", (0.5, 0.0, 0.0))
    leaves.CreatePrototypesRel().SetTargets(["/W/Forest/Protos/Tree/Leaves/Leaf"])
    leaves.CreateProtoIndicesAttr([0, 0])
    leaves.CreatePositionsAttr([(0.0, 3.0, 0.0), (0.0, 4.0, 1.0)])
    bush = UsdGeom.Xform.Define(stage, "/W/Forest/Protos/Bush")
    bush.AddRotateXOp().Set(90.0)
    _mesh(stage, "/W/Forest/Protos/Bush/Body", (0.0, 0.0, 0.0))
    pi.CreatePrototypesRel().SetTargets(["/W/Forest/Protos/Tree", "/W/Forest/Protos/Bush"])
    pi.CreateProtoIndicesAttr([0, 1, 0])
    positions = pi.CreatePositionsAttr()
    positions.Set([(0.0, 0.0, 0.0), (10.0, 0.0, 0.0), (0.0, 10.0, 0.0)])
    positions.Set([(0.0, 0.0, 0.0), (10.0, 0.0, 0.0), (0.0, 10.0, 0.0)], 0.0)
    positions.Set([(0.0, 0.0, 0.0), (20.0, 0.0, 0.0), (0.0, 10.0, -4.0)], 10.0)
    pi.CreateOrientationsAttr(
        Vt.QuathArray([Gf.Quath(1, 0, 0, 0), Gf.Quath(0.6, 0, 0.8, 0), Gf.Quath(1, 0, 0, 0)])
    )
    pi.CreateScalesAttr([(1.0, 1.0, 1.0), (1.0, 3.0, 1.0), (0.5, 0.5, 0.5)])
    _mesh(stage, "/W/Rock", (7.0, 0.0, 0.0))
    stage.Save()
    return file


def _world(cache: UsdGeom.XformCache, prim: Usd.Prim) -> np.ndarray:
    return np.array(cache.GetLocalToWorldTransform(prim))


def _instances(prim: Usd.Prim, code: Usd.TimeCode) -> list[tuple[np.ndarray, str]]:
    inst = UsdGeom.PointInstancer(prim)
    mats = inst.ComputeInstanceTransformsAtTime(code, code)
    targets = [str(t) for t in inst.GetPrototypesRel().GetTargets()]
    indices = inst.GetProtoIndicesAttr().Get(code)
    return [(np.array(m), targets[k]) for m, k in zip(mats, indices, strict=True)]


def expected_vertices(file: Path, time: float | None) -> np.ndarray:
    """Every drawn vertex in world space, by pxr alone (row vectors)."""
    stage = Usd.Stage.Open(str(file))
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    cache = UsdGeom.XformCache(code)
    out: list[np.ndarray] = []

    def prototype(root: str, to_world: np.ndarray) -> None:
        root_prim = stage.GetPrimAtPath(root)
        to_root = np.linalg.inv(_world(cache, root_prim))
        it = iter(Usd.PrimRange(root_prim, Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)))
        for prim in it:
            rel = _world(cache, prim) @ to_root
            if prim.IsA(UsdGeom.PointInstancer):
                it.PruneChildren()
                for m, proto in _instances(prim, code):
                    prototype(proto, m @ rel @ to_world)
            elif prim.IsA(UsdGeom.Mesh):
                pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=float)
                out.append((np.c_[pts, np.ones(len(pts))] @ rel @ to_world)[:, :3])

    forest = stage.GetPrimAtPath("/W/Forest")
    for m, proto in _instances(forest, code):
        prototype(proto, m @ _world(cache, forest))
    rock = stage.GetPrimAtPath("/W/Rock")
    pts = np.array(UsdGeom.Mesh(rock).GetPointsAttr().Get(), dtype=float)
    out.append((np.c_[pts, np.ones(3)] @ _world(cache, rock))[:, :3])
    return np.concatenate(out)


@pytest.mark.parametrize("time", [None, 5.0], ids=["default", "t5"])
def test_instances_are_baked_with_their_prototypes(forest: Path, tmp_path: Path, time) -> None:
    out = tmp_path / "forest.ply"
    args = [str(XFT), "apply", str(forest), "--merge", "-o", str(out)]
    if time is not None:
        args += ["--time", str(time)]
    res = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    got = np.asarray(trimesh.load(out, process=False).vertices, dtype=float)
    want = expected_vertices(forest, time)
    # two trees of 3 triangles (trunk, 2 leaves), a bush and the rock, 3 vertices each:
    # no prototype is drawn at its own place
    assert got.shape == want.shape == ((2 * 3 + 1 + 1) * 3, 3)
    d, _ = cKDTree(got).query(want)
    assert d.max() < 1e-5 * max(1.0, np.abs(want).max())  # float32 in the .ply
    d, _ = cKDTree(want).query(got)
    assert d.max() < 1e-5 * max(1.0, np.abs(want).max())


def test_prototype_frames_keep_their_matrices_but_no_mesh(forest: Path) -> None:
    from xformtree import load

    scene = load(forest)
    by_path = {f.path: f for f in scene.frames}
    assert by_path["/W/Forest/Protos/Tree/Trunk"].mesh is None
    assert by_path["/W/Rock"].mesh is not None
    sources = {by_path[f"/W/Forest/instance_{i}"].mesh.label for i in range(3)}
    assert sources == {"prototype /W/Forest/Protos/Tree", "prototype /W/Forest/Protos/Bush"}


# --- instancers USD computes no instances for --------------------------------------------


def test_an_instancer_usd_cannot_use_has_no_instances_and_a_warning(tmp_path: Path) -> None:
    """positions without a value at the default time (only time samples) or fewer
    positions than protoIndices: ComputeInstanceTransformsAtTime computes nothing there;
    the stage still reads, the good instancer has its instances."""
    file = tmp_path / "bad.usda"
    stage = Usd.Stage.CreateNew(str(file))
    _mesh(stage, "/Proto", (0.0, 0.0, 0.0))
    good = UsdGeom.PointInstancer.Define(stage, "/Good")
    good.CreatePrototypesRel().SetTargets(["/Proto"])
    good.CreateProtoIndicesAttr([0, 0])
    good.CreatePositionsAttr([(1.0, 0.0, 0.0), (2.0, 0.0, 0.0)])
    short = UsdGeom.PointInstancer.Define(stage, "/Short")
    short.CreatePrototypesRel().SetTargets(["/Proto"])
    short.CreateProtoIndicesAttr([0, 0, 0])
    short.CreatePositionsAttr([(1.0, 0.0, 0.0)])
    sampled = UsdGeom.PointInstancer.Define(stage, "/Sampled")
    sampled.CreatePrototypesRel().SetTargets(["/Proto"])
    sampled.CreateProtoIndicesAttr([0])
    sampled.CreatePositionsAttr().Set([(5.0, 0.0, 0.0)], 1.0)
    stage.Save()
    code = Usd.TimeCode.Default()
    for path, count in (("/Good", 2), ("/Short", 0), ("/Sampled", 0)):
        inst = UsdGeom.PointInstancer(stage.GetPrimAtPath(path))
        assert len(inst.ComputeInstanceTransformsAtTime(code, code)) == count

    res = subprocess.run(
        [str(XFT), "world", str(file), "/**/instance_*"], capture_output=True, text=True
    )
    assert res.returncode == 0, res.stderr
    assert "/Good/instance_0" in res.stdout and "/Good/instance_1" in res.stdout
    assert "/Short/instance" not in res.stdout and "/Sampled/instance" not in res.stdout
    assert "/Short: PointInstancer positions has 1 values for 3 protoIndices" in res.stderr
    assert "/Sampled: PointInstancer positions has 0 values for 1 protoIndices" in res.stderr
    assert "Traceback" not in res.stderr
    res = subprocess.run([str(XFT), "check", str(file)], capture_output=True, text=True)
    assert res.returncode == 1, res.stdout + res.stderr
    errors = [line for line in res.stdout.splitlines() if ": error: " in line]
    assert len(errors) == 2 and all("no instance frames" in line for line in errors), errors


# --- value clips ----------------------------------------------------------------------------


def _clip_stage(tmp_path: Path) -> Path:
    """/W translated by a value clip (with a manifest), /W/Child static under it."""
    (tmp_path / "clip.usda").write_text(
        "#usda 1.0\n"
        'def Xform "W"\n{\n'
        "    double3 xformOp:translate.timeSamples = { 0: (0, 0, 0), 10: (10, 0, 4) }\n}\n"
    )
    (tmp_path / "manifest.usda").write_text(
        '#usda 1.0\nover "W"\n{\n    double3 xformOp:translate\n}\n'
    )
    root = tmp_path / "root.usda"
    root.write_text(
        "#usda 1.0\n"
        'def Xform "W" (\n'
        "    clips = {\n"
        "        dictionary default = {\n"
        "            double2[] active = [(0, 0)]\n"
        "            asset[] assetPaths = [@./clip.usda@]\n"
        "            asset manifestAssetPath = @./manifest.usda@\n"
        '            string primPath = "/W"\n'
        "            double2[] times = [(0, 0), (10, 10)]\n"
        "        }\n"
        "    }\n"
        ")\n{\n"
        "    double3 xformOp:translate\n"
        '    uniform token[] xformOpOrder = ["xformOp:translate"]\n'
        '    def Xform "Child"\n    {\n'
        "        double3 xformOp:translate = (0, 1, 0)\n"
        '        uniform token[] xformOpOrder = ["xformOp:translate"]\n'
        "    }\n}\n"
    )
    return root


def test_ops_animated_by_value_clips_follow_the_clips(tmp_path: Path) -> None:
    """With a manifest, the clip layer is not among the stage's layers until a value is
    read from it; the world matrices at numeric times still equal XformCache's."""
    root = _clip_stage(tmp_path)
    from xformtree import load

    scene = load(root)
    stage = Usd.Stage.Open(str(root))
    for t in (0.0, 2.5, 10.0, 13.0):
        cache = UsdGeom.XformCache(Usd.TimeCode(t))
        want = [
            np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(p))).T
            for p in ("/W", "/W/Child")
        ]
        got = scene.world(t)[[scene.index("/W"), scene.index("/W/Child")]]
        np.testing.assert_allclose(got, np.array(want), atol=1e-12, err_msg=f"time {t}")
    assert np.array(want)[0][0, 3] == 10.0  # the clip moves /W: the test can fail


def test_prims_animated_by_value_clips_are_animated_before_any_time_query(tmp_path, monkeypatch):
    """On a fresh load (no value read yet, so the clip layer is not a used layer), /W is
    animated as pxr says, and check's screen finds what the op-by-op check finds: /W's
    translate has no default value."""
    from xformtree import load
    from xformtree.io.usd.read import UsdScene
    from xformtree.scene.check import check_scene

    root = _clip_stage(tmp_path)
    screened = check_scene(root)  # first: nothing has read the clip yet
    animated = {f.path: f.animated for f in load(root).frames}
    with monkeypatch.context() as m:
        m.setattr(UsdScene, "op_table", lambda self, time=None: None)
        every = check_scene(root)
    assert screened == every
    stage = Usd.Stage.Open(str(root))
    want = {p: bool(UsdGeom.Xformable(stage.GetPrimAtPath(p)).GetTimeSamples())
            for p in ("/W", "/W/Child")}  # fmt: skip
    assert want == {"/W": True, "/W/Child": False}
    assert animated == want
    assert any(f.code == "no-default-value" and f.frame == "/W" for f in every), every


def test_instances_whose_count_changes_fail_alone_at_that_time(tmp_path: Path) -> None:
    """Instance frames are fixed when the stage is read (2 here); at a time where USD
    computes 3, those instances are errors, every other prim prints (exit 1)."""
    file = tmp_path / "varying.usda"
    stage = Usd.Stage.CreateNew(str(file))
    _mesh(stage, "/Proto", (0.0, 0.0, 0.0))
    pi = UsdGeom.PointInstancer.Define(stage, "/PI")
    pi.CreatePrototypesRel().SetTargets(["/Proto"])
    indices, positions = pi.CreateProtoIndicesAttr(), pi.CreatePositionsAttr()
    indices.Set([0, 0])
    positions.Set([(1.0, 0.0, 0.0), (2.0, 0.0, 0.0)])
    indices.Set([0, 0, 0], 5.0)
    positions.Set([(1.0, 0.0, 0.0), (2.0, 0.0, 0.0), (3.0, 0.0, 0.0)], 5.0)
    other = UsdGeom.Xform.Define(stage, "/Other")
    other.AddTranslateOp().Set((0.0, 7.0, 0.0))
    stage.Save()
    code = Usd.TimeCode(5.0)
    assert len(pi.ComputeInstanceTransformsAtTime(code, code)) == 3

    args = [str(XFT), "world", str(file), "--time", "5", "--format", "csv"]
    res = subprocess.run(args, capture_output=True, text=True)
    assert res.returncode == 1, res.stderr
    assert "PointInstancer has 3 instances at time 5, 2 at the default time" in res.stderr
    rows = {line.split(",")[0]: line.split(",")[1:] for line in res.stdout.splitlines()[1:]}
    assert "/PI/instance_0" not in rows and "/PI/instance_1" not in rows
    assert [float(v) for v in rows["/Other"]][7] == 7.0  # m13: the y translation
    assert "Traceback" not in res.stderr
