"""OBJ, PLY, STL and OFF baked in place (``xformtree.assets.edit_asset``, ``batch``): the
file comes back whole, only positions, normals and winding changed.

References: the files are written here by hand or with plyfile (an independent PLY
library), read back with plyfile, trimesh or by parsing the text in the test; expected
positions are ``M @ [p, 1]`` and normals ``A⁻ᵀ n`` normalized, computed here with numpy.
"""

from __future__ import annotations

import json
import re
import shutil
import struct
import zlib
from pathlib import Path

import numpy as np
import plyfile
import pytest
import trimesh
from click.testing import CliRunner

from hand import rx, rz, sc, tr
from xformtree.assets import edit_asset, plan_losses
from xformtree.errors import XformtreeError
from xformtree_cli import main as cli_main

DATA = Path(__file__).parent / "data"
MULTIBODY = DATA / "meshes/real/mikedh/trimesh/models/multibody.stl"
TWO_OBJECTS = DATA / "meshes/real/mikedh/trimesh/models/two_objects.obj"

#: A mirror with non-uniform scale, a turn and a move (det < 0).
MIRROR = tr(1.0, -2.0, 3.5) @ rz(30.0) @ sc(-2.0, 0.5, 3.0)
#: The same without the mirror.
PLAIN = tr(0.25, 0.0, -1.0) @ rx(40.0) @ sc(1.5, 2.0, 0.75)


def apply(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ m[:3, :3].T + m[:3, 3]


def normals(m: np.ndarray, n: np.ndarray) -> np.ndarray:
    out = n @ np.linalg.inv(m[:3, :3])  # rows: (A^-T n)^T
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def reversed_corners(face: list) -> list:
    return [face[0], *face[:0:-1]]


def xft(*args: str):
    result = CliRunner().invoke(cli_main.main, list(args), catch_exceptions=False)
    assert "Traceback" not in result.stderr, result.stderr
    return result


# ----------------------------------------------------------------------------------- OBJ

OBJ = """\
# hand-written: two objects, groups, materials, colours, UVs, normals, a quad
mtllib scene.mtl
o box
g top
v 0 0 0 1 0 0
v 1 0 0 0 1 0
v 1 1 0 0 0 1
v 0 1 0 0.5 0.5 0.5
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
vn 0.6 0.8 0
usemtl wood
s 1
f 1/1/1 2/2/1 3/3/2 4/4/2
o tri
g side
v 0 0 2 0.25 0.75 1
vt 0.5 0.5
usemtl metal
f 1/1/1 2/2/2 5/5/1
l 1 5
"""
MTL = """\
newmtl wood
Kd 0.8 0.6 0.4
map_Kd textures/wood.png
newmtl metal
Ks 1 1 1
map_Ks -bm 0.5 ../shared images/metal.png
"""


def obj_rows(text: str, key: str) -> list[list[str]]:
    return [line.split()[1:] for line in text.splitlines() if line.split()[:1] == [key]]


def png(rgb: tuple[int, int, int]) -> bytes:
    """A 1x1 PNG image, written by hand (signature, IHDR, IDAT, IEND)."""

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", crc)

    ihdr = struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(bytes([0, *rgb])))
        + chunk(b"IEND", b"")
    )


WOOD, METAL = png((150, 100, 50)), png((200, 200, 210))


def write_obj_scene(folder: Path) -> Path:
    (folder / "textures").mkdir(parents=True)
    (folder.parent / "shared images").mkdir()
    (folder / "scene.obj").write_text(OBJ)
    (folder / "scene.mtl").write_text(MTL)
    (folder / "textures" / "wood.png").write_bytes(WOOD)
    (folder.parent / "shared images" / "metal.png").write_bytes(METAL)
    return folder / "scene.obj"


