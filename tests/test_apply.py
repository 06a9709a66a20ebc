"""``xft apply`` (xformtree.jobs.apply, xformtree_cli.commands.apply).

Expected values are computed here: the scenes' world matrices by hand (rotation matrices
written out below, products in numpy) and checked against the scene first, the source
meshes' vertices read with trimesh (or pxr), and the written files read back with trimesh
(mesh formats) or pxr (USD, with UsdGeom.XformCache as the oracle for prim transforms) —
never with xformtree's own readers. Triangles are compared as sets (corners sorted within a
triangle, triangles sorted), so the comparison holds whatever vertex order a format keeps;
the winding is checked separately, by the signed volume of closed meshes.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from hand import rx, ry, rz, sc, tr
from xformtree_cli.commands.apply import apply as apply_command
from xformtree_cli.main import XformtreeGroup

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"
FORMATS = ["glb", "gltf", "obj", "ply", "stl", "off", "usda", "usdc", "usd"]
USD = {"usda", "usdc", "usd"}
HAS_USD_SCENES = importlib.util.find_spec("xformtree.io.usd.read") is not None
needs_usd_scenes = pytest.mark.skipif(not HAS_USD_SCENES, reason="USD scene reader not built yet")

# The command under test inside the real root group (its error handler and exit codes), so
# the tests run whether or not main.py's COMMANDS lists it yet.
XFT = XformtreeGroup(name="xft", commands={"apply": apply_command})


def xft(*args: str):
    return CliRunner().invoke(XFT, ["apply", *map(str, args)], catch_exceptions=False)


# --- hand-written transforms (column vectors, degrees) -------------------------------------


# --- the scene -----------------------------------------------------------------------------

SCENE = """\
xformtree: 1
frames:
  - name: a
    translate: [1, 2, 3]
    rotate: [0, 0, 90]
    mesh: meshes/box.ply
    children:
      - name: b                  # a mirror: det = -1
        translate: [0, 1, 0]
        scale: [-1, 1, 1]
        mesh: meshes/box.obj
        children:
          - name: c              # non-uniform scale under the mirror
            translate: [2, 0, 0]
            rotate: [90, 0, 0]
            scale: [1, 2, 0.5]
            mesh: meshes/ico.stl
  - name: d
    ops:
      - translate: [0, 0, -4]
      - rotate_y: 30
    mesh: meshes/ico.glb
  - name: e                      # no mesh
    translate: [5, 0, 0]
  - name: f                      # animated: x from 0 to 10 over times 0..10
    keyframes:
      - {time: 0, translate: [0, 0, 0]}
      - {time: 10, translate: [10, 0, 0]}
    mesh: meshes/ico.stl
"""

MESHES = {
    "/a": "box.ply",
    "/a/b": "box.obj",
    "/a/b/c": "ico.stl",
    "/d": "ico.glb",
    "/f": "ico.stl",
}


def hand_worlds(time: float | None = None) -> dict[str, np.ndarray]:
    """World matrices of SCENE, by hand: TRS is T·R·S, ops are their product in order."""
    w_a = tr(1, 2, 3) @ rz(90)
    w_b = w_a @ tr(0, 1, 0) @ sc(-1, 1, 1)
    w_c = w_b @ tr(2, 0, 0) @ rx(90) @ sc(1, 2, 0.5)
    t = 0.0 if time is None else min(max(time, 0.0), 10.0)
    return {
        "/a": w_a,
        "/a/b": w_b,
        "/a/b/c": w_c,
        "/d": tr(0, 0, -4) @ ry(30),
        "/e": tr(5, 0, 0),
        "/f": tr(t, 0, 0),
    }


def write_meshes(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    box.apply_translation((0.7, 0.2, -0.4))  # off-centre, so a mirror moves it
    ico = trimesh.creation.icosphere(subdivisions=1, radius=0.8)
    ico.apply_translation((0.3, -0.5, 0.1))
    box.export(folder / "box.ply")
    box.export(folder / "box.obj")
    ico.export(folder / "ico.stl")
    ico.export(folder / "ico.glb")


@pytest.fixture
def scene_file(tmp_path: Path) -> Path:
    write_meshes(tmp_path / "meshes")
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE)
    return path


def source_tris(scene_file: Path, frame: str) -> np.ndarray:
    """(F, 3, 3) triangles of a frame's source mesh, read with trimesh."""
    mesh = trimesh.load(scene_file.parent / "meshes" / MESHES[frame], force="mesh", process=False)
    return np.asarray(mesh.vertices)[np.asarray(mesh.faces)]


