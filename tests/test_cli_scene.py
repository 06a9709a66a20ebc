"""``xft tree / world / relative / explain`` end to end: the installed console script in real
subprocesses.

Expected matrices are hand computations written out below (tests/data/cli/chain.yaml says
the same in its header) or come from USD's UsdGeom.XformCache over the same hierarchy built
op by op in an in-memory stage; none comes from the code under test.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

XFT = Path(sys.executable).with_name("xft")
ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data" / "cli"
CHAIN = str(DATA / "chain.yaml")
GLOBS = str(DATA / "globs.yaml")
ANIM = str(DATA / "anim.yaml")
ROBOT = str(ROOT / "samples" / "robot_arm.yaml")
TIMEOUT = 60

needs_robot = pytest.mark.skipif(not Path(ROBOT).exists(), reason="samples/robot_arm.yaml")


def xft(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    """Run the console script; never a traceback on stderr."""
    proc = subprocess.run(
        [str(XFT), *args], input=stdin, capture_output=True, text=True, timeout=TIMEOUT
    )
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


def ok_json(*args: str) -> dict:
    res = xft(*args, "--format", "json")
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


# --- hand-computed matrices of chain.yaml ------------------------------------------------

RZ90 = np.array([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
C45 = math.sqrt(0.5)
RZ45 = np.array([[C45, -C45, 0, 0], [C45, C45, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
W_A = np.array([[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]], dtype=float)
W_B = np.array([[0, -1, 0, 1], [2, 0, 0, 3], [0, 0, 1, 3], [0, 0, 0, 1]], dtype=float)
LOCAL_C = np.array([[0, -1, 0, 1], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
W_C = np.array([[-1, 0, 0, 1], [0, -2, 0, 5], [0, 0, 1, 3], [0, 0, 0, 1]], dtype=float)
# W_b·Rz45: the linear part [[0,-1],[2,0]]·[[c,-c],[c,c]] = [[-c,-c],[2c,-2c]].
W_D = np.array([[-C45, -C45, 0, 1], [2 * C45, -2 * C45, 0, 3], [0, 0, 1, 3], [0, 0, 0, 1]])
W_M = np.array([[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 5], [0, 0, 0, 1]], dtype=float)
# W_m⁻¹·W_c: W_m⁻¹ negates row 0 and takes 5 from z.
C_TO_M = np.array([[1, 0, 0, -1], [0, -2, 0, 5], [0, 0, 1, -2], [0, 0, 0, 1]], dtype=float)
CHAIN_WORLD = {"/a": W_A, "/a/b": W_B, "/a/b/c": W_C, "/a/b/d": W_D, "/m": W_M}


def recompose(entry: dict, order: str) -> np.ndarray:
    """T·R·diag(scale)·H from a decomposition, R from the quaternion (scipy) and checked
    against the Euler angles (scipy, the same order)."""
    w, x, y, z = entry["quat_wxyz"]
    r = Rotation.from_quat([x, y, z, w]).as_matrix()
    assert entry["euler"]["order"] == order
    r_euler = Rotation.from_euler(order, entry["euler"]["angles"], degrees=True).as_matrix()
    np.testing.assert_allclose(r_euler, r, atol=1e-12)
    xy, xz, yz = entry["shear"]
    h = np.array([[1, xy, xz], [0, 1, yz], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = r @ np.diag(entry["scale"]) @ h
    m[:3, 3] = entry["translate"]
    return m


# --- world -------------------------------------------------------------------------------


def test_world_json_matches_hand_computation():
    doc = ok_json("world", CHAIN)
    assert doc["convention"] == {"vectors": "column", "layout": "rows"}
    assert doc["time"] is None
    assert [f["path"] for f in doc["frames"]] == list(CHAIN_WORLD)  # depth-first
    for f in doc["frames"]:
        np.testing.assert_allclose(f["matrix"], CHAIN_WORLD[f["path"]], atol=1e-12)
        assert set(f) == {"path", "matrix"}


def test_world_text_is_rounded_aligned_and_names_its_conventions():
    res = xft("world", CHAIN, "/a/b", "/a/b/d", "--precision", "3")
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert "column vectors" in lines[0] and "translation in the last column" in lines[0]
    i = lines.index("/a/b/d")
    rows = lines[i + 1 : i + 5]
    assert [r.split() for r in rows] == [
        ["-0.707", "-0.707", "0", "1"],
        ["1.414", "-1.414", "0", "3"],
        ["0", "0", "1", "3"],
        ["0", "0", "0", "1"],
    ]
    j = lines.index("/a/b")
    assert lines[j + 1].split() == ["0", "-1", "0", "1"]
    # columns right-aligned over every matrix: each number of a column ends at one place
    matrix_rows = rows + lines[j + 1 : j + 5]
    ends = {tuple(m.end() for m in re.finditer(r"\S+", r)) for r in matrix_rows}
    assert len(ends) == 1, matrix_rows


def test_world_csv_full_precision():
    res = xft("world", CHAIN, "/a/b/d", "--format", "csv")
    assert res.returncode == 0, res.stderr
    header, row = res.stdout.splitlines()
    assert header == "path," + ",".join(f"m{i}{j}" for i in range(4) for j in range(4))
    path, *vals = row.split(",")
    assert path == "/a/b/d"
    np.testing.assert_array_equal(np.array(vals, dtype=float).reshape(4, 4)[3], [0, 0, 0, 1])
    np.testing.assert_allclose(np.array(vals, dtype=float).reshape(4, 4), W_D, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "patterns, expected",
    [
        (["/car/**/wheel*"], ["/car/axle_f/wheel_l", "/car/axle_f/wheel_r",
                              "/car/axle_r/wheel_l", "/car/axle_r/wheel_r",
                              "/car/wheel_spare"]),
        (["/car/*/wheel_l"], ["/car/axle_f/wheel_l", "/car/axle_r/wheel_l"]),
        # two patterns: one list, in depth-first order, no duplicates
        (["/garage", "/car/axle_r/*", "/car/axle_r/wheel_l"],
         ["/car/axle_r/wheel_l", "/car/axle_r/wheel_r", "/garage"]),
    ],
)  # fmt: skip
def test_world_globs(patterns, expected):
    doc = ok_json("world", GLOBS, *patterns)
    assert [f["path"] for f in doc["frames"]] == expected
    by_path = {f["path"]: np.array(f["matrix"]) for f in doc["frames"]}
    if "/car/axle_r/wheel_l" in by_path:  # T(0,0,-1)·T(1,0,0)
        np.testing.assert_allclose(by_path["/car/axle_r/wheel_l"][:3, 3], [1, 0, -1])


def test_world_relative_to_expresses_matrices_in_that_frame():
    doc = ok_json("world", CHAIN, "/a/b/c", "/m", "--relative-to", "/a/b")
    assert doc["relative_to"] == "/a/b"
    got = {f["path"]: np.array(f["matrix"]) for f in doc["frames"]}
    np.testing.assert_allclose(got["/a/b/c"], LOCAL_C, atol=1e-12)  # W_b⁻¹·W_c = local_c
    np.testing.assert_allclose(W_B @ got["/m"], W_M, atol=1e-12)


def test_world_usd_layout_is_the_transpose_and_says_so():
    doc = ok_json("world", CHAIN, "/a/b/c", "--usd-layout")
    assert doc["convention"]["vectors"] == "row" and doc["convention"]["usd_layout"] is True
    np.testing.assert_allclose(doc["frames"][0]["matrix"], W_C.T, atol=1e-12)
    res = xft("world", CHAIN, "/a/b/c", "--usd-layout")
    lines = res.stdout.splitlines()
    assert "USD layout" in lines[0] and "row vectors" in lines[0]
    assert lines[lines.index("/a/b/c") + 4].split() == ["1", "5", "3", "1"]  # translation row


def test_world_decompose_recomposes_to_the_matrix():
    doc = ok_json("world", CHAIN, "--decompose")
    for f in doc["frames"]:
        assert {"translate", "quat_wxyz", "euler", "scale", "shear"} <= set(f)
        np.testing.assert_allclose(recompose(f, "xyz"), f["matrix"], atol=1e-12, err_msg=f["path"])
    b = next(f for f in doc["frames"] if f["path"] == "/a/b")
    # W_b = T(1,3,3)·Rz90·diag(2,1,1): no shear
    np.testing.assert_allclose(b["translate"], [1, 3, 3], atol=1e-12)
    np.testing.assert_allclose(b["quat_wxyz"], [C45, 0, 0, C45], atol=1e-12)
    np.testing.assert_allclose(b["euler"]["angles"], [0, 0, 90], atol=1e-9)
    np.testing.assert_allclose(b["scale"], [2, 1, 1], atol=1e-12)
    np.testing.assert_allclose(b["shear"], [0, 0, 0], atol=1e-12)
    d = next(f for f in doc["frames"] if f["path"] == "/a/b/d")
    assert abs(d["shear"][0]) > 0.1  # non-uniform scale under a rotation: shear
    m = next(f for f in doc["frames"] if f["path"] == "/m")
    np.testing.assert_allclose(m["scale"], [-1, 1, 1], atol=1e-12)  # the mirror is in x


def test_world_decompose_with_intrinsic_order():
    doc = ok_json("world", CHAIN, "/a/b/d", "--decompose", "--order", "ZYX")
    (f,) = doc["frames"]
    np.testing.assert_allclose(recompose(f, "ZYX"), W_D, atol=1e-12)


def test_world_time_samples_keyframes():
    doc = ok_json("world", ANIM, "--time", "5")
    assert doc["time"] == 5
    drone, cam = (np.array(f["matrix"]) for f in doc["frames"])
    want = RZ45.copy()
    want[:3, 3] = [5, 0, 0]  # halfway: translate linear, rotation SLERP (45 of 90 degrees)
    np.testing.assert_allclose(drone, want, atol=1e-12)
    np.testing.assert_allclose(cam[:3, 3], [5 - C45, C45, 0], atol=1e-12)
    first = ok_json("world", ANIM, "/drone")
    assert first["time"] is None
    np.testing.assert_allclose(first["frames"][0]["matrix"], np.eye(4), atol=1e-12)


# --- the robot arm sample against USD -----------------------------------------------------

# Transcribed from samples/robot_arm.yaml as USD xformOps, in xformOpOrder:
# TRS with pivot = T · T(p) · R · T(-p); the gripper's ops as written.
GRIPPER = "/base/shoulder/elbow/gripper"
ROBOT_OPS = {
    "/base": [("t", (0.4, 0.9, -0.3)), ("rxyz", (0, 30, 0))],
    "/base/shoulder": [("t", (0, 0.30, 0)), ("p", (0, -0.20, 0)), ("rxyz", (0, 0, 30)),
                       ("-p", None)],
    "/base/shoulder/elbow": [("t", (0, 0.36, 0)), ("p", (0, -0.16, 0)), ("rxyz", (0, 0, 45)),
                             ("-p", None)],
    "/base/shoulder/elbow/wrist": [("t", (0, 0.16, 0))],
    GRIPPER: [("t", (0, 0.25, 0)), ("p", (0, -0.09, 0)), ("rz", -30), ("-p", None),
              ("ry", 30)],
}  # fmt: skip


def usd_robot_world() -> dict[str, np.ndarray]:
    """World matrices from UsdGeom.XformCache, transposed to column vectors."""
    from pxr import Gf, Usd, UsdGeom

    stage = Usd.Stage.CreateInMemory()
    for path, ops in ROBOT_OPS.items():
        x = UsdGeom.Xform.Define(stage, path)
        for kind, v in ops:
            if kind == "t":
                x.AddTranslateOp().Set(Gf.Vec3d(*v))
            elif kind == "p":
                x.AddTranslateOp(opSuffix="pivot").Set(Gf.Vec3d(*v))
            elif kind == "-p":
                x.AddTranslateOp(opSuffix="pivot", isInverseOp=True)
            elif kind == "rxyz":
                x.AddRotateXYZOp().Set(Gf.Vec3f(*v))
            elif kind == "rz":
                x.AddRotateZOp().Set(v)
            else:
                x.AddRotateYOp().Set(v)
    cache = UsdGeom.XformCache()
    return {
        p: np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(p))).T for p in ROBOT_OPS
    }


@needs_robot
def test_spec_world_example_matches_usd():
    usd = usd_robot_world()
    doc = ok_json("world", ROBOT)
    got = {f["path"]: np.array(f["matrix"]) for f in doc["frames"]}
    assert set(got) == set(ROBOT_OPS)
    for p in ROBOT_OPS:  # USD's rotate ops are float precision: 1e-6
        np.testing.assert_allclose(got[p], usd[p], atol=1e-6, err_msg=p)
    elbow = ok_json("world", ROBOT, "/base/shoulder/elbow", "--decompose")
    (f,) = elbow["frames"]
    np.testing.assert_allclose(f["matrix"], usd["/base/shoulder/elbow"], atol=1e-6)
    np.testing.assert_allclose(recompose(f, "xyz"), f["matrix"], atol=1e-12)
    np.testing.assert_allclose(f["scale"], [1, 1, 1], atol=1e-12)


@needs_robot
def test_spec_relative_example_matches_usd():
    usd = usd_robot_world()
    gripper = GRIPPER  # the reference's example, as written
    want = np.linalg.inv(usd["/base"]) @ usd[gripper]
    doc = ok_json("relative", ROBOT, gripper, "/base")
    assert doc["from"] == gripper and doc["to"] == "/base"
    np.testing.assert_allclose(doc["matrix"], want, atol=1e-6)
    np.testing.assert_allclose(recompose(doc, "xyz"), doc["matrix"], atol=1e-12)
    res = xft("relative", ROBOT, gripper, "/base")
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert "p_to = M·p_from" in lines[0] and "column vectors" in lines[1]
    rows = [[float(x) for x in line.split()] for line in lines[3:7]]
    np.testing.assert_allclose(rows, want, atol=1e-6)
    assert lines[7].split()[0] == "translate"


@needs_robot
def test_explain_running_product_ends_at_usd_world():
    usd = usd_robot_world()
    doc = ok_json("explain", ROBOT, GRIPPER)
    chain = ["/base", "/base/shoulder", "/base/shoulder/elbow", GRIPPER]
    assert [n["path"] for n in doc["chain"]] == chain
    for n in doc["chain"]:
        np.testing.assert_allclose(n["world"], usd[n["path"]], atol=1e-6, err_msg=n["path"])
    np.testing.assert_allclose(doc["world"], usd[GRIPPER], atol=1e-6)
    gripper = doc["chain"][3]
    roles = [(s["depth"], s["kind"], s["role"]) for s in gripper["ops"]]
    assert roles == [
        (0, "translate", "op"),
        (0, "about", "op"),
        (1, "translate", "pivot"),
        (1, "rotate_z", "op"),
        (1, "translate", "unpivot"),
        (0, "rotate_y", "op"),
    ]
    np.testing.assert_allclose(np.array(gripper["ops"][2]["matrix"])[:3, 3], [0, -0.09, 0])
    np.testing.assert_allclose(np.array(gripper["ops"][4]["matrix"])[:3, 3], [0, 0.09, 0])


# --- relative ----------------------------------------------------------------------------


def test_relative_hand_computed_with_mirror():
    doc = ok_json("relative", CHAIN, "/a/b/c", "/m")
    np.testing.assert_allclose(doc["matrix"], C_TO_M, atol=1e-12)
    assert doc["convention"]["vectors"] == "column"
    assert doc["scale"][0] < 0  # det = -2: the mirror is carried by x
    np.testing.assert_allclose(np.prod(doc["scale"]), -2, atol=1e-12)
    np.testing.assert_allclose(recompose(doc, "xyz"), C_TO_M, atol=1e-12)


# --- explain -----------------------------------------------------------------------------


def test_explain_chain_expands_the_pivot_and_ends_at_world():
    doc = ok_json("explain", CHAIN, "/a/b/c")
    assert doc["path"] == "/a/b/c"
    assert [n["path"] for n in doc["chain"]] == ["/a", "/a/b", "/a/b/c"]
    for n in doc["chain"]:
        np.testing.assert_allclose(n["world"], CHAIN_WORLD[n["path"]], atol=1e-12)
    np.testing.assert_allclose(doc["world"], W_C, atol=1e-12)
    c = doc["chain"][2]
    np.testing.assert_allclose(c["local"], LOCAL_C, atol=1e-12)
    steps = c["ops"]
    assert [(s["depth"], s["kind"], s["role"]) for s in steps] == [
        (0, "translate", "op"),
        (0, "about", "op"),
        (1, "translate", "pivot"),
        (1, "rotate_z", "op"),
        (1, "translate", "unpivot"),
    ]
    t_p, rz, t_mp = (np.array(s["matrix"]) for s in steps[2:])
    np.testing.assert_allclose(t_p[:3, 3], [1, 0, 0])
    np.testing.assert_allclose(rz, RZ90, atol=1e-12)
    np.testing.assert_allclose(t_mp[:3, 3], [-1, 0, 0])
    np.testing.assert_allclose(steps[1]["matrix"], t_p @ RZ90 @ t_mp, atol=1e-12)
    top = [np.array(s["matrix"]) for s in steps if s["depth"] == 0]
    np.testing.assert_allclose(top[0] @ top[1], LOCAL_C, atol=1e-12)
    assert steps[0]["source"].startswith(CHAIN + ":")  # FILE:LINE:COL of the op


def test_explain_text_shows_each_step():
    res = xft("explain", CHAIN, "/a/b/c")
    assert res.returncode == 0, res.stderr
    out = res.stdout
    assert "column vectors" in out and "angles in degrees" in out
    assert "T(p), p = (1, 0, 0)" in out and "T(-p)" in out
    assert "world = world(/a/b) · local" in out
    tail = out.splitlines()[-4:]
    np.testing.assert_allclose([[float(x) for x in t.split()] for t in tail], W_C, atol=1e-6)
    assert "Traceback" not in res.stderr and "warning" not in res.stderr  # the mesh exists


# --- tree --------------------------------------------------------------------------------


def test_tree_text_draws_the_hierarchy():
    res = xft("tree", GLOBS)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert "Euler xyz" in lines[0] and "degrees" in lines[0] and "column vectors" in lines[0]
    assert lines[1].split()[:4] == ["frame", "translate", "rotate", "xyz"]
    col = lines[1].index("translate")
    names = [line[:col].rstrip() for line in lines[2:]]
    assert names == [
        "/",
        "├── car",
        "│   ├── body",
        "│   ├── axle_f",
        "│   │   ├── wheel_l",
        "│   │   └── wheel_r",
        "│   ├── axle_r",
        "│   │   ├── wheel_l",
        "│   │   └── wheel_r",
        "│   └── wheel_spare",
        "└── garage",
    ]
    spare = lines[2 + names.index("│   └── wheel_spare")]
    assert spare[col:].split()[:3] == ["0", "1", "-2"]


def test_tree_json_with_world():
    doc = ok_json("tree", CHAIN, "--world")
    frames = {f["path"]: f for f in doc["frames"]}
    assert list(frames) == list(CHAIN_WORLD)
    assert frames["/a/b/c"]["parent"] == "/a/b" and frames["/a"]["parent"] is None
    assert frames["/a/b/c"]["depth"] == 2
    np.testing.assert_allclose(frames["/a/b/c"]["local"], LOCAL_C, atol=1e-12)
    for p, f in frames.items():
        np.testing.assert_allclose(f["world"], CHAIN_WORLD[p], atol=1e-12)
    assert frames["/a"]["mesh"].endswith("box.obj")


# --- errors ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args, code, needle",
    [
        (["world", str(DATA / "no_such.yaml")], 1, "no_such.yaml"),
        (["world", str(DATA / "bad_yaml.yaml")], 1, "bad_yaml.yaml:"),
        (["tree", str(DATA / "cycle.yaml")], 1, "cycle"),
        (["world", GLOBS, "/car/*/tyre"], 1, "/car/*/tyre"),
        (["world", CHAIN, "--relative-to", "/nope"], 1, "/nope"),
        (["world", str(DATA / "singular.yaml"), "--relative-to", "/flat"], 1, "singular"),
        (["relative", CHAIN, "/a", "/zz"], 1, "/zz"),
        (["explain", CHAIN, "/a/q"], 1, "/a/q"),
        (["world", ANIM, "--time", "nan"], 1, "--time"),
        (["world", ANIM, "--time", "soon"], 2, "--time"),
        (["world", CHAIN, "--decompose", "--order", "xyw"], 2, "xyw"),
        (["world", CHAIN, "--format", "xml"], 2, "xml"),
    ],
)
def test_error_paths_exit_with_one_line(args, code, needle):
    res = xft(*args)
    assert res.returncode == code, (res.stdout, res.stderr)
    assert res.stdout == ""
    errors = [line for line in res.stderr.splitlines() if line.startswith("xformtree: error:")]
    assert len(errors) == 1 and needle in errors[0], res.stderr
    if code == 1:
        assert res.stderr.count("\n") == 1, res.stderr


def test_missing_mesh_is_a_warning_for_inspection():
    res = xft("tree", str(DATA / "missing_mesh.yaml"))
    assert res.returncode == 0, res.stderr
    assert res.stderr.startswith("xformtree: warning:") and "no_such_file.obj" in res.stderr
    assert "├── a" in res.stdout or "└── a" in res.stdout
    doc = ok_json("world", str(DATA / "missing_mesh.yaml"))
    np.testing.assert_allclose(doc["frames"][0]["matrix"][0], [1, 0, 0, 1])


def test_explain_keyed_frame_at_a_time():
    doc = ok_json("explain", ANIM, "/drone/cam", "--time", "5")
    drone, cam = doc["chain"]
    assert any("keyframed" in n for n in drone["notes"])
    want = RZ45.copy()
    want[:3, 3] = [5, 0, 0]
    np.testing.assert_allclose(drone["local"], want, atol=1e-12)
    top = [np.array(s["matrix"]) for s in drone["ops"] if s["depth"] == 0]
    np.testing.assert_allclose(np.linalg.multi_dot([np.eye(4), np.eye(4), *top]), want,
                               atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(np.array(cam["world"])[:3, 3], [5 - C45, C45, 0], atol=1e-12)


@pytest.mark.parametrize("command", ["world", "tree"])
def test_empty_scene(tmp_path, command):
    scene = tmp_path / "empty.yaml"
    scene.write_text("frames: []\n")
    res = xft(command, str(scene), "--decompose" if command == "world" else "--world")
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines()[-1] == "(no frames)"
