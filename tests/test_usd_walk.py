"""The USD stage walk (xformtree.io.usd.walk): frames, parents and locals equal to pxr's.

Stages are built with pxr here. The oracle is pxr itself: ``Usd.PrimRange`` with
``Usd.TraverseInstanceProxies()`` for the frames (xformable prims and the prims above
one), each prim's ``GetParent()`` for parents, ``UsdGeom.XformCache`` for world matrices
(transposed to column vectors), and the diagnostics USD emits when asked for each
instance proxy's local (``UsdGeom.Xformable.GetLocalTransformation``) for warnings.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pxr")
from pxr import Gf, Sdf, Usd, UsdGeom, UsdUtils  # noqa: E402

from xformtree.errors import XformtreeError  # noqa: E402
from xformtree.io.usd.read import load_usd_scene  # noqa: E402

PROXIES = Usd.TraverseInstanceProxies()


def usd_frames(stage: Usd.Stage) -> list[Usd.Prim]:
    """Xformable prims of USD's traversal and the prims above one, depth first."""
    prims = list(Usd.PrimRange(stage.GetPseudoRoot(), PROXIES))[1:]
    keep: set[str] = set()
    for p in prims:
        if p.IsA(UsdGeom.Xformable):
            while p and not p.IsPseudoRoot():
                keep.add(str(p.GetPath()))
                p = p.GetParent()
    return [p for p in prims if str(p.GetPath()) in keep]


def usd_worlds(stage: Usd.Stage, prims: list[Usd.Prim], time: float | None) -> np.ndarray:
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else Usd.TimeCode(time))
    return np.array([np.array(cache.GetLocalToWorldTransform(p)).T for p in prims])


def assert_walk_matches_usd(file: Path, times=(None,)) -> None:
    scene = load_usd_scene(file)
    stage = Usd.Stage.Open(str(file))
    want = usd_frames(stage)
    paths = [str(p.GetPath()) for p in want]
    assert scene.paths() == paths
    index = {p: i for i, p in enumerate(paths)}
    parents = [index.get(str(p.GetParent().GetPath()), -1) for p in want]
    assert scene.parents.tolist() == parents
    for t in times:
        np.testing.assert_allclose(scene.world(t), usd_worlds(stage, want, t), atol=1e-12)


def robot_stage(file: Path, n_instances: int) -> Path:
    """``n_instances`` instanceable robots referencing /protos/robot (an Xform with a Scope,
    a Mesh, a prim that resets the xform stack, a time-sampled joint and a nested
    instanceable wheel), each with its own translate and rotate."""
    stage = Usd.Stage.CreateNew(str(file))
    stage.DefinePrim("/protos", "").SetSpecifier(Sdf.SpecifierClass)
    wheel = UsdGeom.Xform.Define(stage, "/protos/wheel")
    wheel.AddRotateXOp().Set(90.0)
    UsdGeom.Xform.Define(stage, "/protos/wheel/hub").AddTranslateOp().Set(Gf.Vec3d(0, 0.2, 0))
    robot = UsdGeom.Xform.Define(stage, "/protos/robot")
    robot.AddScaleOp().Set(Gf.Vec3f(1, 2, 1))
    UsdGeom.Scope.Define(stage, "/protos/robot/parts")
    arm = UsdGeom.Xform.Define(stage, "/protos/robot/parts/arm")
    arm.AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    joint = arm.AddRotateZOp()
    joint.Set(10.0)
    joint.Set(0.0, 0.0)
    joint.Set(90.0, 10.0)
    mesh = UsdGeom.Mesh.Define(stage, "/protos/robot/parts/arm/skin")
    mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
    stage.DefinePrim("/protos/robot/parts/looks", "Material")
    free = UsdGeom.Xform.Define(stage, "/protos/robot/free")
    free.SetResetXformStack(True)
    free.AddTranslateOp().Set(Gf.Vec3d(5, 0, 0))
    w = UsdGeom.Xform.Define(stage, "/protos/robot/parts/arm/wheel")
    w.GetPrim().GetReferences().AddInternalReference("/protos/wheel")
    w.GetPrim().SetInstanceable(True)
    w.AddTranslateOp().Set(Gf.Vec3d(0, 0, 0.5))
    world = UsdGeom.Xform.Define(stage, "/world")
    world.AddTranslateOp().Set(Gf.Vec3d(0, 0, 1))
    rng = np.random.default_rng(3)
    for k in range(n_instances):
        r = UsdGeom.Xform.Define(stage, f"/world/robot_{k}")
        r.GetPrim().GetReferences().AddInternalReference("/protos/robot")
        r.GetPrim().SetInstanceable(True)
        r.AddTranslateOp().Set(Gf.Vec3d(*rng.normal(size=3).tolist()))
        r.AddRotateXYZOp().Set(Gf.Vec3f(*rng.uniform(-180, 180, size=3).tolist()))
    UsdGeom.Xform.Define(stage, "/world/after").AddTranslateOp().Set(Gf.Vec3d(3, 0, 0))
    stage.Save()
    return file