def moved(m: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """M · [v, 1] for every corner, plain numpy."""
    h = np.concatenate([tris, np.ones(tris.shape[:-1] + (1,))], axis=-1)
    return (h @ m.T)[..., :3]


# --- reading outputs back ------------------------------------------------------------------


def usd_tris(path: Path) -> dict[str, np.ndarray]:
    """Every Mesh prim's triangles in world space (XformCache), read with pxr."""
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    out = {}
    for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        if not prim.IsA(UsdGeom.Mesh):
            continue
        mesh = UsdGeom.Mesh(prim)
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
        assert (counts == 3).all()
        idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
        points = np.asarray(mesh.GetPointsAttr().Get(), dtype=np.float64)
        world = np.array(cache.GetLocalToWorldTransform(prim)).T  # USD's rows -> ours
        out[str(prim.GetPath())] = moved(world, points[idx])
    return out


def read_tris(path: Path) -> np.ndarray:
    """All triangles of a written file, in the file's world space."""
    ext = path.suffix.lstrip(".")
    if ext in USD:
        return np.concatenate(list(usd_tris(path).values()))
    mesh = trimesh.load(path, force="mesh", process=False)
    return np.asarray(mesh.vertices)[np.asarray(mesh.faces)]


_DIR3 = np.array([0.5773, 0.3141, 0.7543])
_DIR9 = np.random.default_rng(7).normal(size=9)


def canonical(tris: np.ndarray) -> np.ndarray:
    """Triangles as a set: corners sorted within each (by a generic projection; the winding
    is dropped), then triangles sorted."""
    tris = np.asarray(tris, dtype=np.float64)
    order = np.argsort(tris @ _DIR3, axis=1)
    t = np.take_along_axis(tris, order[..., None], axis=1)
    return t[np.argsort(t.reshape(len(t), 9) @ _DIR9)]


def assert_same_tris(got: np.ndarray, want: np.ndarray, msg: str = "") -> None:
    assert got.shape == want.shape, msg
    np.testing.assert_allclose(canonical(got), canonical(want), atol=2e-5, err_msg=msg)


def signed_volume(tris: np.ndarray) -> float:
    """Divergence theorem: sum of v0 · (v1 × v2) / 6 over counter-clockwise triangles."""
    return float(np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2])).sum() / 6)


def no_temporaries(folder: Path) -> bool:
    return not [p for p in folder.rglob("*") if ".xft-tmp" in p.name]


# --- the fixture itself --------------------------------------------------------------------


def test_hand_worlds_are_the_scenes(scene_file):
    import xformtree

    scene = xformtree.load(scene_file)
    for time in (None, 2.5):
        want = hand_worlds(time)
        for path, m in want.items():
            np.testing.assert_allclose(scene.world_of(path, time), m, atol=1e-12, err_msg=path)
    assert np.linalg.det(hand_worlds()["/a/b"][:3, :3]) < 0  # the mirror is there


# --- folder layout -------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", FORMATS)
def test_folder_every_format_bakes_world_matrices(scene_file, tmp_path, fmt):
    out = tmp_path / "out"
    res = xft(scene_file, "-o", out, "--to", fmt)
    assert res.exit_code == 0, res.output
    worlds = hand_worlds()
    written = sorted(p.relative_to(out).as_posix() for p in out.rglob(f"*.{fmt}"))
    assert written == sorted(f"{p.lstrip('/')}.{fmt}" for p in MESHES)
    for frame in MESHES:
        got = read_tris(out / f"{frame.lstrip('/')}.{fmt}")
        want = moved(worlds[frame], source_tris(scene_file, frame))
        assert_same_tris(got, want, f"{fmt} {frame}")
    assert no_temporaries(out)


def test_folder_default_format_is_each_meshs_own(scene_file, tmp_path):
    out = tmp_path / "out"
    assert xft(scene_file, "-o", out).exit_code == 0
    for frame, name in MESHES.items():
        assert (out / f"{frame.lstrip('/')}{Path(name).suffix}").is_file(), frame


def test_spec_path_layout(tmp_path):
    """docs/reference.md: /base/shoulder -> DIR/base/shoulder.glb."""
    out = tmp_path / "out"
    res = xft(SAMPLES / "robot_arm.yaml", "-o", out, "--to", "glb")
    assert res.exit_code == 0, res.output
    assert (out / "base" / "shoulder.glb").is_file()
    assert (out / "base.glb").is_file()
    assert (out / "base" / "shoulder" / "elbow" / "gripper.glb").is_file()


