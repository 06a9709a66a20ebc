"""`xft batch` on glTF and USD files: edited whole, losses as per-file warnings.

Expected values: the input documents themselves (JSON, pxr), trimesh's and XformCache's
world-space points, and matrices written out by hand.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gltf_hand import world_vertices
from hand import rx, sc
from xformtree_cli import main as cli_main

DATA = Path(__file__).parent / "data"
ASSETS = DATA / "assets"
ACME_DIR = DATA / "meshes/real/donmccurdy/glTF-Transform/packages/cli/test/in"
USD_REAL = DATA / "usd/real"
ASSEMBLY_DIR = USD_REAL / "usd-wg/assets/test_assets/RelationshipEncapsulationTests"
TRIANGLE = USD_REAL / "usd-wg/assets/test_assets/USDZ/AnimatedTriangle/AnimatedTriangle.usdz"
OBJ = DATA / "meshes/real/mikedh/trimesh/models/two_objects.obj"

#: --up-from Y --up-to Z --units-from cm --units-to m, by hand.
Y_CM_TO_Z_M = sc(0.01, 0.01, 0.01) @ rx(90.0)


def xft(*args: str):
    result = CliRunner().invoke(cli_main.main, list(args), catch_exceptions=False)
    assert "Traceback" not in result.stderr, result.stderr
    return result


def report(tmp_path: Path, *args: str) -> tuple[object, dict]:
    path = tmp_path / "report.json"
    path.unlink(missing_ok=True)
    r = xft("batch", *args, "--report", str(path))
    return r, json.loads(path.read_text())


CONVERT = ("--up-from", "Y", "--up-to", "Z", "--units-from", "cm", "--units-to", "m")


def test_gltf_folder_comes_back_whole_by_default(tmp_path: Path) -> None:
    src = tmp_path / "in"
    shutil.copytree(ASSETS, src, ignore=shutil.ignore_patterns("*.md"))
    shutil.copy(ACME_DIR / "ACMEBox.gltf", src)
    shutil.copy(ACME_DIR / "ACMEBox.bin", src)
    out = tmp_path / "out"
    r, doc = report(tmp_path, str(src), "-o", str(out), *CONVERT)
    assert r.exit_code == 0, r.stderr
    assert {f["status"] for f in doc["files"]} == {"ok"}
    assert all(f["warnings"] == [] and f["vertices"] > 0 for f in doc["files"])
    for f in doc["files"]:
        a, b = Path(f["input"]), Path(f["output"])
        np.testing.assert_allclose(f["matrix"], Y_CM_TO_Z_M, atol=1e-15)
        if a.suffix == ".gltf":
            before, after = json.loads(a.read_text("utf-8-sig")), json.loads(b.read_text())
            for key in ("materials", "skins", "animations", "cameras", "meshes", "accessors"):
                assert after.get(key) == before.get(key), (a.name, key)
            assert [n.get("name") for n in after["nodes"]][: len(before["nodes"])] == [
                n.get("name") for n in before["nodes"]
            ]
        if "Skin" not in a.name:  # trimesh does not skin
            want = world_vertices(a) @ Y_CM_TO_Z_M[:3, :3].T
            np.testing.assert_allclose(world_vertices(b), want, atol=1e-9)
    assert json.loads((out / "ACMEBox.gltf").read_text())["extensionsRequired"] == ["ACME_gizmo"]


def test_bake_mode_refuses_skins_without_a_time_and_names_its_losses(tmp_path: Path) -> None:
    skin = ASSETS / "SimpleSkin.gltf"
    r, doc = report(tmp_path, str(skin), "-o", str(tmp_path / "a"), "--mode", "bake")
    assert r.exit_code == 1
    (entry,) = doc["files"]
    assert entry["status"] == "failed" and "give a time" in entry["error"]
    r, doc = report(tmp_path, str(skin), "-o", str(tmp_path / "b"), "--mode", "bake", "--time", "1")
    assert r.exit_code == 0, r.stderr
    (entry,) = doc["files"]
    assert entry["status"] == "ok" and len(entry["warnings"]) == 2
    assert any("posed at t=1 s" in w for w in entry["warnings"])
    assert "frozen at t=1 s" in r.stderr
    r = xft("batch", str(skin), "-o", str(tmp_path / "c"), "--mode", "bake", "--time", "1",
            "--strict")  # fmt: skip
    assert r.exit_code == 1 and "strict" in r.stderr
    assert not (tmp_path / "c" / "SimpleSkin.gltf").exists()


def test_root_mode_is_for_formats_with_a_hierarchy(tmp_path: Path) -> None:
    r, doc = report(tmp_path, str(OBJ), "-o", str(tmp_path / "o"), "--mode", "root")
    assert r.exit_code == 1
    assert "can only be baked" in doc["files"][0]["error"]
    r = xft("batch", str(OBJ), "-o", str(tmp_path / "p"), "--mode", "bake")
    assert r.exit_code == 0, r.stderr


def test_usd_metrics_or_matrix(tmp_path: Path) -> None:
    from pxr import Usd, UsdGeom

    src = ASSEMBLY_DIR / "ReferencedAssembliesWithInternalReferencesTest.usda"
    name = src.name
    flags = ("--up-from", "Z", "--up-to", "Y", "--units-from", "cm", "--units-to", "m")
    r = xft("batch", str(src), "-o", str(tmp_path / "m"), *flags, "--metrics")
    assert r.exit_code == 0, r.stderr
    stage = Usd.Stage.Open(str(tmp_path / "m" / name))
    assert UsdGeom.GetStageUpAxis(stage) == "Y"
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    root = stage.GetPrimAtPath("/World")
    assert "xformOp:transform:xformtree" not in root.GetPropertyNames()
    # the stage resolves every layer from the output folder
    assert len([x for x in stage.GetUsedLayers() if not x.anonymous]) == 4
    # not only a metrics change: a matrix, and a warning saying so
    r = xft("batch", str(src), "-o", str(tmp_path / "n"), *flags, "--metrics", "--scale", "2")
    assert r.exit_code == 0 and "authored as a matrix" in r.stderr
    stage = Usd.Stage.Open(str(tmp_path / "n" / name))
    assert "xformOp:transform:xformtree" in stage.GetPrimAtPath("/World").GetPropertyNames()
    assert UsdGeom.GetStageUpAxis(stage) == "Y"


def test_usdz_comes_back_as_usdz(tmp_path: Path) -> None:
    from pxr import Usd, UsdGeom

    r = xft("batch", str(TRIANGLE), "-o", str(tmp_path / "z"), "--scale", "2")
    assert r.exit_code == 0, r.stderr
    out = tmp_path / "z" / TRIANGLE.name
    assert out.read_bytes()[:2] == b"PK"
    for path, k in ((TRIANGLE, 1.0), (out, 2.0)):
        stage = Usd.Stage.Open(str(path))
        (mesh,) = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
        w = np.array(UsdGeom.XformCache(6.0).GetLocalToWorldTransform(mesh), dtype=float).T
        pts = np.array(UsdGeom.Mesh(mesh).GetPointsAttr().Get(), dtype=float)
        world = pts @ w[:3, :3].T + w[:3, 3]
        if k == 1.0:
            base = world
        else:
            np.testing.assert_allclose(world, 2.0 * base, atol=1e-9)


@pytest.mark.parametrize("flag", ["--flatten", "--strict"])
def test_flags_reach_the_edit(tmp_path: Path, flag: str) -> None:
    pins = DATA / "meshes/real/mikedh/trimesh/models/pins.glb"
    r = xft("batch", str(pins), "-o", str(tmp_path / "o"), "--mode", "bake", flag)
    assert r.exit_code == 0, r.stderr
    from gltf_hand import load

    doc, _ = load(tmp_path / "o" / "pins.glb")
    has_children = any("children" in n for n in doc["nodes"])
    assert has_children == (flag != "--flatten")


def test_dry_run_lists_what_each_mode_would_lose(tmp_path: Path) -> None:
    skin = ASSETS / "SimpleSkin.gltf"
    out = tmp_path / "o"
    r = xft("batch", str(skin), "-o", str(out), "--dry-run", "--mode", "bake", "--time", "1")
    assert r.exit_code == 0, r.stderr
    assert r.stdout.startswith("planned\t") and "posed at t=1 s" in r.stderr
    r = xft("batch", str(skin), "-o", str(out), "--dry-run", "--mode", "bake")
    assert r.exit_code == 1 and "give a time" in r.stderr
    r = xft("batch", str(skin), "-o", str(out), "--dry-run")  # root mode loses nothing
    assert r.exit_code == 0 and "warning" not in r.stderr
    assert not out.exists()
