"""USD primitive shapes (Cube, Sphere, Cylinder, Cone, Capsule, Plane) are meshes wherever
meshes are read: apply bakes them, convert exports them, plot draws them. The reference for
where they end up is USD's own UsdGeom.BBoxCache (world-space bounds of each gprim)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pxr = pytest.importorskip("pxr")
trimesh = pytest.importorskip("trimesh")
from pxr import Gf, Usd, UsdGeom  # noqa: E402

import xformtree  # noqa: E402

XFT = Path(sys.executable).with_name("xft")

SHAPES = {
    "cube": ("Cube", {"size": 0.5}),
    "ball": ("Sphere", {"radius": 0.75}),
    "pipe": ("Cylinder", {"radius": 0.25, "height": 3.0, "axis": "X"}),
    "cone": ("Cone", {"radius": 0.5, "height": 1.0, "axis": "Y"}),
    "pill": ("Capsule", {"radius": 0.2, "height": 1.0}),
    "floor": ("Plane", {"width": 4.0, "length": 2.0, "axis": "Y"}),
}


def make_stage(path: Path) -> None:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    root = UsdGeom.Xform.Define(stage, "/world")
    root.AddRotateYOp().Set(30.0)
    root.AddScaleOp().Set(Gf.Vec3f(2, 2, 2))
    for k, (name, (kind, attrs)) in enumerate(SHAPES.items()):
        holder = UsdGeom.Xform.Define(stage, f"/world/{name}_xf")
        holder.AddTranslateOp().Set(Gf.Vec3d(k * 1.5, 0.5 * k, -k))
        holder.AddRotateXYZOp().Set(Gf.Vec3f(10 * k, 20, 0))
        shape = getattr(UsdGeom, kind).Define(stage, f"/world/{name}_xf/{name}")
        for key, value in attrs.items():
            getattr(shape, f"Get{key[0].upper()}{key[1:]}Attr")().Set(value)
    stage.GetRootLayer().Save()


def usd_extents(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Each gprim's world matrix (column vectors) and local extent (lo, hi), from USD."""
    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    out = {}
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Gprim):
            continue
        ext = UsdGeom.Boundable.ComputeExtentFromPlugins(
            UsdGeom.Boundable(prim), Usd.TimeCode.Default()
        )
        m = np.array(cache.GetLocalToWorldTransform(prim)).T  # USD rows -> column vectors
        out[prim.GetName()] = (m, np.array(ext[0]), np.array(ext[1]))
    return out


def test_gprims_are_meshes_of_the_scene(tmp_path):
    usda = tmp_path / "all_primitives.usda"
    make_stage(usda)
    scene = xformtree.load(usda)
    with_mesh = {f.name: f.mesh for f in scene.frames if f.mesh is not None}
    assert set(with_mesh) == set(SHAPES)
    for name in SHAPES:
        (mesh,) = with_mesh[name].load()
        assert mesh.n_faces > 0, name


def test_apply_bakes_gprims_where_usd_puts_them(tmp_path):
    usda = tmp_path / "all_primitives.usda"
    make_stage(usda)
    out = tmp_path / "out"
    proc = subprocess.run(
        [str(XFT), "apply", str(usda), "-o", str(out), "--to", "glb"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    for name, (m, lo, hi) in usd_extents(usda).items():
        glb = out / "world" / f"{name}_xf" / f"{name}.glb"
        got = trimesh.load(glb, force="mesh")
        # back through USD's own world matrix, the baked vertices fill USD's local extent
        # exactly (the tessellation reaches the extent on every axis: slices are a
        # multiple of 4); glb stores float32
        local = (got.vertices - m[:3, 3]) @ np.linalg.inv(m[:3, :3]).T
        np.testing.assert_allclose(local.min(0), lo, atol=1e-5, err_msg=name)
        np.testing.assert_allclose(local.max(0), hi, atol=1e-5, err_msg=name)
        assert got.is_watertight == (name != "floor"), name


def test_convert_and_plot_read_gprims(tmp_path):
    usda = tmp_path / "all_primitives.usda"
    make_stage(usda)
    yaml_out = tmp_path / "prims.yaml"
    proc = subprocess.run(
        [str(XFT), "convert", str(usda), str(yaml_out), "--mesh-format", "obj"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    back = xformtree.load(yaml_out)
    assert {f.name for f in back.frames if f.mesh is not None} == set(SHAPES)
    np.testing.assert_allclose(
        back.world_of("/world/pipe_xf/pipe"), xformtree.load(usda).world_of("/world/pipe_xf/pipe"),
        atol=1e-12,
    )  # fmt: skip
    png = tmp_path / "p.png"
    proc = subprocess.run(
        [str(XFT), "plot", str(usda), "-o", str(png)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0 and png.stat().st_size > 0, proc.stderr


def test_batch_bake_tessellates_gprims_in_world_space(tmp_path):
    usda = tmp_path / "all_primitives.usda"
    make_stage(usda)
    out = tmp_path / "out"
    report = tmp_path / "report.json"
    proc = subprocess.run(
        [str(XFT), "batch", str(usda), "-o", str(out), "--mode", "bake", "--report", str(report)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    import json

    (entry,) = json.loads(report.read_text())["files"]
    assert entry["meshes"] == len(SHAPES)
    assert sum("tessellated into a Mesh" in w for w in entry["warnings"]) == len(SHAPES)
    baked = Usd.Stage.Open(str(out / usda.name))
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    for name, (m, lo, hi) in usd_extents(usda).items():
        (prim,) = [p for p in baked.Traverse() if p.GetName() == name]
        assert prim.IsA(UsdGeom.Mesh), name
        np.testing.assert_allclose(np.array(cache.GetLocalToWorldTransform(prim)), np.eye(4))
        pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64)
        local = (pts - m[:3, 3]) @ np.linalg.inv(m[:3, :3]).T  # back through USD's matrix
        np.testing.assert_allclose(local.min(0), lo, atol=1e-5, err_msg=name)
        np.testing.assert_allclose(local.max(0), hi, atol=1e-5, err_msg=name)
