"""The scene contract: a reader registered here (a made-up ``.fake`` JSON format) fills
frames, ops, mesh sources and metadata, and every consumer (world, explain, check, apply,
convert to YAML, input_files) works on it unchanged. Also: path globs match in time linear
in the path length."""

from __future__ import annotations

import fnmatch
import functools
import json
import os
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import xformtree
from xformtree.errors import XformtreeError, XformtreeWarning
from xformtree.io.registry import register_reader
from xformtree.mesh.sources import FileMeshSource
from xformtree.scene.model import Frame, Scene
from xformtree.scene.sources import MeshSource
from xformtree.transform.ops import Op, ops_matrix

# --------------------------------------------------------------------------------------------
# a reader that exists only in this test


def load_fake(path: str | os.PathLike[str]) -> Scene:
    """``{"frames": [{"name", "parent", "translate", "rotate_z", "mesh"?}]}`` (depth-first,
    parents by index, degrees, mesh paths relative to the file)."""
    file = os.fspath(path)
    data = json.loads(Path(file).read_text())
    frames: list[Frame] = []
    paths: list[str] = []
    for e in data["frames"]:
        parent = int(e["parent"])
        paths.append(("" if parent < 0 else paths[parent]) + "/" + e["name"])
        ops = [Op("translate", tuple(e["translate"])), Op("rotate_z", float(e["rotate_z"]))]
        mesh = FileMeshSource(Path(file).parent / e["mesh"]) if "mesh" in e else None
        frames.append(Frame(paths[-1], e["name"], parent, ops, mesh=mesh, form="ops"))
    local = np.stack([ops_matrix(f.ops) for f in frames])
    return Scene(frames, local, up_axis="Z", source=file, time_note="no time (static)")


register_reader("fake", (".fake",), f"{__name__}:load_fake")


def rz(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    return m


def tr(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


TRI = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])


@pytest.fixture
def fake(tmp_path: Path) -> Path:
    obj = "".join(f"v {x} {y} {z}\n" for x, y, z in TRI) + "f 1 2 3\n"
    (tmp_path / "tri.obj").write_text(obj)
    doc = {
        "frames": [
            {"name": "arm", "parent": -1, "translate": [1, 2, 3], "rotate_z": 90},
            {"name": "hand", "parent": 0, "translate": [0, 1, 0], "rotate_z": 0, "mesh": "tri.obj"},
        ]
    }
    path = tmp_path / "robot.fake"
    path.write_text(json.dumps(doc))
    return path


# world matrices written out by hand: W_arm = T(1,2,3)·Rz(90), W_hand = W_arm·T(0,1,0)
W_ARM = tr(1, 2, 3) @ rz(90)
W_HAND = W_ARM @ tr(0, 1, 0)


def test_fake_reader_world_and_metadata(fake: Path) -> None:
    scene = xformtree.load(fake)
    assert scene.format == "fake"  # filled by the registry from the registration
    assert scene.up_axis == "Z" and scene.time_note == "no time (static)"
    np.testing.assert_allclose(scene.world_of("/arm/hand"), W_HAND, atol=1e-12)
    # W_hand maps (0, 0, 0) to (1, 2, 3) + Rz(90)·(0, 1, 0) = (0, 2, 3)
    np.testing.assert_allclose(scene.world_of("/arm/hand")[:3, 3], [0, 2, 3], atol=1e-12)
    assert isinstance(scene.frames[1].mesh, MeshSource)
    assert scene.input_files() == [str(fake), str(fake.parent / "tri.obj")]


def test_fake_reader_world_and_explain_cli(fake: Path) -> None:
    from xformtree_cli.main import main

    r = CliRunner().invoke(main, ["world", str(fake), "--format", "json"])
    assert r.exit_code == 0, r.output
    got = {f["path"]: np.array(f["matrix"]) for f in json.loads(r.output)["frames"]}
    np.testing.assert_allclose(got["/arm/hand"], W_HAND, atol=1e-9)
    r = CliRunner().invoke(main, ["explain", str(fake), "/arm/hand"])
    assert r.exit_code == 0, r.output
    assert "rotate_z 90°" in r.output and "mesh " + str(fake.parent / "tri.obj") in r.output
    r = CliRunner().invoke(main, ["tree", str(fake)])
    assert r.exit_code == 0 and "mesh " + str(fake.parent / "tri.obj") in r.output


