"""The glTF scene walk: frame order, parents and paths against a plain depth-first walk
written here, on random forests (shuffled node indices, deep chains, wide fans, several
roots, nodes of no scene, a child listed twice, clashing and missing names), and a deep
chain whose world translations are summed by hand."""

from __future__ import annotations

import json
import random
import re
from pathlib import Path

import numpy as np
import pytest

import xformtree

NAMES = ["a", "b", "a_3", "x y", "", None, "a", "b_1", "node_2", "q/r"]


def forest(seed: int) -> tuple[dict, list[int]]:
    """A glTF document and the roots of its scene 0 (some parentless nodes left out)."""
    rng = random.Random(seed)
    n = rng.choice([1, 2, 7, 40, 300])
    chain = rng.random() < 0.4
    parent = [
        -1 if i == 0 or rng.random() < 0.1 else (i - 1 if chain else rng.randrange(i))
        for i in range(n)
    ]
    index = list(range(n))
    rng.shuffle(index)  # node i of the tree is glTF node index[i]
    nodes: list[dict] = [{} for _ in range(n)]
    for i in range(n):
        kids = [index[c] for c in range(n) if parent[c] == i]
        rng.shuffle(kids)
        node = nodes[index[i]]
        if kids:
            node["children"] = kids + ([kids[0]] if rng.random() < 0.05 else [])
        name = rng.choice(NAMES)
        if name is not None:
            node["name"] = name
        node["translation"] = [rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)]
    tops = [index[i] for i in range(n) if parent[i] < 0]
    rng.shuffle(tops)
    roots = [r for r in tops if rng.random() < 0.8] or tops[:1]
    doc = {"asset": {"version": "2.0"}, "scenes": [{"nodes": roots}], "nodes": nodes}
    return doc, roots


def hand_walk(doc: dict, roots: list[int]) -> tuple[list[int], list[int], list[str]]:
    """(nodes, parent frames, paths) depth-first, children in file order, repeats of a
    child skipped; segments sanitized, ``node_<i>`` when unnamed, ``_<i>`` on clashes."""
    nodes = doc["nodes"]

    def segments(group: list[int]) -> list[str]:
        seen: set[str] = set()
        out = []
        for i in group:
            s = re.sub(r"[^A-Za-z0-9_.\-]", "_", nodes[i].get("name") or "") or f"node_{i}"
            while s in seen:
                s = f"{s}_{i}"
            seen.add(s)
            out.append(s)
        return out

    order: list[int] = []
    parents: list[int] = []
    paths: list[str] = []

    def visit(group: list[int], parent_frame: int, prefix: str) -> None:
        for node, seg in zip(group, segments(group), strict=True):
            frame = len(order)
            order.append(node)
            parents.append(parent_frame)
            paths.append(f"{prefix}/{seg}")
            kids = list(dict.fromkeys(nodes[node].get("children", [])))
            visit(kids, frame, paths[-1])

    visit(roots, -1, "")
    return order, parents, paths


@pytest.mark.parametrize("seed", range(40))
def test_walk_equals_a_plain_depth_first_walk(seed: int, tmp_path: Path) -> None:
    doc, roots = forest(seed)
    file = tmp_path / "f.gltf"
    file.write_text(json.dumps(doc))
    scene = xformtree.load(file)
    order, parents, paths = hand_walk(doc, roots)
    assert scene.nodes.tolist() == order
    assert scene.parents.tolist() == parents
    assert scene.paths() == paths
    world = scene.world()
    for f, node in enumerate(order):  # translations only: the world is a sum up the chain
        expect = np.array(doc["nodes"][node]["translation"])
        p = parents[f]
        if p >= 0:
            expect = expect + world[p][:3, 3]
        np.testing.assert_allclose(world[f][:3, 3], expect, atol=1e-12)


def test_a_deep_chain(tmp_path: Path) -> None:
    n = 20_000
    rng = np.random.default_rng(1)
    t = rng.uniform(-1, 1, size=(n, 3))
    nodes = [{"translation": t[i].tolist(), "children": [i + 1]} for i in range(n)]
    del nodes[-1]["children"]
    file = tmp_path / "chain.gltf"
    file.write_text(json.dumps({"asset": {"version": "2.0"}, "nodes": nodes}))
    scene = xformtree.load(file)
    assert scene.nodes.tolist() == list(range(n))
    assert scene.parents.tolist() == list(range(-1, n - 1))
    assert scene.path(2) == "/node_0/node_1/node_2"  # not paths(): O(depth²) characters
    np.testing.assert_allclose(scene.world()[:, :3, 3], np.cumsum(t, axis=0), atol=1e-9)


@pytest.mark.parametrize("doc", [{"scenes": [{"nodes": []}], "nodes": []}, {}])
def test_a_file_without_nodes_is_an_empty_scene(doc: dict, tmp_path: Path) -> None:
    file = tmp_path / "empty.gltf"
    file.write_text(json.dumps({"asset": {"version": "2.0"}, **doc}))
    scene = xformtree.load(file)
    assert scene.paths() == [] and scene.world().shape == (0, 4, 4)
