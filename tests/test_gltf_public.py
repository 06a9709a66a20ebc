"""Public Khronos sample models: world matrices against the test's own reading of the file
(tests/test_gltf_read.py: accessors decoded with plain numpy, T·R·S composed by hand, the
glTF spec's interpolation formulas, scipy's Slerp) and trimesh's per-edge matrices.

- InterpolationTest: nine animations, one node each: STEP, LINEAR and CUBICSPLINE keys on
  translation, rotation and scale (an external .bin buffer)
- SimpleInstancing: EXT_mesh_gpu_instancing, 125 instances of one cube (a GLB)
- MultipleScenes: two scenes of one node each; the file's default is scene 1
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import xformtree
from test_gltf_cli import ok
from test_gltf_read import (
    DATA,
    accessor,
    hand_animated,
    hand_worlds,
    read_json,
    trimesh_worlds,
    trs,
)

INTERP = DATA / "gltf" / "InterpolationTest" / "InterpolationTest.gltf"
INSTANCING = DATA / "gltf" / "SimpleInstancing.glb"
SCENES = DATA / "gltf" / "MultipleScenes.gltf"


def key_times(doc: dict, anim: int) -> np.ndarray:
    sampler = doc["animations"][anim]["samplers"][0]
    return accessor(doc, None, sampler["input"], INTERP.parent)[:, 0]


def sample_times(keys: np.ndarray) -> list[float]:
    """Before the first key, at every key, a fifth and a half into every interval, after
    the last key."""
    gaps = np.diff(keys)
    times = [keys[0] - 0.5, *keys, *(keys[:-1] + 0.2 * gaps), *(keys[:-1] + 0.5 * gaps)]
    return [float(t) for t in [*times, keys[-1] + 0.75]]


@pytest.mark.parametrize("path", [INTERP, INSTANCING, SCENES], ids=lambda p: p.name)
def test_authored_worlds_equal_hand_and_trimesh(path: Path, tmp_path: Path) -> None:
    doc, _ = read_json(path)
    hand = hand_worlds(doc)
    tm = trimesh_worlds(path, tmp_path)
    scene = xformtree.load(path)
    world = scene.world()
    node_frames = [(f, n) for f, n in enumerate(scene.nodes.tolist()) if n >= 0]
    assert sorted(n for _, n in node_frames) == sorted(hand)
    for f, n in node_frames:
        np.testing.assert_allclose(world[f], hand[n], atol=1e-9, err_msg=f"node {n}")
        np.testing.assert_allclose(world[f], tm[n], atol=1e-9, err_msg=f"trimesh node {n}")


def test_interpolation_sample_has_each_kind_on_each_property() -> None:
    doc, _ = read_json(INTERP)
    kinds = set()
    for a in doc["animations"]:
        (ch,) = a["channels"]
        kinds.add((a["samplers"][0]["interpolation"], ch["target"]["path"]))
    assert kinds == {
        (i, p)
        for i in ("STEP", "LINEAR", "CUBICSPLINE")
        for p in ("translation", "rotation", "scale")
    }


@pytest.mark.parametrize("anim", range(9))
def test_interpolation_worlds_equal_hand_sampling(anim: int) -> None:
    doc, _ = read_json(INTERP)
    a = doc["animations"][anim]
    target = a["channels"][0]["target"]["node"]
    scene = xformtree.load(INTERP, animation=a["name"])
    assert scene.animation_index == anim
    moved = set()
    for t in sample_times(key_times(doc, anim)):
        hand = hand_worlds(doc, hand_animated(doc, anim, t, base=INTERP.parent))
        world = scene.world(t)
        for f, n in enumerate(scene.nodes.tolist()):
            np.testing.assert_allclose(
                world[f], hand[n], atol=1e-9, err_msg=f"{a['name']}: node {n} at t={t}"
            )
        moved.add(tuple(np.round(world[scene.nodes.tolist().index(target)], 6).ravel()))
    assert len(moved) >= 2, "the animated node moves"


def test_step_holds_and_cubic_rotation_stays_a_rotation() -> None:
    doc, _ = read_json(INTERP)
    names = [a["name"] for a in doc["animations"]]
    step = names.index("Step Translation")
    keys = key_times(doc, step)
    node = doc["animations"][step]["channels"][0]["target"]["node"]
    out = accessor(doc, None, doc["animations"][step]["samplers"][0]["output"], INTERP.parent)
    scene = xformtree.load(INTERP, animation=step)
    f = scene.nodes.tolist().index(node)
    for k in range(len(keys) - 1):
        just_before = float(keys[k + 1]) - 1e-6
        np.testing.assert_allclose(scene.local(just_before)[f][:3, 3], out[k], atol=1e-12)
        np.testing.assert_allclose(scene.local(float(keys[k + 1]))[f][:3, 3], out[k + 1])
    cubic = xformtree.load(INTERP, animation="CubicSpline Rotation")
    f = cubic.nodes.tolist().index(doc["animations"][4]["channels"][0]["target"]["node"])
    for t in sample_times(key_times(doc, 4)):
        r = cubic.local(t)[f][:3, :3]
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)


def test_cli_world_at_a_time_of_a_named_animation() -> None:
    doc, _ = read_json(INTERP)
    hand = hand_worlds(doc, hand_animated(doc, 7, 0.9, base=INTERP.parent))
    out = json.loads(
        ok("world", INTERP, "--animation", "CubicSpline Translation", "--time", "0.9",
           "--format", "json")
    )  # fmt: skip
    assert out["time"] == 0.9
    for frame in out["frames"]:
        np.testing.assert_allclose(frame["matrix"], hand[frame["node"]], atol=1e-9)


def rotation_about(axis: tuple[float, float, float], deg: float) -> np.ndarray:
    """Rodrigues' formula: R = I + sin θ K + (1 - cos θ) K²."""
    x, y, z = np.asarray(axis) / np.linalg.norm(axis)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    th = math.radians(deg)
    return np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * k @ k


