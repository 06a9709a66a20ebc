"""glTF root mode: the transform goes above the roots, the rest of the document is kept.

Evidence: the output JSON equals the input JSON except the roots' transforms (or one new
root node), the buffers are the same bytes, and the world-space vertices that trimesh
composes from the output equal M times the ones it composes from the input.
"""

from __future__ import annotations

import base64
import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from gltf_hand import (
    ACME,
    ASSETS,
    NO_INDICES,
    PINS,
    assert_close_rel,
    buffer_bytes,
    document,
    skinned_vertices,
    split_glb,
    transformed,
    trs_matrix,
    world_vertices,
)
from hand import rx, sc, tr
from xformtree.assets import edit_asset, plan_losses
from xformtree.errors import XformtreeError

FILES = [
    ASSETS / "BoxTextured.glb",
    ASSETS / "BoxInterleaved.glb",
    ASSETS / "SimpleSkin.gltf",
    ASSETS / "SimpleMorph.gltf",
    ASSETS / "Cameras.gltf",
    ACME,
    PINS,
    NO_INDICES,
]

#: Y-up centimetres to Z-up metres: +90° about X, then x0.01 (written out by hand).
UP_UNITS = sc(0.01, 0.01, 0.01) @ rx(90.0)
#: A rotation, a uniform scale and a translation.
GENERAL = tr(1.0, -2.0, 0.5) @ rx(30.0) @ sc(2.0, 2.0, 2.0)


TRANSFORM_KEYS = ("matrix", "translation", "rotation", "scale")


@pytest.mark.parametrize("src", FILES, ids=lambda p: p.name)
@pytest.mark.parametrize("m", [UP_UNITS, GENERAL], ids=["up+units", "general"])
def test_root_keeps_everything_but_the_roots(tmp_path: Path, src: Path, m: np.ndarray) -> None:
    dst = tmp_path / "out" / src.name
    dst.parent.mkdir()
    result = edit_asset(src, dst, m)
    assert result.losses == []
    assert result.outputs[0] == dst
    before, bin_before = document(src)
    after, bin_after = document(dst)
    assert bin_after == bin_before  # the GLB BIN chunk byte for byte
    for key in set(before) | set(after):
        if key not in ("nodes", "scenes", "buffers"):
            assert after.get(key) == before.get(key), key
    assert buffer_bytes(dst, after) == buffer_bytes(src, before)
    assert after["scenes"] == before["scenes"]
    assert len(after["nodes"]) == len(before["nodes"])
    roots = {r for s in before.get("scenes", []) for r in s["nodes"]}
    for i, (a, b) in enumerate(zip(after["nodes"], before["nodes"], strict=True)):
        assert {k: v for k, v in a.items() if k not in TRANSFORM_KEYS} == {
            k: v for k, v in b.items() if k not in TRANSFORM_KEYS
        }, i
        if i in roots and "skin" not in b:
            np.testing.assert_allclose(trs_matrix(a), m @ trs_matrix(b), atol=1e-12)
        else:  # a skinned mesh node's transform is ignored by glTF: left alone
            assert a == b, i
    if before.get("skins"):
        assert_close_rel(skinned_vertices(dst), transformed(m, skinned_vertices(src)))
    else:
        assert_close_rel(world_vertices(dst), transformed(m, world_vertices(src)), src.name)


def test_external_buffer_copied_beside_the_output_named_by_content(tmp_path: Path) -> None:
    dst = tmp_path / "ACMEBox.gltf"
    result = edit_asset(ACME, dst, UP_UNITS)
    after = json.loads(dst.read_text())
    (buf,) = after["buffers"]
    data = ACME.with_suffix(".bin").read_bytes()
    assert buf["uri"] == f"ACMEBox.{hashlib.sha256(data).hexdigest()[:16]}.bin"
    assert (tmp_path / buf["uri"]).read_bytes() == data
    assert set(result.outputs) == {dst, tmp_path / buf["uri"]}
    assert after["extensionsRequired"] == ["ACME_gizmo"]
    # written again with other bytes (a bake): one buffer is left, the one it names
    edit_asset(ACME, dst, UP_UNITS, mode="bake")
    bins = sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".bin")
    assert bins == [json.loads(dst.read_text())["buffers"][0]["uri"]] and bins != [buf["uri"]]