@pytest.mark.parametrize("m", [MIRROR, PLAIN], ids=["mirror", "plain"])
def test_obj_keeps_everything_but_geometry(tmp_path: Path, m: np.ndarray) -> None:
    src = write_obj_scene(tmp_path / "in")
    dst = tmp_path / "out" / "scene.obj"
    result = edit_asset(src, dst, m, mode="bake")
    assert result.losses == []
    before, after = OBJ, dst.read_text()
    v0 = np.array(obj_rows(before, "v"), dtype=float)
    v1 = np.array(obj_rows(after, "v"), dtype=float)
    np.testing.assert_allclose(v1[:, :3], apply(m, v0[:, :3]), rtol=1e-12, atol=1e-12)
    assert [r[3:] for r in obj_rows(after, "v")] == [r[3:] for r in obj_rows(before, "v")]
    n1 = np.array(obj_rows(after, "vn"), dtype=float)
    np.testing.assert_allclose(n1, normals(m, np.array(obj_rows(before, "vn"), float)))
    faces0, faces1 = obj_rows(before, "f"), obj_rows(after, "f")
    det = np.linalg.det(m[:3, :3])
    assert faces1 == ([reversed_corners(f) for f in faces0] if det < 0 else faces0)
    # every other line is the input's, in order
    keep = ("v", "vn", "f")
    assert [x for x in after.splitlines() if x.split()[:1] not in [[k] for k in keep]] == [
        x for x in before.splitlines() if x.split()[:1] not in [[k] for k in keep]
    ]
    # the material library and both images resolve from the output, inside its folder
    mtl = (dst.parent / "scene.mtl").read_text()
    assert "map_Kd textures/wood.png" in mtl
    (moved,) = re.findall(r"map_Ks -bm 0\.5 (metal\.[0-9a-f]{16}\.png)\n", mtl)
    assert (dst.parent / "textures/wood.png").read_bytes() == WOOD
    assert (dst.parent / moved).read_bytes() == METAL  # moved inside the output folder
    assert not (tmp_path / "shared images" / "scene.mtl").exists()
    assert sorted(p.name for p in result.outputs) == sorted(
        ["scene.obj", "scene.mtl", "wood.png", moved]
    )


def test_obj_read_back_by_trimesh(tmp_path: Path) -> None:
    """trimesh (an independent reader) sees the input's UVs, M·p, and faces facing out."""
    src = write_obj_scene(tmp_path / "in")
    dst = tmp_path / "out" / "scene.obj"
    edit_asset(src, dst, MIRROR)
    kw = {"process": False, "force": "scene", "split_objects": True, "group_material": False}
    a, b = trimesh.load(src, **kw).geometry, trimesh.load(dst, **kw).geometry
    assert list(a) == list(b) and len(a) == 2
    for name in a:
        ga, gb = a[name], b[name]
        np.testing.assert_allclose(gb.vertices, apply(MIRROR, ga.vertices), rtol=1e-9)
        np.testing.assert_array_equal(gb.visual.uv, ga.visual.uv)
        np.testing.assert_allclose(
            np.sort(gb.face_normals, axis=0), np.sort(normals(MIRROR, ga.face_normals), axis=0)
        )
        assert gb.visual.material.name == ga.visual.material.name


def test_obj_colours_read_back_by_trimesh(tmp_path: Path) -> None:
    src = tmp_path / "c.obj"
    src.write_text("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n")
    dst = tmp_path / "o" / "c.obj"
    edit_asset(src, dst, MIRROR)
    a, b = (trimesh.load(p, process=False) for p in (src, dst))
    np.testing.assert_array_equal(b.visual.vertex_colors, a.visual.vertex_colors)
    np.testing.assert_array_equal(b.faces, a.faces[:, [0, 2, 1]])