@pytest.mark.parametrize("fmt", ["glb", "stl", "usda"])
def test_mirrored_frame_keeps_outward_normals(scene_file, tmp_path, fmt):
    """/a/b and /a/b/c have det < 0: the closed meshes keep a positive signed volume (and
    |det| times the source's), so their faces still wind counter-clockwise from outside."""
    out = tmp_path / "out"
    assert xft(scene_file, "-o", out, "--to", fmt).exit_code == 0
    worlds = hand_worlds()
    for frame in ("/a/b", "/a/b/c", "/a"):
        src = source_tris(scene_file, frame)
        assert signed_volume(src) > 0
        got = read_tris(out / f"{frame.lstrip('/')}.{fmt}")
        det = abs(np.linalg.det(worlds[frame][:3, :3]))
        assert signed_volume(got) > 0, frame
        assert signed_volume(got) == pytest.approx(det * signed_volume(src), rel=1e-5), frame


def test_mirrored_normals_point_outward(scene_file, tmp_path):
    """Normals read back with trimesh (face normals from the winding) point away from the
    mirrored box's centre on every face."""
    out = tmp_path / "out"
    assert xft(scene_file, "-o", out, "--to", "ply").exit_code == 0
    mesh = trimesh.load(out / "a" / "b.ply", force="mesh", process=False)
    tris = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    centre = np.asarray(mesh.vertices).mean(axis=0)
    outward = np.einsum("ij,ij->i", normals, tris.mean(axis=1) - centre)
    assert (outward > 0).all()


def test_frame_option_expresses_meshes_in_that_frame(scene_file, tmp_path):
    out = tmp_path / "out"
    assert xft(scene_file, "-o", out, "--to", "ply", "--frame", "/a/b").exit_code == 0
    worlds = hand_worlds()
    inv_b = np.linalg.inv(worlds["/a/b"])
    for frame in MESHES:
        got = read_tris(out / f"{frame.lstrip('/')}.ply")
        want = moved(inv_b @ worlds[frame], source_tris(scene_file, frame))
        assert_same_tris(got, want, frame)
    # the frame itself: its mesh as authored (identity)
    assert_same_tris(read_tris(out / "a" / "b.ply"), source_tris(scene_file, "/a/b"))


def test_time_samples_keyframes(scene_file, tmp_path):
    for time, x in ((None, 0.0), ("2.5", 2.5), ("99", 10.0)):
        out = tmp_path / f"out{time}"
        args = ["-o", out, "--to", "ply"] + ([] if time is None else ["--time", time])
        assert xft(scene_file, *args).exit_code == 0
        want = moved(tr(x, 0, 0), source_tris(scene_file, "/f"))
        assert_same_tris(read_tris(out / "f.ply"), want, f"time={time}")


def test_several_meshes_in_one_source_file(tmp_path):
    """An OBJ with two objects: both baked into the frame's file (glb keeps them apart,
    named below the frame's path)."""
    (tmp_path / "two.obj").write_text(
        "o left\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no right\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf 4 5 6\n"
    )
    (tmp_path / "s.yaml").write_text(
        "frames:\n  - {name: g, translate: [0, 0, 7], mesh: two.obj}\n"
    )
    out = tmp_path / "out"
    assert xft(tmp_path / "s.yaml", "-o", out, "--to", "glb").exit_code == 0
    loaded = trimesh.load(out / "g.glb", force="scene")
    assert sorted(loaded.geometry) == ["g/left", "g/right"]
    want = np.array([[[0, 0, 7], [1, 0, 7], [0, 1, 7]], [[5, 0, 7], [6, 0, 7], [5, 1, 7]]])
    assert_same_tris(read_tris(out / "g.glb"), want.astype(float))


def test_instances_share_a_mesh_file(tmp_path):
    """The car sample: every wheel instance gets its own baked file."""
    out = tmp_path / "out"
    res = xft(SAMPLES / "car.yaml", "-o", out, "--to", "stl")
    assert res.exit_code == 0, res.output
    import xformtree

    scene = xformtree.load(SAMPLES / "car.yaml")
    frames = [f for f in scene.frames if f.mesh is not None]
    assert {p.relative_to(out).as_posix() for p in out.rglob("*.stl")} == {
        f"{f.path.lstrip('/')}.stl" for f in frames
    }
    for f in frames:
        src = trimesh.load(f.mesh.file, force="mesh", process=False)
        want = moved(scene.world_of(f.path), np.asarray(src.vertices)[np.asarray(src.faces)])
        assert_same_tris(read_tris(out / f"{f.path.lstrip('/')}.stl"), want, f.path)


