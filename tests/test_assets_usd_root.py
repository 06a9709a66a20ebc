"""USD root mode: the root layer edited in place of re-authoring the stage.

Evidence from pxr itself: UsdGeom.XformCache world matrices and points of the output
equal M times the input's; every prim and every property of the input composes the same
in the output (but the one new op and xformOpOrder on the edited prims); sublayers,
references and payloads resolve from another output folder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hand import rx, sc, tr
from xformtree.assets import edit_asset, plan_losses
from xformtree.errors import XformtreeError

pxr = pytest.importorskip("pxr")
from pxr import Sdf, Usd, UsdGeom, UsdUtils  # noqa: E402

REAL = Path(__file__).parent / "data" / "usd" / "real"
ASSEMBLY = (
    REAL / "usd-wg/assets/test_assets/RelationshipEncapsulationTests"
    "/ReferencedAssembliesWithInternalReferencesTest.usda"
)
SCENE = REAL / "usd-wg/assets/intent-vfx/scenes/simpleAssetScene.usd"
TRIANGLE = REAL / "usd-wg/assets/test_assets/USDZ/AnimatedTriangle/AnimatedTriangle.usdz"
INSTANCED = (
    REAL / "PixarAnimationStudios/OpenUSD/pxr/usd/usdGeom/testenv/testUsdGeomBBoxCache"
    "/cubeSbdv_instanced.usda"
)
RESET_LATE = (
    REAL / "lighttransport/tinyusdz/tests/usda/fail-case/resetxformstack-invalid-order.usda"
)
RESET_CRATE = REAL / "lighttransport/tinyusdz/tests/usdc/xform-resetxformstack-001.usdc"
STAGES = [ASSEMBLY, SCENE, TRIANGLE, INSTANCED, RESET_LATE, RESET_CRATE]

#: Z-up centimetres to Y-up metres (-90° about X, x0.01) plus a shift, written by hand.
UP_UNITS = tr(0.5, 0.0, -1.0) @ sc(0.01, 0.01, 0.01) @ rx(-90.0)
OP = "xformOp:transform:xformtree"


def world_points(path: Path, time: float | None = None) -> dict[str, np.ndarray]:
    """World-space points of every PointBased prim and the origin of every Xformable
    (instance proxies included), from pxr's XformCache."""
    stage = Usd.Stage.Open(str(path))
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    cache = UsdGeom.XformCache(code)
    out = {}
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        if not prim.IsA(UsdGeom.Xformable):
            continue
        world = np.array(cache.GetLocalToWorldTransform(prim), dtype=float).T
        pts = np.zeros((1, 3))
        if prim.IsA(UsdGeom.PointBased):
            value = UsdGeom.PointBased(prim).GetPointsAttr().Get(code)
            if value:
                pts = np.array(value, dtype=float)
        out[str(prim.GetPath())] = pts @ world[:3, :3].T + world[:3, 3]
    return out


def transformed(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ m[:3, :3].T + m[:3, 3]


def properties(path: Path) -> dict[str, dict[str, object]]:
    """Every prim's type, metadata that composition carries, and every property's
    default value (relationship targets for relationships)."""
    stage = Usd.Stage.Open(str(path))
    out: dict[str, dict[str, object]] = {}
    for prim in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)):
        props: dict[str, object] = {
            "<type>": str(prim.GetTypeName()),
            "<variants>": {
                name: prim.GetVariantSet(name).GetVariantSelection()
                for name in prim.GetVariantSets().GetNames()
            },
            "<kind>": prim.GetMetadata("kind"),
            "<instanceable>": prim.IsInstanceable(),
        }
        for prop in prim.GetProperties():
            if isinstance(prop, Usd.Attribute):
                value = prop.Get()
                if prop.GetName() == "xformOpOrder":
                    props["xformOpOrder"] = [str(t) for t in value or []]
                    continue
                props[prop.GetName()] = (
                    str(value.resolvedPath or value.path)
                    if isinstance(value, Sdf.AssetPath)
                    else repr(value)
                )
                props[prop.GetName() + "<samples>"] = tuple(prop.GetTimeSamples())
            else:
                props[prop.GetName()] = tuple(str(t) for t in prop.GetTargets())
        out[str(prim.GetPath())] = props
    return out


