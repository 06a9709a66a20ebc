"""The USD reader (xformtree.io.usd.read): world matrices equal UsdGeom.XformCache.

Every stage here is built with pxr in the test (one concern each) or is a real public stage
from tests/data/usd/real (tests/data/usd/SOURCES.md). The oracle is pxr's own
UsdGeom.XformCache (GetLocalToWorldTransform for worlds, GetLocalTransformation for one
prim's local), transposed here to column vectors; a few values are also computed by hand
below. Tolerances: 1e-9 (double ops) and 1e-5 (half/float ops), relative to the matrix size.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pxr")
from pxr import Gf, Sdf, Usd, UsdGeom  # noqa: E402

import xformtree  # noqa: E402
from xformtree.io.usd.read import UsdOp, load_usd_scene  # noqa: E402
from xformtree.transform.ops import ops_matrix  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
REAL = Path(__file__).resolve().parent / "data" / "usd" / "real"
SAMPLE = ROOT / "samples" / "pivots_and_samples.usda"
XFT = Path(sys.executable).with_name("xft")

TIMES = (None, -5.0, 0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 5.0, 12.3, 24.0, 50.0, 100.0, 192.1)

OP = UsdGeom.XformOp
PRECISIONS = {"half": OP.PrecisionHalf, "float": OP.PrecisionFloat, "double": OP.PrecisionDouble}
VEC3 = {"half": Gf.Vec3h, "float": Gf.Vec3f, "double": Gf.Vec3d}
QUAT = {"half": Gf.Quath, "float": Gf.Quatf, "double": Gf.Quatd}
ROTATE3 = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


# --- the oracle ------------------------------------------------------------------------------


def code(time: float | None) -> Usd.TimeCode:
    return Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)


def usd_xformable_paths(stage: Usd.Stage) -> list[str]:
    """What the reader must list: every Xformable prim of the default traversal with
    instance proxies, and the other prims above one of them (a Scope in the chain), depth
    first."""
    rng = Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies())
    prims = list(rng)
    keep = {str(p.GetPath()) for p in prims if p.IsA(UsdGeom.Xformable)}
    for path in list(keep):
        while path.count("/") > 1:
            path = path.rsplit("/", 1)[0]
            keep.add(path)
    return [str(p.GetPath()) for p in prims if str(p.GetPath()) in keep]


def usd_worlds(stage: Usd.Stage, paths: list[str], time: float | None) -> np.ndarray:
    cache = UsdGeom.XformCache(code(time))
    mats = [cache.GetLocalToWorldTransform(stage.GetPrimAtPath(p)) for p in paths]
    return np.array([np.array(m, dtype=np.float64).T for m in mats]).reshape(-1, 4, 4)


def usd_local(stage: Usd.Stage, path: str, time: float | None) -> np.ndarray:
    cache = UsdGeom.XformCache(code(time))
    m, _ = cache.GetLocalTransformation(stage.GetPrimAtPath(path))
    return np.array(m, dtype=np.float64).T


def close(a: np.ndarray, b: np.ndarray, tol: float) -> float:
    """max |a - b| relative to max(1, max |b|): the error measure of these tests."""
    b = np.asarray(b, dtype=np.float64)
    if b.size == 0:
        return 0.0
    return float(np.abs(np.asarray(a) - b).max() / max(1.0, float(np.abs(b).max())))


def assert_matches_usd(file: Path | str, times=TIMES, tol: float = 1e-9) -> xformtree.Scene:
    """Paths in USD's order and world matrices equal to XformCache at every time."""
    scene = load_usd_scene(file)
    stage = Usd.Stage.Open(str(file))
    paths = usd_xformable_paths(stage)
    # PointInstancer instances are frames too, checked against pxr's instance transforms
    prims = [i for i, f in enumerate(scene.frames) if f.form != "usd-instance"]
    assert [scene.path(i) for i in prims] == paths
    for t in times:
        err = close(scene.world(t)[prims], usd_worlds(stage, paths, t), tol)
        assert err <= tol, f"{file}: time={t}: world differs from XformCache by {err:.3g}"
        for inst in (p for p in stage.Traverse() if p.IsA(UsdGeom.PointInstancer)):
            pi = UsdGeom.PointInstancer(inst)
            world = usd_worlds(stage, [str(inst.GetPath())], t)[0]
            want = [
                world @ np.array(m).T for m in pi.ComputeInstanceTransformsAtTime(code(t), code(t))
            ]
            got = [scene.world_of(f"{inst.GetPath()}/instance_{k}", t) for k in range(len(want))]
            assert close(np.array(got), np.array(want), tol) <= tol, f"{inst.GetPath()} at {t}"
    return scene


