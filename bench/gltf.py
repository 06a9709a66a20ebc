"""Reading a big glTF: ``xformtree.load(file).world()`` vs trimesh and vs the floor.

Run: .venv/bin/python bench/gltf.py [--nodes 100000] [--repeat 3] [--file out/bench.glb]

A random tree of ``--nodes`` named nodes (each node's parent drawn uniformly from the nodes
before it, a few roots; translation, rotation and scale on every node, a matrix on every
tenth), one small mesh on every hundredth node, and one animation (a LINEAR rotation
channel on 1% of the nodes) is written once to a .glb (kept at ``--file``, regenerated
when the node count differs). Then, each the best of ``--repeat`` rounds in which the
measured functions take turns:

- ``floor``      ``json.loads`` of the JSON chunk plus a plain numpy read of every
                 animation accessor (``np.frombuffer`` on the BIN chunk): what any reader
                 must at least do
- ``xformtree``  ``xformtree.load(file).world()``: parse, frames and paths, the local
                 matrices, the batched composition (and ``world(t)`` at one time, reported
                 apart)
- ``trimesh``    ``trimesh.load(file, force="scene")`` and every node's world matrix
                 (``scene.graph.get``), once (it takes long)

Ratios printed: trimesh / xformtree (target >= 20) and xformtree / floor (target <= 2),
the latter also in CPU time (steadier when other processes share the cores).
World matrices are cross-checked against trimesh's (max |difference|). Not a test: the
machine is shared and the numbers are noisy.
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"  # before numpy is imported

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import struct  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import xformtree  # noqa: E402

ROOTS = 8


def generate(path: Path, n: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    idx = np.arange(n)
    parents = np.where(idx < ROOTS, -1, (rng.random(n) * idx).astype(np.int64))
    t = rng.normal(scale=2.0, size=(n, 3))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    s = rng.uniform(0.5, 2.0, size=(n, 3))
    children: list[list[int]] = [[] for _ in range(n)]
    for i, p in enumerate(parents.tolist()):
        if p >= 0:
            children[p].append(i)
    nodes = []
    for i in range(n):
        node: dict = {"name": f"node{i}"}
        if i % 10 == 9:
            m = np.eye(4)
            m[:3, 3] = t[i]
            node["matrix"] = m.T.reshape(-1).tolist()
        else:
            node["translation"] = t[i].tolist()
            node["rotation"] = q[i].tolist()
            node["scale"] = s[i].tolist()
        if children[i]:
            node["children"] = children[i]
        if i % 100 == 0:
            node["mesh"] = 0
        nodes.append(node)
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype="<f4")
    animated = np.arange(0, n, 100) + 1
    animated = animated[animated % 10 != 9]
    times = np.linspace(0, 4, 9, dtype="<f4")
    keys = rng.normal(size=(len(animated), len(times), 4)).astype("<f4")
    keys /= np.linalg.norm(keys, axis=2, keepdims=True)
    blob = bytearray(pos.tobytes()) + times.tobytes()
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
         "min": [0, 0, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5126, "count": len(times), "type": "SCALAR",
         "min": [0.0], "max": [4.0]},
    ]  # fmt: skip
    views = [
        {"buffer": 0, "byteOffset": 0, "byteLength": 36},
        {"buffer": 0, "byteOffset": 36, "byteLength": times.nbytes},
    ]
    samplers, channels = [], []
    for k, node in enumerate(animated.tolist()):
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": keys[k].nbytes})
        blob += keys[k].tobytes()
        accessors.append(
            {"bufferView": len(views) - 1, "componentType": 5126, "count": len(times),
             "type": "VEC4"}
        )  # fmt: skip
        samplers.append({"input": 1, "output": len(accessors) - 1})
        channels.append({"sampler": k, "target": {"node": node, "path": "rotation"}})
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": np.flatnonzero(parents < 0).tolist()}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "animations": [{"samplers": samplers, "channels": channels}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob)}],
    }
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    out = struct.pack("<III", 0x46546C67, 2, 28 + len(js) + len(blob))
    out += struct.pack("<II", len(js), 0x4E4F534A) + js
    out += struct.pack("<II", len(blob), 0x004E4942) + bytes(blob)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(out)


def floor(path: Path) -> float:
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n])
    binary = memoryview(data)[28 + n :]
    total = 0.0
    for acc in doc["accessors"]:
        view = doc["bufferViews"][acc["bufferView"]]
        width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]]
        arr = np.frombuffer(binary, "<f4", acc["count"] * width, view["byteOffset"])
        total += float(arr[0])
    return total + len(doc["nodes"])


def interleaved(fns: list, repeat: int) -> tuple[list[float], list[float]]:
    """Best wall time and best CPU time of each function over ``repeat`` rounds, the
    functions taking turns in each round (on a shared machine the load drifts; taking
    turns exposes each to it, and CPU time leaves out the waits for a core)."""
    best = [float("inf")] * len(fns)
    cpu = [float("inf")] * len(fns)
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            gc.collect()
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            best[k] = min(best[k], time.perf_counter() - t0)
            cpu[k] = min(cpu[k], time.process_time() - c0)
    return best, cpu


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--nodes", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--file", default="out/bench_gltf.glb")
    args = ap.parse_args()
    path = Path(args.file)
    meta = path.with_suffix(".nodes")
    if not path.exists() or not meta.exists() or meta.read_text() != str(args.nodes):
        generate(path, args.nodes)
        meta.write_text(str(args.nodes))
    print(f"{path}: {args.nodes} nodes, {path.stat().st_size / 1e6:.1f} MB")
    (t_floor, t_ours, t_anim), (c_floor, c_ours, c_anim) = interleaved(
        [
            lambda: floor(path),
            lambda: xformtree.load(path).world(),
            lambda: xformtree.load(path).world(1.7),
        ],
        args.repeat,
    )
    import trimesh

    t0 = time.perf_counter()
    tm = trimesh.load(path, force="scene")
    tm_worlds = {name: tm.graph.get(name)[0] for name in tm.graph.nodes if name != "world"}
    t_tm = time.perf_counter() - t0
    scene = xformtree.load(path)
    world = scene.world()
    diff = max(
        float(np.abs(world[i] - tm_worlds[p.rsplit("/", 1)[-1]]).max())
        for i, p in enumerate(scene.paths())
        if p.rsplit("/", 1)[-1] in tm_worlds
    )
    print(f"floor (json.loads + numpy accessors) {t_floor * 1e3:9.1f} ms")
    print(f"xformtree load + world              {t_ours * 1e3:9.1f} ms")
    print(f"xformtree load + world(t) animated  {t_anim * 1e3:9.1f} ms")
    print(f"trimesh load + every node's world   {t_tm * 1e3:9.1f} ms")
    print(f"trimesh / xformtree = {t_tm / t_ours:.1f}x (target >= 20)")
    print(
        f"xformtree / floor = {t_ours / t_floor:.2f}x (target <= 2; CPU time "
        f"{c_ours / c_floor:.2f}x, animated {c_anim / c_floor:.2f}x)"
    )
    print(f"max |world - trimesh world| = {diff:.2e} (trimesh's get() rounds near-rigid ones)")


if __name__ == "__main__":
    main()