# --- merge ---------------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["glb", "obj", "ply", "usda"])
def test_merge_contains_every_mesh(scene_file, tmp_path, fmt):
    out = tmp_path / f"all.{fmt}"
    res = xft(scene_file, "-o", out, "--merge")
    assert res.exit_code == 0, res.output
    assert [p.name for p in tmp_path.glob("all.*") if p.suffix == f".{fmt}"] == [out.name]
    worlds = hand_worlds()
    want = np.concatenate([moved(worlds[f], source_tris(scene_file, f)) for f in MESHES])
    assert_same_tris(read_tris(out), want)


def test_merge_glb_keeps_one_node_per_mesh(scene_file, tmp_path):
    out = tmp_path / "all.glb"
    assert xft(scene_file, "-o", out, "--merge").exit_code == 0
    loaded = trimesh.load(out, force="scene")
    assert sorted(loaded.geometry) == sorted(p.lstrip("/") for p in MESHES)


def test_merge_into_a_folder_names_the_file_after_the_scene(scene_file, tmp_path):
    out = tmp_path / "out"
    res = xft(scene_file, "-o", f"{out}/", "--merge", "--to", "glb")
    assert res.exit_code == 0, res.output
    assert [p.name for p in out.iterdir()] == ["scene.glb"]


def test_merge_usd_keeps_gprims_leaves(scene_file, tmp_path):
    """Frames with children get their mesh as a child prim; leaves are the Mesh prim."""
    out = tmp_path / "all.usda"
    assert xft(scene_file, "-o", out, "--merge").exit_code == 0
    assert sorted(usd_tris(out)) == ["/a/b/c", "/a/b/mesh", "/a/mesh", "/d", "/f"]


def test_spec_example_apply_merge_glb(tmp_path, monkeypatch):
    """docs/reference.md: `xft apply samples/robot_arm.yaml -o out/ --merge --to glb`, in a scratch
    folder; the merged file holds the five links moved by their world matrices."""
    import xformtree

    scene = xformtree.load(SAMPLES / "robot_arm.yaml")
    monkeypatch.chdir(tmp_path)
    res = xft(SAMPLES / "robot_arm.yaml", "-o", "out/", "--merge", "--to", "glb")
    assert res.exit_code == 0, res.output
    (glb,) = (tmp_path / "out").rglob("*.glb")
    want = []
    for f in scene.frames:
        if f.mesh is not None:
            src = trimesh.load(f.mesh.file, force="mesh", process=False)
            want.append(moved(scene.world_of(f.path), np.asarray(src.vertices)[src.faces]))
    assert_same_tris(read_tris(glb), np.concatenate(want))


# --- keep hierarchy ------------------------------------------------------------------------


def xform_cache_worlds(path: Path, prim_paths, time=None) -> dict[str, np.ndarray]:
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else Usd.TimeCode(time))
    out = {}
    for p in prim_paths:
        prim = stage.GetPrimAtPath(p)
        assert prim.IsValid(), p
        out[p] = np.array(cache.GetLocalToWorldTransform(prim)).T
    return out


@pytest.mark.parametrize("fmt", sorted(USD))
def test_keep_hierarchy_xform_cache_equals_scene_worlds(scene_file, tmp_path, fmt):
    out = tmp_path / f"h.{fmt}"
    res = xft(scene_file, "-o", out, "--keep-hierarchy", "--time", "2.5")
    assert res.exit_code == 0, res.output
    worlds = hand_worlds(2.5)
    got = xform_cache_worlds(out, worlds)
    for path, m in worlds.items():
        np.testing.assert_allclose(got[path], m, atol=1e-12, err_msg=path)
    # meshes untouched: the source vertices, under their frames
    meshes = usd_tris(out)
    assert sorted(meshes) == ["/a/b/c", "/a/b/mesh", "/a/mesh", "/d", "/f"]
    for frame in MESHES:
        prim = frame if frame in meshes else f"{frame}/mesh"
        want = moved(worlds[frame], source_tris(scene_file, frame))
        assert_same_tris(meshes[prim], want, frame)
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(out))
    points = np.asarray(UsdGeom.Mesh(stage.GetPrimAtPath("/a/b/mesh")).GetPointsAttr().Get())
    src = trimesh.load(scene_file.parent / "meshes" / "box.obj", force="mesh", process=False)
    assert_same_tris(points[np.asarray(src.faces)], np.asarray(src.vertices)[src.faces])


