"""glTF reader: world matrices against a hand-written composition and trimesh's node
matrices, at the authored pose and at times before, at, between and after the keys.

The references never use the reader: the test parses the JSON (and GLB chunks) itself,
decodes accessors with plain numpy, composes T·R·S by hand, samples animations with its
own formulas (scipy's Slerp for LINEAR rotations) and takes trimesh's per-edge local
matrices (its graph.get() rounds near-rigid products by up to 1.5e-6, so the test composes
trimesh's unrounded edge matrices itself).
"""

from __future__ import annotations

import base64
import json
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

import xformtree

DATA = Path(__file__).parent / "data"
REAL = DATA / "meshes" / "real"
PINS = REAL / "mikedh/trimesh/models/pins.glb"
POLE = REAL / "mikedh/trimesh/models/simple_pole.glb"
BUILDING = REAL / "mikedh/trimesh/models/no_indices_3storybuilding.glb"
ACME = REAL / "donmccurdy/glTF-Transform/packages/cli/test/in/ACMEBox.gltf"
BOX = DATA / "gltf" / "BoxAnimated.gltf"
FEATURES = DATA / "gltf" / "features.gltf"
FEATURES_GLB = DATA / "gltf" / "features.glb"
REAL_FILES = [PINS, POLE, BUILDING, ACME, BOX]


# ---- an independent reading of the file --------------------------------------------------


def read_json(path: Path) -> tuple[dict, bytes | None]:
    data = path.read_bytes()
    if data[:4] != b"glTF":
        return json.loads(data), None
    n_json = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n_json])
    rest = data[20 + n_json :]
    return doc, rest[8:] if rest else None


def pack_glb(doc: dict, binary: bytes | None) -> bytes:
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js
    if binary is not None:
        binary += b"\0" * (-len(binary) % 4)
        body += struct.pack("<II", len(binary), 0x004E4942) + binary
    return struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body


def accessor(doc: dict, binary: bytes | None, i: int, base: Path | None = None) -> np.ndarray:
    """Float accessors and normalized int16 only (what the test files use), with stride
    and sparse substitution, written plainly. Buffers: the GLB ``binary``, data URIs, or
    files named relative to the folder ``base``."""
    acc = doc["accessors"][i]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]]
    view = doc["bufferViews"][acc["bufferView"]]
    uri = doc["buffers"][view["buffer"]].get("uri")
    if uri is None:
        buf = binary
    elif uri.startswith("data:"):
        buf = base64.b64decode(uri.split(",", 1)[1])
    else:
        buf = (base / uri).read_bytes()
    dt, size = {5126: ("<f4", 4), 5122: ("<i2", 2)}[acc["componentType"]]
    stride = view.get("byteStride", width * size)
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    rows = [
        np.frombuffer(buf, dtype=dt, count=width, offset=start + k * stride)
        for k in range(acc["count"])
    ]
    out = np.array(rows, dtype=np.float64)
    if acc.get("normalized"):
        out = np.maximum(out / 32767.0, -1.0)
    if "sparse" in acc:
        sp = acc["sparse"]
        iv = doc["bufferViews"][sp["indices"]["bufferView"]]
        vv = doc["bufferViews"][sp["values"]["bufferView"]]
        idx = np.frombuffer(buf, "<u2", sp["count"], iv.get("byteOffset", 0))
        vals = np.frombuffer(buf, dt, sp["count"] * width, vv.get("byteOffset", 0))
        out[idx.astype(int)] = vals.reshape(-1, width)
    return out


def quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    n = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def trs(t=(0, 0, 0), r=(0, 0, 0, 1), s=(1, 1, 1)) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = quat_matrix(*r) @ np.diag(s)
    m[:3, 3] = t
    return m


def node_local(node: dict, over: dict | None = None) -> np.ndarray:
    over = over or {}
    if "matrix" in node and not over:
        return np.array(node["matrix"], dtype=float).reshape(4, 4).T  # column-major
    return trs(
        over.get("translation", node.get("translation", (0, 0, 0))),
        over.get("rotation", node.get("rotation", (0, 0, 0, 1))),
        over.get("scale", node.get("scale", (1, 1, 1))),
    )


def hand_worlds(doc: dict, overrides: dict | None = None) -> dict[int, np.ndarray]:
    """World matrix of every node of the default scene, composed down from the roots."""
    overrides = overrides or {}
    out: dict[int, np.ndarray] = {}
    scene = doc["scenes"][doc.get("scene", 0)]
    stack = [(r, np.eye(4)) for r in scene["nodes"]]
    while stack:
        i, parent = stack.pop()
        out[i] = parent @ node_local(doc["nodes"][i], overrides.get(i))
        stack.extend((c, out[i]) for c in doc["nodes"][i].get("children", []))
    return out


