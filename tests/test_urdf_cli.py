"""URDF scenes through the commands: --joints-stream against the hand chain, explain's
product, convert to YAML and USD, and the link geometry as mesh sources (trimesh)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import xformtree
from test_urdf_kinematics import HandChain
from xformtree.io.urdf.kinematics import KinematicModel, link_poses
from xformtree.io.urdf.read import load_robot

XFT = Path(sys.executable).with_name("xft")
ROOT = Path(__file__).parent.parent
ARM = ROOT / "samples" / "arm6.urdf"
UR5 = Path(__file__).parent / "data" / "urdf" / "ur5_robot.urdf"
TOOL = "/base_link/shoulder_link/upper_arm_link/forearm_link/wrist_pitch_link/wrist_yaw_link/wrist_roll_link/gripper_link/tool0"  # noqa: E501


def xft(*args, stdin=None):
    proc = subprocess.run(
        [str(XFT), *map(str, args)], input=stdin, capture_output=True, text=True, timeout=60
    )
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


def _rows(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-100, 100, (n, 3)), rng.uniform(0, 0.04, n)


@pytest.mark.parametrize("fmt", ["csv", "json", "text"])
def test_joints_stream_matches_hand_chain(fmt):
    deg, finger = _rows(300)
    lines = ["elbow, shoulder_pan  wrist_roll finger_left"]
    lines += [
        f"{a!r},{b!r} {c!r} {f!r}"
        for (a, b, c), f in zip(deg.tolist(), finger.tolist(), strict=True)
    ]
    res = xft("world", ARM, "tool0", "finger_right", "--joints-stream", "--format", fmt,
              stdin="\n".join(lines) + "\n")  # fmt: skip
    assert res.returncode == 0, res.stderr
    out = res.stdout.splitlines()
    if fmt == "csv":
        assert out[0] == "path," + ",".join(f"m{i}{j}" for i in range(4) for j in range(4))
        got = np.array([[float(x) for x in r.split(",")[1:]] for r in out[1:]])
        paths = [r.split(",")[0] for r in out[1:]]
    elif fmt == "json":
        docs = [json.loads(r) for r in out]
        assert [d["row"] for d in docs[:4]] == [1, 1, 2, 2]
        got = np.array([np.ravel(d["matrix"]) for d in docs])
        paths = [d["path"] for d in docs]
    else:
        got = np.array([[float(x) for x in r.split()[1:]] for r in out])
        paths = [r.split()[0] for r in out]
    assert len(got) == 600
    assert paths[0].endswith("/gripper_link/finger_right") and paths[1] == TOOL
    hand = HandChain(ARM)
    tol = 1e-9 if fmt != "text" else 1e-6
    for k in range(0, 300, 37):
        cfg = {
            "elbow": np.radians(deg[k, 0]),
            "shoulder_pan": np.radians(deg[k, 1]),
            "wrist_roll": np.radians(deg[k, 2]),
            "finger_left": finger[k],
        }
        np.testing.assert_allclose(got[2 * k + 1], hand.world("tool0", cfg).ravel(), atol=tol)
        want = hand.world("finger_right", cfg).ravel()
        np.testing.assert_allclose(got[2 * k], want, atol=tol)


def test_joints_stream_radians_errors_and_limits():
    res = xft("world", ARM, "tool0", "--joints-stream", "--radians", "--format", "csv",
              stdin="elbow\n0.5\n")  # fmt: skip
    model = KinematicModel(load_robot(ARM))
    q = np.zeros((1, len(model.joint_names)))
    q[0, model.column["elbow"]] = 0.5
    got = np.array([float(x) for x in res.stdout.splitlines()[1].split(",")[1:]])
    np.testing.assert_allclose(got, link_poses(model, "tool0", q)[0].ravel(), atol=1e-12)
    res = xft("world", ARM, "tool0", "--joints-stream", stdin="elbow\n1\n2\nx\n3\n")
    assert res.returncode == 1 and len(res.stdout.splitlines()) == 2
    assert res.stderr.strip() == "xformtree: error: <stdin>:4: 'x' is not a number"
    res = xft("world", ARM, "tool0", "--joints-stream", stdin="elbow finger_right\n1 0\n")
    assert res.returncode == 1 and "<stdin>:1: joint finger_right takes no value" in res.stderr
    res = xft("world", ARM, "tool0", "--joints-stream", stdin="elbow\n1\n170\n180\n")
    assert res.returncode == 0 and len(res.stdout.splitlines()) == 3
    assert res.stderr.count("warning") == 1 and "<stdin>:3: joint elbow" in res.stderr
    res = xft("world", ARM, "tool0", "--joints-stream", "--strict", stdin="elbow\n1\n170\n")
    assert res.returncode == 1 and len(res.stdout.splitlines()) == 1
    assert "<stdin>:3: joint elbow: value outside its limits" in res.stderr


def test_explain_product_and_tree_notes():
    res = xft("explain", ARM, TOOL, "--joint", "elbow=30,wrist_yaw=-45", "--format", "json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    model = KinematicModel(load_robot(ARM))
    q = model.configuration({"elbow": 30, "wrist_yaw": -45}, degrees=True)
    want = link_poses(model, "tool0", q[None, :])[0]
    assert np.allclose(doc["world"] if "world" in doc else doc["nodes"][-1]["world"], want)
    text = xft("explain", ARM, TOOL, "--joint", "elbow=30").stdout
    assert "revolute joint elbow about (0, 1, 0), limits [-143.239°, 143.239°], q = 30°" in text
    assert "origin xyz (0, 0, 0.4)" in text
    tree = xft("tree", ARM, "--joint", "finger_left=0.01").stdout
    assert "mimics finger_left (q = 1·q_finger_left + 0 m), q = 0.01 m" in tree


@pytest.mark.parametrize("ext", [".yaml", ".usda"])
def test_convert_keeps_world_matrices(tmp_path, ext):
    out = tmp_path / f"arm{ext}"
    res = xft("convert", ARM, out, "--joint", "shoulder_lift=-30,elbow=60,finger_left=0.02")
    assert res.returncode == 0, res.stderr
    src = xformtree.load(ARM, joints={"shoulder_lift": -30, "elbow": 60, "finger_left": 0.02},
                         degrees=True)  # fmt: skip
    back = xformtree.load(out)
    w = {p: back.world()[i] for i, p in enumerate(back.paths())}
    for i, p in enumerate(src.paths()):
        np.testing.assert_allclose(w[p], src.world()[i], atol=1e-9, err_msg=p)


def test_mesh_sources_are_primitives_in_the_link_frame():
    trimesh = pytest.importorskip("trimesh")
    scene = xformtree.load(ARM)
    frames = {f.name: f for f in scene.frames}
    src = frames["wrist_yaw_link"].visual
    assert src.label == "visual box 0.05 x 0.05 x 0.08" and src.file is None and src.exists()
    (mesh,) = src.load()
    ref = trimesh.creation.box(extents=(0.05, 0.05, 0.08))
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    m = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0.04], [0, 0, 0, 1]])  # origin by hand
    ref.apply_transform(m)
    # the same 8 corners (trimesh's box as the reference), in any order
    np.testing.assert_allclose(
        np.unique(mesh.vertices.round(12), axis=0), np.unique(ref.vertices.round(12), axis=0)
    )
    cyl = frames["base_link"].collision
    assert cyl.role == "collision"
    (mesh,) = cyl.load()
    np.testing.assert_allclose(mesh.bounds, [[-0.12, -0.12, 0], [0.12, 0.12, 0.1]], atol=1e-9)
    sphere = frames["wrist_pitch_link"].visual.load()[0]
    np.testing.assert_allclose(np.linalg.norm(sphere.vertices, axis=1), 0.045, atol=1e-9)
    ur5 = xformtree.load(UR5)
    missing = [f for f in ur5.frames if f.visual is not None and not f.visual.exists()]
    assert missing and all(f.visual.file.endswith(".dae") for f in missing)


def test_package_dir_resolves_package_urls(tmp_path):
    pkg = tmp_path / "pkgs" / "mypkg" / "meshes"
    pkg.mkdir(parents=True)
    trimesh = pytest.importorskip("trimesh")
    trimesh.creation.box(extents=(1, 2, 3)).export(pkg / "b.stl")
    urdf = tmp_path / "robot" / "r.urdf"
    urdf.parent.mkdir()
    urdf.write_text(
        '<robot name="r"><link name="a"><visual><origin xyz="0 0 1"/><geometry>'
        '<mesh filename="package://mypkg/meshes/b.stl" scale="2 2 2"/></geometry></visual>'
        "</link></robot>"
    )
    assert xformtree.load(urdf).findings  # not found without the package folder
    scene = xformtree.load(urdf, package_dirs=[str(tmp_path / "pkgs")])
    assert not scene.findings
    (mesh,) = scene.frames[0].visual.load()
    np.testing.assert_allclose(mesh.bounds, [[-1, -2, -2], [1, 2, 4]], atol=1e-9)
    res = xft("check", urdf, "--package-dir", tmp_path / "pkgs")
    assert res.returncode == 0, res.stdout + res.stderr