def test_keep_hierarchy_in_a_frame(scene_file, tmp_path):
    out = tmp_path / "h.usda"
    assert xft(scene_file, "-o", out, "--keep-hierarchy", "--frame", "/d").exit_code == 0
    worlds = hand_worlds()
    inv_d = np.linalg.inv(worlds["/d"])
    got = xform_cache_worlds(out, worlds)
    for path, m in worlds.items():
        np.testing.assert_allclose(got[path], inv_d @ m, atol=1e-12, err_msg=path)


# --- USD scenes ----------------------------------------------------------------------------

USD_SCENE = """\
#usda 1.0
(
    metersPerUnit = 1
    upAxis = "Y"
)

def Xform "root"
{
    double3 xformOp:translate = (1, 2, 3)
    double3 xformOp:rotateXYZ = (10, 20, 30)
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]

    def Scope "group"
    {
        def Mesh "mirrored"
        {
            double3 xformOp:scale = (-1, 2, 1)
            uniform token[] xformOpOrder = ["xformOp:scale"]
            point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
            int[] faceVertexCounts = [3, 3, 3, 3]
            int[] faceVertexIndices = [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]
        }

        def Xform "reset"
        {
            double3 xformOp:translate.timeSamples = {0: (0, 0, 0), 10: (10, 0, 0)}
            uniform token[] xformOpOrder = ["!resetXformStack!", "xformOp:translate"]

            def Mesh "tet"
            {
                double3 xformOp:translate = (0, 5, 0)
                uniform token[] xformOpOrder = ["xformOp:translate"]
                point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
                int[] faceVertexCounts = [3, 3, 3, 3]
                int[] faceVertexIndices = [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]
            }
        }
    }
}
"""
USD_MESHES = ["/root/group/mirrored", "/root/group/reset/tet"]
USD_FRAMES = ["/root", "/root/group/mirrored", "/root/group/reset", "/root/group/reset/tet"]


def usd_source(path: Path, time: float | None) -> dict[str, np.ndarray]:
    """The oracle: each Mesh prim's triangles moved by the source stage's XformCache."""
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    cache = UsdGeom.XformCache(code)
    out = {}
    for p in USD_MESHES:
        prim = stage.GetPrimAtPath(p)
        mesh = UsdGeom.Mesh(prim)
        pts = np.asarray(mesh.GetPointsAttr().Get(code), dtype=np.float64)
        idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
        out[p] = moved(np.array(cache.GetLocalToWorldTransform(prim)).T, pts[idx])
    return out


@pytest.fixture
def usd_scene(tmp_path: Path) -> Path:
    path = tmp_path / "stage.usda"
    path.write_text(USD_SCENE)
    return path


@needs_usd_scenes
@pytest.mark.parametrize("time", [None, 4.0])
def test_usd_scene_folder_and_merge(usd_scene, tmp_path, time):
    want = usd_source(usd_scene, time)
    targs = [] if time is None else ["--time", str(time)]
    out = tmp_path / "out"
    res = xft(usd_scene, "-o", out, *targs)
    assert res.exit_code == 0, res.output
    for p in USD_MESHES:
        got = out / f"{p.lstrip('/')}.usda"  # the stage's own format by default
        assert_same_tris(read_tris(got), want[p], p)
        assert signed_volume(read_tris(got)) > 0, p
    merged = tmp_path / "all.ply"
    assert xft(usd_scene, "-o", merged, "--merge", *targs).exit_code == 0
    assert_same_tris(read_tris(merged), np.concatenate([want[p] for p in USD_MESHES]))


@needs_usd_scenes
def test_usd_scene_keep_hierarchy_matches_source_xform_cache(usd_scene, tmp_path):
    out = tmp_path / "h.usdc"
    res = xft(usd_scene, "-o", out, "--keep-hierarchy", "--time", "4")
    assert res.exit_code == 0, res.output
    want = xform_cache_worlds(usd_scene, USD_FRAMES, time=4.0)
    got = xform_cache_worlds(out, USD_FRAMES)
    for p in USD_FRAMES:
        np.testing.assert_allclose(got[p], want[p], atol=1e-12, err_msg=p)
    from pxr import Usd

    stage = Usd.Stage.Open(str(out))
    assert stage.GetPrimAtPath("/root/group").GetTypeName() == "Scope"
    assert_same_tris(
        np.concatenate(list(usd_tris(out).values())),
        np.concatenate(list(usd_source(usd_scene, 4.0).values())),
    )


