"""glTF writer and conversions through ``xft convert``: round trips keep every world
matrix, checked against independent readers (trimesh for the written glTF, pxr's
XformCache for the written USD) and the test's own composition of the source.

Tolerances: static transforms are written as JSON doubles (1e-9). Animation keys live in
float32 accessors (glTF allows no other float type), so animated worlds after a trip
through glTF agree to 1e-6 relative, not 1e-9.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import xformtree
from test_gltf_read import BOX, FEATURES, PINS, hand_animated, hand_worlds, read_json

XFT = str(Path(sys.executable).with_name("xft"))
SAMPLES = Path(__file__).parent.parent / "samples"
TIMES = [-1.0, 0.0, 0.3, 1.0, 1.7, 2.0, 2.9, 3.0, 5.0]


def convert(src: Path, out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [XFT, "convert", str(src), str(out), *extra], capture_output=True, text=True, timeout=120
    )


def linear_only(tmp: Path) -> Path:
    """features.gltf with animation 0's STEP channel and the CUBICSPLINE animation removed."""
    doc, _ = read_json(FEATURES)
    doc["animations"] = doc["animations"][:1]
    doc["animations"][0]["channels"] = [
        c for c in doc["animations"][0]["channels"] if c["target"]["path"] != "scale"
    ]
    path = tmp / "linear.gltf"
    path.write_text(json.dumps(doc))
    return path


def trimesh_node_worlds(path: Path) -> dict[str, np.ndarray]:
    """trimesh's world matrix per node name, composed from its unrounded edge matrices."""
    import trimesh

    tf = trimesh.load(path, force="scene").graph.transforms
    out = {}
    for name in tf.parents:
        m, cur = np.eye(4), name
        while cur in tf.parents:
            m = np.asarray(tf.edge_data[(tf.parents[cur], cur)].get("matrix", np.eye(4))) @ m
            cur = tf.parents[cur]
        out[name] = m
    return out


@pytest.mark.parametrize("ext", [".gltf", ".glb"])
def test_gltf_to_gltf_keeps_worlds_and_every_interpolation(tmp_path: Path, ext: str) -> None:
    for anim in (0, 1):
        src = FEATURES
        out = tmp_path / f"out{anim}{ext}"
        r = convert(src, out, "--animation", str(anim))
        assert r.returncode == 0, r.stderr
        doc, _ = read_json(src)
        back = xformtree.load(out)
        assert back.paths() == xformtree.load(src).paths()
        for t in [None, *TIMES]:
            over = {} if t is None else hand_animated(doc, anim, t)
            hand = hand_worlds(doc, over)
            w = back.world(t)
            for f, n in enumerate(xformtree.load(src).nodes.tolist()):
                if n >= 0:
                    np.testing.assert_allclose(w[f], hand[n], atol=1e-6, err_msg=f"{anim} t={t}")


def test_written_gltf_reads_the_same_in_trimesh(tmp_path: Path) -> None:
    src = xformtree.load(SAMPLES / "robot_arm.yaml")
    out = tmp_path / "arm.glb"
    assert convert(SAMPLES / "robot_arm.yaml", out).returncode == 0
    tm = trimesh_node_worlds(out)
    for i, p in enumerate(src.paths()):
        name = p.rsplit("/", 1)[-1]
        np.testing.assert_allclose(tm[name], src.world()[i], atol=1e-9, err_msg=p)
    import trimesh

    scene = trimesh.load(out, force="scene")
    assert len(scene.geometry) == sum(1 for f in src.frames if f.mesh is not None)


def test_meshes_are_carried_in_node_space(tmp_path: Path) -> None:
    out = tmp_path / "pins.gltf"
    assert convert(PINS, out).returncode == 0
    a, b = xformtree.load(PINS), xformtree.load(out)
    for fa, fb in zip(a.frames, b.frames, strict=True):
        if fa.mesh_source is None:
            assert fb.mesh_source is None
            continue
        ma, mb = fa.mesh_source.load(), fb.mesh_source.load()
        assert [m.n_faces for m in ma] == [m.n_faces for m in mb]
        for x, y in zip(ma, mb, strict=True):
            np.testing.assert_allclose(x.vertices[x.face_indices], y.vertices[y.face_indices])