def test_many_instances_match_xformcache(tmp_path):
    file = robot_stage(tmp_path / "robots.usda", 40)
    stage = Usd.Stage.Open(str(file))
    assert len(stage.GetPrototypes()) == 2  # the robot and the wheel nested in it
    assert_walk_matches_usd(file, times=(None, 0.0, 5.0, 10.0))


def test_instance_proxy_frames_have_their_prims(tmp_path):
    """Frames below an instance get the instance proxy prim (its ops, its mesh), looked up
    by path, as USD's own traversal gives it."""
    file = robot_stage(tmp_path / "robots.usda", 3)
    scene = load_usd_scene(file)
    stage = Usd.Stage.Open(str(file))
    for frame in scene.frames:
        prim = scene._prims[scene.index(frame.path)]
        assert str(prim.GetPath()) == frame.path
        want = stage.GetPrimAtPath(frame.path)
        assert prim.IsInstanceProxy() == want.IsInstanceProxy()
        order = UsdGeom.Xformable(want).GetXformOpOrderAttr().Get() if frame.xformable else []
        assert [op.op_name for op in frame.ops] == list(order or [])
    arm = scene.frames[scene.index("/world/robot_2/parts/arm")]
    assert arm.animated
    assert scene.frames[scene.index("/world/robot_1/parts/arm/wheel")].instance_of
    skins = [f.path for f in scene.frames if f.mesh]
    assert skins == [f"/world/robot_{k}/parts/arm/skin" for k in range(3)]
    [mesh] = scene.frames[scene.index("/world/robot_1/parts/arm/skin")].mesh.load()
    assert mesh.n_vertices == 3


def missing_op_in_prototype(tmp_path: Path) -> Path:
    """Two instances of a prototype whose child names an op without an attribute."""
    return _write(
        tmp_path / "missing.usda",
        '#usda 1.0\n(\n    upAxis = "Z"\n    metersPerUnit = 1\n)\n'
        'class "P"\n{\n    def Xform "c"\n    {\n'
        "        double3 xformOp:translate = (1, 0, 0)\n"
        '        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX:gone"]\n'
        "    }\n}\n"
        'def Xform "a" (\n    instanceable = true\n    references = </P>\n)\n{\n'
        "    double3 xformOp:translate = (0, 1, 0)\n"
        '    uniform token[] xformOpOrder = ["xformOp:translate"]\n}\n'
        'def Xform "b" (\n    instanceable = true\n    references = </P>\n)\n{\n}\n',
    )


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_missing_op_in_a_prototype_is_a_finding_per_instance_proxy(tmp_path):
    file = missing_op_in_prototype(tmp_path)
    stage = Usd.Stage.Open(str(file))
    delegate = UsdUtils.CoalescingDiagnosticDelegate()
    for prim in usd_frames(stage):
        UsdGeom.Xformable(prim).GetLocalTransformation()
    usd_said = [str(d.commentary) for d in delegate.TakeUncoalescedDiagnostics()]
    del delegate
    assert len(usd_said) == 2  # USD warns once per instance proxy
    scene = load_usd_scene(file)
    found = [f for f in scene.findings if f.code == "missing-op-attribute"]
    assert [f.frame for f in found] == ["/a/c", "/b/c"]
    assert [f.message for f in found] == ["USD: " + t for t in usd_said]
    assert_walk_matches_usd(file)


def test_invalid_op_in_a_prototype_names_the_first_instance_proxy(tmp_path):
    file = _write(
        tmp_path / "badop.usda",
        '#usda 1.0\nclass "P"\n{\n    def Xform "c"\n    {\n'
        "        double3 xformOp:wobble = (1, 2, 3)\n"
        '        uniform token[] xformOpOrder = ["xformOp:wobble"]\n    }\n}\n'
        'def Xform "a" (\n    instanceable = true\n    references = </P>\n)\n{\n}\n'
        'def Xform "b" (\n    instanceable = true\n    references = </P>\n)\n{\n}\n',
    )
    with pytest.raises(XformtreeError) as info:
        load_usd_scene(file)
    assert (info.value.file, info.value.prim) == (str(file), "/a/c")
    assert "wobble" in info.value.message