def assert_ops_match_usd(file: Path | str, times=TIMES, tol: float = 1e-9) -> None:
    """For every frame, the product of its UsdOps (decoded by xformtree, multiplied by
    xformtree) equals XformCache's local matrix: the op decoding (types, precisions,
    invert, orient order, the transform transpose) is right."""
    scene = load_usd_scene(file)
    stage = Usd.Stage.Open(str(file))
    for frame in scene.frames:
        if frame.form == "usd-instance":  # a PointInstancer instance: no prim, no ops
            continue
        for t in times:
            ops = frame.ops_at(t)
            assert all(isinstance(op, UsdOp) for op in ops)
            err = close(ops_matrix(ops), usd_local(stage, frame.path, t), tol)
            labels = [op.label() for op in ops]
            assert err <= tol, f"{frame.path} at time={t}: {labels}: off by {err:.3g}"


def new_stage(path: Path, up: str = "Y", mpu: float = 1.0) -> Usd.Stage:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, up)
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    return stage


def parent_xform(stage: Usd.Stage, path: str = "/P") -> UsdGeom.Xform:
    """A parent with a rotation and a translation, so composition order matters."""
    p = UsdGeom.Xform.Define(stage, path)
    p.AddTranslateOp().Set(Gf.Vec3d(1.0, -2.0, 0.5))
    p.AddRotateXYZOp().Set(Gf.Vec3f(20.0, -35.0, 50.0))
    return p


# --- every op type and precision ---------------------------------------------------------------


def op_value(op_type: str, precision: str, variant: int = 0):
    k = 1.0 + 0.25 * variant
    if op_type == "translate":
        return VEC3[precision](1.5 * k, -2.25, 3.0)
    if op_type == "scale":
        return VEC3[precision](2.0 * k, 0.5, 1.25)
    if op_type in ("rotateX", "rotateY", "rotateZ"):
        return 37.5 * k
    if op_type.startswith("rotate"):
        return VEC3[precision](10.0 * k, -25.0, 62.5)
    if op_type == "orient":
        q = np.array([0.8, 0.2 * k, -0.4, 0.3])
        q /= np.linalg.norm(q)
        return QUAT[precision](*q.tolist())
    assert op_type == "transform"
    # a rotation about Z by 30°, scale, shear and a translation, in USD's layout
    # (row vectors: the translation is the last row)
    return Gf.Matrix4d(
        (0.866, 0.5, 0.0, 0.0), (-0.5 * k, 0.866, 0.3, 0.0), (0.2, 0.0, 1.5, 0.0), (4, 5, 6, 1)
    )


OP_TYPES = [
    "translate",
    "scale",
    "rotateX",
    "rotateY",
    "rotateZ",
    *(f"rotate{o}" for o in ROTATE3),
    "orient",
    "transform",
]
OP_CASES = [(t, p) for t in OP_TYPES for p in (("double",) if t == "transform" else PRECISIONS)]


@pytest.fixture(scope="module")
def every_op_stage(tmp_path_factory) -> Path:
    """One prim per (op type, precision), each with the op once plain and once inverted
    (two different values), under a rotated, translated parent."""
    file = tmp_path_factory.mktemp("ops") / "every_op.usda"
    stage = new_stage(file)
    parent_xform(stage)
    for op_type, precision in OP_CASES:
        x = UsdGeom.Xform.Define(stage, f"/P/{op_type}_{precision}")
        kind = getattr(OP, "Type" + op_type[0].upper() + op_type[1:])
        x.AddXformOp(kind, PRECISIONS[precision]).Set(op_value(op_type, precision))
        y = UsdGeom.Xform.Define(stage, f"/P/{op_type}_{precision}/inverted")
        y.AddXformOp(kind, PRECISIONS[precision], "a").Set(op_value(op_type, precision, 1))
        y.AddXformOp(kind, PRECISIONS[precision], "b", isInverseOp=True).GetAttr().Set(
            op_value(op_type, precision, 2)
        )
    stage.Save()
    return file


def test_every_op_type_and_precision_world(every_op_stage):
    # tolerance of the half/float cases: their values are rounded once, in both readers
    assert_matches_usd(every_op_stage, times=(None, 1.0), tol=1e-9)