def assert_points_moved(src: Path, dst: Path, m: np.ndarray, time: float | None = None) -> None:
    before, after = world_points(src, time), world_points(dst, time)
    assert sorted(after) == sorted(before)
    for key, pts in before.items():
        scale = max(1.0, float(np.abs(pts).max()))
        np.testing.assert_allclose(
            after[key], transformed(m, pts), rtol=0, atol=1e-6 * scale, err_msg=key
        )


@pytest.mark.parametrize("src", STAGES, ids=lambda p: p.name)
def test_root_mode_moves_every_point_and_keeps_every_property(tmp_path: Path, src: Path) -> None:
    dst = tmp_path / "elsewhere" / "deeper" / src.name
    dst.parent.mkdir(parents=True)
    result = edit_asset(src, dst, UP_UNITS)
    assert result.losses == [] and result.outputs == [dst]
    assert_points_moved(src, dst, UP_UNITS)
    before, after = properties(src), properties(dst)
    assert sorted(after) == sorted(before)
    edited = 0
    for path, props in before.items():
        got = dict(after[path])
        if OP in got:
            edited += 1
            got.pop(OP)
            got.pop(OP + "<samples>")
            order = got.pop("xformOpOrder")
            assert [t for t in order if t != OP] == props.get("xformOpOrder", []), path
            props = {k: v for k, v in props.items() if k != "xformOpOrder"}
        assert got == props, path
    assert edited >= 1


def test_sublayers_references_and_payloads_still_resolve(tmp_path: Path) -> None:
    for src in (ASSEMBLY, SCENE):
        dst = tmp_path / "out" / src.name
        dst.parent.mkdir(exist_ok=True)
        edit_asset(src, dst, UP_UNITS)
        _layers, _assets, unresolved = UsdUtils.ComputeAllDependencies(Sdf.AssetPath(str(dst)))
        assert unresolved == [], src.name
        out_layer = Sdf.Layer.FindOrOpen(str(dst))
        src_layer = Sdf.Layer.FindOrOpen(str(src))
        assert len(out_layer.subLayerPaths) == len(src_layer.subLayerPaths)
        for old, new in zip(src_layer.subLayerPaths, out_layer.subLayerPaths, strict=True):
            assert (dst.parent / new).resolve() == (src.parent / old).resolve()
        # the referenced layers were not rewritten: the edit lives in the root layer only
        stage = Usd.Stage.Open(str(dst))
        used = {Path(layer.realPath).name for layer in stage.GetUsedLayers() if layer.realPath}
        assert dst.name in used and len(used) > 1


def test_text_usd_stays_text_and_crate_stays_crate(tmp_path: Path) -> None:
    edit_asset(SCENE, tmp_path / "scene.usd", UP_UNITS)
    assert (tmp_path / "scene.usd").read_bytes()[:8] == b"#usda 1."
    edit_asset(RESET_CRATE, tmp_path / "x.usdc", UP_UNITS)
    assert (tmp_path / "x.usdc").read_bytes()[:8] == b"PXR-USDC"


def test_reset_xform_stack_stays_first_and_late_resets_keep_their_meaning(tmp_path: Path) -> None:
    edit_asset(RESET_CRATE, tmp_path / "a.usdc", UP_UNITS)
    stage = Usd.Stage.Open(str(tmp_path / "a.usdc"))
    prim = next(iter(stage.GetPseudoRoot().GetChildren()))
    order = [str(t) for t in UsdGeom.Xformable(prim).GetXformOpOrderAttr().Get()]
    assert order[:2] == ["!resetXformStack!", OP]
    # ops before a late !resetXformStack! are ignored by USD: the new op goes after it
    edit_asset(RESET_LATE, tmp_path / "b.usda", UP_UNITS)
    assert_points_moved(RESET_LATE, tmp_path / "b.usda", UP_UNITS)


