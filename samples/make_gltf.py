"""Writes samples/crane.gltf: a tower crane with an 8-second animation (glTF 2.0, one file,
the buffer as a data URI). Deterministic: re-running it reproduces the committed file.

    .venv/bin/python samples/make_gltf.py

Nodes (Y up, metres): /crane (the base) > tower > jib > trolley > hook, plus a
counterweight on the jib. Animation 0 "work", in seconds:
- jib rotation, LINEAR: a full turn about Y in 90° steps at t = 0, 2, 4, 6, 8;
- trolley translation, CUBICSPLINE: out along the jib from x = 2 to x = 9 and back;
- hook translation, STEP: down 6 m at t = 3, back up at t = 6.
Each node but the crane root has a box mesh in its own coordinates.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np

OUT = Path(__file__).with_name("crane.gltf")
H = float(np.sqrt(0.5))


class Blob:
    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def add(self, arr: np.ndarray, kind: str, ctype: int = 5126, bounds: bool = False) -> int:
        a = np.ascontiguousarray(arr, dtype="<f4" if ctype == 5126 else "<u2")
        self.views.append({"buffer": 0, "byteOffset": len(self.data), "byteLength": a.nbytes})
        self.data += a.tobytes()
        while len(self.data) % 4:
            self.data.append(0)
        acc = {"bufferView": len(self.views) - 1, "componentType": ctype, "count": len(a)}
        acc["type"] = kind
        if bounds:
            flat = a.reshape(len(a), -1).astype(float)
            acc["min"], acc["max"] = flat.min(axis=0).tolist(), flat.max(axis=0).tolist()
        self.accessors.append(acc)
        return len(self.accessors) - 1


def box(blob: Blob, lo: tuple[float, ...], hi: tuple[float, ...]) -> dict:
    """A box mesh from corner lo to corner hi: 8 vertices, 12 outward triangles."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = [[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]
    faces = [
        [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # -x, +x
        [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # -y, +y
        [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # -z, +z
    ]  # fmt: skip
    pos = blob.add(np.array(v), "VEC3", bounds=True)
    idx = blob.add(np.array(faces).reshape(-1), "SCALAR", ctype=5123)
    return {"primitives": [{"attributes": {"POSITION": pos}, "indices": idx}]}


def build() -> dict:
    b = Blob()
    meshes = [
        dict(name="tower", **box(b, (-0.5, 0, -0.5), (0.5, 20, 0.5))),
        dict(name="jib", **box(b, (-4, -0.5, -0.4), (12, 0.5, 0.4))),
        dict(name="trolley", **box(b, (-0.4, -0.6, -0.4), (0.4, 0, 0.4))),
        dict(name="hook", **box(b, (-0.2, -0.5, -0.2), (0.2, 0, 0.2))),
        dict(name="counterweight", **box(b, (-1, -1, -1), (1, 1, 1))),
    ]
    t_jib = b.add(np.array([0.0, 2.0, 4.0, 6.0, 8.0]), "SCALAR", bounds=True)
    r_jib = b.add(
        np.array([[0, 0, 0, 1], [0, H, 0, H], [0, 1, 0, 0], [0, H, 0, -H], [0, 0, 0, -1]]), "VEC4"
    )
    t_trolley = b.add(np.array([0.0, 4.0, 8.0]), "SCALAR", bounds=True)
    # (in-tangent, value, out-tangent) per key; the tangents are velocities in m/s
    trolley = [[0, 0, 0], [2, -0.6, 0], [0, 0, 0], [0, 0, 0], [9, -0.6, 0], [0, 0, 0],
               [0, 0, 0], [2, -0.6, 0], [0, 0, 0]]  # fmt: skip
    v_trolley = b.add(np.array(trolley), "VEC3")
    t_hook = b.add(np.array([0.0, 3.0, 6.0]), "SCALAR", bounds=True)
    v_hook = b.add(np.array([[0, -1, 0], [0, -7, 0], [0, -1, 0]]), "VEC3")
    nodes = [
        {"name": "crane", "children": [1], "translation": [10, 0, -5]},
        {"name": "tower", "children": [2], "mesh": 0},
        {"name": "jib", "children": [3, 5], "translation": [0, 20, 0], "mesh": 1},
        {"name": "trolley", "children": [4], "translation": [2, -0.6, 0], "mesh": 2},
        {"name": "hook", "translation": [0, -1, 0], "mesh": 3},
        {"name": "counterweight", "translation": [-3, -0.5, 0], "scale": [1, 0.5, 0.5], "mesh": 4},
    ]
    return {
        "asset": {"version": "2.0", "generator": "xformtree samples/make_gltf.py"},
        "scene": 0,
        "scenes": [{"name": "site", "nodes": [0]}],
        "nodes": nodes,
        "meshes": meshes,
        "animations": [
            {
                "name": "work",
                "samplers": [
                    {"input": t_jib, "output": r_jib, "interpolation": "LINEAR"},
                    {"input": t_trolley, "output": v_trolley, "interpolation": "CUBICSPLINE"},
                    {"input": t_hook, "output": v_hook, "interpolation": "STEP"},
                ],
                "channels": [
                    {"sampler": 0, "target": {"node": 2, "path": "rotation"}},
                    {"sampler": 1, "target": {"node": 3, "path": "translation"}},
                    {"sampler": 2, "target": {"node": 4, "path": "translation"}},
                ],
            }
        ],
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [
            {
                "byteLength": len(b.data),
                "uri": "data:application/octet-stream;base64,"
                + base64.b64encode(bytes(b.data)).decode("ascii"),
            }
        ],
    }


def text() -> str:
    return json.dumps(build(), indent=1) + "\n"


if __name__ == "__main__":
    OUT.write_text(text())