@pytest.mark.parametrize(("op_type", "precision"), OP_CASES)
def test_every_op_type_and_precision_decoded(every_op_stage, op_type, precision):
    scene = load_usd_scene(every_op_stage)
    stage = Usd.Stage.Open(str(every_op_stage))
    tol = 1e-9 if precision == "double" else 1e-5
    for path in (f"/P/{op_type}_{precision}", f"/P/{op_type}_{precision}/inverted"):
        frame = scene.frames[scene.index(path)]
        assert all(op.op_type == op_type and op.precision == precision for op in frame.ops)
        err = close(ops_matrix(frame.ops), usd_local(stage, path, None), tol)
        assert err <= tol, f"{path}: {[op.label() for op in frame.ops]}: off by {err:.3g}"
        w = scene.world_of(path)
        assert close(w, usd_worlds(stage, [path], None)[0], tol) <= tol


def test_op_names_types_and_invert_are_the_authored_ones(every_op_stage):
    scene = load_usd_scene(every_op_stage)
    frame = scene.frames[scene.index("/P/rotateYZX_half/inverted")]
    assert [op.op_name for op in frame.ops] == [
        "xformOp:rotateYZX:a",
        "!invert!xformOp:rotateYZX:b",
    ]
    assert [op.invert for op in frame.ops] == [False, True]
    assert [op.type_name for op in frame.ops] == ["half3", "half3"]
    assert frame.ops[0].kind == "rotate_yzx"
    # half3 (12.5, -25, 62.5): exactly representable, so the value is as authored
    assert frame.ops[0].authored == (12.5, -25.0, 62.5)
    orient = scene.frames[scene.index("/P/orient_double")].ops[0]
    q = np.array([0.8, 0.2, -0.4, 0.3]) / np.linalg.norm([0.8, 0.2, -0.4, 0.3])
    np.testing.assert_allclose(orient.authored, q, atol=1e-7)  # GfQuat (real, i, j, k) = w x y z
    transform = scene.frames[scene.index("/P/transform_double")].ops[0]
    # column-vector rows: the translation (4, 5, 6) is the last column
    np.testing.assert_allclose(np.asarray(transform.authored)[:3, 3], [4, 5, 6])


