"""Writes features.gltf and features.glb: a small glTF that exercises what the reader must
handle, with values chosen by hand (run from this folder: python make_features.py).

- two scenes (scene 1 is the default; scene 0 holds only `other`), a node in no scene;
- a column-major `matrix` node, TRS nodes, unnamed nodes, names needing sanitizing, two
  sibling nodes with one name;
- EXT_mesh_gpu_instancing with 3 instances (rotations as normalized int16);
- animation 0 "move": LINEAR translation (interleaved bufferView with byteStride), STEP
  scale, LINEAR rotation through a sparse accessor; animation 1 "spin": CUBICSPLINE
  rotation and translation;
- a triangle mesh (uint16 indices) used by two nodes.
"""

from __future__ import annotations

import base64
import json
import struct
import sys

import numpy as np


class Buf:
    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, raw: bytes, stride: int | None = None) -> int:
        while len(self.data) % 4:
            self.data.append(0)
        v = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if stride:
            v["byteStride"] = stride
        self.data += raw
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, arr: np.ndarray, ctype: int, kind: str, **extra: object) -> int:
        dt = {5126: "<f4", 5123: "<u2", 5122: "<i2"}[ctype]
        raw = np.ascontiguousarray(arr, dtype=dt).tobytes()
        a = {
            "bufferView": self.view(raw),
            "componentType": ctype,
            "count": len(arr),
            "type": kind,
            **extra,
        }
        if kind == "VEC3" and ctype == 5126:
            a["min"] = np.asarray(arr, dtype=np.float32).min(axis=0).tolist()
            a["max"] = np.asarray(arr, dtype=np.float32).max(axis=0).tolist()
        self.accessors.append(a)
        return len(self.accessors) - 1

    def raw_accessor(self, a: dict) -> int:
        self.accessors.append(a)
        return len(self.accessors) - 1