def test_fake_reader_check(fake: Path, tmp_path: Path) -> None:
    from xformtree.scene.check import check_scene

    assert [f for f in check_scene(fake) if f.severity == "error"] == []
    (tmp_path / "tri.obj").unlink()  # the reader reports nothing: check asks the source
    errors = [f for f in check_scene(fake) if f.severity == "error"]
    assert [(f.code, f.frame) for f in errors] == [("missing-mesh", "/arm/hand")]
    assert "tri.obj" in errors[0].message


def test_fake_reader_apply_bakes_the_world_matrix(fake: Path, tmp_path: Path) -> None:
    import trimesh

    from xformtree.jobs.apply import apply_scene

    report = apply_scene(fake, tmp_path / "out", to="ply")
    assert [o.path for o in report.written] == [str(tmp_path / "out" / "arm" / "hand.ply")]
    got = trimesh.load(report.written[0].path, force="mesh", process=False)
    want = TRI @ W_HAND[:3, :3].T + W_HAND[:3, 3]
    np.testing.assert_allclose(np.asarray(got.vertices), want, atol=1e-6)
    with pytest.raises(XformtreeError, match="never overwrites its inputs"):
        apply_scene(fake, tmp_path / "tri.obj", merge=True, overwrite=True)


def test_fake_reader_converts_to_yaml(fake: Path, tmp_path: Path) -> None:
    from xformtree.jobs.convert import convert

    out = tmp_path / "robot.yaml"
    convert(fake, out)
    back = xformtree.load(out)
    assert back.paths() == ["/arm", "/arm/hand"] and back.up_axis == "Z"
    np.testing.assert_allclose(back.world(), np.stack([W_ARM, W_HAND]), atol=1e-12)
    assert os.path.samefile(back.frames[1].mesh.file, tmp_path / "tri.obj")
    usd = pytest.importorskip("pxr")  # convert to USD: the fake format is not USD
    assert usd is not None
    from pxr import Usd, UsdGeom

    convert(fake, tmp_path / "robot.usda")
    stage = Usd.Stage.Open(str(tmp_path / "robot.usda"))
    cache = UsdGeom.XformCache()
    w = np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath("/arm/hand"))).T
    np.testing.assert_allclose(w, W_HAND, atol=1e-12)


# --------------------------------------------------------------------------------------------
# globs


def _reference_match(pattern: str, path: str) -> bool:
    """Glob semantics by recursion over segments, fnmatch per segment (small cases only)."""
    pat = [s for s in pattern.strip("/").split("/") if s]
    segs = [s for s in path.strip("/").split("/") if s]

    @functools.cache
    def go(i: int, j: int) -> bool:
        if i == len(pat):
            return j == len(segs)
        if pat[i] == "**":
            return any(go(i + 1, k) for k in range(j, len(segs) + 1))
        return j < len(segs) and fnmatch.fnmatchcase(segs[j], pat[i]) and go(i + 1, j + 1)

    return go(0, 0)


def _chain_and_tree() -> Scene:
    paths = ["/a", "/a/b", "/a/b/a", "/a/b/a/c", "/a/x", "/a/x/bb", "/b", "/b/a", "/b/a/b"]
    parents = [-1, 0, 1, 2, 0, 4, -1, 6, 7]
    return Scene.from_arrays(paths, parents, np.tile(np.eye(4), (len(paths), 1, 1)))


@pytest.mark.parametrize(
    "pattern",
    ["/**", "/**/b", "**/a/**", "/a/**/a/**", "/**/**/b/**/**", "/*/b*", "/?/[bx]*/**",
     "/**/[!a]", "**/*/*/*", "/a/**/*/c", "/**/**/**/**"],
)  # fmt: skip
def test_globs_match_as_the_reference(pattern: str) -> None:
    s = _chain_and_tree()
    want = [i for i, p in enumerate(s.paths()) if _reference_match(pattern, p)]
    try:
        got = s.select(pattern).tolist()
    except XformtreeError:
        got = []
    assert got == want, pattern