@needs_usd_scenes
def test_robot_arm_usda_matches_yaml(tmp_path):
    """The committed USD twin of the robot arm gives the same merged triangles."""
    a, b = tmp_path / "a.ply", tmp_path / "b.ply"
    assert xft(SAMPLES / "robot_arm.yaml", "-o", a, "--merge").exit_code == 0
    assert xft(SAMPLES / "robot_arm.usda", "-o", b, "--merge").exit_code == 0
    assert_same_tris(read_tris(b), read_tris(a))


# --- rules: inputs, existing outputs, atomicity, errors ------------------------------------


def test_existing_outputs_refused_then_overwrite_or_skip(scene_file, tmp_path):
    out = tmp_path / "out"
    assert xft(scene_file, "-o", out, "--to", "ply").exit_code == 0
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*.ply")}
    res = xft(scene_file, "-o", out, "--to", "ply")
    assert res.exit_code == 1
    assert "output exists" in res.output and "--overwrite" in res.output
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*.ply")} == before
    (out / "d.ply").unlink()
    res = xft(scene_file, "-o", out, "--to", "ply", "--skip-existing")
    assert res.exit_code == 0, res.output
    assert (out / "d.ply").is_file()
    assert {p: p.stat().st_mtime_ns for p in before if p.name != "d.ply"} == {
        p: t for p, t in before.items() if p.name != "d.ply"
    }
    assert "kept 4 existing" in res.output
    res = xft(scene_file, "-o", out, "--to", "ply", "--overwrite")
    assert res.exit_code == 0
    assert all(p.stat().st_mtime_ns != t for p, t in before.items() if p.name != "d.ply")


def test_existing_merged_output_refused(scene_file, tmp_path):
    out = tmp_path / "all.glb"
    out.write_bytes(b"keep me")
    res = xft(scene_file, "-o", out, "--merge")
    assert res.exit_code == 1 and "output exists" in res.output
    assert out.read_bytes() == b"keep me"
    assert xft(scene_file, "-o", out, "--merge", "--skip-existing").exit_code == 0
    assert out.read_bytes() == b"keep me"
    assert xft(scene_file, "-o", out, "--merge", "--overwrite").exit_code == 0
    assert out.read_bytes()[:4] == b"glTF"


def test_inputs_never_overwritten(tmp_path):
    (tmp_path / "meshes").mkdir()
    trimesh.creation.box().export(tmp_path / "meshes" / "box.stl")
    original = (tmp_path / "meshes" / "box.stl").read_bytes()
    scene = tmp_path / "s.yaml"
    scene.write_text("frames:\n  - {name: box, translate: [1, 0, 0], mesh: meshes/box.stl}\n")
    for extra in ([], ["--overwrite"]):
        res = xft(scene, "-o", tmp_path / "meshes", "--to", "stl", *extra)
        assert res.exit_code == 1
        assert "never overwrites its inputs" in res.output
    assert (tmp_path / "meshes" / "box.stl").read_bytes() == original
    # the scene file itself, as a merged output
    res = xft(scene, "-o", tmp_path / "s.usda", "--merge", "--overwrite")
    assert res.exit_code == 0  # a different file: fine
    res = xft(tmp_path / "s.usda", "-o", tmp_path / "s.usda", "--merge", "--overwrite")
    assert res.exit_code == 1 and "never overwrites its inputs" in res.output


def test_missing_mesh_is_an_error_with_its_location(scene_file, tmp_path):
    (scene_file.parent / "meshes" / "ico.glb").unlink()
    out = tmp_path / "out"
    res = xft(scene_file, "-o", out, "--to", "ply")
    assert res.exit_code == 1
    line = SCENE.splitlines().index("    mesh: meshes/ico.glb") + 1
    assert f"scene.yaml:{line}:11:" in res.output
    assert "apply" in res.output and "xformtree: error:" in res.output
    assert not out.exists() or not list(out.rglob("*.ply"))


def test_scene_without_meshes_is_an_error(tmp_path):
    scene = tmp_path / "s.yaml"
    scene.write_text("frames:\n  - {name: a, translate: [1, 0, 0]}\n")
    res = xft(scene, "-o", tmp_path / "out")
    assert res.exit_code == 1 and "no mesh" in res.output