def test_usdz_in_usdz_out_with_its_time_samples(tmp_path: Path) -> None:
    dst = tmp_path / "tri.usdz"
    edit_asset(TRIANGLE, dst, UP_UNITS)
    assert dst.read_bytes()[:2] == b"PK"
    for t in (0.0, 6.0, 12.0):
        assert_points_moved(TRIANGLE, dst, UP_UNITS, time=t)


def test_metrics_are_set_instead_of_a_matrix(tmp_path: Path) -> None:
    dst = tmp_path / "a.usda"
    result = edit_asset(
        ASSEMBLY, dst, UP_UNITS, metrics={"upAxis": "Y", "metersPerUnit": 1.0}, metrics_only=True
    )
    assert result.losses == []
    stage = Usd.Stage.Open(str(dst))
    assert UsdGeom.GetStageUpAxis(stage) == "Y"
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert all(OP not in props for props in properties(dst).values())
    assert_points_moved(ASSEMBLY, dst, np.eye(4))


def test_flatten_writes_one_layer(tmp_path: Path) -> None:
    dst = tmp_path / "flat.usda"
    edit_asset(ASSEMBLY, dst, UP_UNITS, flatten=True)
    stage = Usd.Stage.Open(str(dst))
    layers = [x for x in stage.GetUsedLayers() if not x.anonymous]
    assert [Path(x.realPath) for x in layers] == [dst]
    assert_points_moved(ASSEMBLY, dst, UP_UNITS)


def test_editing_twice_composes(tmp_path: Path) -> None:
    once, twice = tmp_path / "once.usda", tmp_path / "twice.usda"
    edit_asset(INSTANCED, once, UP_UNITS)
    edit_asset(once, twice, UP_UNITS)
    assert_points_moved(INSTANCED, twice, UP_UNITS @ UP_UNITS)
    stage = Usd.Stage.Open(str(twice))
    prim = next(iter(stage.GetPseudoRoot().GetChildren()))
    order = [str(t) for t in UsdGeom.Xformable(prim).GetXformOpOrderAttr().Get() or []]
    assert order.count(OP) <= 1


def test_usd_refusals(tmp_path: Path) -> None:
    with pytest.raises(XformtreeError, match="keeps its format"):
        edit_asset(ASSEMBLY, tmp_path / "a.usdc", UP_UNITS)
    with pytest.raises(XformtreeError, match="overwrite its input"):
        edit_asset(ASSEMBLY, ASSEMBLY, UP_UNITS)
    assert plan_losses(SCENE, UP_UNITS).losses == []


def test_an_output_this_process_holds_open_is_read_anew(tmp_path: Path) -> None:
    dst = tmp_path / "a.usda"
    edit_asset(INSTANCED, dst, UP_UNITS)
    held = Sdf.Layer.FindOrOpen(str(dst))  # e.g. a viewer or a report still holds it
    edit_asset(INSTANCED, dst, UP_UNITS @ UP_UNITS)  # overwrite, same process
    for key, pts in world_points(INSTANCED).items():
        np.testing.assert_allclose(
            world_points(dst)[key], transformed(UP_UNITS @ UP_UNITS, pts), atol=1e-9
        )
    assert held.identifier == Sdf.Layer.FindOrOpen(str(dst)).identifier


@pytest.mark.parametrize(
    "metrics", [{"upAxis": "X"}, {"metersPerUnit": 0.0}, {"units": "cm"}], ids=str
)
def test_bad_metrics_are_refused(tmp_path: Path, metrics: dict) -> None:
    with pytest.raises(XformtreeError):
        edit_asset(ASSEMBLY, tmp_path / "a.usda", np.eye(4), metrics=metrics)
    assert list(tmp_path.iterdir()) == []


def test_metrics_recorded_with_the_transform(tmp_path: Path) -> None:
    dst = tmp_path / "a.usda"
    result = edit_asset(ASSEMBLY, dst, UP_UNITS, metrics={"upAxis": "Y", "metersPerUnit": 1.0})
    stage = Usd.Stage.Open(str(dst))
    assert UsdGeom.GetStageUpAxis(stage) == "Y"
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert_points_moved(ASSEMBLY, dst, UP_UNITS)
    assert result.meshes == 13 and result.vertices > 0 and result.faces > 0
