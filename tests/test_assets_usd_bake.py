"""USD bake mode: world-space points authored into the root layer, the rest kept.

Evidence from pxr: XformCache world matrices and points of the input at the bake time,
mapped by M, equal the output's points under identity transforms; normals equal the
inverse transpose applied by hand; a mirrored cube keeps a positive signed volume once
its ``orientation`` is honoured.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hand import rx, rz, sc, tr
from xformtree.assets import edit_asset, plan_losses
from xformtree.errors import XformtreeError

pytest.importorskip("pxr")
from pxr import Usd, UsdGeom, UsdLux, UsdShade  # noqa: E402

REAL = Path(__file__).parent / "data" / "usd" / "real"
ASSEMBLY = (
    REAL / "usd-wg/assets/test_assets/RelationshipEncapsulationTests"
    "/ReferencedAssembliesWithInternalReferencesTest.usda"
)
TRIANGLE = REAL / "usd-wg/assets/test_assets/USDZ/AnimatedTriangle/AnimatedTriangle.usdz"
PIXAR = REAL / "PixarAnimationStudios/OpenUSD/pxr"
INSTANCED = PIXAR / "usd/usdGeom/testenv/testUsdGeomBBoxCache/cubeSbdv_instanced.usda"
CULLING = (
    PIXAR / "usdImaging/usdImagingGL/testenv/testUsdImagingGLHWFaceCulling/testHWFaceCulling.usda"
)
GENERAL = tr(1.0, -2.0, 0.5) @ sc(2.0, 0.5, 3.0) @ rx(30.0)
MIRROR = tr(0.0, 1.0, 0.0) @ rz(25.0) @ sc(-1.0, 1.0, 1.0)


def world_points(path: Path, time: float | None = None) -> dict[str, np.ndarray]:
    stage = Usd.Stage.Open(str(path))
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    cache = UsdGeom.XformCache(code)
    out = {}
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        if prim.IsA(UsdGeom.PointBased):
            pts = np.array(UsdGeom.PointBased(prim).GetPointsAttr().Get(code) or [], float)
            if len(pts):
                w = np.array(cache.GetLocalToWorldTransform(prim), dtype=float).T
                out[str(prim.GetPath())] = pts @ w[:3, :3].T + w[:3, 3]
    return out


def transformed(m: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ m[:3, :3].T + m[:3, 3]


CASES = [(ASSEMBLY, None), (INSTANCED, None), (TRIANGLE, 6.0), (CULLING, 2.0)]


@pytest.mark.parametrize(("src", "time"), CASES, ids=lambda v: getattr(v, "name", str(v)))
@pytest.mark.parametrize("m", [GENERAL, MIRROR], ids=["general", "mirror"])
def test_bake_writes_world_points_under_identity_transforms(
    tmp_path: Path, src: Path, time: float | None, m: np.ndarray
) -> None:
    dst = tmp_path / "out" / src.name
    dst.parent.mkdir()
    edit_asset(src, dst, m, mode="bake", time=time)
    before = world_points(src, time)
    after = world_points(dst)
    assert sorted(after) == sorted(before)
    for key, pts in before.items():
        scale = max(1.0, float(np.abs(pts).max()))
        np.testing.assert_allclose(after[key], transformed(m, pts), atol=2e-6 * scale, err_msg=key)
    stage = Usd.Stage.Open(str(dst))
    cache = UsdGeom.XformCache()
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.PointBased):
            world = np.array(cache.GetLocalToWorldTransform(prim), dtype=float)
            np.testing.assert_allclose(world, np.eye(4), atol=1e-12, err_msg=str(prim.GetPath()))
            extent = np.array(UsdGeom.Boundable(prim).GetExtentAttr().Get(), dtype=float)
            pts = after[str(prim.GetPath())]
            np.testing.assert_allclose(extent, [pts.min(0), pts.max(0)], rtol=1e-6, atol=1e-6)


def test_normals_by_the_inverse_transpose_and_bindings_kept(tmp_path: Path) -> None:
    dst = tmp_path / ASSEMBLY.name
    edit_asset(ASSEMBLY, dst, GENERAL, mode="bake")
    src_stage, dst_stage = Usd.Stage.Open(str(ASSEMBLY)), Usd.Stage.Open(str(dst))
    cache = UsdGeom.XformCache()
    checked = 0
    for prim in src_stage.Traverse():
        if not prim.IsA(UsdGeom.Mesh):
            continue
        out = dst_stage.GetPrimAtPath(prim.GetPath())
        n0 = UsdGeom.Mesh(prim).GetNormalsAttr().Get()
        if n0:
            lin = (GENERAL @ np.array(cache.GetLocalToWorldTransform(prim), dtype=float).T)[:3, :3]
            want = np.array(n0, dtype=float) @ np.linalg.inv(lin)  # (A^-T n) as rows
            want /= np.linalg.norm(want, axis=1, keepdims=True)
            got = np.array(UsdGeom.Mesh(out).GetNormalsAttr().Get(), dtype=float)
            np.testing.assert_allclose(got, want, atol=1e-6)
            checked += 1
        b0 = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0]
        b1 = UsdShade.MaterialBindingAPI(out).ComputeBoundMaterial()[0]
        assert b0.GetPath() == b1.GetPath()
        for name in ("faceVertexIndices", "faceVertexCounts", "primvars:st"):
            a0, a1 = prim.GetAttribute(name), out.GetAttribute(name)
            assert (a1.Get() if a1 else None) == (a0.Get() if a0 else None), name
    assert checked > 0
    # lights keep their place in the world: M times where they were
    for prim in src_stage.Traverse():
        if prim.HasAPI(UsdLux.LightAPI):
            w0 = np.array(cache.GetLocalToWorldTransform(prim), dtype=float).T
            w1 = np.array(
                UsdGeom.XformCache().GetLocalToWorldTransform(
                    dst_stage.GetPrimAtPath(prim.GetPath())
                ),
                dtype=float,
            ).T
            np.testing.assert_allclose(w1, GENERAL @ w0, atol=1e-6)


def _signed_volume(stage: Usd.Stage, prim: Usd.Prim) -> float:
    mesh = UsdGeom.Mesh(prim)
    pts = np.array(mesh.GetPointsAttr().Get(), dtype=float)
    w = np.array(UsdGeom.XformCache().GetLocalToWorldTransform(prim), dtype=float).T
    pts = pts @ w[:3, :3].T + w[:3, 3]
    counts = list(mesh.GetFaceVertexCountsAttr().Get())
    idx = list(mesh.GetFaceVertexIndicesAttr().Get())
    left = mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded
    vol, at = 0.0, 0
    for c in counts:
        face = idx[at : at + c][::-1] if left else idx[at : at + c]
        at += c
        for k in range(1, c - 1):
            a, b, d = pts[face[0]], pts[face[k]], pts[face[k + 1]]
            vol += float(np.dot(a, np.cross(b, d))) / 6.0
    return vol


def test_mirror_keeps_cubes_outward(tmp_path: Path) -> None:
    dst = tmp_path / INSTANCED.name
    edit_asset(INSTANCED, dst, MIRROR, mode="bake")
    s0, s1 = Usd.Stage.Open(str(INSTANCED)), Usd.Stage.Open(str(dst))
    meshes = [p for p in s0.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert meshes
    for prim in meshes:
        v0 = _signed_volume(s0, prim)
        v1 = _signed_volume(s1, s1.GetPrimAtPath(prim.GetPath()))
        assert v0 > 0 and v1 > 0, prim.GetPath()
        assert v1 == pytest.approx(v0, rel=1e-5)  # |det MIRROR| = 1


def test_animated_stage_refused_without_a_time_and_losses_named(tmp_path: Path) -> None:
    with pytest.raises(XformtreeError, match="animated; give a time"):
        edit_asset(CULLING, tmp_path / "c.usda", GENERAL, mode="bake")
    plan = plan_losses(CULLING, GENERAL, mode="bake", time=2.0)
    assert [x.code for x in plan.losses] == ["animation-frozen"] and plan.outputs == []
    assert list(tmp_path.iterdir()) == []
    plan = plan_losses(INSTANCED, GENERAL, mode="bake")
    assert {x.code for x in plan.losses} == {"instancing-dropped"}
    with pytest.raises(XformtreeError, match="strict"):
        edit_asset(INSTANCED, tmp_path / "i.usda", GENERAL, mode="bake", strict=True)
    assert list(tmp_path.iterdir()) == []
    # a plan leaves the source layer as it was (its edits went to a session layer)
    stage = Usd.Stage.Open(str(INSTANCED))
    assert stage.GetPrimAtPath("/instanced_parent").IsInstanceable()