def test_obj_missing_material_is_a_named_loss(tmp_path: Path) -> None:
    src = tmp_path / "in" / "m.obj"
    src.parent.mkdir()
    src.write_text("mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    result = edit_asset(src, tmp_path / "out" / "m.obj", PLAIN)
    assert [x.code for x in result.losses] == ["missing-material-library"]
    with pytest.raises(XformtreeError, match="strict"):
        edit_asset(src, tmp_path / "out2" / "m.obj", PLAIN, strict=True)
    assert not (tmp_path / "out2" / "m.obj").exists()


def test_obj_root_mode_refused(tmp_path: Path) -> None:
    with pytest.raises(XformtreeError, match="can only be baked"):
        edit_asset(TWO_OBJECTS, tmp_path / "o.obj", PLAIN, mode="root")


def test_real_obj_with_shared_numbering(tmp_path: Path) -> None:
    dst = tmp_path / "two_objects.obj"
    edit_asset(TWO_OBJECTS, dst, MIRROR)
    kw = {"process": False, "force": "scene", "split_objects": True, "group_material": False}
    a, b = trimesh.load(TWO_OBJECTS, **kw), trimesh.load(dst, **kw)
    assert list(a.geometry) == list(b.geometry)
    for name in a.geometry:
        ga, gb = a.geometry[name], b.geometry[name]
        np.testing.assert_allclose(gb.vertices, apply(MIRROR, ga.vertices), rtol=1e-9)
        np.testing.assert_array_equal(gb.faces, ga.faces[:, [0, 2, 1]])
        # outward normals stay outward: the volume keeps its sign (both closed)
        assert np.sign(gb.volume) == np.sign(ga.volume)


# ----------------------------------------------------------------------------------- PLY


def ply_data(quads: bool) -> plyfile.PlyData:
    rng = np.random.default_rng(7)
    n = 6
    vert = np.zeros(
        n,
        dtype=[
            ("x", "f4"), ("y", "f4"), ("z", "f4"), ("nx", "f4"), ("ny", "f4"), ("nz", "f4"),
            ("red", "u1"), ("green", "u1"), ("blue", "u1"), ("s", "f4"), ("t", "f4"),
            ("quality", "f8"),
        ],
    )  # fmt: skip
    for k in ("x", "y", "z", "s", "t", "quality"):
        vert[k] = rng.uniform(-1, 1, n)
    nrm = rng.normal(size=(n, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    vert["nx"], vert["ny"], vert["nz"] = nrm.T
    for k in ("red", "green", "blue"):
        vert[k] = rng.integers(0, 256, n)
    corners = [[0, 1, 2], [0, 2, 3, 4] if quads else [0, 2, 3], [3, 4, 5]]
    face = np.empty(
        len(corners),
        dtype=[("vertex_indices", "O"), ("texcoord", "O"), ("red", "u1"), ("flags", "i4")],
    )
    for i, c in enumerate(corners):
        face[i] = (np.array(c, "i4"), np.arange(2 * len(c), dtype="f4") + i, 10 * i, -i)
    return plyfile.PlyData(
        [plyfile.PlyElement.describe(vert, "vertex"), plyfile.PlyElement.describe(face, "face")],
        comments=["hand-made with plyfile"],
    )


@pytest.mark.parametrize("encoding", ["ascii", "<", ">"])
@pytest.mark.parametrize("quads", [False, True], ids=["triangles", "polygons"])
@pytest.mark.parametrize("m", [MIRROR, PLAIN], ids=["mirror", "plain"])
def test_ply_keeps_every_property(
    tmp_path: Path, encoding: str, quads: bool, m: np.ndarray
) -> None:
    data = ply_data(quads)
    data.text = encoding == "ascii"
    data.byte_order = "=" if data.text else encoding
    src, dst = tmp_path / "a.ply", tmp_path / "out" / "a.ply"
    data.write(str(src))
    result = edit_asset(src, dst, m)
    assert result.losses == [] and result.vertices == 6 and result.faces == 3
    a, b = plyfile.PlyData.read(str(src)), plyfile.PlyData.read(str(dst))
    assert b.text == a.text and (a.text or b.byte_order == a.byte_order)
    assert b.comments == a.comments
    assert src.read_bytes().split(b"end_header")[0] == dst.read_bytes().split(b"end_header")[0]
    va, vb = a["vertex"].data, b["vertex"].data
    assert vb.dtype.descr == va.dtype.descr
    p = np.stack([va[k] for k in "xyz"], axis=1).astype(float)
    q = np.stack([vb[k] for k in "xyz"], axis=1).astype(float)
    np.testing.assert_allclose(q, apply(m, p), rtol=1e-6, atol=1e-6)
    na = np.stack([va[k] for k in ("nx", "ny", "nz")], axis=1).astype(float)
    nb = np.stack([vb[k] for k in ("nx", "ny", "nz")], axis=1).astype(float)
    np.testing.assert_allclose(nb, normals(m, na), rtol=1e-6, atol=1e-6)
    for k in ("red", "green", "blue", "s", "t", "quality"):
        np.testing.assert_array_equal(vb[k], va[k], err_msg=k)
    fa, fb = a["face"].data, b["face"].data
    np.testing.assert_array_equal(fb["red"], fa["red"])
    np.testing.assert_array_equal(fb["flags"], fa["flags"])
    mirror = np.linalg.det(m[:3, :3]) < 0
    for ra, rb in zip(fa, fb, strict=True):
        ia, ib = list(ra["vertex_indices"]), list(rb["vertex_indices"])
        assert ib == (reversed_corners(ia) if mirror else ia)
        uv_a = np.asarray(ra["texcoord"]).reshape(-1, 2).tolist()
        uv_b = np.asarray(rb["texcoord"]).reshape(-1, 2).tolist()
        assert uv_b == (reversed_corners(uv_a) if mirror else uv_a)  # UVs follow corners


def test_ply_integer_positions_are_a_named_loss(tmp_path: Path) -> None:
    src = tmp_path / "i.ply"
    src.write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty int x\nproperty int y\n"
        "property int z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"
    )
    result = edit_asset(src, tmp_path / "o" / "i.ply", sc(2.5, 1.0, 1.0))
    assert [x.code for x in result.losses] == ["integer-positions"]
    rows = (tmp_path / "o" / "i.ply").read_text().split("end_header\n")[1].splitlines()
    assert rows[:3] == ["0 0 0", "2 0 0", "0 1 0"]  # 2.5 rounds to even


def test_ply_truncated_names_the_file(tmp_path: Path) -> None:
    data = ply_data(False)
    src = tmp_path / "t.ply"
    data.write(str(src))
    src.write_bytes(src.read_bytes()[:-7])
    with pytest.raises(XformtreeError, match="ends inside") as e:
        edit_asset(src, tmp_path / "o.ply", PLAIN)
    assert e.value.file == str(src)


# ----------------------------------------------------------------------------------- STL


def binary_stl(path: Path) -> np.ndarray:
    tri = np.array(
        [[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [0, 1, 0], [0, 0, 1]]], dtype="<f4"
    )
    n = np.array([[0, 0, 1], [1, 0, 0]], dtype="<f4")
    header = b"COLOR=\x10\x20\x30\xff hand-written binary STL".ljust(80, b" ")
    body = b"".join(
        struct.pack("<12fH", *n[i], *tri[i].ravel(), attr)
        for i, attr in enumerate([0x801F, 0x7C00])
    )
    path.write_bytes(header + struct.pack("<I", 2) + body)
    return tri


@pytest.mark.parametrize("m", [MIRROR, PLAIN], ids=["mirror", "plain"])
def test_binary_stl_keeps_header_and_attributes(tmp_path: Path, m: np.ndarray) -> None:
    src, dst = tmp_path / "b.stl", tmp_path / "o" / "b.stl"
    binary_stl(src)
    assert edit_asset(src, dst, m).losses == []
    a, b = src.read_bytes(), dst.read_bytes()
    assert len(b) == len(a) and b[:84] == a[:84]
    rec_a = [struct.unpack("<12fH", a[84 + 50 * i : 134 + 50 * i]) for i in range(2)]
    rec_b = [struct.unpack("<12fH", b[84 + 50 * i : 134 + 50 * i]) for i in range(2)]
    assert [r[12] for r in rec_b] == [r[12] for r in rec_a] == [0x801F, 0x7C00]
    na, nb = (np.array([r[:3] for r in rec], float) for rec in (rec_a, rec_b))
    np.testing.assert_allclose(nb, normals(m, na), rtol=1e-6, atol=1e-6)
    ta = np.array([r[3:12] for r in rec_a], float).reshape(-1, 3, 3)
    tb = np.array([r[3:12] for r in rec_b], float).reshape(-1, 3, 3)
    want = apply(m, ta.reshape(-1, 3)).reshape(-1, 3, 3)
    if np.linalg.det(m[:3, :3]) < 0:
        want = want[:, [0, 2, 1]]
    np.testing.assert_allclose(tb, want, rtol=1e-6, atol=1e-6)
    # trimesh's facet normals (from the winding) agree with the transformed ones: outward
    mesh = trimesh.load(dst, process=False)
    np.testing.assert_allclose(mesh.face_normals, nb, atol=1e-6)


def test_ascii_stl_keeps_solids_and_names(tmp_path: Path) -> None:
    dst = tmp_path / "multibody.stl"
    assert edit_asset(MULTIBODY, dst, MIRROR).losses == []
    a, b = MULTIBODY.read_text(), dst.read_text()
    heads = ("solid", "endsolid", "outer", "endloop", "endfacet")
    assert [x for x in b.splitlines() if x.split()[:1] and x.split()[0] in heads] == [
        x for x in a.splitlines() if x.split()[:1] and x.split()[0] in heads
    ]
    ga = trimesh.load(MULTIBODY, process=False, force="scene").geometry
    gb = trimesh.load(dst, process=False, force="scene").geometry
    assert list(ga) == list(gb)
    for name in ga:
        tri_a, tri_b = ga[name].triangles, gb[name].triangles
        want = apply(MIRROR, tri_a.reshape(-1, 3)).reshape(-1, 3, 3)[:, [0, 2, 1]]
        np.testing.assert_allclose(tri_b, want, rtol=1e-6, atol=1e-5)
    n_a = np.array([x.split()[2:] for x in a.splitlines() if "facet normal" in x], float)
    n_b = np.array([x.split()[2:] for x in b.splitlines() if "facet normal" in x], float)
    np.testing.assert_allclose(n_b, normals(MIRROR, n_a), atol=1e-6)


# ----------------------------------------------------------------------------------- OFF

COFF = """\
COFF
# hand-written: vertex colours (COFF) and face colours, a quad
5 2 0
0 0 0 255 0 0 255
1 0 0 0 255 0 255
1 1 0 0 0 255 255
0 1 0 10 20 30 40
0 0 1 1 2 3 4
4 0 1 2 3 200 100 50
3 0 1 4 0.1 0.2 0.3 1
"""


@pytest.mark.parametrize("m", [MIRROR, PLAIN], ids=["mirror", "plain"])
def test_off_keeps_colours(tmp_path: Path, m: np.ndarray) -> None:
    src, dst = tmp_path / "c.off", tmp_path / "o" / "c.off"
    src.write_text(COFF)
    assert edit_asset(src, dst, m).losses == []
    a = [x.split() for x in COFF.splitlines()]
    b = [x.split() for x in dst.read_text().splitlines()]
    assert b[:3] == a[:3]
    np.testing.assert_allclose(
        np.array([r[:3] for r in b[3:8]], float),
        apply(m, np.array([r[:3] for r in a[3:8]], float)),
        rtol=1e-12,
        atol=1e-12,
    )
    assert [r[3:] for r in b[3:8]] == [r[3:] for r in a[3:8]]
    mirror = np.linalg.det(m[:3, :3]) < 0
    for fa, fb in zip(a[8:], b[8:], strict=True):
        k = int(fa[0])
        assert fb[0] == fa[0] and fb[1 + k :] == fa[1 + k :]
        assert fb[1 : 1 + k] == (reversed_corners(fa[1 : 1 + k]) if mirror else fa[1 : 1 + k])


def test_noff_normals(tmp_path: Path) -> None:
    src = tmp_path / "n.off"
    src.write_text("NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0.6 0 0.8\n3 0 1 2\n")
    edit_asset(src, tmp_path / "o" / "n.off", MIRROR)
    rows = [x.split() for x in (tmp_path / "o" / "n.off").read_text().splitlines()[2:5]]
    n0 = np.array([[0, 0, 1], [0, 0, 1], [0.6, 0, 0.8]])
    np.testing.assert_allclose(np.array([r[3:] for r in rows], float), normals(MIRROR, n0))


# ---------------------------------------------------------------------------------- batch


def test_batch_bakes_mesh_files_whole(tmp_path: Path) -> None:
    src = tmp_path / "in"
    write_obj_scene(src)
    ply_data(True).write(str(src / "p.ply"))
    binary_stl(src / "b.stl")
    (src / "c.off").write_text(COFF)
    shutil.copy(MULTIBODY, src)
    out, rep = tmp_path / "out", tmp_path / "report.json"
    r = xft("batch", str(src), "-o", str(out), "--scale", "-1,2,1", "--report", str(rep))
    assert r.exit_code == 0, r.stderr
    doc = json.loads(rep.read_text())
    assert {f["status"] for f in doc["files"]} == {"ok"}
    assert all(f["warnings"] == [] for f in doc["files"])
    assert "warning" not in r.stderr
    assert (out / "textures" / "wood.png").is_file() and (out / "scene.mtl").is_file()
    a, b = plyfile.PlyData.read(str(src / "p.ply")), plyfile.PlyData.read(str(out / "p.ply"))
    np.testing.assert_allclose(b["vertex"]["y"], 2 * a["vertex"]["y"], rtol=1e-6)
    np.testing.assert_array_equal(b["vertex"]["quality"], a["vertex"]["quality"])
    # --dry-run plans the same, writes nothing, says nothing is lost
    r = xft("batch", str(src), "-o", str(tmp_path / "dry"), "--scale", "2", "--dry-run")
    assert r.exit_code == 0 and "warning" not in r.stderr
    assert not (tmp_path / "dry").exists()


def test_batch_names_an_obj_loss_and_strict_fails_it(tmp_path: Path) -> None:
    src = tmp_path / "in" / "m.obj"
    src.parent.mkdir()
    src.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (src.parent / "m.mtl").write_text("newmtl a\nmap_Kd gone.png\n")
    r = xft("batch", str(src), "-o", str(tmp_path / "o"))
    assert r.exit_code == 0 and "warning" in r.stderr and "gone.png" in r.stderr
    r = xft("batch", str(src), "-o", str(tmp_path / "d"), "--dry-run")
    assert "gone.png" in r.stderr
    r = xft("batch", str(src), "-o", str(tmp_path / "s"), "--strict")
    assert r.exit_code == 1 and "strict" in r.stderr
    assert not (tmp_path / "s" / "m.obj").exists()


def test_plan_losses_writes_nothing(tmp_path: Path) -> None:
    src = write_obj_scene(tmp_path / "in")
    result = plan_losses(src, MIRROR)
    assert result.outputs == [] and result.losses == []
    assert sorted(p.name for p in (tmp_path / "in").iterdir()) == [
        "scene.mtl",
        "scene.obj",
        "textures",
    ]


# ------------------------------------------------------------------- layouts and errors


@pytest.mark.parametrize("text", [True, False], ids=["ascii", "binary"])
def test_ply_one_corner_list_of_mixed_polygons(tmp_path: Path, text: bool) -> None:
    """The usual face element (one list, first): triangles and quads mixed, mirrored."""
    rng = np.random.default_rng(3)
    n = 40
    vert = np.zeros(n, dtype=[("x", "f8"), ("y", "f8"), ("z", "f8")])
    for k in "xyz":
        vert[k] = rng.uniform(-5, 5, n)
    corners = [rng.choice(n, 3 + i % 3, replace=False).astype("i4") for i in range(50)]
    face = np.empty(len(corners), dtype=[("vertex_indices", "O")])
    for i, c in enumerate(corners):
        face[i] = (c,)
    data = plyfile.PlyData(
        [plyfile.PlyElement.describe(vert, "vertex"), plyfile.PlyElement.describe(face, "face")],
        text=text,
    )
    src, dst = tmp_path / "m.ply", tmp_path / "o" / "m.ply"
    data.write(str(src))
    edit_asset(src, dst, MIRROR)
    b = plyfile.PlyData.read(str(dst))
    p = np.stack([vert[k] for k in "xyz"], axis=1)
    q = np.stack([b["vertex"].data[k] for k in "xyz"], axis=1)
    np.testing.assert_allclose(q, apply(MIRROR, p), rtol=1e-12, atol=1e-12)
    got = [list(r) for r in b["face"].data["vertex_indices"]]
    assert got == [reversed_corners(list(c)) for c in corners]


def test_obj_crlf_and_indentation_are_kept(tmp_path: Path) -> None:
    src = tmp_path / "w.obj"
    src.write_bytes(
        b"# windows\r\nv 0 0 0\r\n  v 1 0 0\r\nv 0 1 0\r\n\tvn 0 0 1\r\nf 1//1 2//1 3//1\r\n"
    )
    dst = tmp_path / "o" / "w.obj"
    edit_asset(src, dst, MIRROR)
    out = dst.read_bytes()
    assert out.count(b"\r\n") == 6 and out.count(b"\n") == 6
    lines = out.decode().split("\r\n")
    assert lines[0] == "# windows" and lines[2].startswith("  v ") and lines[4].startswith("\tvn ")
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    q = np.array([x.split()[1:] for x in lines[1:4]], dtype=float)
    np.testing.assert_allclose(q, apply(MIRROR, p), atol=1e-12)
    assert lines[5] == "f 1//1 3//1 2//1"


@pytest.mark.parametrize(
    ("name", "body", "line"),
    [
        ("bad.obj", "v 0 0 0\nv 1 zero 0\nf 1 2 1\n", 2),
        ("bad.off", "OFF\n2 0 0\n0 0 0\n1 x 0\n", 4),
        (
            "bad.stl",
            "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 q\n"
            "vertex 0 1 0\nendloop\nendfacet\nendsolid s\n",
            5,
        ),
    ],  # fmt: skip
)
def test_a_bad_number_names_its_line(tmp_path: Path, name: str, body: str, line: int) -> None:
    src = tmp_path / name
    src.write_text(body)
    with pytest.raises(XformtreeError) as e:
        edit_asset(src, tmp_path / "o" / name, PLAIN)
    assert e.value.file == str(src) and e.value.line == line
    r = xft("batch", str(src), "-o", str(tmp_path / "b"))
    assert r.exit_code == 1 and f"{src}:{line}" in r.stderr


def test_obj_side_files_never_overwrite_their_sources(tmp_path: Path) -> None:
    """An output folder above the input's: the library one level up is left as it is,
    and the output names a copy of it."""
    sub = tmp_path / "lib" / "sub"
    sub.mkdir(parents=True)
    lib = tmp_path / "lib" / "m.mtl"
    lib.write_text("newmtl a\nKd 1 0 0\n")
    (sub / "a.obj").write_text("mtllib ../m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    before = lib.stat().st_mtime_ns
    result = edit_asset(sub / "a.obj", tmp_path / "lib" / "a.obj", PLAIN)
    assert lib.stat().st_mtime_ns == before
    (name,) = re.findall(r"mtllib (m\.[0-9a-f]{16}\.mtl)", (tmp_path / "lib" / "a.obj").read_text())
    assert (tmp_path / "lib" / name).read_bytes() == lib.read_bytes()
    assert [p.name for p in result.outputs] == ["a.obj", name]


def test_moved_images_of_two_objs_do_not_collide(tmp_path: Path) -> None:
    """Two OBJs in one folder name different images ../a/x.png and ../b/x.png: each
    output's library names its own image."""
    for sub, rgb in (("a", (255, 0, 0)), ("b", (0, 0, 255))):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "x.png").write_bytes(png(rgb))
    src = tmp_path / "in"
    src.mkdir()
    for sub in ("a", "b"):
        (src / f"{sub}.mtl").write_text(f"newmtl m\nmap_Kd ../{sub}/x.png\n")
        (src / f"{sub}.obj").write_text(f"mtllib {sub}.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    out = tmp_path / "out"
    r = xft("batch", str(src), "-o", str(out))
    assert r.exit_code == 0, r.stderr
    for sub, rgb in (("a", (255, 0, 0)), ("b", (0, 0, 255))):
        name = (out / f"{sub}.mtl").read_text().split()[-1]
        assert (out / name).read_bytes() == png(rgb), sub