def test_singular_frame_fails_before_writing(scene_file, tmp_path):
    scene = scene_file.parent / "flat.yaml"
    scene.write_text(SCENE.replace("scale: [1, 2, 0.5]", "scale: [1, 0, 0.5]"))
    for args in (["-o", tmp_path / "out", "--to", "ply"], ["-o", tmp_path / "all.glb", "--merge"]):
        res = xft(scene, *args)
        assert res.exit_code == 1
        assert "singular" in res.output and "/a/b/c" in res.output
    assert not (tmp_path / "all.glb").exists()
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").rglob("*.*"))
    assert no_temporaries(tmp_path)


def test_unknown_frame_and_singular_frame_option(scene_file, tmp_path):
    res = xft(scene_file, "-o", tmp_path / "out", "--frame", "/nope")
    assert res.exit_code == 1 and "/nope" in res.output
    scene = scene_file.parent / "flat.yaml"
    scene.write_text(SCENE.replace("translate: [5, 0, 0]", "translate: [5, 0, 0]\n    scale: 0"))
    res = xft(scene, "-o", tmp_path / "out", "--frame", "/e")
    assert res.exit_code == 1 and "singular" in res.output


@pytest.mark.parametrize(
    "args, words",
    [
        (["-o", "x.glb"], "--merge"),
        (["-o", "x.obj", "--merge", "--to", "glb"], "disagrees"),
        (["-o", "x", "--merge"], "needs a format"),
        (["-o", "x.glb", "--keep-hierarchy"], "USD"),
        (["-o", "x", "--overwrite", "--skip-existing"], "exclude"),
        (["-o", "x", "--to", "fbx"], "fbx"),
    ],
)
def test_usage_errors_exit_2(scene_file, tmp_path, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    res = xft(scene_file, *args)
    assert res.exit_code == 2, res.output
    assert words in res.output
    assert not list(tmp_path.glob("x*"))


def test_output_folder_that_is_a_file(scene_file, tmp_path):
    (tmp_path / "out").write_text("a file")
    res = xft(scene_file, "-o", tmp_path / "out", "--to", "ply")
    assert res.exit_code == 1 and "not a folder" in res.output


def test_library_report(scene_file, tmp_path):
    from xformtree.jobs.apply import apply_scene

    report = apply_scene(scene_file, tmp_path / "all.usda", merge=True, time=1.0)
    assert report.mode == "merge" and len(report.written) == 1
    (out,) = report.outputs
    assert out.frames == list(MESHES) and out.meshes == 5 and out.format == "usda"
    total = sum(len(source_tris(scene_file, f)) for f in MESHES)
    assert out.faces == total
    report = apply_scene(scene_file, tmp_path / "dir", to="glb")
    assert [o.path for o in report.outputs] == [
        str(tmp_path / "dir" / f"{f.lstrip('/')}.glb") for f in MESHES
    ]


def test_real_process_data_on_no_stdout(scene_file, tmp_path):
    """In a real process (SIGPIPE, warnings routing): exit 0, stdout empty, the summary on
    stderr."""
    code = (
        "import sys; from xformtree_cli.main import XformtreeGroup;"
        "from xformtree_cli.commands.apply import apply;"
        "g = XformtreeGroup(name='xft', commands={'apply': apply});"
        f"g.main(['apply', {str(scene_file)!r}, '-o', {str(tmp_path / 'o')!r}, '--to', 'ply'])"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""
    assert "wrote 5 files" in proc.stderr


# --- real public stages (tests/data/usd, see SOURCES.md) -----------------------------------

REAL = ROOT / "tests" / "data" / "usd" / "real"
REAL_STAGES = [
    # 35 Mesh prims, most through instanceable prims (instance proxies), transform ops only
    ("PixarAnimationStudios/OpenUSD/pxr/usd/usdGeom/testenv/testUsdGeomBBoxCache/"
     "cubeSbdv_instanced.usda", None, False),
    # external and internal references, a pivot stack in a sublayer; 13 Mesh prims
    ("usd-wg/assets/test_assets/RelationshipEncapsulationTests/"
     "ReferencedAssembliesWithInternalReferencesTest.usda", None, False),
    # polygons (a triangle and two quads); at time 2 the scale sample is (-1, 1, 1): a mirror
    ("PixarAnimationStudios/OpenUSD/pxr/usdImaging/usdImagingGL/testenv/"
     "testUsdImagingGLHWFaceCulling/testHWFaceCulling.usda", 2.0, True),
    # a usdz package (written back as usdc), an animated orient
    ("usd-wg/assets/test_assets/USDZ/AnimatedTriangle/AnimatedTriangle.usdz", 0.5, False),
]  # fmt: skip


def usd_meshes(stage, time) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, bool]]:
    """Mesh prim path -> (points moved by XformCache, counts, indices, mirrored), with pxr."""
    from pxr import Usd, UsdGeom

    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    cache = UsdGeom.XformCache(code)
    out = {}
    for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        if not prim.IsA(UsdGeom.Mesh):
            continue
        mesh = UsdGeom.Mesh(prim)
        world = np.array(cache.GetLocalToWorldTransform(prim)).T
        points = np.asarray(mesh.GetPointsAttr().Get(code), dtype=np.float64)
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(code))
        indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(code))
        flip = np.linalg.det(world[:3, :3]) < 0
        flip ^= mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded
        out[str(prim.GetPath())] = (moved(world, points), counts, indices, bool(flip))
    return out