def build() -> dict:
    b = Buf()
    pos = b.accessor(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]), 5126, "VEC3")
    idx = b.accessor(np.array([0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2]), 5123, "SCALAR")
    # animation 0, translation: times and values interleaved in one view (stride 16)
    t_times = np.array([0.0, 1.0, 2.0], dtype="<f4")
    t_vals = np.array([[0, 0, 0], [2, 0, 0], [2, 4, 0]], dtype="<f4")
    inter = np.zeros((3, 4), dtype="<f4")
    inter[:, 0] = t_times
    inter[:, 1:] = t_vals
    iv = b.view(inter.tobytes(), stride=16)
    tin = b.raw_accessor(
        {
            "bufferView": iv,
            "componentType": 5126,
            "count": 3,
            "type": "SCALAR",
            "min": [0.0],
            "max": [2.0],
        }
    )
    tout = b.raw_accessor(
        {"bufferView": iv, "byteOffset": 4, "componentType": 5126, "count": 3, "type": "VEC3"}
    )
    s_times = b.accessor(np.array([0.5, 1.5]), 5126, "SCALAR", min=[0.5], max=[1.5])
    s_vals = b.accessor(np.array([[1, 1, 1], [2, 0.5, -1]]), 5126, "VEC3")
    # rotation through a sparse accessor: base all identity, keys 1 and 2 substituted
    r_times = b.accessor(np.array([0.0, 1.0, 3.0]), 5126, "SCALAR", min=[0.0], max=[3.0])
    base = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    h = np.sqrt(0.5)
    sub = np.array([[0, 0, h, h], [0, 0, 1.0, 0.0]], dtype="<f4")
    base_acc = b.accessor(base, 5126, "VEC4")
    acc = dict(b.accessors[base_acc])
    acc["sparse"] = {
        "count": 2,
        "indices": {
            "bufferView": b.view(np.array([1, 2], dtype="<u2").tobytes()),
            "componentType": 5123,
        },
        "values": {"bufferView": b.view(sub.tobytes())},
    }
    r_vals = b.raw_accessor(acc)
    # animation 1: CUBICSPLINE (in-tangent, value, out-tangent per key)
    c_times = b.accessor(np.array([0.0, 2.0]), 5126, "SCALAR", min=[0.0], max=[2.0])
    c_rot = b.accessor(
        np.array(
            [[0, 0, 0, 0], [0, 0, 0, 1], [0, 0.3, 0, 0], [0, 0, 0, 0], [0, h, 0, h], [0, 0, 0, 0]]
        ),
        5126,
        "VEC4",
    )
    c_tr = b.accessor(
        np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 2, 0], [3, 1, 0], [0, 0, 0]]),
        5126,
        "VEC3",
    )
    # instancing: translation float, rotation normalized int16 (x y z w), scale float
    inst_t = b.accessor(np.array([[0, 0, 0], [3, 0, 0], [0, 0, -2]]), 5126, "VEC3")
    q = np.array([[0, 0, 0, 1], [0, h, 0, h], [1, 0, 0, 0]])
    inst_r = b.accessor(np.round(q * 32767), 5122, "VEC4", normalized=True)
    inst_s = b.accessor(np.array([[1, 1, 1], [2, 2, 2], [1, 0.5, 1]]), 5126, "VEC3")
    m = np.array(  # rotate 90° about Z, scale 2 along x, translate (5, 0, 1)
        [[0, -1, 0, 5], [2, 0, 0, 0], [0, 0, 1, 1], [0, 0, 0, 1]], dtype=float
    )
    nodes = [
        {"name": "root", "children": [1, 2, 3, 4], "translation": [0, 1, 0]},
        {"name": "arm", "translation": [1, 2, 3], "rotation": [0, 0, h, h], "scale": [1, 2, 1]},
        {"name": "arm", "matrix": m.T.reshape(-1).tolist(), "mesh": 0},
        {"children": [5], "rotation": [0.5, 0.5, 0.5, 0.5]},
        {
            "name": "crowd",
            "mesh": 0,
            "translation": [0, 0, 4],
            "extensions": {
                "EXT_mesh_gpu_instancing": {
                    "attributes": {"TRANSLATION": inst_t, "ROTATION": inst_r, "SCALE": inst_s}
                }
            },
        },
        {"name": "hand: left #1", "mesh": 0, "scale": [1, 1, 3]},
        {"name": "other", "translation": [9, 9, 9]},
        {"name": "orphan"},
    ]
    doc = {
        "asset": {"version": "2.0", "generator": "xformtree tests/data/gltf/make_features.py"},
        "extensionsUsed": ["EXT_mesh_gpu_instancing"],
        "scene": 1,
        "scenes": [{"name": "side", "nodes": [6]}, {"name": "main", "nodes": [0]}],
        "nodes": nodes,
        "meshes": [
            {"name": "tetra", "primitives": [{"attributes": {"POSITION": pos}, "indices": idx}]}
        ],
        "animations": [
            {
                "name": "move",
                "samplers": [
                    {"input": tin, "output": tout},
                    {"input": s_times, "output": s_vals, "interpolation": "STEP"},
                    {"input": r_times, "output": r_vals, "interpolation": "LINEAR"},
                ],
                "channels": [
                    {"sampler": 0, "target": {"node": 1, "path": "translation"}},
                    {"sampler": 1, "target": {"node": 5, "path": "scale"}},
                    {"sampler": 2, "target": {"node": 3, "path": "rotation"}},
                ],
            },
            {
                "name": "spin",
                "samplers": [
                    {"input": c_times, "output": c_rot, "interpolation": "CUBICSPLINE"},
                    {"input": c_times, "output": c_tr, "interpolation": "CUBICSPLINE"},
                ],
                "channels": [
                    {"sampler": 0, "target": {"node": 0, "path": "rotation"}},
                    {"sampler": 1, "target": {"node": 1, "path": "translation"}},
                ],
            },
        ],
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": len(b.data)}],
    }
    return doc, bytes(b.data)


def glb(doc: dict, data: bytes) -> bytes:
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    data += b"\0" * (-len(data) % 4)
    total = 12 + 8 + len(js) + 8 + len(data)
    out = struct.pack("<III", 0x46546C67, 2, total)
    out += struct.pack("<II", len(js), 0x4E4F534A) + js
    out += struct.pack("<II", len(data), 0x004E4942) + data
    return out


def main() -> None:
    doc, data = build()
    with open("features.glb", "wb") as fh:
        fh.write(glb(doc, data))
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(
        data
    ).decode("ascii")
    with open("features.gltf", "w") as fh:
        json.dump(doc, fh, indent=1)
        fh.write("\n")
    sys.stdout.write("wrote features.gltf, features.glb\n")


if __name__ == "__main__":
    main()