def test_rotate_orders_by_hand(tmp_path):
    """rotateXYZ (x, y, z) = Rz(z)·Ry(y)·Rx(x): the X rotation applies first; rotateZYX
    the other way round (hand-computed for 90° about X then 90° about Z)."""
    file = tmp_path / "orders.usda"
    stage = new_stage(file)
    UsdGeom.Xform.Define(stage, "/xyz").AddRotateXYZOp().Set(Gf.Vec3f(90, 0, 90))
    UsdGeom.Xform.Define(stage, "/zyx").AddRotateZYXOp().Set(Gf.Vec3f(90, 0, 90))
    stage.Save()
    scene = assert_matches_usd(file, times=(None,))
    # Rz(90)·Rx(90): x -> y, y -> z, z -> x
    xyz = np.array([[0, 0, 1, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
    # Rx(90)·Rz(90): x -> z, y -> -x, z -> -y
    zyx = np.array([[0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(scene.world_of("/xyz"), xyz, atol=1e-12)
    np.testing.assert_allclose(scene.world_of("/zyx"), zyx, atol=1e-12)


# --- invert, resetXformStack, pivots, negative scale, shear ----------------------------------


def test_invert_same_attribute_cancels(tmp_path):
    """One translate attribute used twice, plain and !invert!: the translations cancel."""
    file = tmp_path / "invert.usda"
    stage = new_stage(file)
    parent_xform(stage)
    x = UsdGeom.Xform.Define(stage, "/P/C")
    t = x.AddTranslateOp(OP.PrecisionFloat)
    t.Set(Gf.Vec3f(3, 4, 5))
    x.AddRotateZOp().Set(90.0)
    x.GetXformOpOrderAttr().Set(
        ["xformOp:translate", "xformOp:rotateZ", "!invert!xformOp:translate"]
    )
    stage.Save()
    scene = assert_matches_usd(file, times=(None,))
    # T(p)·Rz(90)·T(-p) with p = (3, 4, 5): translation p - Rz·p = (3+4, 4-3, 0)
    expected = np.array([[0, -1, 0, 7], [1, 0, 0, 1], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(scene.local_of("/P/C"), expected, atol=1e-12)


def test_reset_xform_stack(tmp_path):
    file = tmp_path / "reset.usda"
    stage = new_stage(file)
    parent_xform(stage)
    c = UsdGeom.Xform.Define(stage, "/P/C")
    c.SetResetXformStack(True)
    c.AddTranslateOp().Set(Gf.Vec3d(0, 0, 5))
    g = UsdGeom.Xform.Define(stage, "/P/C/G")
    g.AddTranslateOp().Set(Gf.Vec3d(1, 0, 0))
    d = UsdGeom.Xform.Define(stage, "/P/D")  # a reset that is not first
    d.AddTranslateOp(opSuffix="a").Set(Gf.Vec3d(7, 7, 7))
    d.AddTranslateOp(opSuffix="b").Set(Gf.Vec3d(0, 2, 0))
    d.GetXformOpOrderAttr().Set(["xformOp:translate:a", "!resetXformStack!", "xformOp:translate:b"])
    stage.Save()
    scene = assert_matches_usd(file, times=(None,))
    # by hand: /P/C ignores /P, so its world is its local; /P/C/G composes with it;
    # /P/D drops the op before the reset
    np.testing.assert_allclose(scene.world_of("/P/C")[:3, 3], [0, 0, 5], atol=1e-12)
    np.testing.assert_allclose(scene.world_of("/P/C/G")[:3, 3], [1, 0, 5], atol=1e-12)
    np.testing.assert_allclose(scene.world_of("/P/D")[:3, 3], [0, 2, 0], atol=1e-12)
    # the hierarchy stays the prim hierarchy
    assert scene.parents[scene.index("/P/C")] == scene.index("/P")
    assert scene.frames[scene.index("/P/C")].resets_xform_stack
    assert [op.status for op in scene.frames[scene.index("/P/D")].ops] == [
        "ignored",
        "reset",
        "ok",
    ]


def test_pivot_styles(tmp_path):
    """XformCommonAPI's pivot, Maya's rotate/scale pivot chain with rotateAxis, a pivot
    made of a transform op and its inverse, and an unmatched pivot."""
    file = tmp_path / "pivots.usda"
    stage = new_stage(file)
    parent_xform(stage)
    common = UsdGeom.Xform.Define(stage, "/P/common")
    UsdGeom.XformCommonAPI(common).SetXformVectors(
        Gf.Vec3d(1, 2, 3),
        Gf.Vec3f(10, 20, 30),
        Gf.Vec3f(2, 1, 0.5),
        Gf.Vec3f(0.5, -1, 2),
        UsdGeom.XformCommonAPI.RotationOrderZXY,
        Usd.TimeCode.Default(),
    )
    maya = UsdGeom.Xform.Define(stage, "/P/maya")
    maya.AddTranslateOp().Set(Gf.Vec3d(4, 0, 0))
    maya.AddTranslateOp(opSuffix="rotatePivotTranslate").Set(Gf.Vec3d(0.1, 0.2, 0.3))
    maya.AddTranslateOp(opSuffix="rotatePivot").Set(Gf.Vec3d(1, 1, 0))
    maya.AddRotateXYZOp().Set(Gf.Vec3f(0, 45, 30))
    maya.AddRotateXYZOp(opSuffix="rotateAxis").Set(Gf.Vec3f(5, 0, 0))
    maya.AddTranslateOp(opSuffix="rotatePivot", isInverseOp=True)
    maya.AddTranslateOp(opSuffix="scalePivotTranslate").Set(Gf.Vec3d(0, 0.5, 0))
    maya.AddTranslateOp(opSuffix="scalePivot").Set(Gf.Vec3d(0, 2, 0))
    maya.AddTransformOp(opSuffix="shear").Set(
        Gf.Matrix4d((1, 0, 0, 0), (0.3, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))
    )
    maya.AddScaleOp().Set(Gf.Vec3f(1, 3, 1))
    maya.AddTranslateOp(opSuffix="scalePivot", isInverseOp=True)
    mat = UsdGeom.Xform.Define(stage, "/P/matrix_pivot")
    mat.AddTransformOp(opSuffix="pivot").Set(Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(0, 3, 0)))
    mat.AddRotateYOp().Set(90.0)
    mat.AddTransformOp(opSuffix="pivot", isInverseOp=True)
    lone = UsdGeom.Xform.Define(stage, "/P/unmatched")
    lone.AddTranslateOp(opSuffix="pivot").Set(Gf.Vec3d(9, 0, 0))
    lone.AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    stage.Save()
    assert_matches_usd(file, times=(None,))
    assert_ops_match_usd(file, times=(None,))
    scene = load_usd_scene(file)
    # by hand: T(0,3,0)·Ry(90)·T(0,-3,0) leaves the pivot fixed: translation 0
    np.testing.assert_allclose(scene.local_of("/P/matrix_pivot")[:3, 3], [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(scene.local_of("/P/unmatched")[:3, 3], [9, 1, 0], atol=1e-12)
    names = [op.op_name for op in scene.frames[scene.index("/P/common")].ops]
    assert names == [
        "xformOp:translate",
        "xformOp:translate:pivot",
        "xformOp:rotateZXY",
        "xformOp:scale",
        "!invert!xformOp:translate:pivot",
    ]


def test_negative_scale_and_shear(tmp_path):
    file = tmp_path / "mirror.usda"
    stage = new_stage(file)
    parent_xform(stage)
    m = UsdGeom.Xform.Define(stage, "/P/mirror")
    m.AddScaleOp().Set(Gf.Vec3f(-1, 2, 3))
    s = UsdGeom.Xform.Define(stage, "/P/mirror/sheared")
    # USD layout: row 1 (the image of y) gets an x component: x += 0.5·y
    s.AddTransformOp().Set(Gf.Matrix4d((1, 0, 0, 0), (0.5, 1, 0, 0), (0, 0, 1, 0), (1, 2, 3, 1)))
    stage.Save()
    scene = assert_matches_usd(file, times=(None,))
    assert np.linalg.det(scene.world_of("/P/mirror")[:3, :3]) < 0
    # column-vector layout of the shear: M[0][1] = 0.5, translation in the last column
    expected = np.array([[1, 0.5, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(scene.local_of("/P/mirror/sheared"), expected, atol=1e-15)


# --- time samples ---------------------------------------------------------------------------


def test_time_samples_at_and_between_samples(tmp_path):
    file = tmp_path / "anim.usda"
    stage = new_stage(file)
    a = UsdGeom.Xform.Define(stage, "/A")
    t = a.AddTranslateOp()
    t.Set(Gf.Vec3d(5, 5, 5))  # the default differs from every sample
    t.Set(Gf.Vec3d(0, 0, 0), 0.0)
    t.Set(Gf.Vec3d(10, 0, 0), 10.0)
    r = a.AddRotateZOp(OP.PrecisionFloat)
    r.Set(0.0, 0.0)
    r.Set(90.0, 10.0)
    b = UsdGeom.Xform.Define(stage, "/A/B")  # only time samples: nothing at the default time
    o = b.AddOrientOp()
    o.Set(Gf.Quatf(1, 0, 0, 0), 0.0)
    o.Set(Gf.Quatf(0.7071068, 0, 0.7071068, 0), 8.0)
    m = b.AddTransformOp()
    m.Set(Gf.Matrix4d(1), 0.0)
    m.Set(Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(0, 4, 0)), 8.0)
    c = UsdGeom.Xform.Define(stage, "/A/B/C")  # static: never re-evaluated, still composed
    c.AddTranslateOp().Set(Gf.Vec3d(0, 0, 1))
    stage.Save()
    times = (None, -1.0, 0.0, 2.5, 5.0, 8.0, 10.0, 11.0)
    scene = assert_matches_usd(file, times=times)
    assert_ops_match_usd(file, times=times, tol=1e-5)
    # by hand: the default time uses the default (5, 5, 5) and no rotation (the rotateZ
    # has only samples); t = 5 is halfway: (5, 0, 0) and 45°; outside the samples: held
    np.testing.assert_allclose(scene.world_of("/A"), np.eye(4) + _t(5, 5, 5), atol=1e-12)
    w5 = scene.world_of("/A", 5.0)
    np.testing.assert_allclose(w5[:3, 3], [5, 0, 0], atol=1e-12)
    np.testing.assert_allclose(w5[0, :2], [math.sqrt(0.5), -math.sqrt(0.5)], atol=1e-6)
    np.testing.assert_allclose(scene.world_of("/A", 11.0)[:3, 3], [10, 0, 0], atol=1e-12)
    np.testing.assert_allclose(scene.local_of("/A/B"), np.eye(4), atol=0)  # default time
    assert [op.status for op in scene.frames[scene.index("/A/B")].ops] == ["no-value"] * 2
    # the transform op interpolates entry by entry: halfway at t = 4 is (0, 2, 0)
    assert scene.frames[scene.index("/A/B")].ops_at(4.0)[1].authored[1][3] == pytest.approx(2.0)
    assert scene.time_range == (0.0, 10.0)


def _t(x: float, y: float, z: float) -> np.ndarray:
    out = np.zeros((4, 4))
    out[:3, 3] = (x, y, z)
    return out


# --- instancing, Scope, up axes, size -----------------------------------------------------------


def test_instancing_and_scope(tmp_path):
    file = tmp_path / "instances.usda"
    stage = new_stage(file, up="Z", mpu=0.01)
    proto = UsdGeom.Xform.Define(stage, "/protos/wheel")
    stage.GetPrimAtPath("/protos").SetSpecifier(Sdf.SpecifierClass)
    proto.AddRotateXOp().Set(90.0)
    UsdGeom.Scope.Define(stage, "/protos/wheel/parts")
    hub = UsdGeom.Xform.Define(stage, "/protos/wheel/parts/hub")
    hub.AddTranslateOp().Set(Gf.Vec3d(0, 0.2, 0))
    mesh = UsdGeom.Mesh.Define(stage, "/protos/wheel/parts/hub/tire")
    mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
    car = UsdGeom.Xform.Define(stage, "/car")
    car.AddTranslateOp().Set(Gf.Vec3d(0, 0, 1))
    for name, x in (("fl", 1.0), ("fr", -1.0)):
        w = UsdGeom.Xform.Define(stage, f"/car/{name}")
        w.GetPrim().GetReferences().AddInternalReference("/protos/wheel")
        w.GetPrim().SetInstanceable(True)
        w.AddTranslateOp().Set(Gf.Vec3d(x, 2, 0))
    stage.Save()
    scene = assert_matches_usd(file, times=(None,))
    # the prototype appears under each instance; the class is not listed; the Scope is an
    # identity frame (not xformable, no ops) and the hub keeps its real path below it
    assert scene.paths() == [
        "/car",
        "/car/fl",
        "/car/fl/parts",
        "/car/fl/parts/hub",
        "/car/fl/parts/hub/tire",
        "/car/fr",
        "/car/fr/parts",
        "/car/fr/parts/hub",
        "/car/fr/parts/hub/tire",
    ]
    assert scene.parents[scene.index("/car/fr/parts/hub")] == scene.index("/car/fr/parts")
    scope = scene.frames[scene.index("/car/fr/parts")]
    assert (scope.xformable, scope.prim_type, scope.ops) == (False, "Scope", [])
    np.testing.assert_array_equal(scene.local_of("/car/fr/parts"), np.eye(4))
    meshes = [f.mesh.label for f in scene.frames if f.mesh]
    assert meshes == ["prim /car/fl/parts/hub/tire", "prim /car/fr/parts/hub/tire"]
    assert scene.frames[scene.index("/car/fl")].instance_of
    # by hand: AddTranslateOp appended to the referenced xformOpOrder, so the wheel's local
    # is Rx(90)·T(1,2,0) and hub = T(0,0,1)·Rx(90)·T(1,2,0)·T(0,0.2,0); Rx(90) maps
    # (1, 2.2, 0) to (1, 0, 2.2)
    assert [op.op_name for op in scene.frames[scene.index("/car/fl")].ops] == [
        "xformOp:rotateX",
        "xformOp:translate",
    ]
    np.testing.assert_allclose(scene.world_of("/car/fl/parts/hub")[:3, 3], [1, 0, 3.2], atol=1e-12)
    assert (scene.up_axis, scene.meters_per_unit) == ("Z", 0.01)
    assert [f.code for f in scene.findings] == []


@pytest.mark.parametrize("up", ["Y", "Z"])
def test_up_axis_and_units_never_change_matrices(tmp_path, up):
    file = tmp_path / f"up_{up}.usda"
    stage = new_stage(file, up=up, mpu=0.025)
    parent_xform(stage)
    UsdGeom.Xform.Define(stage, "/P/C").AddRotateYOp().Set(30.0)
    stage.Save()
    scene = assert_matches_usd(file, times=(None,))
    assert (scene.up_axis, scene.meters_per_unit) == (up, 0.025)
    # the same ops give the same matrices whatever the up axis (USD applies neither):
    # by hand, Ry(30°) = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    expected = np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(scene.local_of("/P/C"), expected, atol=1e-12)


def test_deep_chain_200_levels(tmp_path):
    file = tmp_path / "chain.usdc"
    stage = new_stage(file)
    path = ""
    for k in range(200):
        path += f"/n{k}"
        x = UsdGeom.Xform.Define(stage, path)
        x.AddTranslateOp(OP.PrecisionFloat).Set(Gf.Vec3f(0.1, 0.0, 0.02 * (k % 3)))
        x.AddRotateXYZOp().Set(Gf.Vec3f(1.0, 2.0, 3.0 + k % 5))
        if k % 7 == 0:
            x.AddScaleOp().Set(Gf.Vec3f(1.01, 0.99, 1.0))
    stage.Save()
    scene = assert_matches_usd(file, times=(None,))
    assert int(scene.depths.max()) == 199


def test_wide_stage_2000_prims(tmp_path):
    file = tmp_path / "wide.usdc"
    layer = Sdf.Layer.CreateNew(str(file))
    root = Sdf.PrimSpec(layer, "root", Sdf.SpecifierDef, "Xform")
    rng = np.random.default_rng(4)
    values = rng.uniform(-10, 10, size=(2000, 6)).tolist()
    with Sdf.ChangeBlock():
        for i, v in enumerate(values):
            spec = Sdf.PrimSpec(root, f"c{i}", Sdf.SpecifierDef, "Xform")
            t = Sdf.AttributeSpec(spec, "xformOp:translate", Sdf.ValueTypeNames.Double3)
            t.default = Gf.Vec3d(*v[:3])
            r = Sdf.AttributeSpec(spec, "xformOp:rotateZYX", Sdf.ValueTypeNames.Float3)
            r.default = Gf.Vec3f(*(x * 18 for x in v[3:]))
            order = Sdf.AttributeSpec(
                spec,
                "xformOpOrder",
                Sdf.ValueTypeNames.TokenArray,
                variability=Sdf.VariabilityUniform,
            )
            order.default = ["xformOp:translate", "xformOp:rotateZYX"]
    layer.Save()
    scene = assert_matches_usd(file, times=(None,), tol=1e-9)
    assert len(scene) == 2001


# --- real stages ------------------------------------------------------------------------------

REAL_ROOTS = {
    "assembly": "usd-wg/assets/test_assets/RelationshipEncapsulationTests/"
    "ReferencedAssembliesWithInternalReferencesTest.usda",
    "environment": "usd-wg/assets/test_assets/RelationshipEncapsulationTests/utils/"
    "Environment.usda",
    "simple_asset_scene": "usd-wg/assets/intent-vfx/scenes/simpleAssetScene.usd",
    "animated_triangle": "usd-wg/assets/test_assets/USDZ/AnimatedTriangle/AnimatedTriangle.usdz",
    "bbox_instanced": "PixarAnimationStudios/OpenUSD/pxr/usd/usdGeom/testenv/"
    "testUsdGeomBBoxCache/cubeSbdv_instanced.usda",
    "animated_bounds": "PixarAnimationStudios/OpenUSD/pxr/usdImaging/bin/testusdview/testenv/"
    "testUsdviewAnimatedBounds/test.usda",
    "face_culling": "PixarAnimationStudios/OpenUSD/pxr/usdImaging/usdImagingGL/testenv/"
    "testUsdImagingGLHWFaceCulling/testHWFaceCulling.usda",
    "value_block": "lighttransport/tinyusdz/tests/usda/timesamples-none-000.usda",
    "reset_not_first": "lighttransport/tinyusdz/tests/usda/fail-case/"
    "resetxformstack-invalid-order.usda",
    "invert_twice": "lighttransport/tinyusdz/tests/usda/properties-001.usda",
    "reset_usdc": "lighttransport/tinyusdz/tests/usdc/xform-resetxformstack-001.usdc",
    "pivot_usdc": "lighttransport/tinyusdz/tests/usdc/xform-002.usdc",
}


@pytest.mark.parametrize("name", sorted(REAL_ROOTS))
def test_real_stage_matches_xformcache(name):
    file = REAL / REAL_ROOTS[name]
    scene = assert_matches_usd(file)
    assert_ops_match_usd(file, times=(None, 1.0, 2.5, 12.3, 150.0), tol=1e-5)
    assert not [f for f in scene.findings if f.code.startswith("missing-") and "mesh" in f.code]


def test_real_stage_facts():
    """Facts stated in tests/data/usd/SOURCES.md (from the assets' own descriptions)."""
    meshes = {
        name: sum(f.mesh is not None for f in load_usd_scene(REAL / REAL_ROOTS[name]).frames)
        for name in ("assembly", "bbox_instanced")
    }
    assert meshes == {"assembly": 13, "bbox_instanced": 35}
    env = load_usd_scene(REAL / REAL_ROOTS["environment"])
    # rotateXYZ (0, 0, 180) about the pivot: world translation = 2·pivot xy
    pivot = np.array(env.frames[env.index("/Environment/Lights")].ops[1].authored)
    np.testing.assert_allclose(env.world_of("/Environment/Lights")[:2, 3], 2 * pivot[:2], rtol=1e-6)
    big = load_usd_scene(REAL / REAL_ROOTS["simple_asset_scene"])
    assert sum(f.xformable and f.form != "usd-instance" for f in big.frames) == 1645
    assert big.frames[0].prim_type == "Scope"  # its root prim
    block = load_usd_scene(REAL / REAL_ROOTS["value_block"])
    for t in (None, 0.0, 50.0, 99.0, 100.0, 150.0, 192.1):  # four full turns, and a block
        np.testing.assert_allclose(block.world(t)[0], np.eye(4), atol=1e-9, err_msg=f"t={t}")
    reset = load_usd_scene(REAL / REAL_ROOTS["reset_not_first"])
    np.testing.assert_allclose(reset.world()[0], np.eye(4), atol=0)
    usdc = load_usd_scene(REAL / REAL_ROOTS["reset_usdc"])
    np.testing.assert_allclose(usdc.world()[0][:3, 3], [1, 2, 3])
    twice = load_usd_scene(REAL / REAL_ROOTS["invert_twice"])
    np.testing.assert_allclose(twice.world()[0][:3, 3], [0, 0, 0], atol=1e-12)
    bounds = load_usd_scene(REAL / REAL_ROOTS["animated_bounds"])
    geos = [bounds.frames[bounds.index(p)] for p in ("/geo1", "/geo2")]
    assert [(op.op_name, op.status) for f in geos for op in f.ops] == [
        ("xformOp:transform:transform1", "no-value"),
        ("xformOp:transform:transform2", "no-value"),
    ]


def test_sample_stage(tmp_path):
    assert_matches_usd(SAMPLE, times=(None, 0.0, 3.0, 6.0, 12.0, 18.5, 24.0, 30.0))
    assert_ops_match_usd(SAMPLE, times=(None, 6.0, 18.5), tol=1e-5)
    scene = xformtree.load(SAMPLE)
    assert scene.time_range == (0.0, 24.0)
    # by hand: the handle's turn is -45° at t = 6 and 0 at the default time (only samples)
    frame = scene.frames[scene.index("/rig/door/hardware/handle")]
    assert frame.ops_at(6.0)[1].authored == -45.0
    assert frame.ops[1].status == "no-value"


def test_load_dispatches_every_extension(tmp_path):
    src = REAL / REAL_ROOTS["environment"]
    stage = Usd.Stage.Open(str(src))
    for ext in ("usda", "usdc", "usd"):
        out = tmp_path / f"env.{ext}"
        stage.Export(str(out))
        scene = xformtree.load(out)
        assert close(scene.world(), load_usd_scene(src).world(), 1e-12) <= 1e-12


# --- the command line on .usda and .usdc ---------------------------------------------------------


def xft(*args: str) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run([str(XFT), *args], capture_output=True, text=True, timeout=120)
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


@pytest.fixture(scope="module")
def sample_usdc(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "pivots.usdc"
    Usd.Stage.Open(str(SAMPLE)).Export(str(out))
    return out


@pytest.mark.parametrize("fmt", ["usda", "usdc"])
def test_cli_world_json(sample_usdc, fmt):
    file = SAMPLE if fmt == "usda" else sample_usdc
    res = xft("world", str(file), "--time", "6", "--format", "json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    stage = Usd.Stage.Open(str(file))
    paths = [f["path"] for f in doc["frames"]]
    assert paths == usd_xformable_paths(stage)
    got = np.array([f["matrix"] for f in doc["frames"]])
    assert close(got, usd_worlds(stage, paths, 6.0), 1e-9) <= 1e-9
    assert doc["time"] == 6.0


def test_cli_tree_and_explain(sample_usdc):
    tree = xft("tree", str(sample_usdc))
    assert tree.returncode == 0, tree.stderr
    assert "handle" in tree.stdout and "mesh prim /rig/door/hardware/handle/grip" in tree.stdout
    res = xft("explain", str(SAMPLE), "/rig/door/hardware/handle", "--time", "6")
    assert res.returncode == 0, res.stderr
    ops = [line.strip() for line in res.stdout.splitlines() if line.strip().startswith("op ")]
    # the door's real xformOpOrder, in order, then the handle's
    assert [o.split(":", 1)[1].split(" (")[0].strip() for o in ops] == [
        "xformOp:translate",
        "xformOp:translate",
        "xformOp:translate:rotatePivotTranslate",
        "xformOp:translate:rotatePivot",
        "xformOp:rotateXYZ",
        "xformOp:rotateXYZ:rotateAxis",
        "!invert!xformOp:translate:rotatePivot",
        "xformOp:translate:scalePivotTranslate",
        "xformOp:translate:scalePivot",
        "xformOp:scale",
        "!invert!xformOp:translate:scalePivot",
        "xformOp:translate",
        "xformOp:rotateZ:turn",
    ]
    assert "xformOp:rotateZ:turn (half) = -45°" in res.stdout
    at_default = xft("explain", str(SAMPLE), "/rig/door/hardware/handle", "--format", "json")
    doc = json.loads(at_default.stdout)
    labels = [op["label"] for op in doc["chain"][-1]["ops"]]
    assert "no value at the default time" in labels[1]
    stage = Usd.Stage.Open(str(SAMPLE))
    world = usd_worlds(stage, ["/rig/door/hardware/handle"], None)[0]
    assert close(np.array(doc["world"]), world, 1e-9) <= 1e-9