def _gltf_with_external_image(folder: Path, image_uri: str) -> Path:
    """BoxTextured as a .gltf with an external .bin and an external PNG at ``image_uri``
    (relative to ``folder``), cut from the .glb's own chunks."""
    doc, binary = split_glb(ASSETS / "BoxTextured.glb")
    assert binary is not None
    image = doc["images"][0]
    view = doc["bufferViews"][image["bufferView"]]
    png = binary[view.get("byteOffset", 0) : view.get("byteOffset", 0) + view["byteLength"]]
    (folder / image_uri).parent.mkdir(parents=True, exist_ok=True)
    (folder / image_uri).write_bytes(png)
    doc["images"][0] = {"uri": image_uri, "mimeType": image["mimeType"]}
    doc["buffers"][0]["uri"] = "box_data.bin"
    (folder / "box_data.bin").write_bytes(binary)
    # Unknown data that must come back as it was.
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] = {
        "KHR_texture_transform": {"offset": [0.25, 0.5], "rotation": 0.3, "scale": [2, 2]}
    }
    doc.setdefault("extensionsUsed", []).append("KHR_texture_transform")
    doc["extras"] = {"studio": {"take": 7, "tags": ["a", "b"]}}
    path = folder / "box.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_external_images_copied_or_referenced(tmp_path: Path) -> None:
    src_dir = tmp_path / "src"
    src_dir.mkdir()
    src = _gltf_with_external_image(src_dir, "textures/logo.png")
    dst = tmp_path / "out" / "box.gltf"
    dst.parent.mkdir()
    result = edit_asset(src, dst, UP_UNITS)
    assert (dst.parent / "textures/logo.png").read_bytes() == (
        src_dir / "textures/logo.png"
    ).read_bytes()
    assert buffer_bytes(dst, json.loads(dst.read_text())) == buffer_bytes(
        src, json.loads(src.read_text())
    )
    assert dst in result.outputs and dst.parent / "textures/logo.png" in result.outputs
    before, after = json.loads(src.read_text()), json.loads(dst.read_text())
    for key in ("images", "materials", "textures", "samplers", "extras"):
        assert after[key] == before[key], key
    assert_close_rel(world_vertices(dst), transformed(UP_UNITS, world_vertices(src)))

    # An image outside the document's folder is referenced where it is, not copied.
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.move(src_dir / "textures/logo.png", elsewhere / "logo.png")
    before["images"][0]["uri"] = "../elsewhere/logo.png"
    src.write_text(json.dumps(before))
    dst2 = tmp_path / "deep" / "er" / "box.gltf"
    dst2.parent.mkdir(parents=True)
    edit_asset(src, dst2, UP_UNITS)
    uri = json.loads(dst2.read_text())["images"][0]["uri"]
    assert (dst2.parent / uri).resolve() == (elsewhere / "logo.png").resolve()


def test_data_uri_buffers_stay_embedded(tmp_path: Path) -> None:
    src = ASSETS / "SimpleSkin.gltf"
    edit_asset(src, tmp_path / "s.gltf", GENERAL)
    after = json.loads((tmp_path / "s.gltf").read_text())
    before = json.loads(src.read_text())
    assert [b["uri"] for b in after["buffers"]] == [b["uri"] for b in before["buffers"]]
    assert base64.b64decode(after["buffers"][0]["uri"].split(",")[1])[:4] == bytes([0, 0, 1, 0])
    assert list(tmp_path.iterdir()) == [tmp_path / "s.gltf"]


def _animate_a_root(tmp_path: Path) -> Path:
    """SimpleSkin with its rotation channel moved onto root node 1."""
    doc = json.loads((ASSETS / "SimpleSkin.gltf").read_text("utf-8-sig"))
    doc["animations"][0]["channels"][0]["target"]["node"] = 1
    path = tmp_path / "animated_root.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_animated_roots_get_a_new_root_node(tmp_path: Path) -> None:
    src = _animate_a_root(tmp_path)
    dst = tmp_path / "out.gltf"
    result = edit_asset(src, dst, UP_UNITS)
    assert result.losses == []
    before, after = json.loads(src.read_text()), json.loads(dst.read_text())
    assert after["nodes"][: len(before["nodes"])] == before["nodes"]
    new = after["nodes"][-1]
    assert new["name"] == "xformtree_root"
    assert new["children"] == before["scenes"][0]["nodes"]
    assert after["scenes"][0]["nodes"] == [len(before["nodes"])]
    np.testing.assert_allclose(np.array(new["matrix"]).reshape(4, 4).T, UP_UNITS, atol=1e-15)
    assert after["animations"] == before["animations"] and after["skins"] == before["skins"]
    assert_close_rel(world_vertices(dst), transformed(UP_UNITS, world_vertices(src)))


def test_a_root_that_would_shear_gets_a_new_root_node(tmp_path: Path) -> None:
    # A non-uniform scale (a valid T·R·S) above a root rotated -45° about X: their product
    # shears, which a node may not hold, so a new root node keeps the scale alone.
    m = sc(1.0, 3.0, 1.0)
    src = ASSETS / "Cameras.gltf"
    dst = tmp_path / "c.gltf"
    result = edit_asset(src, dst, m)
    before, after = json.loads(src.read_text("utf-8-sig")), json.loads(dst.read_text())
    assert after["nodes"][:-1] == before["nodes"]
    assert after["nodes"][-1]["name"] == "xformtree_root"
    assert result.losses == []
    assert_close_rel(world_vertices(dst), transformed(m, world_vertices(src)))


def test_a_shearing_transform_is_a_named_loss_and_strict_refuses(tmp_path: Path) -> None:
    shear = np.eye(4)
    shear[0, 1] = 0.5
    dst = tmp_path / "a.glb"
    with pytest.raises(XformtreeError, match="strict"):
        edit_asset(PINS, dst, shear, strict=True)
    assert not dst.exists()
    assert [x.code for x in plan_losses(PINS, shear).losses] == ["matrix-not-trs"]


def test_format_is_kept_and_bad_matrices_refused(tmp_path: Path) -> None:
    with pytest.raises(XformtreeError, match="keeps its format"):
        edit_asset(PINS, tmp_path / "a.gltf", np.eye(4))
    projective = np.eye(4)
    projective[3, 0] = 0.1
    with pytest.raises(XformtreeError, match="projective"):
        edit_asset(PINS, tmp_path / "a.glb", projective)
    with pytest.raises(XformtreeError, match="shape"):
        edit_asset(PINS, tmp_path / "a.glb", np.eye(3))


def test_broken_gltf_is_a_located_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.gltf"
    bad.write_text('{"asset": {"version": "2.0"},\n "nodes": [}')
    with pytest.raises(XformtreeError) as info:
        edit_asset(bad, tmp_path / "o.gltf", np.eye(4))
    assert info.value.file == str(bad) and info.value.line == 2
