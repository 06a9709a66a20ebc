"""glTF through the installed ``xft``: every scene command, findings, and located errors
(one line, exit 1, never a traceback). Expected matrices come from the test's own reading
of the file (tests/test_gltf_read.py) or are written by hand."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from test_gltf_read import BUILDING, FEATURES, PINS, hand_worlds, pack_glb, read_json

XFT = str(Path(sys.executable).with_name("xft"))


def xft(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.run(
        [XFT, *map(str, args)], capture_output=True, text=True, input=stdin, env=env, timeout=120
    )


def ok(*args: str, stdin: str | None = None) -> str:
    r = xft(*args, stdin=stdin)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_world_json_globs_node_indices_and_time() -> None:
    doc, _ = read_json(FEATURES)
    hand = hand_worlds(doc)
    out = json.loads(ok("world", FEATURES, "/root/**/hand*", "/root/arm", "--format", "json"))
    got = {f["path"]: f for f in out["frames"]}
    assert set(got) == {"/root/arm", "/root/node_3/hand__left__1"}
    assert got["/root/arm"]["node"] == 1
    np.testing.assert_allclose(got["/root/arm"]["matrix"], hand[1], atol=1e-12)
    np.testing.assert_allclose(got["/root/node_3/hand__left__1"]["matrix"], hand[5], atol=1e-12)
    later = json.loads(ok("world", FEATURES, "/root/arm", "--time", "9", "--format", "json"))
    # animation 0 clamps at its last translation key (2, 4, 0)
    assert later["time"] == 9.0
    np.testing.assert_allclose(np.array(later["frames"][0]["matrix"])[:3, 3], [2, 5, 0], atol=1e-6)


def test_world_decompose_relative_to_and_relative() -> None:
    doc, _ = read_json(FEATURES)
    hand = hand_worlds(doc)
    out = json.loads(
        ok(
            "world",
            FEATURES,
            "/root/arm",
            "--decompose",
            "--relative-to",
            "/root",
            "--format",
            "json",
        )
    )
    f = out["frames"][0]
    np.testing.assert_allclose(f["matrix"], np.linalg.inv(hand[0]) @ hand[1], atol=1e-12)
    np.testing.assert_allclose(f["scale"], [1, 2, 1], atol=1e-9)
    rel = json.loads(ok("relative", FEATURES, "/root/arm_2", "/root/arm", "--format", "json"))
    np.testing.assert_allclose(rel["matrix"], np.linalg.inv(hand[1]) @ hand[2], atol=1e-12)


def test_tree_json_and_scene_animation_options() -> None:
    out = json.loads(ok("tree", FEATURES, "--format", "json", "--world"))
    nodes = [f.get("node") for f in out["frames"]]
    assert nodes == [0, 1, 2, 3, 5, 4, None, None, None]
    side = json.loads(ok("tree", FEATURES, "--scene", "0", "--format", "json"))
    assert [f["path"] for f in side["frames"]] == ["/other"]
    bad = xft("world", FEATURES, "--animation", "nope", "--time", "1")
    assert bad.returncode == 1 and "no animation named 'nope'" in bad.stderr
    assert "Traceback" not in bad.stderr
    opt = xft("world", "samples/robot_arm.yaml", "--scene", "1")
    assert opt.returncode == 1 and "not an option of yaml scenes" in opt.stderr


def test_points_maps_rows_between_frames() -> None:
    doc, _ = read_json(FEATURES)
    hand = hand_worlds(doc)
    out = ok(
        "points", FEATURES, "--from", "/root/arm", "--to", "/", "--format", "csv", stdin="1,0,0\n"
    )
    got = np.array(out.strip().splitlines()[-1].split(","), dtype=float)
    np.testing.assert_allclose(got, (hand[1] @ [1, 0, 0, 1])[:3], atol=1e-9)


def test_explain_names_authored_values_and_channels() -> None:
    out = ok("explain", FEATURES, "/root/arm", "--time", "0.5")
    assert "glTF node 1 ('arm')" in out
    assert "translation: animation 0 ('move'), animations[0].channels[0] (LINEAR)" in out
    assert "rotation: as authored (not animated)" in out
    assert "differs" not in out  # the ops multiply to the local matrix
    matrix = ok("explain", FEATURES, "/root/arm_2")
    assert "T·R·S" not in matrix.split("/root/arm_2")[-1].split("\n")[1] or "matrix" in matrix


def test_check_reports_gltf_findings(tmp_path: Path) -> None:
    doc, _ = read_json(FEATURES)
    doc["nodes"][1]["rotation"] = [0, 0, 1, 1]  # non-unit
    doc["nodes"][2]["translation"] = [1, 0, 0]  # matrix and TRS
    doc["nodes"][6]["scale"] = [-1, 1, 1]  # negative scale (a mirror)
    doc["scenes"][1]["nodes"] = [0, 0]  # a node used twice
    doc["animations"][0]["channels"].append({"sampler": 0, "target": {"node": 99, "path": "scale"}})
    doc["nodes"].append(
        {"name": "flat", "matrix": [1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}
    )
    doc["nodes"][0]["children"].append(8)
    path = tmp_path / "findings.gltf"
    path.write_text(json.dumps(doc))
    r = xft("check", path, "--scene", "0", "--format", "json")
    side = json.loads(r.stdout)["findings"]
    assert not any(f["code"] == "node-used-twice" for f in side)  # scene 0 lists no node twice
    other = xft("check", path, "--format", "json")
    codes = {f["code"]: f for f in json.loads(other.stdout)["findings"]}
    for code in (
        "non-unit-quaternion",
        "matrix-and-trs",
        "node-used-twice",
        "missing-reference",
        "unused-node",
        "singular",
    ):
        assert code in codes, (code, sorted(codes))
    assert codes["missing-reference"]["severity"] == "error" and other.returncode == 1
    assert "nodes[1].rotation" in codes["non-unit-quaternion"]["message"]
    assert r.returncode in (0, 1) and "Traceback" not in r.stderr


def test_check_reports_negative_scale(tmp_path: Path) -> None:
    doc, _ = read_json(FEATURES)
    doc["nodes"][1]["scale"] = [-1, 1, 1]
    path = tmp_path / "mirror.gltf"
    path.write_text(json.dumps(doc))
    found = json.loads(xft("check", path, "--format", "json").stdout)["findings"]
    assert any(f["code"] == "mirror" and f["frame"] == "/root/arm" for f in found)


def test_plot_writes_a_png(tmp_path: Path) -> None:
    out = tmp_path / "pins.png"
    ok("plot", PINS, "-o", out, "--meshes", "none")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---- errors ----------------------------------------------------------------------------------


def one_error(path: Path, *extra: str) -> str:
    r = xft("world", path, *extra)
    assert r.returncode == 1, r.stdout
    lines = r.stderr.strip().splitlines()
    assert "Traceback" not in r.stderr and len(lines) == 1, r.stderr
    assert lines[0].startswith("xformtree: error: "), lines[0]
    return lines[0]


def test_json_syntax_error_has_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "bad.gltf"
    path.write_text('{\n  "asset": {"version": "2.0"},\n  "nodes": [\n    {"name": "a",}\n  ]\n}\n')
    assert f"{path}:4:" in one_error(path)


def test_bad_values_name_their_json_path(tmp_path: Path) -> None:
    doc, _ = read_json(FEATURES)
    for edit, where in (
        (lambda d: d["nodes"][3].__setitem__("rotation", [0, 0, 1]), "nodes[3].rotation"),
        (lambda d: d["nodes"][1].__setitem__("scale", [1, "2", 1]), "nodes[1].scale"),
        (lambda d: d["nodes"][1].__setitem__("translation", [1, True, 1]), "nodes[1].translation"),
        (lambda d: d["nodes"][2]["matrix"].__setitem__(3, 1.0), "nodes[2].matrix"),
        # node 5 is a child of node 3 already: the second parent is the error
        (lambda d: d["nodes"][0]["children"].append(5), "nodes[3].children[0]"),
        (lambda d: d["nodes"][5].__setitem__("children", [0]), "nodes[3].children[0]"),
        (lambda d: [v.__setitem__("byteOffset", 10**7) for v in d["bufferViews"]], "bufferViews["),
    ):
        d = json.loads(json.dumps(doc))
        edit(d)
        path = tmp_path / "bad.gltf"
        path.write_text(json.dumps(d))
        line = one_error(path, "--time", "1") if where.startswith("buffer") else one_error(path)
        assert f"{path}: {where}" in line, line


def test_cycle_and_missing_buffer(tmp_path: Path) -> None:
    doc = {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"children": [1]}, {"children": [2]}, {"children": [1]}],
    }
    path = tmp_path / "cycle.gltf"
    path.write_text(json.dumps(doc))
    assert "already has parent" in one_error(path) or "cycle" in one_error(path)
    doc["nodes"] = [{}, {"children": [2]}, {"children": [1]}]
    path.write_text(json.dumps(doc))
    assert "node cycle" in one_error(path)
    d, _ = read_json(FEATURES)
    d["buffers"][0]["uri"] = "missing.bin"
    path.write_text(json.dumps(d))
    assert "missing.bin" in one_error(path, "--time", "1")


def test_broken_glb_files(tmp_path: Path) -> None:
    good = (Path(FEATURES).with_suffix(".glb")).read_bytes()
    cases = {
        "truncated": good[:-10],
        "magic": b"glTX" + good[4:],
        "length": good[:8] + (len(good) + 4).to_bytes(4, "little") + good[12:],
        "tiny": good[:7],
    }
    for name, data in cases.items():
        path = tmp_path / f"{name}.glb"
        path.write_bytes(data)
        line = one_error(path)
        assert str(path) in line, (name, line)
    doc, binary = read_json(Path(FEATURES).with_suffix(".glb"))
    doc["buffers"][0]["byteLength"] = len(binary) + 100
    path = tmp_path / "short.glb"
    path.write_bytes(pack_glb(doc, binary))
    assert "buffers[0]" in one_error(path, "--time", "1")


def test_apply_and_real_glb_commands(tmp_path: Path) -> None:
    ok("tree", BUILDING)
    ok("world", PINS, "/world/dowel*", "--decompose")
    shutil.copy(PINS, tmp_path / "pins.glb")
    r = xft("apply", tmp_path / "pins.glb", "-o", tmp_path / "out", "--merge", "--to", "glb")
    assert r.returncode == 0, r.stderr
    import trimesh

    scene = __import__("xformtree").load(PINS)
    expected = []  # every mesh vertex by its frame's world matrix, composed here
    doc, _ = read_json(PINS)
    hand = hand_worlds(doc)
    for f, n in zip(scene.frames, scene.nodes.tolist(), strict=True):
        if f.mesh_source is not None:
            for m in f.mesh_source.load():
                v = np.c_[m.vertices, np.ones(len(m.vertices))] @ hand[n].T
                expected.append(v[:, :3])
    got = trimesh.load(tmp_path / "out" / "pins.glb", force="scene").to_geometry()
    want = np.concatenate(expected)
    assert len(got.vertices) == len(want)
    np.testing.assert_allclose(np.sort(got.vertices, axis=0), np.sort(want, axis=0), atol=1e-3)
