"""glTF bake mode: world-space geometry inside the original document.

Expected values come from trimesh (world-space vertices it composes from the input's node
graph), scipy (rotations, nearest neighbours) and accessors decoded here by hand from the
glTF 2.0 layout; never from xformtree.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from gltf_hand import (
    ACME,
    ASSETS,
    NO_INDICES,
    PINS,
    accessor,
    assert_same_points,
    image_bytes,
    load,
    transformed,
    unedited_accessors,
    world_vertices,
)
from hand import rx, rz, sc, tr
from xformtree.assets import edit_asset, plan_losses
from xformtree.errors import XformtreeError

STATIC = [
    ASSETS / "BoxTextured.glb",
    ASSETS / "BoxInterleaved.glb",
    ASSETS / "Cameras.gltf",
    ACME,
    PINS,
    NO_INDICES,
]
GENERAL = tr(1.0, -2.0, 0.5) @ rx(30.0) @ sc(2.0, 0.5, 3.0)
MIRROR = rz(20.0) @ sc(-1.0, 1.0, 1.0)
TRANSFORM_KEYS = ("matrix", "translation", "rotation", "scale")

# -- static files --------------------------------------------------------------------------


@pytest.mark.parametrize("src", STATIC, ids=lambda p: p.name)
@pytest.mark.parametrize("m", [GENERAL, MIRROR], ids=["general", "mirror"])
def test_bake_writes_world_space_with_identity_nodes(
    tmp_path: Path, src: Path, m: np.ndarray
) -> None:
    dst = tmp_path / src.name
    result = edit_asset(src, dst, m, mode="bake")
    assert result.losses == []
    before, bufs0 = load(src)
    after, bufs1 = load(dst)
    assert len(after["nodes"]) == len(before["nodes"])
    for a, b in zip(after["nodes"], before["nodes"], strict=True):
        assert a.get("name") == b.get("name") and a.get("children") == b.get("children")
        if "camera" not in a:
            assert not any(k in a for k in TRANSFORM_KEYS), a
    for key in ("materials", "textures", "samplers", "cameras", "extensionsUsed"):
        assert after.get(key) == before.get(key), key
    assert image_bytes(after, bufs1) == image_bytes(before, bufs0)
    # every accessor the bake did not replace is still there, the same values
    assert unedited_accessors(after, bufs1) == unedited_accessors(before, bufs0)
    assert_same_points(world_vertices(dst), transformed(m, world_vertices(src)))


def test_cameras_keep_their_world_placement(tmp_path: Path) -> None:
    src = ASSETS / "Cameras.gltf"
    edit_asset(src, tmp_path / "c.gltf", GENERAL, mode="bake")
    after, _ = load(tmp_path / "c.gltf")
    for i in (1, 2):  # camera nodes translated by (0.5, 0.5, 3.0) under no parent
        placed = np.array(after["nodes"][i]["matrix"]).reshape(4, 4).T
        np.testing.assert_allclose(placed, GENERAL @ tr(0.5, 0.5, 3.0), atol=1e-12)


def _triangles_and_normals(path: Path) -> tuple[np.ndarray, np.ndarray]:
    doc, bufs = load(path)
    tris, nrms = [], []
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            pos = accessor(doc, bufs, prim["attributes"]["POSITION"])
            nrm = accessor(doc, bufs, prim["attributes"]["NORMAL"])
            idx = accessor(doc, bufs, prim["indices"]).astype(int).reshape(-1, 3)
            tris.append(pos[idx])
            nrms.append(nrm[idx].mean(axis=1))
    return np.concatenate(tris), np.concatenate(nrms)


@pytest.mark.parametrize("src", [ASSETS / "BoxTextured.glb", ACME], ids=lambda p: p.name)
def test_mirror_keeps_outward_normals_and_positive_volume(tmp_path: Path, src: Path) -> None:
    dst = tmp_path / src.name
    edit_asset(src, dst, MIRROR, mode="bake")
    for path, sign in ((src, 1.0), (dst, 1.0)):
        tri, nrm = _triangles_and_normals(path)
        face = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        assert np.all(np.einsum("ij,ij->i", face, nrm) > 0), path
        assert sign * trimesh.triangles.mass_properties(tri).volume > 0, path
    doc, bufs = load(dst)
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            n = accessor(doc, bufs, prim["attributes"]["NORMAL"])
            np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)


def test_shared_mesh_duplicated_only_when_needed(tmp_path: Path) -> None:
    before, _ = load(PINS)
    uses = [n["mesh"] for n in before["nodes"] if "mesh" in n]
    dst = tmp_path / "p.glb"
    result = edit_asset(PINS, dst, GENERAL, mode="bake")
    after, _ = load(dst)
    # "dowel" is placed by six different matrices: five copies; "sides" is used once.
    assert len(after["meshes"]) == len(before["meshes"]) + (uses.count(1) - 1)
    assert len({n["mesh"] for n in after["nodes"] if "mesh" in n}) == len(uses)
    assert any("duplicated" in note for note in result.notes)
    assert [m["name"] for m in after["meshes"][2:]] == [before["meshes"][1]["name"]] * 5


def test_flatten_makes_every_node_a_root(tmp_path: Path) -> None:
    dst = tmp_path / "p.glb"
    edit_asset(PINS, dst, GENERAL, mode="bake", flatten=True)
    after, _ = load(dst)
    assert all("children" not in n for n in after["nodes"])
    assert sorted(after["scenes"][0]["nodes"]) == list(range(len(after["nodes"])))
    assert_same_points(world_vertices(dst), transformed(GENERAL, world_vertices(PINS)))


# -- morph targets, skins, animations ------------------------------------------------------


def test_morph_target_deltas_move_like_their_attribute(tmp_path: Path) -> None:
    src = ASSETS / "SimpleMorph.gltf"
    dst = tmp_path / "m.gltf"
    edit_asset(src, dst, GENERAL, mode="bake")
    doc0, b0 = load(src)
    doc1, b1 = load(dst)
    p0, p1 = doc0["meshes"][0]["primitives"][0], doc1["meshes"][0]["primitives"][0]
    lin = GENERAL[:3, :3]
    np.testing.assert_allclose(
        accessor(doc1, b1, p1["attributes"]["POSITION"]),
        transformed(GENERAL, accessor(doc0, b0, p0["attributes"]["POSITION"])),
        atol=1e-6,
    )
    for t0, t1 in zip(p0["targets"], p1["targets"], strict=True):
        np.testing.assert_allclose(
            accessor(doc1, b1, t1["POSITION"]),
            accessor(doc0, b0, t0["POSITION"]) @ lin.T,
            atol=1e-6,
        )
    # morph weights stay animated, with the same keys
    (a0,), (a1,) = doc0["animations"], doc1["animations"]
    assert a1["channels"] == a0["channels"]
    for s0, s1 in zip(a0["samplers"], a1["samplers"], strict=True):
        for key in ("input", "output"):
            np.testing.assert_array_equal(accessor(doc1, b1, s1[key]), accessor(doc0, b0, s0[key]))
    assert doc1["meshes"][0]["weights"] == [0.5, 0.5]


def test_animated_or_skinned_files_are_refused_without_a_time(tmp_path: Path) -> None:
    src = ASSETS / "SimpleSkin.gltf"
    with pytest.raises(XformtreeError, match="animated.*skinned.*give a time") as info:
        edit_asset(src, tmp_path / "s.gltf", GENERAL, mode="bake")
    assert info.value.file == str(src)
    assert not (tmp_path / "s.gltf").exists()
    with pytest.raises(XformtreeError, match="give a time"):
        plan_losses(src, GENERAL, mode="bake")


def test_skin_posed_at_a_time_by_hand(tmp_path: Path) -> None:
    """SimpleSkin at t = 1 s: key 2 of the rotation channel, 90° about Z on joint 2 (node
    2, below node 1 at (0, 1, 0)); both inverse bind matrices translate by (0, -1, 0)."""
    src = ASSETS / "SimpleSkin.gltf"
    dst = tmp_path / "s.gltf"
    result = edit_asset(src, dst, GENERAL, mode="bake", time=1.0)
    assert {x.code for x in result.losses} == {"skin-posed", "animation-frozen"}
    doc0, b0 = load(src)
    keys = accessor(doc0, b0, 6)[2]  # the rotation at t = 1.0 s, x y z w
    np.testing.assert_allclose(keys, [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-3)
    prim = doc0["meshes"][0]["primitives"][0]["attributes"]
    pos = accessor(doc0, b0, prim["POSITION"])
    joints = accessor(doc0, b0, prim["JOINTS_0"]).astype(int)
    weights = accessor(doc0, b0, prim["WEIGHTS_0"])
    angle = np.degrees(2 * np.arctan2(keys[2], keys[3]))
    skin = [np.eye(4), tr(0, 1, 0) @ rz(angle) @ tr(0, -1, 0)]
    expected = np.array(
        [
            sum(w * (skin[j] @ np.append(p, 1.0))[:3] for j, w in zip(js, ws, strict=True))
            for p, js, ws in zip(pos, joints, weights, strict=True)
        ]
    )
    doc1, b1 = load(dst)
    got = accessor(doc1, b1, doc1["meshes"][0]["primitives"][0]["attributes"]["POSITION"])
    np.testing.assert_allclose(got, transformed(GENERAL, expected), atol=1e-5)
    assert "skin" not in doc1["nodes"][0]
    baked = doc1["meshes"][0]["primitives"][0]["attributes"]
    assert "JOINTS_0" not in baked and "WEIGHTS_0" not in baked
    # the buffer that held only joints and weights is gone, none is left empty
    assert len(doc1["buffers"]) == len(doc0["buffers"]) - 1
    assert all(b["byteLength"] > 0 for b in doc1["buffers"])
    assert "animations" not in doc1  # its one channel drove a node transform
    assert doc1["skins"][0]["joints"] == doc0["skins"][0]["joints"]
    np.testing.assert_array_equal(
        accessor(doc1, b1, doc1["skins"][0]["inverseBindMatrices"]),
        accessor(doc0, b0, doc0["skins"][0]["inverseBindMatrices"]),
    )


def test_strict_refuses_a_frozen_animation(tmp_path: Path) -> None:
    with pytest.raises(XformtreeError, match="strict"):
        edit_asset(
            ASSETS / "SimpleSkin.gltf",
            tmp_path / "s.gltf",
            GENERAL,
            mode="bake",
            time=0.5,
            strict=True,
        )
    assert list(tmp_path.iterdir()) == []


# -- accessor forms: quantized, tangents, non-indexed mirrors ------------------------------


def _quad(tmp_path: Path, *, quantized: bool = False, tangents: bool = False) -> Path:
    """A unit quad in z = 0 facing +z, written by hand: POSITION (float or normalized
    uint16), NORMAL, optional TANGENT (+x, w = 1), no indices."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    nrm = np.tile([0.0, 0.0, 1.0], (6, 1))
    tan = np.tile([1.0, 0.0, 0.0, 1.0], (6, 1))
    blobs = [
        (pos * 65535).astype("<u2").tobytes() if quantized else pos.astype("<f4").tobytes(),
        nrm.astype("<f4").tobytes(),
        tan.astype("<f4").tobytes(),
    ]
    data, views = b"", []
    for blob in blobs:
        data += b"\0" * (-len(data) % 4)
        views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(blob)})
        data += blob
    accessors = [
        {
            "bufferView": 0,
            "componentType": 5123 if quantized else 5126,
            "count": 6,
            "type": "VEC3",
            "min": [0, 0, 0],
            "max": [65535, 65535, 0] if quantized else [1, 1, 0],
            "normalized": quantized,
        },
        {"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC3"},
        {"bufferView": 2, "componentType": 5126, "count": 6, "type": "VEC4"},
    ]
    if not quantized:
        del accessors[0]["normalized"]
    attrs = {"POSITION": 0, "NORMAL": 1}
    if tangents:
        attrs["TANGENT"] = 2
    doc = {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "translation": [0, 0, 1]}],
        "meshes": [{"primitives": [{"attributes": attrs}]}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [
            {
                "byteLength": len(data),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode(),
            }
        ],
    }
    path = tmp_path / "quad.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_tangents_follow_the_linear_part_and_flip_handedness_on_mirrors(tmp_path: Path) -> None:
    src = _quad(tmp_path, tangents=True)
    # Non-uniform scales after a rotation: normals (inverse transpose) and tangents (the
    # linear part) then point in different directions than a plain linear map gives.
    for m, w in ((sc(2.0, 0.5, 3.0) @ rx(30.0), 1.0), (sc(-1.0, 2.0, 1.0) @ rx(40.0), -1.0)):
        dst = tmp_path / "out.gltf"
        edit_asset(src, dst, m, mode="bake")
        doc, bufs = load(dst)
        prim = doc["meshes"][0]["primitives"][0]
        tan = accessor(doc, bufs, prim["attributes"]["TANGENT"])
        expect = m[:3, :3] @ [1.0, 0.0, 0.0]
        np.testing.assert_allclose(
            tan[:, :3], np.tile(expect / np.linalg.norm(expect), (6, 1)), atol=1e-6
        )
        np.testing.assert_allclose(tan[:, 3], w)
        nrm = accessor(doc, bufs, prim["attributes"]["NORMAL"])
        inv_t = np.linalg.inv(m[:3, :3]).T @ [0.0, 0.0, 1.0]
        np.testing.assert_allclose(nrm, np.tile(inv_t / np.linalg.norm(inv_t), (6, 1)), atol=1e-6)
        pos = accessor(doc, bufs, prim["attributes"]["POSITION"])
        if w < 0:  # non-indexed triangles got an index list in the other winding
            idx = accessor(doc, bufs, prim["indices"]).astype(int).reshape(-1, 3)
            tri = pos[idx]
        else:
            tri = pos.reshape(-1, 3, 3)
        face = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        assert np.all(np.einsum("ij,j->i", face, inv_t) > 0)