def test_instances_equal_hand_trs_of_the_extension_accessors() -> None:
    doc, binary = read_json(INSTANCING)
    ext = doc["nodes"][0]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]
    t = accessor(doc, binary, ext["TRANSLATION"])
    r = accessor(doc, binary, ext["ROTATION"])
    s = accessor(doc, binary, ext["SCALE"])
    assert len(t) == len(r) == len(s) == 125
    scene = xformtree.load(INSTANCING)
    hand = hand_worlds(doc)
    world = scene.world()
    assert scene.paths()[0] == "/node_0"
    for i in range(125):
        j = scene.index(f"/node_0/instance_{i}")
        assert scene.parents[j] == 0 and scene.nodes[j] == -1
        np.testing.assert_allclose(
            world[j], hand[0] @ trs(t[i], r[i], s[i]), atol=1e-9, err_msg=f"instance {i}"
        )
        assert scene.frames[j].mesh_source is not None
    assert scene.frames[0].mesh_source is None  # the instances draw the mesh
    # The first instance is the unit cube as it is; the last one sits at (10, 10, 10),
    # scaled by 2, with the quaternion (1/2, 1/2, 1/2, 1/2): 120° about (1, 1, 1).
    np.testing.assert_allclose(world[scene.index("/node_0/instance_0")], np.eye(4), atol=1e-7)
    np.testing.assert_allclose(r[124], [0.5, 0.5, 0.5, 0.5], atol=1e-7)
    last = np.eye(4)
    last[:3, :3] = rotation_about((1, 1, 1), 120) * 2.0
    last[:3, 3] = 10.0
    np.testing.assert_allclose(world[scene.index("/node_0/instance_124")], last, atol=1e-6)


def test_both_scenes_with_the_scene_option() -> None:
    doc, _ = read_json(SCENES)
    assert doc["scene"] == 1
    default = xformtree.load(SCENES)
    assert default.scene_index == 1
    assert default.paths() == ["/node_1"] and default.nodes.tolist() == [1]
    first = xformtree.load(SCENES, scene=0)
    assert first.paths() == ["/node_0"] and first.nodes.tolist() == [0]
    for which, scene in ((1, default), (0, first)):
        hand = hand_worlds({**doc, "scene": which})
        np.testing.assert_allclose(scene.world()[0], hand[which], atol=1e-12)
    # the square (4 vertices, 2 triangles) in scene 1, the triangle in scene 0
    (square,) = default.frames[0].mesh_source.load()
    (triangle,) = first.frames[0].mesh_source.load()
    assert (len(square.vertices), len(square.face_counts)) == (4, 2)
    assert (len(triangle.vertices), len(triangle.face_counts)) == (3, 1)
    for args, node in (((), 1), (("--scene", "0"), 0), (("--scene", "1"), 1)):
        out = json.loads(ok("world", SCENES, *args, "--format", "json"))
        assert [(f["path"], f["node"]) for f in out["frames"]] == [(f"/node_{node}", node)]
        tree = json.loads(ok("tree", SCENES, *args, "--format", "json"))
        assert [f["path"] for f in tree["frames"]] == [f"/node_{node}"]