def test_deep_and_mixed_tree_parents_and_pass_through_prims(tmp_path):
    """A 300-deep chain and a random tree of Xforms, Scopes, typeless prims and Materials:
    kept prims (xformable or above one), parents and worlds as USD's."""
    file = tmp_path / "mixed.usdc"
    stage = Usd.Stage.CreateNew(str(file))
    path = Sdf.Path("/chain")
    UsdGeom.Xform.Define(stage, path)
    for k in range(300):
        path = path.AppendChild(f"c{k}")
        kind = "Scope" if k % 7 == 3 else "Xform"
        prim = stage.DefinePrim(path, kind)
        if kind == "Xform":
            UsdGeom.Xformable(prim).AddTranslateOp().Set(Gf.Vec3d(0.1, k * 0.01, 0))
            UsdGeom.Xformable(prim).AddRotateYOp().Set(float(k))
    rng = np.random.default_rng(7)
    made = [Sdf.Path("/mix")]
    stage.DefinePrim("/mix", "")
    kinds = ["Xform", "Scope", "", "Material", "Xform"]
    for k in range(600):
        parent = made[int(rng.integers(len(made)))]
        kind = kinds[int(rng.integers(len(kinds)))]
        p = parent.AppendChild(f"n{k}")
        prim = stage.DefinePrim(p, kind)
        if kind == "Xform":
            UsdGeom.Xformable(prim).AddTranslateOp().Set(Gf.Vec3d(*rng.normal(size=3).tolist()))
        if kind != "Material":  # a shader-like leaf under a Material has no frames
            made.append(p)
    stage.Save()
    assert_walk_matches_usd(file)


def test_point_instancer_inside_a_prototype(tmp_path):
    """A PointInstancer below an instance: its instances are frames under each instance
    proxy, with pxr's instance transforms."""
    file = tmp_path / "pi_in_proto.usda"
    stage = Usd.Stage.CreateNew(str(file))
    stage.DefinePrim("/P", "").SetSpecifier(Sdf.SpecifierClass)
    pi = UsdGeom.PointInstancer.Define(stage, "/P/pi")
    pi.AddTranslateOp().Set(Gf.Vec3d(0, 0, 2))
    UsdGeom.Xform.Define(stage, "/P/pi/protos/box").AddScaleOp().Set(Gf.Vec3f(2, 1, 1))
    pi.CreatePrototypesRel().SetTargets(["/P/pi/protos/box"])
    pi.CreateProtoIndicesAttr([0, 0, 0])
    pi.CreatePositionsAttr([(1, 0, 0), (0, 1, 0), (0, 0, 1)])
    pi.CreateOrientationsAttr([Gf.Quath(1, 0, 0, 0), Gf.Quath(0, 1, 0, 0), Gf.Quath(1, 0, 0, 0)])
    for name, x in (("a", 1.0), ("b", -3.0)):
        inst = UsdGeom.Xform.Define(stage, f"/{name}")
        inst.GetPrim().GetReferences().AddInternalReference("/P")
        inst.GetPrim().SetInstanceable(True)
        inst.AddTranslateOp().Set(Gf.Vec3d(x, 0, 0))
    stage.Save()
    scene = load_usd_scene(file)
    stage = Usd.Stage.Open(str(file))
    cache = UsdGeom.XformCache()
    for name in ("a", "b"):
        prim = stage.GetPrimAtPath(f"/{name}/pi")
        assert prim.IsInstanceProxy()
        world = np.array(cache.GetLocalToWorldTransform(prim)).T
        tc = Usd.TimeCode.Default()
        want = [
            world @ np.array(m).T
            for m in UsdGeom.PointInstancer(prim).ComputeInstanceTransformsAtTime(tc, tc)
        ]
        got = [scene.world_of(f"/{name}/pi/instance_{k}") for k in range(3)]
        np.testing.assert_allclose(got, want, atol=1e-12)
    frames = [f for f in scene.frames if f.form != "usd-instance"]
    want_frames = usd_frames(stage)
    assert [f.path for f in frames] == [str(p.GetPath()) for p in want_frames]
    np.testing.assert_allclose(
        scene.world()[[scene.index(f.path) for f in frames]],
        usd_worlds(stage, want_frames, None),
        atol=1e-12,
    )