def reversed_faces(counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Each face's corners reversed, its first kept: a b c d -> a d c b (a loop, by hand)."""
    out, at = [], 0
    for n in counts.tolist():
        face = indices[at : at + n].tolist()
        out += face[:1] + face[1:][::-1]
        at += n
    return np.asarray(out)


@needs_usd_scenes
@pytest.mark.parametrize(
    "rel, time, mirrored", REAL_STAGES, ids=[Path(r[0]).stem for r in REAL_STAGES]
)
def test_real_stages_merge_and_keep_hierarchy(tmp_path, rel, time, mirrored):
    from pxr import Usd, UsdGeom

    src = Usd.Stage.Open(str(REAL / rel))
    want = usd_meshes(src, time)
    targs = [] if time is None else ["--time", str(time)]
    merged = tmp_path / "merged.usda"
    res = xft(REAL / rel, "-o", merged, "--merge", *targs)
    assert res.exit_code == 0, res.output
    got = usd_meshes(Usd.Stage.Open(str(merged)), None)
    assert sorted(got) == sorted(want)  # every Mesh prim, at its own path
    for path, (points, counts, indices, flip) in want.items():
        g_points, g_counts, g_indices, g_flip = got[path]
        assert not g_flip, path  # baked: identity transforms, right-handed
        np.testing.assert_allclose(g_points, points, atol=1e-5, err_msg=path)
        np.testing.assert_array_equal(g_counts, counts, err_msg=path)
        expect = reversed_faces(counts, indices) if flip else indices
        np.testing.assert_array_equal(g_indices, expect, err_msg=path)
    assert any(flip for *_, flip in want.values()) == mirrored  # the case is exercised

    hier = tmp_path / "hier.usdc"
    assert xft(REAL / rel, "-o", hier, "--keep-hierarchy", *targs).exit_code == 0
    out = Usd.Stage.Open(str(hier))
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    src_cache, out_cache = UsdGeom.XformCache(code), UsdGeom.XformCache()
    n = 0
    for prim in Usd.PrimRange(src.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        if not prim.IsA(UsdGeom.Xformable):
            continue
        o = out.GetPrimAtPath(prim.GetPath())
        assert o.IsValid(), prim.GetPath()
        np.testing.assert_allclose(
            np.array(out_cache.GetLocalToWorldTransform(o)),
            np.array(src_cache.GetLocalToWorldTransform(prim)),
            atol=1e-9,
            err_msg=str(prim.GetPath()),
        )
        n += 1
    assert n >= len(want)
    kept = usd_meshes(out, None)
    for path, (points, _, indices, _) in want.items():
        np.testing.assert_allclose(kept[path][0], points, atol=1e-5, err_msg=path)
        np.testing.assert_array_equal(kept[path][2], indices, err_msg=path)  # untouched


@needs_usd_scenes
def test_usdz_scene_default_format_is_usdc(tmp_path):
    """.usdz cannot be written: a usdz scene's meshes default to usdc, at their prim paths."""
    out = tmp_path / "out"
    res = xft(REAL / REAL_STAGES[3][0], "-o", out)
    assert res.exit_code == 0, res.output
    assert [p.relative_to(out).as_posix() for p in out.rglob("*.*")] == [
        "AnimatedTriangle/Geom/node_0.usdc"
    ]