def test_quantized_positions_become_float_with_a_named_loss(tmp_path: Path) -> None:
    src = _quad(tmp_path, quantized=True)
    dst = tmp_path / "out.gltf"
    result = edit_asset(src, dst, GENERAL, mode="bake")
    assert [x.code for x in result.losses] == ["quantization-dropped"]
    assert "POSITION" in result.losses[0].message
    doc, bufs = load(dst)
    acc_index = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    assert doc["accessors"][acc_index]["componentType"] == 5126
    quad = np.array([[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    np.testing.assert_allclose(
        accessor(doc, bufs, acc_index), transformed(GENERAL, quad), atol=1e-6
    )
    with pytest.raises(XformtreeError, match="quantization of POSITION dropped"):
        edit_asset(src, tmp_path / "strict.gltf", GENERAL, mode="bake", strict=True)


def test_file_without_mesh_is_a_note(tmp_path: Path) -> None:
    doc = {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "empty", "translation": [1, 2, 3]}],
    }
    src = tmp_path / "empty.gltf"
    src.write_text(json.dumps(doc))
    for mode in ("root", "bake"):
        result = edit_asset(src, tmp_path / f"{mode}.gltf", GENERAL, mode=mode)
        assert result.losses == [] and any("no mesh" in n for n in result.notes)


def test_sparse_positions_are_densified(tmp_path: Path) -> None:
    """SimpleSparseAccessor: 14 base positions, 3 of them replaced by sparse values
    (decoded here by hand from the glTF layout)."""
    src = ASSETS / "SimpleSparseAccessor.gltf"
    doc0, b0 = load(src)
    acc = doc0["accessors"][1]
    dense = accessor(doc0, b0, 1)
    sparse = acc["sparse"]
    raw = b0[0]
    at = doc0["bufferViews"][sparse["indices"]["bufferView"]]["byteOffset"]
    idx = np.frombuffer(raw, "<u2", sparse["count"], at)
    at = doc0["bufferViews"][sparse["values"]["bufferView"]]["byteOffset"]
    dense[idx] = np.frombuffer(raw, "<f4", 3 * sparse["count"], at).reshape(-1, 3)
    dst = tmp_path / "s.gltf"
    result = edit_asset(src, dst, GENERAL, mode="bake")
    assert result.losses == [] and any("sparse" in n for n in result.notes)
    doc1, b1 = load(dst)
    new = doc1["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    assert "sparse" not in doc1["accessors"][new]
    np.testing.assert_allclose(accessor(doc1, b1, new), transformed(GENERAL, dense), atol=1e-6)
    np.testing.assert_allclose(
        doc1["accessors"][new]["max"], transformed(GENERAL, dense).max(0), rtol=1e-6
    )


def test_replaced_vertex_data_leave_the_buffer_unless_an_extension_may_use_it(
    tmp_path: Path,
) -> None:
    src = ASSETS / "BoxTextured.glb"
    dst = tmp_path / "b.glb"
    result = edit_asset(src, dst, MIRROR, mode="bake")
    assert any("removed from the buffers" in n for n in result.notes)
    # 24 new positions and normals and 36 new indices (648 bytes) replace as many: the
    # file grows by a few JSON fields, not by a second copy of the geometry
    assert dst.stat().st_size - src.stat().st_size < 200
    doc, _ = load(dst)
    assert len(doc["accessors"]) == len(load(src)[0]["accessors"])
    # ACMEBox names an unknown required extension: nothing is renumbered or removed
    result = edit_asset(ACME, tmp_path / "a.gltf", MIRROR, mode="bake")
    assert any("left in the buffers" in n for n in result.notes)
    before, after = load(ACME)[0], load(tmp_path / "a.gltf")[0]
    assert after["accessors"][: len(before["accessors"])] == before["accessors"]


def test_baking_beside_the_input_never_writes_over_its_buffer(tmp_path: Path) -> None:
    for name in ("ACMEBox.gltf", "ACMEBox.bin"):
        (tmp_path / name).write_bytes((ACME.parent / name).read_bytes())
    src = tmp_path / "ACMEBox.gltf"
    original = (tmp_path / "ACMEBox.bin").read_bytes()
    dst = tmp_path / "ACMEBox_baked.gltf"
    result = edit_asset(src, dst, MIRROR, mode="bake")
    assert (tmp_path / "ACMEBox.bin").read_bytes() == original
    uri = json.loads(dst.read_text())["buffers"][0]["uri"]
    assert uri.startswith("ACMEBox_baked.") and uri.endswith(".bin")
    assert tmp_path / uri in result.outputs
    assert_same_points(world_vertices(dst), transformed(MIRROR, world_vertices(src)))
    assert_same_points(world_vertices(src), world_vertices(ACME))


def test_compressed_geometry_is_refused_in_bake_and_kept_in_root_mode(tmp_path: Path) -> None:
    doc = json.loads((ASSETS / "Cameras.gltf").read_text("utf-8-sig"))
    doc["extensionsUsed"] = ["KHR_draco_mesh_compression"]
    src = tmp_path / "draco.gltf"
    src.write_text(json.dumps(doc))
    with pytest.raises(XformtreeError, match="KHR_draco_mesh_compression"):
        edit_asset(src, tmp_path / "out.gltf", GENERAL, mode="bake")
    assert edit_asset(src, tmp_path / "out.gltf", GENERAL).losses == []


def test_the_frozen_animation_can_be_named(tmp_path: Path) -> None:
    doc = json.loads((ASSETS / "SimpleSkin.gltf").read_text("utf-8-sig"))
    doc["animations"][0]["name"] = "wave"
    src = tmp_path / "named.gltf"
    src.write_text(json.dumps(doc))
    a, b = tmp_path / "a.gltf", tmp_path / "b.gltf"
    edit_asset(src, a, GENERAL, mode="bake", time=1.0, animation="wave")
    edit_asset(src, b, GENERAL, mode="bake", time=1.0, animation=0)
    assert load(a)[0] == load(b)[0]
    with pytest.raises(XformtreeError, match="no animation named 'run'"):
        edit_asset(src, a, GENERAL, mode="bake", time=1.0, animation="run")
