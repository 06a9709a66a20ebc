"""``batch --to FORMAT``: every conversion the tool supports names what it loses, from what
the input holds.

For each input (real and hand-written files holding different things) and each output
format, the file is converted and both sides are inspected here with independent readers
(hand parsing for OBJ, STL and OFF, plyfile, pygltflib, pxr). The report must name every
inspected feature the input holds and the output does not (nothing dropped silently), and
no feature the input does not hold (an input without UVs never reports lost UVs).
"""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path

import numpy as np
import plyfile
import pytest
from click.testing import CliRunner

from test_mesh_edit import COFF, binary_stl, ply_data, write_obj_scene
from xformtree.assets.conversion import FEATURES
from xformtree_cli import main as cli_main

DATA = Path(__file__).parent / "data"
MODELS = DATA / "meshes/real/mikedh/trimesh/models"
ASSETS = DATA / "assets"
ACME = DATA / "meshes/real/donmccurdy/glTF-Transform/packages/cli/test/in"
TRIANGLE = DATA / "usd/real/usd-wg/assets/test_assets/USDZ/AnimatedTriangle/AnimatedTriangle.usdz"
TARGETS = ["obj", "ply", "stl", "off", "glb", "gltf", "usda", "usdc", "usd"]

#: Features inspected on both sides here.
CHECKED = {
    "uvs", "normals", "vertex-colors", "face-colors", "materials", "textures", "animations",
    "skins", "cameras", "morph-targets", "variants", "payloads", "custom-data",
    "extensions", "stl-attributes", "solid-names", "polygons",
}  # fmt: skip

USDA = """\
#usda 1.0
(
    defaultPrim = "World"
    upAxis = "Y"
    metersPerUnit = 1
    customLayerData = { string note = "hand-written" }
)
def Xform "World" (
    variants = { string look = "red" }
    prepend variantSets = "look"
    customData = { int version = 3 }
)
{
    def Mesh "quad" (prepend apiSchemas = ["MaterialBindingAPI"])
    {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
        normal3f[] normals = [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1)] (
            interpolation = "vertex"
        )
        texCoord2f[] primvars:st = [(0, 0), (1, 0), (1, 1), (0, 1)] (interpolation = "vertex")
        color3f[] primvars:displayColor = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1)] (
            interpolation = "vertex"
        )
        uniform token subdivisionScheme = "none"
        rel material:binding = </World/Looks/red>
    }
    def Scope "Looks"
    {
        def Material "red"
        {
        }
    }
    def Xform "extra" (prepend payload = @part.usda@</Part>)
    {
    }
    variantSet "look" = {
        "red" {
        }
        "blue" {
        }
    }
}
"""
PART = """\
#usda 1.0
def Xform "Part"
{
    def Mesh "tri"
    {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 1), (1, 0, 1), (0, 1, 1)]
    }
}
"""
PLAIN_USDA = """\
#usda 1.0
def Mesh "tri"
{
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
}
"""
TRIANGLE_TEXT = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def make_input(name: str, folder: Path) -> Path:
    """One input file (with the files it needs) in its own folder."""
    folder.mkdir(parents=True)
    if name == "rich.obj":
        return write_obj_scene(folder / "scene")
    if name == "plain.obj":
        (folder / name).write_text(TRIANGLE_TEXT)
    elif name == "rich.ply":  # triangles: trimesh reads no per-corner lists of polygons
        ply_data(False).write(str(folder / name))
    elif name == "plain.ply":
        v = np.array(
            [(0, 0, 0), (1, 0, 0), (0, 1, 0)], dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")]
        )
        f = np.array([([0, 1, 2],)], dtype=[("vertex_indices", "i4", (3,))])
        plyfile.PlyData(
            [plyfile.PlyElement.describe(v, "vertex"), plyfile.PlyElement.describe(f, "face")],
            text=True,
        ).write(str(folder / name))
    elif name == "attrs.stl":
        binary_stl(folder / name)
    elif name == "rich.off":
        (folder / name).write_text(COFF)
    elif name == "plain.off":
        (folder / name).write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    elif name == "rich.usda":
        (folder / name).write_text(USDA)
        (folder / "part.usda").write_text(PART)
    elif name == "plain.usda":
        (folder / name).write_text(PLAIN_USDA)
    else:
        source = {
            "multibody.stl": MODELS / "multibody.stl",
            "two_objects.obj": MODELS / "two_objects.obj",
            "pins.glb": MODELS / "pins.glb",
            "SimpleSkin.gltf": ASSETS / "SimpleSkin.gltf",
            "SimpleMorph.gltf": ASSETS / "SimpleMorph.gltf",
            "Cameras.gltf": ASSETS / "Cameras.gltf",
            "BoxTextured.glb": ASSETS / "BoxTextured.glb",
            "ACMEBox.gltf": ACME / "ACMEBox.gltf",
            "AnimatedTriangle.usdz": TRIANGLE,
        }[name]
        shutil.copy(source, folder / name)
        if name == "ACMEBox.gltf":
            shutil.copy(ACME / "ACMEBox.bin", folder)
    return folder / name