def test_many_double_stars_on_a_deep_chain_are_fast() -> None:
    depth = 40
    paths = ["/" + "/".join(["n"] * (k + 1)) for k in range(depth)]
    s = Scene.from_arrays(paths, np.arange(depth) - 1, np.tile(np.eye(4), (depth, 1, 1)))
    pattern = "/**/n/**/n/**/n/**/n/**/n/**/x"  # six ** and no match: every split tried
    t0 = time.perf_counter()
    with pytest.raises(XformtreeError, match="no frame matches"):
        s.select(pattern)
    hits = s.select("/**/n/**/n/**/n/**/n/**/n/**").tolist()
    elapsed = time.perf_counter() - t0
    assert elapsed < 0.5, f"{elapsed:.3f} s"
    assert hits == [
        i for i, p in enumerate(paths) if _reference_match("/**/n/**/n/**/n/**/n/**/n/**", p)
    ]
    assert hits == list(range(4, depth))  # five n segments at least


# --------------------------------------------------------------------------------------------
# the USD reader fills the same contract


def test_usd_scene_fills_the_contract(tmp_path: Path) -> None:
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom

    sub = """#usda 1.0

def Xform "extra"
{
    double3 xformOp:translate = (0, 0, 5)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
"""
    root = """#usda 1.0
(
    subLayers = [@./sub.usda@]
    timeCodesPerSecond = 30
    upAxis = "Z"
    metersPerUnit = 1
)

def Xform "arm"
{
    double3 xformOp:translate.timeSamples = {0: (1, 0, 0), 10: (3, 0, 0)}
    uniform token[] xformOpOrder = ["xformOp:translate"]

    def Mesh "tri"
    {
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 2, 0)]
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        double3 xformOp:translate = (0, 1, 0)
        uniform token[] xformOpOrder = ["!resetXformStack!", "xformOp:translate"]
    }
}
"""
    (tmp_path / "sub.usda").write_text(sub)
    (tmp_path / "root.usda").write_text(root)
    scene = xformtree.load(tmp_path / "root.usda")
    assert scene.format == "usd" and scene.up_axis == "Z"
    assert scene.time_unit == "time codes" and scene.time_codes_per_second == 30.0
    assert "30 per second" in scene.time_note
    inputs = {os.path.realpath(p) for p in scene.input_files()}
    assert inputs == {str((tmp_path / n).resolve()) for n in ("root.usda", "sub.usda")}
    tri = scene.frames[scene.index("/arm/tri")]
    src = tri.mesh
    assert isinstance(src, MeshSource)
    assert (src.label, src.file, src.exists()) == ("prim /arm/tri", None, True)
    (mesh,) = src.load()
    np.testing.assert_allclose(mesh.vertices, TRI)  # the prim's own space, as authored
    assert [op.resets for op in tri.ops] == [True, False]
    assert [op.contributes for op in tri.ops] == [False, True]
    arm = scene.frames[scene.index("/arm")]
    assert [op.contributes for op in arm.ops] == [False]  # no value at the default time
    assert arm.animated and not tri.animated
    with pytest.warns(XformtreeWarning, match="only time samples"):
        track = arm.keyframes()
    assert track is not None
    np.testing.assert_allclose(track.times, [0, 10])
    np.testing.assert_allclose(track.translate, [[1, 0, 0], [3, 0, 0]])
    # worlds at time 5 from the contract equal USD's own composition
    stage = Usd.Stage.Open(str(tmp_path / "root.usda"))
    cache = UsdGeom.XformCache(5.0)
    for path in ("/arm", "/arm/tri"):
        want = np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(path))).T
        np.testing.assert_allclose(scene.world_of(path, 5.0), want, atol=1e-12)
    np.testing.assert_allclose(scene.world_of("/arm", 5.0)[:3, 3], [2, 0, 0])  # halfway