@pytest.mark.parametrize("which", ["features", "BoxAnimated"])
def test_gltf_to_usd_to_gltf(tmp_path: Path, which: str) -> None:
    from pxr import Usd, UsdGeom

    src = linear_only(tmp_path) if which == "features" else BOX
    usd = tmp_path / "scene.usda"
    r = convert(src, usd)
    assert r.returncode == 0, r.stderr
    doc, _ = read_json(src)
    scene = xformtree.load(src)
    stage = Usd.Stage.Open(str(usd))
    tcps = stage.GetTimeCodesPerSecond()
    for t in [0.0, 0.4, 1.0, 2.5, 3.0, 4.0]:
        hand = hand_worlds(doc, hand_animated(doc, 0, t))
        cache = UsdGeom.XformCache(Usd.TimeCode(t * tcps))
        for f, n in enumerate(scene.nodes.tolist()):
            if n < 0:
                continue
            prim = stage.GetPrimAtPath(scene.paths()[f])
            got = np.array(cache.GetLocalToWorldTransform(prim)).T
            np.testing.assert_allclose(got, hand[n], atol=1e-6, err_msg=f"t={t} node {n}")
    back = tmp_path / "back.glb"
    r = convert(usd, back)
    assert r.returncode == 0, r.stderr
    again = xformtree.load(back)
    for t in [0.0, 0.4, 1.0, 2.5, 3.0, 4.0]:
        hand = hand_worlds(doc, hand_animated(doc, 0, t))
        for f, n in enumerate(scene.nodes.tolist()):
            if n >= 0:
                j = again.index(scene.paths()[f])
                np.testing.assert_allclose(again.world(t)[j], hand[n], atol=1e-6)


def test_yaml_to_gltf_to_yaml_keeps_worlds(tmp_path: Path) -> None:
    for name in ("robot_arm.yaml", "solar_system.yaml"):
        src = SAMPLES / name
        glb = tmp_path / f"{name}.glb"
        yml = tmp_path / f"{name}.back.yaml"
        assert convert(src, glb).returncode == 0
        r = convert(glb, yml)
        assert r.returncode == 0, r.stderr
        a, b = xformtree.load(src), xformtree.load(yml)
        # a keyed pivot is three glTF nodes: the frame is the last one
        where = [b.index(p.replace("/moon", "/moon_pivot/moon_rs/moon")) for p in a.paths()]
        times = [None] if a.time_range is None else [None, -5.0, 0.0, 12.5, 90.0, 200.0, 400.0]
        for t in times:
            tol = 1e-9 if a.time_range is None else 1e-6 * np.abs(a.world(t)).max()
            np.testing.assert_allclose(b.world(t)[where], a.world(t), atol=tol, err_msg=f"t={t}")


def test_step_and_cubic_are_refused_for_yaml_and_usd(tmp_path: Path) -> None:
    r = convert(FEATURES, tmp_path / "x.yaml")
    assert r.returncode == 1
    assert "STEP" in r.stderr and "--time T" in r.stderr and "Traceback" not in r.stderr
    ok = convert(FEATURES, tmp_path / "x.yaml", "--time", "1.25")
    assert ok.returncode == 0, ok.stderr
    doc, _ = read_json(FEATURES)
    hand = hand_worlds(doc, hand_animated(doc, 0, 1.25))
    back = xformtree.load(tmp_path / "x.yaml")
    for f, n in enumerate(xformtree.load(FEATURES).nodes.tolist()):
        if n >= 0:
            np.testing.assert_allclose(back.world()[f], hand[n], atol=1e-9)
