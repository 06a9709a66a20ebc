"""Mesh I/O (xformtree.mesh.formats) and atomic writes (xformtree.io.atomic).

Every format: a baked mesh is written, read back, and its triangle corners compared with
``M @ [v, 1]`` computed here with numpy (float32 formats to float32 precision); UVs,
colours and normals survive where the format keeps them. USD files are also read with pxr
directly (points, counts, UsdGeom.XformCache) as the independent reference, and the real
public assets in tests/data are cross-checked against trimesh's own scene
flattening.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

from xformtree.errors import XformtreeError
from xformtree.io import atomic, temporaries
from xformtree.mesh.bake import bake
from xformtree.mesh.formats import (
    FORMATS,
    Asset,
    Mesh,
    fan_triangulate,
    format_of,
    merge_meshes,
    read_mesh_file,
    write_mesh_file,
)

ROOT = Path(__file__).resolve().parents[1]
# Real public files, copied into tests/data with their attribution (SOURCES.md there).
REAL_MESHES = ROOT / "tests" / "data" / "meshes" / "real"
REAL_USD = ROOT / "tests" / "data" / "usd" / "real"

WRITABLE = [name for name, f in FORMATS.items() if f.write is not None]
#: formats that store float32 positions (the rest: obj 8 digits, off 17)
TOL = {"glb": 1e-5, "gltf": 1e-5, "ply": 1e-5, "stl": 1e-5, "usda": 1e-5, "usdc": 1e-5}
TOL.update({"usd": 1e-5, "obj": 1e-7, "off": 1e-12})
KEEPS_UV = {"glb", "gltf", "obj", "ply", "usda", "usdc", "usd"}
KEEPS_COLOR = {"glb", "gltf", "obj", "ply", "usda", "usdc", "usd"}
KEEPS_NORMALS = {"glb", "gltf", "obj", "ply", "usda", "usdc", "usd"}


def homogeneous(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    h = np.concatenate([v, np.ones((len(v), 1))], axis=1)
    return (m @ h.T).T[:, :3]


def sphere(uv: bool = False, colors: bool = False) -> Mesh:
    tm = trimesh.creation.icosphere(1, radius=3.0)
    rng = np.random.default_rng(0)
    n = len(tm.vertices)
    mesh = Mesh(
        "ball",
        np.array(tm.vertices, dtype=np.float64),
        np.full(len(tm.faces), 3, dtype=np.int64),
        np.array(tm.faces, dtype=np.int64).reshape(-1),
        normals=np.array(tm.vertex_normals, dtype=np.float64),
    )
    if uv:
        mesh.uvs = rng.random((n, 2))
    if colors:  # exact in 8 bits
        mesh.colors = np.concatenate([np.round(rng.random((n, 3)) * 255) / 255, np.ones((n, 1))], 1)
    return mesh


M = np.array([[2.0, 0.3, 0.0, 1.0], [0.0, -3.0, 0.0, 2.0], [0.1, 0.0, 1.5, 3.0], [0, 0, 0, 1]])
assert np.linalg.det(M[:3, :3]) < 0  # a mirror: every triangle a b c is written a c b
FLIP = [0, 2, 1]


def corners(mesh: Mesh, attr: str = "vertices") -> np.ndarray:
    """Per-triangle corner values (T, 3, k) of an attribute (vertices or a vertex attr)."""
    tri = mesh.triangles()
    if attr == "vertices":
        return mesh.vertices[tri]
    data = getattr(mesh, attr)
    interp = getattr(mesh, f"{attr}_interp")
    if interp == "vertex":
        return data[tri]
    assert interp == "faceVarying"
    c, _ = fan_triangulate(mesh.face_counts)
    return data[c]


@pytest.mark.parametrize("fmt", WRITABLE)
def test_baked_vertices_survive_every_format(tmp_path, fmt):
    src = sphere()
    expected = homogeneous(M, src.vertices)[src.triangles()[:, FLIP]]
    path = tmp_path / f"ball.{fmt}"
    write_mesh_file(Asset([bake(src, M)]), path)
    back = read_mesh_file(path)
    assert len(back.meshes) == 1
    got = corners(back.meshes[0])
    assert got.shape == expected.shape
    np.testing.assert_allclose(got, expected, atol=TOL[fmt] * np.abs(expected).max())
    # the mirror (det < 0) kept the volume positive through the file
    tm = trimesh.Trimesh(back.meshes[0].vertices, back.meshes[0].triangles(), process=False)
    assert tm.volume > 0


@pytest.mark.parametrize("fmt", sorted(KEEPS_UV))
def test_uvs_and_normals_survive(tmp_path, fmt):
    src = sphere(uv=True)
    baked = bake(src, M)
    path = tmp_path / f"ball.{fmt}"
    write_mesh_file(Asset([baked]), path)
    mesh = read_mesh_file(path).meshes[0]
    assert mesh.uvs is not None
    np.testing.assert_allclose(corners(mesh, "uvs"), src.uvs[src.triangles()[:, FLIP]], atol=1e-6)
    assert mesh.normals is not None
    a_inv_t = np.linalg.inv(M[:3, :3]).T
    want = (a_inv_t @ src.normals.T).T
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    np.testing.assert_allclose(corners(mesh, "normals"), want[src.triangles()[:, FLIP]], atol=1e-6)


@pytest.mark.parametrize("fmt", sorted(KEEPS_COLOR))
def test_vertex_colors_survive(tmp_path, fmt):
    src = sphere(colors=True)
    baked = bake(src, M)
    path = tmp_path / f"ball.{fmt}"
    write_mesh_file(Asset([baked]), path)
    mesh = read_mesh_file(path).meshes[0]
    assert mesh.colors is not None
    np.testing.assert_allclose(
        corners(mesh, "colors"), src.colors[src.triangles()[:, FLIP]], atol=1e-6
    )


@pytest.mark.parametrize("fmt", ["glb", "gltf", "obj", "usda", "usdc"])
def test_several_meshes_keep_their_names(tmp_path, fmt):
    a = sphere()
    b = sphere().replace(name="other", vertices=a.vertices + [10.0, 0, 0])
    path = tmp_path / f"two.{fmt}"
    write_mesh_file(Asset([a, b]), path)
    back = {m.name.rsplit("/", 1)[-1]: m for m in read_mesh_file(path).meshes}
    assert set(back) == {"ball", "other"}
    tol = TOL[fmt] * 20
    np.testing.assert_allclose(corners(back["other"]), b.vertices[b.triangles()], atol=tol)


@pytest.mark.parametrize("fmt", ["ply", "stl", "off"])
def test_single_mesh_formats_merge(tmp_path, fmt):
    a = sphere()
    b = sphere().replace(name="other", vertices=a.vertices + [10.0, 0, 0])
    path = tmp_path / f"two.{fmt}"
    write_mesh_file(Asset([a, b]), path)
    (mesh,) = read_mesh_file(path).meshes
    assert mesh.n_faces == a.n_faces + b.n_faces
    want = np.concatenate([a.vertices[a.triangles()], b.vertices[b.triangles()]])
    np.testing.assert_allclose(corners(mesh), want, atol=TOL[fmt] * 20)


def quad_cube() -> Mesh:
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=np.float64)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    uv = (
        np.tile([[0, 0], [1, 0], [1, 1], [0, 1]], (6, 1)).astype(np.float64)
        + np.repeat(np.arange(6.0), 4)[:, None]
    )
    return Mesh(
        "/World/cube",
        v,
        np.full(6, 4),
        np.array(quads).reshape(-1),
        uvs=uv,
        uvs_interp="faceVarying",
        groups={"top": np.array([3]), "rest": np.array([0, 1, 2, 4, 5])},
    )


@pytest.mark.parametrize("fmt", ["usda", "usdc"])
def test_usd_keeps_polygons_face_groups_and_face_varying_uvs(tmp_path, fmt):
    from pxr import Usd, UsdGeom

    cube = quad_cube()
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    path = tmp_path / f"cube.{fmt}"
    write_mesh_file(Asset([bake(cube, mirror)], up_axis="Z", meters_per_unit=0.01), path)
    # read with pxr directly: the independent reference
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(stage) == "Z"
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)
    geom = UsdGeom.Mesh(stage.GetPrimAtPath("/World/cube"))
    assert list(geom.GetFaceVertexCountsAttr().Get()) == [4] * 6
    idx = np.array(geom.GetFaceVertexIndicesAttr().Get()).reshape(6, 4)
    # winding reversed with the first corner kept: a b c d -> a d c b
    np.testing.assert_array_equal(idx, np.array(cube.face_indices).reshape(6, 4)[:, [0, 3, 2, 1]])
    pts = np.array(geom.GetPointsAttr().Get())
    np.testing.assert_allclose(pts, cube.vertices * [-1, 1, 1])
    st = UsdGeom.PrimvarsAPI(geom.GetPrim()).GetPrimvar("st")
    assert st.GetInterpolation() == "faceVarying"
    uv = np.array(st.ComputeFlattened()).reshape(6, 4, 2)
    np.testing.assert_allclose(uv, cube.uvs.reshape(6, 4, 2)[:, [0, 3, 2, 1]])
    subsets = {s.GetPrim().GetName(): list(s.GetIndicesAttr().Get()) for s in
               UsdGeom.Subset.GetAllGeomSubsets(geom)}  # fmt: skip
    assert subsets == {"top": [3], "rest": [0, 1, 2, 4, 5]}
    # and our reader gives the same back
    (mesh,) = read_mesh_file(path).meshes
    np.testing.assert_array_equal(mesh.face_counts, [4] * 6)
    assert set(mesh.groups) == {"top", "rest"}
    extent = np.array(geom.GetExtentAttr().Get())
    np.testing.assert_allclose(extent, [[-1, 0, 0], [0, 1, 1]])


def test_usd_reader_bakes_world_transforms(tmp_path):
    from pxr import Gf, Usd, UsdGeom

    path = tmp_path / "xf.usda"
    stage = Usd.Stage.CreateNew(str(path))
    root = UsdGeom.Xform.Define(stage, "/root")
    root.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    root.AddRotateYOp().Set(90.0)
    geom = UsdGeom.Mesh.Define(stage, "/root/tri")
    geom.AddScaleOp().Set(Gf.Vec3f(2, 1, 1))
    geom.CreatePointsAttr([(1, 0, 0), (0, 1, 0), (0, 0, 1)])
    geom.CreateFaceVertexCountsAttr([3])
    geom.CreateFaceVertexIndicesAttr([0, 1, 2])
    stage.Save()
    (mesh,) = read_mesh_file(path).meshes
    # by hand: v' = T(1,2,3) · Ry(90) · S(2,1,1) · v, Ry(90): x -> -z, z -> x
    want = np.array([[1 + 0, 2 + 0, 3 - 2], [1, 3, 3], [1 + 1, 2, 3]], dtype=np.float64)
    np.testing.assert_allclose(mesh.vertices, want, atol=1e-6)
    assert mesh.name == "/root/tri"


def test_usd_left_handed_mesh_becomes_right_handed(tmp_path):
    from pxr import Usd, UsdGeom

    tm = trimesh.creation.icosphere(1)
    path = tmp_path / "lh.usda"
    stage = Usd.Stage.CreateNew(str(path))
    geom = UsdGeom.Mesh.Define(stage, "/m")
    geom.CreatePointsAttr([tuple(p) for p in tm.vertices])
    geom.CreateFaceVertexCountsAttr([3] * len(tm.faces))
    geom.CreateFaceVertexIndicesAttr(tm.faces[:, ::-1].reshape(-1).tolist())  # clockwise
    geom.CreateOrientationAttr("leftHanded")
    stage.Save()
    (mesh,) = read_mesh_file(path).meshes
    assert trimesh.Trimesh(mesh.vertices, mesh.triangles(), process=False).volume > 0


def test_gltf_side_files_do_not_collide(tmp_path):
    write_mesh_file(Asset([sphere()]), tmp_path / "a.gltf")
    write_mesh_file(Asset([sphere().replace(vertices=sphere().vertices * 2)]), tmp_path / "b.gltf")
    names = sorted(p.name for p in tmp_path.iterdir())
    assert [n for n in names if n.endswith(".gltf")] == ["a.gltf", "b.gltf"]
    bins = [n for n in names if n.endswith(".bin")]
    assert len(bins) == 2 and bins[0].startswith("a.") and bins[1].startswith("b.")
    a = read_mesh_file(tmp_path / "a.gltf").meshes[0]
    b = read_mesh_file(tmp_path / "b.gltf").meshes[0]
    np.testing.assert_allclose(b.vertices, a.vertices * 2, rtol=1e-6)


def test_merge_promotes_mixed_interpolations():
    a = quad_cube()
    b = quad_cube().replace(name="b", uvs=np.zeros((8, 2)), uvs_interp="vertex")
    m = merge_meshes([a, b], "ab")
    assert m.uvs_interp == "faceVarying" and m.uvs.shape == (48, 2)
    assert m.n_vertices == 16 and m.face_indices.max() == 15
    np.testing.assert_array_equal(m.groups["top"], [3, 9])


# --- errors --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, data",
    [
        ("bad.glb", b"glTF\x02\x00\x00\x00garbage that is not a glb"),
        ("bad.gltf", b"{ this is not json"),
        ("bad.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 9\n"),
        ("bad.off", b"OFF\n3 1 0\n0 0\n"),
        ("bad.usda", b"#usda 1.0\ndef Mesh 'x' { point3f[] points = [(1, 2"),
        ("bad.usdc", b"PXR-USDC garbage"),
        ("empty.stl", b""),
        ("text.obj", b"just some words\n"),
    ],
)
def test_corrupt_files_are_errors_naming_the_file(tmp_path, name, data):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(XformtreeError) as info:
        read_mesh_file(path)
    assert info.value.file == str(path)
    assert name in str(info.value)


def test_unknown_and_missing_files(tmp_path):
    (tmp_path / "x.xyz").write_text("1 2 3\n")
    with pytest.raises(XformtreeError, match=r"unknown mesh format \.xyz"):
        read_mesh_file(tmp_path / "x.xyz")
    with pytest.raises(XformtreeError, match="no such file"):
        read_mesh_file(tmp_path / "missing.obj")
    with pytest.raises(XformtreeError, match="unknown mesh format 'fbx'"):
        format_of("a.obj", "fbx")
    with pytest.raises(XformtreeError, match="not supported"):
        write_mesh_file(Asset([sphere()]), tmp_path / "x.usdz")


def test_bad_indices_are_errors(tmp_path):
    from pxr import Usd, UsdGeom

    path = tmp_path / "idx.usda"
    stage = Usd.Stage.CreateNew(str(path))
    geom = UsdGeom.Mesh.Define(stage, "/m")
    geom.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    geom.CreateFaceVertexCountsAttr([3])
    geom.CreateFaceVertexIndicesAttr([0, 1, 7])
    stage.Save()
    with pytest.raises(XformtreeError, match=r"outside 0\.\.2") as info:
        read_mesh_file(path)
    assert info.value.prim == "/m"


# --- real public assets ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "rel",
    [
        "mikedh/trimesh/models/pins.glb",
        "mikedh/trimesh/models/simple_pole.glb",
        "mikedh/trimesh/models/no_indices_3storybuilding.glb",
        "donmccurdy/glTF-Transform/packages/cli/test/in/ACMEBox.gltf",
        "mikedh/trimesh/models/multibody.stl",
    ],
)
def test_real_meshes_match_trimesh_flattening(rel):
    path = REAL_MESHES / rel
    asset = read_mesh_file(path)
    scene = trimesh.load(str(path), force="scene", process=False)
    flat = scene.to_geometry()  # trimesh applies its node transforms itself
    ours = np.concatenate([m.vertices[m.triangles()].reshape(-1, 3) for m in asset.meshes])
    theirs = flat.vertices[flat.faces].reshape(-1, 3)
    assert ours.shape == theirs.shape
    np.testing.assert_allclose(
        np.sort(ours, axis=0), np.sort(theirs, axis=0), atol=1e-6 * np.abs(theirs).max()
    )


def test_real_obj_objects_are_separate_meshes():
    asset = read_mesh_file(REAL_MESHES / "mikedh/trimesh/models/two_objects.obj")
    assert sorted((m.name, m.n_faces) for m in asset.meshes) == [("cube", 12), ("tetra", 4)]


def test_real_usd_meshes_match_xform_cache():
    from pxr import Usd, UsdGeom

    path = (
        REAL_USD / "usd-wg/assets/test_assets/RelationshipEncapsulationTests/utils/Environment.usda"
    )
    asset = read_mesh_file(path)
    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.XformCache()
    want = {}
    for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        if prim.IsA(UsdGeom.Mesh):
            world = np.array(cache.GetLocalToWorldTransform(prim)).T  # to column vectors
            pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64)
            want[str(prim.GetPath())] = homogeneous(world, pts)
    assert {m.name for m in asset.meshes} == set(want)
    for m in asset.meshes:
        np.testing.assert_allclose(m.vertices, want[m.name], atol=1e-9)
    assert asset.up_axis == "Z" and asset.meters_per_unit == pytest.approx(0.01)


# --- atomic writes -------------------------------------------------------------------------


def test_atomic_write_replaces_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "out.bin"
    atomic.write_bytes(target, b"old")
    atomic.write_bytes(target, b"new")
    assert target.read_bytes() == b"new"
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"]
    with pytest.raises(XformtreeError, match="output exists"):
        atomic.write_bytes(target, b"x", atomic.WriteOptions(overwrite=False))
    assert target.read_bytes() == b"new"


def test_full_disk_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "ball.glb"
    target.write_bytes(b"previous complete file")

    def full(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(atomic.os, "write", full)
    with pytest.raises(XformtreeError, match="No space left on device") as info:
        write_mesh_file(Asset([sphere()]), target)
    assert info.value.file == str(target)  # the error names the output
    monkeypatch.undo()
    assert target.read_bytes() == b"previous complete file"
    assert [p.name for p in tmp_path.iterdir()] == ["ball.glb"]


def test_usd_writer_failure_leaves_no_temporary(tmp_path, monkeypatch):
    from pxr import Sdf

    monkeypatch.setattr(Sdf.Layer, "Export", lambda self, path: False)
    with pytest.raises(XformtreeError, match="could not write"):
        write_mesh_file(Asset([sphere()]), tmp_path / "x.usda")
    assert list(tmp_path.iterdir()) == []


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path):
    import subprocess
    import sys

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    pid = int(dead.stdout)
    host, run, mark = temporaries._HOST, "0123456789ab", atomic.TEMP_MARK
    stale = tmp_path / f"{mark}.{host}.{pid}.{run}.00001234.glb"
    live = tmp_path / f"{mark}.{host}.{os.getpid()}.{run}.00005678.glb"
    other_host = tmp_path / f"{mark}.0000aaaabbbb.{pid}.{run}.00009abc.glb"
    for p in (stale, live, other_host):
        p.write_bytes(b"partial")
    assert atomic.remove_stale_temporaries(tmp_path) == 1
    assert not stale.exists() and live.exists() and other_host.exists()
    assert atomic.remove_run_temporaries(tmp_path, "ba9876543210") == 0
    assert atomic.remove_run_temporaries(tmp_path, run) == 2  # the run is over: all of it
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("err, words", [(errno.EROFS, "read-only"), (errno.EACCES, "not writable")])
def test_unwritable_output_folder(tmp_path, monkeypatch, err, words):
    real_open = os.open

    def refuse(path, flags, *args):
        if flags & os.O_CREAT:
            raise OSError(err, os.strerror(err), str(path))
        return real_open(path, flags, *args)

    monkeypatch.setattr(atomic.os, "open", refuse)
    with pytest.raises(XformtreeError, match=words) as info:
        atomic.check_writable_folder(tmp_path / "out")
    assert info.value.file == str(tmp_path / "out")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes to read-only folders anyway")
def test_read_only_folder_for_real(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(XformtreeError, match="not writable"):
            atomic.check_writable_folder(folder)
    finally:
        folder.chmod(0o700)


@pytest.mark.parametrize(
    "rel, count",
    [  # the Mesh prim counts tests/data/usd/SOURCES.md gives for the default traversal
        (
            "PixarAnimationStudios/OpenUSD/pxr/usd/usdGeom/testenv/testUsdGeomBBoxCache/"
            "cubeSbdv_instanced.usda",
            35,
        ),
        (
            "usd-wg/assets/test_assets/RelationshipEncapsulationTests/"
            "ReferencedAssembliesWithInternalReferencesTest.usda",
            13,
        ),
    ],  # fmt: skip
)
def test_real_usd_instance_proxies_and_references(rel, count):
    asset = read_mesh_file(REAL_USD / rel)
    assert len(asset.meshes) == count
    assert len({m.name for m in asset.meshes}) == count  # every instance its own path
