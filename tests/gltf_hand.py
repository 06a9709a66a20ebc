"""glTF decoded by hand for the tests, from the layout of the glTF 2.0 specification (GLB
chunks, buffers, accessors, node TRS), and world-space vertices as trimesh composes them:
expected values that never come from xformtree."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

#: Public glTF files the asset tests edit (attribution in data/SOURCES.md).
DATA = Path(__file__).parent / "data"
ASSETS = DATA / "assets"
MESHES = DATA / "meshes" / "real"
ACME = MESHES / "donmccurdy/glTF-Transform/packages/cli/test/in/ACMEBox.gltf"
PINS = MESHES / "mikedh/trimesh/models/pins.glb"
NO_INDICES = MESHES / "mikedh/trimesh/models/no_indices_3storybuilding.glb"

_DT = {5126: "<f4", 5123: "<u2", 5125: "<u4", 5121: "<u1", 5122: "<i2"}
_N = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def load(path: Path) -> tuple[dict, list[bytes]]:
    """The JSON document and every buffer's bytes (GLB BIN chunk, data URI or file)."""
    doc, binary = document(path)
    buffers = []
    for _, data in buffer_bytes(path, doc):
        buffers.append(binary or b"" if data is None else data)
    return doc, buffers


def accessor(doc: dict, buffers: list[bytes], i: int) -> np.ndarray:
    acc = doc["accessors"][i]
    view = doc["bufferViews"][acc["bufferView"]]
    dt = np.dtype(_DT[acc["componentType"]])
    n = _N[acc["type"]]
    stride = view.get("byteStride", dt.itemsize * n)
    base = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    data = buffers[view["buffer"]]
    rows = [
        np.frombuffer(data, dt, n, base + k * stride) for k in range(acc["count"])
    ]  # a loop is fine for test-sized accessors
    out = np.array(rows, dtype=float).reshape(acc["count"], n)
    if acc.get("normalized") and acc["componentType"] == 5123:
        out = out / 65535.0
    return out


def image_bytes(doc: dict, buffers: list[bytes]) -> list[tuple[str | None, bytes | str]]:
    out = []
    for img in doc.get("images", []):
        if "bufferView" in img:
            v = doc["bufferViews"][img["bufferView"]]
            off = v.get("byteOffset", 0)
            out.append((img.get("mimeType"), buffers[v["buffer"]][off : off + v["byteLength"]]))
        else:
            out.append((img.get("mimeType"), img["uri"]))
    return out


def unedited_accessors(doc: dict, buffers: list[bytes]) -> list[tuple[str, bytes]]:
    """The accessors a bake keeps (all but POSITION, NORMAL, TANGENT and indices), as
    (semantic, value bytes), in mesh order."""
    out = []
    for mesh in doc.get("meshes", []):
        for prim in mesh["primitives"]:
            for name, i in sorted(prim["attributes"].items()):
                if name not in ("POSITION", "NORMAL", "TANGENT"):
                    out.append((name, accessor(doc, buffers, i).tobytes()))
    return out


def world_vertices(path: Path) -> np.ndarray:
    scene = trimesh.load(path, force="scene", process=False)
    return np.concatenate(
        [
            trimesh.transform_points(scene.geometry[g].vertices, scene.graph[n][0])
            for n in scene.graph.nodes_geometry
            for g in [scene.graph[n][1]]
        ]
    )


def transformed(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ m[:3, :3].T + m[:3, 3]


def assert_same_points(actual: np.ndarray, expected: np.ndarray) -> None:
    """Same multiset of points to 1e-6 relative (order free: duplicated meshes move)."""
    assert actual.shape == expected.shape
    scale = max(1.0, float(np.abs(expected).max()))
    d, _ = cKDTree(actual).query(expected)
    assert d.max() <= 1e-6 * scale, d.max()
    d, _ = cKDTree(expected).query(actual)
    assert d.max() <= 1e-6 * scale, d.max()


def split_glb(path: Path) -> tuple[dict, bytes | None]:
    """The JSON and BIN chunk of a .glb (the layout from the glTF 2.0 specification)."""
    raw = path.read_bytes()
    assert raw[:4] == b"glTF"
    pos, doc, binary = 12, None, None
    while pos < len(raw):
        size, kind = struct.unpack_from("<II", raw, pos)
        body = raw[pos + 8 : pos + 8 + size]
        if kind == 0x4E4F534A:
            doc = json.loads(body)
        elif kind == 0x004E4942:
            binary = body
        pos += 8 + size
    assert doc is not None
    return doc, binary


def document(path: Path) -> tuple[dict, bytes | None]:
    if path.suffix == ".glb":
        return split_glb(path)
    return json.loads(path.read_text("utf-8-sig")), None


def buffer_bytes(path: Path, doc: dict) -> list[tuple[int, bytes | None]]:
    """Each buffer's byteLength and its bytes (external files read; data URIs decoded)."""
    out = []
    for b in doc.get("buffers", []):
        uri = b.get("uri")
        if uri is None:
            data = None  # the GLB BIN chunk, compared separately
        elif uri.startswith("data:"):
            data = base64.b64decode(uri.split(",", 1)[1])
        else:
            data = (path.parent / uri).read_bytes()
        out.append((b["byteLength"], data))
    return out


def trs_matrix(node: dict) -> np.ndarray:
    """A node's local matrix, from its column-major matrix or scipy's quaternion (x y z w)."""
    if "matrix" in node:
        return np.array(node["matrix"], dtype=float).reshape(4, 4).T
    m = np.eye(4)
    rot = Rotation.from_quat(node.get("rotation", [0, 0, 0, 1])).as_matrix()
    m[:3, :3] = rot @ np.diag(node.get("scale", [1, 1, 1]))
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def skinned_vertices(path: Path) -> np.ndarray:
    """World positions of skinned meshes at their authored pose, by hand: the sum over
    joints of weight · (joint world · inverse bind matrix) · vertex."""
    doc, bufs = load(path)
    nodes = doc["nodes"]
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}

    def world(i: int) -> np.ndarray:
        return trs_matrix(nodes[i]) if i not in parent else world(parent[i]) @ trs_matrix(nodes[i])

    out = []
    for node in nodes:
        if "skin" not in node:
            continue
        skin = doc["skins"][node["skin"]]
        ibm = accessor(doc, bufs, skin["inverseBindMatrices"]).reshape(-1, 4, 4)
        joints = [world(j) @ ibm[k].T for k, j in enumerate(skin["joints"])]
        for prim in doc["meshes"][node["mesh"]]["primitives"]:
            attrs = prim["attributes"]
            pos = accessor(doc, bufs, attrs["POSITION"])
            js = accessor(doc, bufs, attrs["JOINTS_0"]).astype(int)
            ws = accessor(doc, bufs, attrs["WEIGHTS_0"])
            for p, jrow, wrow in zip(pos, js, ws, strict=True):
                mat = sum(w * joints[j] for j, w in zip(jrow, wrow, strict=True))
                out.append((mat @ np.append(p, 1.0))[:3])
    return np.array(out)


def assert_close_rel(actual: np.ndarray, expected: np.ndarray, msg: str = "") -> None:
    scale = max(1.0, float(np.abs(expected).max()))
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-6 * scale, err_msg=msg)