def trimesh_worlds(path: Path, tmp: Path) -> dict[int, np.ndarray]:
    """trimesh's world matrix of each node: every node renamed n<i> in a copy (so trimesh's
    frame names are known), then trimesh's edge matrices composed up to its base frame."""
    import trimesh

    doc, binary = read_json(path)
    for i, node in enumerate(doc["nodes"]):
        node["name"] = f"n{i}"
    copy = tmp / path.name
    if path.suffix == ".glb":
        copy.write_bytes(pack_glb(doc, binary))
    else:
        copy.write_text(json.dumps(doc))
        for b in doc.get("buffers", []) + doc.get("images", []):
            if "uri" in b and not b["uri"].startswith("data:"):
                shutil.copy(path.parent / b["uri"], tmp / b["uri"])
    scene = trimesh.load(copy, force="scene")
    tf = scene.graph.transforms
    out = {}
    for i in range(len(doc["nodes"])):
        name = f"n{i}"
        if name not in tf.parents:
            continue
        m = np.eye(4)
        while name in tf.parents:
            parent = tf.parents[name]
            m = np.asarray(tf.edge_data[(parent, name)].get("matrix", np.eye(4))) @ m
            name = parent
        out[i] = m
    return out


# ---- static worlds ---------------------------------------------------------------------------


@pytest.mark.parametrize("path", REAL_FILES + [FEATURES, FEATURES_GLB], ids=lambda p: p.name)
def test_authored_worlds_equal_hand_and_trimesh(path: Path, tmp_path: Path) -> None:
    scene = xformtree.load(path)
    doc, _ = read_json(path)
    hand = hand_worlds(doc)
    tm = trimesh_worlds(path, tmp_path)
    world = scene.world()
    node_frames = [(f, int(n)) for f, n in enumerate(scene.nodes) if n >= 0]
    assert sorted(n for _, n in node_frames) == sorted(hand), "frames = the scene's nodes"
    for f, n in node_frames:
        np.testing.assert_allclose(world[f], hand[n], atol=1e-9, err_msg=f"node {n}")
        np.testing.assert_allclose(world[f], tm[n], atol=1e-9, err_msg=f"trimesh node {n}")


def test_paths_follow_the_naming_rules() -> None:
    scene = xformtree.load(FEATURES)
    assert scene.paths()[:6] == [
        "/root",
        "/root/arm",
        "/root/arm_2",  # a second "arm" among siblings: _<node index>
        "/root/node_3",  # unnamed
        "/root/node_3/hand__left__1",  # "hand: left #1" sanitized
        "/root/crowd",
    ]
    assert scene.nodes.tolist() == [0, 1, 2, 3, 5, 4, -1, -1, -1]
    pole = xformtree.load(POLE)
    assert all(p.rsplit("/", 1)[-1].startswith("node_") for p in pole.paths())
    assert pole.paths()[1] == f"/node_0/node_{pole.nodes[1]}"
    pins = xformtree.load(PINS)
    assert "/world/dowel_1_10_6_8_7" in pins.paths()  # "dowel#1:10:6:8:7"


def test_instances_are_frames_below_their_node() -> None:
    doc, _ = read_json(FEATURES)
    scene = xformtree.load(FEATURES)
    crowd = scene.index("/root/crowd")
    ext = doc["nodes"][4]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]
    t = accessor(doc, None, ext["TRANSLATION"])
    r = accessor(doc, None, ext["ROTATION"])
    s = accessor(doc, None, ext["SCALE"])
    hand = hand_worlds(doc)
    for i in range(3):
        j = scene.index(f"/root/crowd/instance_{i}")
        assert scene.parents[j] == crowd
        np.testing.assert_allclose(
            scene.world()[j], hand[4] @ trs(t[i], r[i], s[i]), atol=1e-9, err_msg=f"instance {i}"
        )
    assert scene.frames[j].mesh_source is not None
    assert scene.frames[crowd].mesh_source is None  # the instances draw the mesh


def test_scene_option_picks_another_scene() -> None:
    side = xformtree.load(FEATURES, scene=0)
    assert side.paths() == ["/other"]
    assert xformtree.load(FEATURES, scene="side").paths() == ["/other"]
    np.testing.assert_allclose(side.world()[0], trs((9, 9, 9)), atol=1e-12)
    with pytest.raises(xformtree.XformtreeError, match="no scene 5"):
        xformtree.load(FEATURES, scene=5)


# ---- animations ------------------------------------------------------------------------------


def sample_linear(times, values, t):
    t = min(max(t, times[0]), times[-1])
    return np.array([np.interp(t, times, values[:, c]) for c in range(values.shape[1])])


def sample_slerp(times, xyzw, t):
    from scipy.spatial.transform import Rotation, Slerp

    t = min(max(t, times[0]), times[-1])
    return Slerp(times, Rotation.from_quat(xyzw))([t]).as_quat()[0]


def sample_step(times, values, t):
    k = max(0, int(np.searchsorted(times, t, side="right")) - 1)
    return values[k]