INPUTS = [
    "rich.obj", "plain.obj", "two_objects.obj", "rich.ply", "plain.ply", "attrs.stl",
    "multibody.stl", "rich.off", "plain.off", "pins.glb", "BoxTextured.glb", "SimpleSkin.gltf",
    "SimpleMorph.gltf", "Cameras.gltf", "ACMEBox.gltf", "rich.usda", "plain.usda",
    "AnimatedTriangle.usdz",
]  # fmt: skip


# ------------------------------------------------------------------ what a file holds


def holds(path: Path) -> set[str]:
    """The CHECKED features ``path`` holds, read here without xformtree."""
    ext = path.suffix.lower()
    if ext == ".obj":
        return obj_holds(path)
    if ext == ".ply":
        return ply_holds(path)
    if ext == ".stl":
        return stl_holds(path)
    if ext == ".off":
        return off_holds(path)
    if ext in (".gltf", ".glb"):
        return gltf_holds(path)
    return usd_holds(path)


def obj_holds(path: Path) -> set[str]:
    rows = [line.split() for line in path.read_text().splitlines() if line.split()]
    keys = {r[0] for r in rows}
    out = {code for key, code in (("vt", "uvs"), ("vn", "normals")) if key in keys}
    if any(r[0] == "v" and len(r) >= 7 for r in rows):
        out.add("vertex-colors")
    if any(r[0] == "f" and len(r) > 4 for r in rows):
        out.add("polygons")
    libs = [path.parent / r[1] for r in rows if r[0] == "mtllib"]
    if "usemtl" in keys or any(lib.exists() for lib in libs):
        out.add("materials")
    for lib in libs:
        if lib.exists() and any(
            line.split()[:1] and line.split()[0].lower().startswith(("map_", "bump"))
            for line in lib.read_text().splitlines()
        ):
            out.add("textures")
    return out


def ply_holds(path: Path) -> set[str]:
    data = plyfile.PlyData.read(str(path))
    out = set()
    v = {p.name for p in data["vertex"].properties}
    if {"red", "r"} & v:
        out.add("vertex-colors")
    if "nx" in v:
        out.add("normals")
    if {"s", "u", "texture_u"} & v:
        out.add("uvs")
    if "face" in data:
        f = {p.name for p in data["face"].properties}
        if "red" in f:
            out.add("face-colors")
        if "texcoord" in f:
            out.add("uvs")
        if any(len(r) > 3 for r in data["face"].data["vertex_indices"]):
            out.add("polygons")
    return out


def stl_holds(path: Path) -> set[str]:
    data = path.read_bytes()
    n = struct.unpack("<I", data[80:84])[0] if len(data) >= 84 else -1
    if len(data) == 84 + 50 * n:
        attrs = [
            struct.unpack("<H", data[84 + 50 * i + 48 : 84 + 50 * i + 50])[0] for i in range(n)
        ]
        return {"stl-attributes"} if any(attrs) else set()
    names = [
        line.split()[1:] for line in data.decode().splitlines() if line.split()[:1] == ["solid"]
    ]
    return {"solid-names"} if any(names) else set()


def off_holds(path: Path) -> set[str]:
    rows = [line.split() for line in path.read_text().splitlines()]
    rows = [r for r in rows if r and not r[0].startswith("#")]
    head = rows[0][0]
    nv, nf = int(rows[1][0]), int(rows[1][1])
    out = set()
    if "C" in head.replace("OFF", ""):
        out.add("vertex-colors")
    if "N" in head.replace("OFF", "").replace("n", ""):
        out.add("normals")
    for r in rows[2 + nv : 2 + nv + nf]:
        k = int(r[0])
        if k > 3:
            out.add("polygons")
        if len(r) > 1 + k:
            out.add("face-colors")
    return out


def gltf_holds(path: Path) -> set[str]:
    import pygltflib

    doc = pygltflib.GLTF2().load(str(path))
    out = set()
    for key in ("animations", "skins", "cameras", "materials"):
        if getattr(doc, key):
            out.add(key)
    if doc.images:
        out.add("textures")
    if doc.extensionsUsed:
        out.add("extensions")
    for mesh in doc.meshes:
        for prim in mesh.primitives:
            a = prim.attributes
            if a.TEXCOORD_0 is not None:
                out.add("uvs")
            if a.NORMAL is not None:
                out.add("normals")
            if a.COLOR_0 is not None:
                out.add("vertex-colors")
            if prim.targets:
                out.add("morph-targets")
    return out


