"""``check`` on generated YAML and glTF scenes: hundreds of random clean frames and a
frame for each finding kind planted among them. The findings are the ones the planted
values call for (the rules written out here), and the same as when every frame is
checked op by op (no op table: nothing screened out).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from xformtree.scene.check import check_scene
from xformtree.scene.model import Scene

N_CLEAN = 400


def _clean_yaml(rng: np.random.Generator, i: int) -> str:
    t = ", ".join(f"{x:.3f}" for x in rng.normal(size=3))
    r = rng.uniform(-170, 170, 3)
    r[1] = rng.uniform(-80, 80)  # the middle angle away from a lock
    s = ", ".join(f"{x:.3f}" for x in rng.uniform(0.5, 2, 3))
    rot = ", ".join(f"{x:.3f}" for x in r)
    parent = f", parent: c{rng.integers(0, i)}" if i > 5 else ""
    return f"  - {{name: c{i}, translate: [{t}], rotate: [{rot}], scale: [{s}]{parent}}}\n"


#: (frame name, entry, the codes check must report for it)
YAML_PLANTED = [
    ("gimbal", "rotate: [10, 89.95, 5]", {"gimbal-lock"}),
    ("gimbal_zyx", "{rotate: [0, -90.05, 3], rotate_order: zyx}", {"gimbal-lock"}),
    ("proper", "ops: [{euler: {angles: [30, 179.95, 10], seq: ZXZ}}]", {"gimbal-lock"}),
    ("sheared", "ops: [{translate: [1, 0, 0]}, {shear: {yz: 0.25}}]", {"shear"}),
    ("flat", "ops: [{scale: [1, 0, 1]}]", {"singular"}),
    ("mirrored", "scale: -1", {"mirror"}),
    ("turned", "scale: [-1, -1, 1]", {"negative-scale"}),
    (
        "skewed",
        "ops: [{matrix: [[1, 0.2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}]",
        {"non-orthonormal"},
    ),
    (
        "reflected",
        "ops: [{matrix: [[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}]",
        {"mirror"},
    ),
    ("about", "ops: [{about: [1, 0, 0], ops: [{scale: [1, -2, 1]}]}]", {"mirror"}),
    ("pivoted", "{pivot: [0, 1, 0], scale: [2, 2, -2]}", {"mirror"}),
    ("keyed", "keyframes: [{time: 0, scale: 1}, {time: 1, scale: [1, 0, 1]}]", {"singular"}),
    ("quat", "orient: [2, 0, 0, 0]", {"non-unit-quaternion"}),
]


def yaml_scene(path) -> None:
    rng = np.random.default_rng(3)
    lines = ["prototypes:\n  leg:\n    children:\n      - {name: foot, scale: [1, -1, 1]}\n"]
    lines.append("frames:\n")
    lines += [_clean_yaml(rng, i) for i in range(N_CLEAN)]
    for k, (name, entry, _) in enumerate(YAML_PLANTED):
        body = entry[1:-1] if entry.startswith("{") else entry
        lines.append(f"  - {{name: {name}, {body}, parent: c{k * 7 + 3}}}\n")
    lines += [f"  - {{name: leg{k}, instance: leg}}\n" for k in range(3)]
    path.write_text("".join(lines), encoding="utf-8")


@pytest.fixture
def no_table(monkeypatch):
    """Every frame checked op by op."""

    def use() -> None:
        monkeypatch.setattr(Scene, "op_table", lambda self, time=None: None)
        for cls in Scene.__subclasses__():
            if "op_table" in vars(cls):
                monkeypatch.setattr(cls, "op_table", lambda self, time=None: None)

    return use


def test_yaml_planted_findings_and_the_op_by_op_check(tmp_path, no_table):
    path = tmp_path / "planted.yaml"
    yaml_scene(path)
    found = check_scene(path)
    got: dict[str, set[str]] = {}
    for f in found:
        got.setdefault(f.frame.rsplit("/", 1)[-1], set()).add(f.code)
    want = {name: codes for name, _, codes in YAML_PLANTED}
    want["foot"] = {"mirror"}  # the prototype's child, reported once for its 3 instances
    assert got == want
    (foot,) = [f for f in found if f.frame.endswith("/foot")]
    assert foot.frame == "/leg0/foot" and "(and 2 more frames instancing it)" in foot.message
    text = path.read_text().splitlines()
    for f in found:  # located on the planted entry's line (the prototype's for the foot)
        name = f.frame.rsplit("/", 1)[-1]
        assert f"name: {name}," in text[f.line - 1], f
    screened = [check_scene(path, time) for time in (None, 0.5)]
    no_table()
    assert [check_scene(path, time) for time in (None, 0.5)] == screened


def _quat(rng: np.random.Generator) -> list[float]:
    q = rng.normal(size=4)
    return (q / np.linalg.norm(q)).tolist()


def test_gltf_planted_findings_and_the_op_by_op_check(tmp_path, no_table):
    rng = np.random.default_rng(5)
    nodes: list[dict] = []
    for i in range(N_CLEAN):
        node = {
            "name": f"n{i}",
            "translation": rng.normal(size=3).tolist(),
            "rotation": _quat(rng),
            "scale": rng.uniform(0.5, 2, 3).tolist(),
        }
        if i % 10 == 5:  # a rigid matrix: clean
            c, s = np.cos(0.3 * i), np.sin(0.3 * i)
            node = {"name": f"n{i}", "matrix": [c, s, 0, 0, -s, c, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1]}
        nodes.append(node)
    planted = {
        "flat": ({"scale": [1, 0, 1]}, {"singular"}),
        "mirrored": ({"scale": [1, 1, -3]}, {"mirror"}),
        "turned": ({"scale": [-1, 1, -1], "rotation": [0, 0, 0.6, 0.8]}, {"negative-scale"}),
        "stretched": (
            {"matrix": [2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},
            {"non-orthonormal"},
        ),
        "reflected": ({"matrix": [1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}, {"mirror"}),
    }
    for name, (keys, _) in planted.items():
        nodes.append({"name": name, **keys})
    children = {int(rng.integers(0, i)): [] for i in range(1, len(nodes))}
    for i in range(1, len(nodes)):  # each node below one before it
        children.setdefault(int(rng.integers(0, i)), []).append(i)
    for i, kids in children.items():
        if kids:
            nodes[i]["children"] = kids
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes}
    path = tmp_path / "planted.gltf"
    path.write_text(json.dumps(doc), encoding="utf-8")
    found = check_scene(path)
    got: dict[str, set[str]] = {}
    for f in found:
        got.setdefault(f.frame.rsplit("/", 1)[-1], set()).add(f.code)
    assert got == {name: codes for name, (_, codes) in planted.items()}
    no_table()
    assert check_scene(path) == found