def sample_cubic(times, values, t):
    """glTF's Hermite spline, one key interval, written from the spec's formula."""
    v = values.reshape(len(times), 3, -1)
    t = min(max(t, times[0]), times[-1])
    k = min(max(0, int(np.searchsorted(times, t, side="right")) - 1), len(times) - 2)
    td = times[k + 1] - times[k]
    s = (t - times[k]) / td
    p0, m0 = v[k, 1], td * v[k, 2]
    p1, m1 = v[k + 1, 1], td * v[k + 1, 0]
    return (
        (2 * s**3 - 3 * s**2 + 1) * p0
        + (s**3 - 2 * s**2 + s) * m0
        + (-2 * s**3 + 3 * s**2) * p1
        + (s**3 - s**2) * m1
    )


def hand_animated(
    doc: dict, anim: int, t: float, binary: bytes | None = None, base: Path | None = None
) -> dict[int, dict]:
    over: dict[int, dict] = {}
    a = doc["animations"][anim]
    for ch in a["channels"]:
        smp = a["samplers"][ch["sampler"]]
        times = accessor(doc, binary, smp["input"], base)[:, 0]
        values = accessor(doc, binary, smp["output"], base)
        path = ch["target"]["path"]
        interp = smp.get("interpolation", "LINEAR")
        if interp == "STEP":
            v = sample_step(times, values, t)
        elif interp == "CUBICSPLINE":
            v = sample_cubic(times, values, t)
            if path == "rotation":
                v = v / np.linalg.norm(v)
        elif path == "rotation":
            v = sample_slerp(times, values, t)
        else:
            v = sample_linear(times, values, t)
        over.setdefault(ch["target"]["node"], {})[path] = v
    return over


TIMES = [-1.0, 0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.6, 3.0, 7.5]


@pytest.mark.parametrize("anim", [0, 1, "spin"])
@pytest.mark.parametrize("time", TIMES)
def test_animated_worlds_equal_hand_sampling(anim, time: float) -> None:
    doc, _ = read_json(FEATURES)
    index = 1 if anim == "spin" else anim
    hand = hand_worlds(doc, hand_animated(doc, index, time))
    for path in (FEATURES, FEATURES_GLB):
        scene = xformtree.load(path, animation=anim)
        world = scene.world(time)
        for f, n in enumerate(scene.nodes.tolist()):
            if n >= 0:
                np.testing.assert_allclose(
                    world[f], hand[n], atol=1e-9, err_msg=f"{path.name} node {n} t={time}"
                )


@pytest.mark.parametrize("anim", [0, 1])
@pytest.mark.parametrize("time", [-1.0, 0.0, 0.6, 1.25, 1.5, 1.875, 2.5, 3.0, 3.7083, 9.0])
def test_public_animated_sample_equals_hand_sampling(anim: int, time: float) -> None:
    doc, _ = read_json(BOX)
    hand = hand_worlds(doc, hand_animated(doc, anim, time))
    scene = xformtree.load(BOX, animation=anim)
    world = scene.world(time)
    for f, n in enumerate(scene.nodes.tolist()):
        np.testing.assert_allclose(world[f], hand[n], atol=1e-9, err_msg=f"node {n} t={time}")


def test_time_range_and_authored_pose_without_time() -> None:
    scene = xformtree.load(FEATURES)
    assert scene.time_range == (0.0, 3.0)
    assert scene.time_unit == "seconds"
    assert xformtree.load(FEATURES, animation=1).time_range == (0.0, 2.0)
    doc, _ = read_json(FEATURES)
    hand = hand_worlds(doc)
    i = scene.index("/root/node_3")
    np.testing.assert_allclose(scene.world()[i], hand[3], atol=1e-12)


def test_cubic_rotation_is_normalized_and_step_holds() -> None:
    scene = xformtree.load(FEATURES, animation="spin")
    r = scene.local(1.0)[scene.index("/root")][:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    move = xformtree.load(FEATURES)
    hand_frame = move.index("/root/node_3/hand__left__1")
    # STEP scale keys at 0.5 (1,1,1) and 1.5 (2,0.5,-1): held until the next key
    np.testing.assert_allclose(np.diag(move.local(1.49)[hand_frame])[:3], (1, 1, 1))
    np.testing.assert_allclose(np.diag(move.local(1.5)[hand_frame])[:3], (2, 0.5, -1))


def test_mesh_source_reads_primitives_in_node_space() -> None:
    import trimesh

    scene = xformtree.load(PINS)
    src = scene.frames[scene.index("/world/dowel_1_10_6_8_7")].mesh_source
    assert src.label.startswith("mesh ") and src.file == str(PINS) and src.exists()
    meshes = src.load()
    tm = trimesh.load(PINS, force="scene")
    geom = tm.geometry[src.name] if src.name in tm.geometry else None
    assert meshes and meshes[0].vertices.shape[1] == 3
    if geom is not None:
        assert meshes[0].n_faces == len(geom.faces)
        np.testing.assert_allclose(
            np.sort(meshes[0].vertices, axis=0), np.sort(geom.vertices, axis=0), atol=1e-6
        )
    building = xformtree.load(BUILDING)  # non-indexed triangles
    got = building.frames[1].mesh_source.load()
    assert got[0].n_faces * 3 == got[0].n_vertices