def usd_holds(path: Path) -> set[str]:
    from pxr import Usd, UsdGeom, UsdShade

    stage = Usd.Stage.Open(str(path))
    out = set()
    if stage.GetRootLayer().customLayerData:
        out.add("custom-data")
    for prim in stage.Traverse():
        if prim.GetVariantSets().GetNames():
            out.add("variants")
        if prim.HasAuthoredPayloads():
            out.add("payloads")
        if prim.HasAuthoredMetadata("customData"):
            out.add("custom-data")
        if prim.IsA(UsdShade.Material):
            out.add("materials")
        if any(a.GetNumTimeSamples() > 1 for a in prim.GetAttributes()):
            out.add("animations")
        if prim.IsA(UsdGeom.Mesh):
            mesh = UsdGeom.Mesh(prim)
            pv = UsdGeom.PrimvarsAPI(prim)
            if pv.HasPrimvar("st") and pv.GetPrimvar("st").HasAuthoredValue():
                out.add("uvs")
            if mesh.GetNormalsAttr().HasAuthoredValue():
                out.add("normals")
            color = pv.GetPrimvar("displayColor")
            if color and color.HasAuthoredValue():
                uniform = color.GetInterpolation() == "uniform"
                out.add("face-colors" if uniform else "vertex-colors")
            if any(c != 3 for c in mesh.GetFaceVertexCountsAttr().Get() or []):
                out.add("polygons")
    return out


# --------------------------------------------------------------------------------- tests


def xft(*args: str):
    result = CliRunner().invoke(cli_main.main, list(args), catch_exceptions=False)
    assert "Traceback" not in result.stderr, result.stderr
    return result


def reported(warnings: list[str]) -> set[str]:
    """The feature codes named in a report's warnings."""
    codes = set()
    for w in warnings:
        hit = [c for c, label in FEATURES.items() if f": {label} lost converting to " in w]
        assert len(hit) == 1, w
        codes.add(hit[0])
    return codes


PAIRS = [(i, t) for i in INPUTS for t in TARGETS if Path(i).suffix[1:] != t]


@pytest.mark.parametrize(("name", "target"), PAIRS)
def test_conversion_names_what_it_loses(tmp_path: Path, name: str, target: str) -> None:
    src = make_input(name, tmp_path / "in")
    out, rep = tmp_path / "out", tmp_path / "report.json"
    r = xft("batch", str(src), "-o", str(out), "--to", target, "--report", str(rep))
    assert r.exit_code == 0, r.stderr
    (entry,) = json.loads(rep.read_text())["files"]
    assert entry["status"] == "ok"
    codes = reported(entry["warnings"])
    before, after = holds(src), holds(Path(entry["output"]))
    assert codes & CHECKED <= before, f"reported {codes & CHECKED - before} the input lacks"
    dropped = (before - after) & CHECKED
    assert dropped <= codes, f"{dropped - codes} dropped silently"
    # (a writer may add a default material of its own)
    kept = codes & after & CHECKED - {"materials"}
    assert not kept, f"{kept} reported lost but kept"
    for w in entry["warnings"]:
        assert w in r.stderr  # each loss is on stderr too


def test_dry_run_lists_the_losses_and_strict_fails(tmp_path: Path) -> None:
    src = make_input("rich.obj", tmp_path / "in")
    out = tmp_path / "out"
    r = xft("batch", str(src), "-o", str(out), "--to", "stl", "--dry-run")
    assert r.exit_code == 0, r.stderr
    for label in (FEATURES["uvs"], FEATURES["normals"], FEATURES["vertex-colors"]):
        assert f"{label} lost converting to STL" in r.stderr
    assert not out.exists()
    r = xft("batch", str(src), "-o", str(out), "--to", "stl", "--dry-run", "--strict")
    assert r.exit_code == 1 and "strict" in r.stderr
    r = xft("batch", str(src), "-o", str(out), "--to", "stl", "--strict")
    assert r.exit_code == 1 and "strict" in r.stderr
    assert not (out / "scene.stl").exists()


def test_a_plain_input_loses_nothing(tmp_path: Path) -> None:
    src = make_input("plain.obj", tmp_path / "in")
    for target in ("stl", "ply", "off", "glb", "usda"):
        r = xft("batch", str(src), "-o", str(tmp_path / target), "--to", target)
        assert r.exit_code == 0 and "warning" not in r.stderr, (target, r.stderr)
