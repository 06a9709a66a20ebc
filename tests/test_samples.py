"""The sample scenes (samples/*.yaml) and their meshes.

Expected world matrices are computed by hand here, from each sample's dimensions and angles
as its YAML comments describe them (the robot arm as a planar linkage, the car's wheels at
their four places, the moon on its circle), with rotation matrices written out below — not
with the library's own builders. Meshes are read back with trimesh.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"
MESHES = SAMPLES / "meshes"
XFT = Path(sys.executable).with_name("xft")
SAMPLE_NAMES = ["car", "check_me", "flat", "robot_arm", "solar_system"]
CLEAN = [n for n in SAMPLE_NAMES if n != "check_me"]


# --- hand-written rotations (column vectors, degrees) -------------------------------------


def rx(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rigid(rotation: np.ndarray, position) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = position
    return m


def load(name: str):
    import xformtree

    return xformtree.load(SAMPLES / f"{name}.yaml")


def xft(*args: str) -> subprocess.CompletedProcess[str]:
    """The installed console script, run from the repository root as the reference's examples."""
    proc = subprocess.run(
        [str(XFT), *args], cwd=ROOT, capture_output=True, text=True, timeout=60, check=False
    )
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


# --- every sample -------------------------------------------------------------------------


def test_the_samples_are_these():
    assert sorted(p.stem for p in SAMPLES.glob("*.yaml")) == SAMPLE_NAMES


@pytest.mark.parametrize("name", SAMPLE_NAMES)
def test_sample_loads(name):
    scene = load(name)
    world = np.asarray(scene.world())
    assert world.shape == (len(scene), 4, 4)
    assert np.isfinite(world).all()
    assert len(scene.paths()) == len(set(scene.paths()))


@pytest.mark.parametrize("name", CLEAN)
def test_sample_is_check_clean(name):
    from xformtree.scene.check import check_scene

    assert check_scene(SAMPLES / f"{name}.yaml") == []
    assert list(load(name).findings) == []


@pytest.mark.parametrize("name", CLEAN)
def test_every_sample_frame_mesh_exists(name):
    scene = load(name)
    for frame in scene.frames:
        if frame.mesh is not None:
            assert Path(frame.mesh.file).is_file(), frame.path


# --- robot_arm ----------------------------------------------------------------------------

BASE_AT, BASE_YAW = np.array([0.4, 0.9, -0.3]), 30.0
BASE_TOP = 0.10  # the shoulder joint, above the base's origin
L_UPPER, L_FORE = 0.40, 0.32  # joint to joint
GRIP_CENTRE = 0.09  # the gripper's centre from the wrist joint
SHOULDER, ELBOW, WRIST, ROLL = 30.0, 45.0, -30.0, 30.0
ARM = [
    "/base",
    "/base/shoulder",
    "/base/shoulder/elbow",
    "/base/shoulder/elbow/wrist",
    "/base/shoulder/elbow/gripper",
]


def arm_direction(deg: float) -> np.ndarray:
    """+Y (a link at rest) turned by `deg` about Z: the link's direction in the base frame."""
    return np.array([-math.sin(math.radians(deg)), math.cos(math.radians(deg)), 0.0])


def arm_in_base() -> dict[str, np.ndarray]:
    """The planar linkage in the base's frame: each link's centre (its frame origin) from the
    joints, each joint at the end of the previous link; the wrist housing sits on the wrist
    joint, fixed to the forearm; the gripper turns about that joint, then rolls."""
    j1 = np.array([0.0, BASE_TOP, 0.0])
    a1, a2, a3 = SHOULDER, SHOULDER + ELBOW, SHOULDER + ELBOW + WRIST
    j2 = j1 + L_UPPER * arm_direction(a1)
    j3 = j2 + L_FORE * arm_direction(a2)
    return {
        "/base/shoulder": rigid(rz(a1), j1 + L_UPPER / 2 * arm_direction(a1)),
        "/base/shoulder/elbow": rigid(rz(a2), j2 + L_FORE / 2 * arm_direction(a2)),
        "/base/shoulder/elbow/wrist": rigid(rz(a2), j3),
        "/base/shoulder/elbow/gripper": rigid(
            rz(a3) @ ry(ROLL), j3 + GRIP_CENTRE * arm_direction(a3)
        ),
    }


def test_robot_arm_world_matrices_by_hand():
    scene = load("robot_arm")
    assert scene.paths() == ARM
    base = rigid(ry(BASE_YAW), BASE_AT)
    np.testing.assert_allclose(scene.world_of("/base"), base, atol=1e-12)
    for path, in_base in arm_in_base().items():
        np.testing.assert_allclose(scene.world_of(path), base @ in_base, atol=1e-12, err_msg=path)


def test_robot_arm_gripper_position_written_out():
    """The gripper's centre from the link lengths and joint angles, as numbers: in the base
    frame x = -(0.4 sin 30 + 0.32 sin 75 + 0.09 sin 45), y = 0.1 + 0.4 cos 30 + 0.32 cos 75
    + 0.09 cos 45; then yawed 30 deg about Y and moved to (0.4, 0.9, -0.3)."""
    x = -(0.4 * 0.5 + 0.32 * 0.9659258262890683 + 0.09 * 0.7071067811865476)
    y = 0.1 + 0.4 * 0.8660254037844387 + 0.32 * 0.25881904510252074 + 0.09 * 0.7071067811865476
    world = (0.4 + x * 0.8660254037844387, 0.9 + y, -0.3 - x * 0.5)
    scene = load("robot_arm")
    gripper = "/base/shoulder/elbow/gripper"
    np.testing.assert_allclose(scene.world_of(gripper)[:3, 3], world, atol=1e-12)
    np.testing.assert_allclose(scene.relative(gripper, "/base")[:3, 3], (x, y, 0), atol=1e-12)


def test_robot_arm_joints_stay_put():
    """Each joint (a pivot) is the same point seen from both links it connects."""
    scene = load("robot_arm")
    joints = [  # (parent, the joint in its frame; child, the joint in its frame)
        ("/base", (0, BASE_TOP, 0), "/base/shoulder", (0, -L_UPPER / 2, 0)),
        ("/base/shoulder", (0, L_UPPER / 2, 0), "/base/shoulder/elbow", (0, -L_FORE / 2, 0)),
        ("/base/shoulder/elbow", (0, L_FORE / 2, 0), "/base/shoulder/elbow/wrist", (0, 0, 0)),
        ("/base/shoulder/elbow/wrist", (0, 0, 0), "/base/shoulder/elbow/gripper",
         (0, -GRIP_CENTRE, 0)),
    ]  # fmt: skip
    for parent, p_point, child, c_point in joints:
        a = scene.world_of(parent) @ np.append(p_point, 1.0)
        b = scene.world_of(child) @ np.append(c_point, 1.0)
        np.testing.assert_allclose(a, b, atol=1e-12, err_msg=child)


def test_robot_arm_forms():
    text = (SAMPLES / "robot_arm.yaml").read_text()
    assert "about:" in text and "pivot:" in text
    forms = {f.path: f.form for f in load("robot_arm").frames}
    assert forms["/base/shoulder/elbow/gripper"] == "ops"
    assert forms["/base/shoulder"] == forms["/base/shoulder/elbow"] == "trs"


def test_spec_example_world_decompose_json():
    proc = xft(
        "world", "samples/robot_arm.yaml", "/base/shoulder/elbow", "--decompose", "--format", "json"
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    (frame,) = doc["frames"]
    assert frame["path"] == "/base/shoulder/elbow"
    expected = rigid(ry(BASE_YAW), BASE_AT) @ arm_in_base()["/base/shoulder/elbow"]
    np.testing.assert_allclose(frame["matrix"], expected, atol=1e-12)
    np.testing.assert_allclose(frame["translate"], expected[:3, 3], atol=1e-12)
    np.testing.assert_allclose(frame["scale"], [1, 1, 1], atol=1e-12)
    # the rotation Ry(30)·Rz(75) as a quaternion, the Hamilton product (c1, s1 ŷ)(c2, s2 ẑ)
    # of the half-angle ones: w = c1 c2, v = c1 s2 ẑ + c2 s1 ŷ + s1 s2 (ŷ × ẑ = x̂)
    h1, h2 = math.radians(BASE_YAW) / 2, math.radians(SHOULDER + ELBOW) / 2
    q = [
        math.cos(h1) * math.cos(h2),
        math.sin(h1) * math.sin(h2),
        math.sin(h1) * math.cos(h2),
        math.cos(h1) * math.sin(h2),
    ]
    np.testing.assert_allclose(frame["quat_wxyz"], q, atol=1e-12)


def test_spec_example_relative():
    proc = xft("relative", "samples/robot_arm.yaml", "/base/shoulder/elbow/gripper", "/base")
    assert proc.returncode == 0, proc.stderr
    numbers = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", proc.stdout)]
    x, y, _ = arm_in_base()["/base/shoulder/elbow/gripper"][:3, 3]
    assert any(abs(v - x) < 1e-6 for v in numbers) and any(abs(v - y) < 1e-6 for v in numbers)


def test_spec_example_apply_merge_glb(tmp_path):
    """`xft apply samples/robot_arm.yaml -o out/ --merge --to glb` (run in a scratch folder):
    the merged mesh is the five link meshes moved by their hand-computed world matrices."""
    import trimesh

    args = ["apply", str(SAMPLES / "robot_arm.yaml"), "-o", "out/", "--merge", "--to", "glb"]
    proc = subprocess.run(
        [str(XFT), *args], cwd=tmp_path, capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    (glb,) = (tmp_path / "out").rglob("*.glb")
    merged = trimesh.load(glb, force="mesh")
    base = rigid(ry(BASE_YAW), BASE_AT)
    worlds = {"/base": base, **{p: base @ m for p, m in arm_in_base().items()}}
    files = {"/base": "base.stl", "/base/shoulder": "shoulder.obj",
             "/base/shoulder/elbow": "elbow.ply", "/base/shoulder/elbow/wrist": "wrist.obj",
             "/base/shoulder/elbow/gripper": "gripper.stl"}  # fmt: skip
    points, faces = [], 0
    for path, name in files.items():
        mesh = trimesh.load(MESHES / "robot_arm" / name, force="mesh")
        faces += len(mesh.faces)
        points.append(mesh.vertices @ worlds[path][:3, :3].T + worlds[path][:3, 3])
    points = np.concatenate(points)
    assert len(merged.faces) == faces
    np.testing.assert_allclose(merged.bounds, [points.min(0), points.max(0)], atol=1e-6)


# --- car ----------------------------------------------------------------------------------

CAR_AT, CAR_YAW = np.array([3.0, 0.0, -2.0]), 30.0
WHEELS = {  # name: (position in the car's frame, yaw about Y)
    "wheel_fl": ((0.78, 0.33, 1.35), 15.0),
    "wheel_fr": ((-0.78, 0.33, 1.35), 195.0),
    "wheel_rl": ((0.78, 0.33, -1.3), 0.0),
    "wheel_rr": ((-0.78, 0.33, -1.3), 180.0),
}
HUB_OFFSET = 0.115  # along the wheel's own +X


def test_car_paths_instance_the_prototype():
    scene = load("car")
    assert scene.paths() == [
        "/car",
        "/car/wheel_fl", "/car/wheel_fl/hub",
        "/car/wheel_fr", "/car/wheel_fr/hub",
        "/car/wheel_rl", "/car/wheel_rl/hub",
        "/car/wheel_rr", "/car/wheel_rr/hub",
        "/car/chase_cam",
    ]  # fmt: skip
    frames = {f.path: f for f in scene.frames}
    for wheel in WHEELS:
        assert frames[f"/car/{wheel}"].instance_of == "wheel"
        assert Path(frames[f"/car/{wheel}"].mesh.file).name == "wheel.ply"
        assert Path(frames[f"/car/{wheel}/hub"].mesh.file).name == "hub.stl"


def test_car_wheels_at_their_four_places():
    scene = load("car")
    car = rigid(ry(CAR_YAW), CAR_AT)
    c, s = math.cos(math.radians(CAR_YAW)), math.sin(math.radians(CAR_YAW))
    for wheel, ((x, y, z), yaw) in WHEELS.items():
        # the wheel's centre: the car's yaw applied to its place, written out
        centre = (3 + x * c + z * s, y, -2 - x * s + z * c)
        w = scene.world_of(f"/car/{wheel}")
        np.testing.assert_allclose(w[:3, 3], centre, atol=1e-12, err_msg=wheel)
        np.testing.assert_allclose(w, car @ rigid(ry(yaw), (x, y, z)), atol=1e-12, err_msg=wheel)
        # the hub on the outer face: left wheels (+X) outwards to +X, right ones to -X
        hub = scene.relative(f"/car/{wheel}/hub", "/car")[:3, 3]
        side = 1 if x > 0 else -1
        assert side * (hub[0] - x) > 0.11, wheel
        np.testing.assert_allclose(np.linalg.norm(hub - (x, y, z)), HUB_OFFSET, atol=1e-12)


def test_car_chase_camera_looks_forward_and_down():
    """The camera looks along its -Z: the car's forward direction (+Z turned by the car's
    yaw) tilted 12 deg down; it sits 6 m behind the car and 1.8 m up."""
    scene = load("car")
    cam = scene.world_of("/car/chase_cam")
    c, s = math.cos(math.radians(CAR_YAW)), math.sin(math.radians(CAR_YAW))
    forward = np.array([s, 0.0, c])
    view = cam[:3, :3] @ [0, 0, -1]
    tilt = math.radians(12)
    np.testing.assert_allclose(view, math.cos(tilt) * forward + [0, -math.sin(tilt), 0], atol=1e-12)
    np.testing.assert_allclose(cam[:3, 3], CAR_AT + [0, 1.8, 0] - 6 * forward, atol=1e-12)


# --- solar_system -------------------------------------------------------------------------

EARTH_R, MOON_R = 10.0, 1.5


def moon_position(t: float) -> np.ndarray:
    """Earth orbit: 1 deg a day; moon: 120 deg every 9 days; times clamp to [0, 360]."""
    t = min(max(t, 0.0), 360.0)
    theta, phi = math.radians(t), math.radians(t * 120 / 9)
    local = (EARTH_R + MOON_R * math.cos(phi), MOON_R * math.sin(phi), 0.0)
    return rz(math.degrees(theta)) @ local


@pytest.mark.parametrize("t", [None, -5, 0, 4.5, 45, 90, 100, 137.25, 315, 359, 360, 400])
def test_solar_system_moon_on_its_circles(t):
    scene = load("solar_system")
    moon = scene.world_of("/sun/earth_orbit/earth/moon", t)
    earth = scene.world_of("/sun/earth_orbit/earth", t)
    tt = 0.0 if t is None else float(t)
    np.testing.assert_allclose(moon[:3, 3], moon_position(tt), atol=1e-9)
    clamped = min(max(tt, 0), 360)
    np.testing.assert_allclose(earth[:3, 3], rz(clamped) @ (EARTH_R, 0, 0), atol=1e-9)
    # the moon keeps one face to the earth: its -X axis points at the earth's centre
    to_earth = earth[:3, 3] - moon[:3, 3]
    np.testing.assert_allclose(moon[:3, :3] @ [-MOON_R, 0, 0], to_earth, atol=1e-9)


def test_solar_system_relative_example():
    scene = load("solar_system")
    rel = scene.relative("/sun/earth_orbit/earth/moon", "/sun", 90)
    # t = 90: the earth a quarter round (at +Y), the moon 1200 deg = 120 deg round it
    expected = (
        -MOON_R * math.sin(math.radians(120)),
        EARTH_R + MOON_R * math.cos(math.radians(120)),
    )
    np.testing.assert_allclose(rel[:3, 3], (*expected, 0), atol=1e-9)
    proc = xft(
        "relative",
        "samples/solar_system.yaml",
        "/sun/earth_orbit/earth/moon",
        "/sun",
        "--time",
        "90",
    )
    assert proc.returncode == 0, proc.stderr
    assert scene.up_axis == "Z"
    assert scene.time_range == (0.0, 360.0)


# --- flat ---------------------------------------------------------------------------------


def test_flat_paths_units_and_order():
    scene = load("flat")
    assert scene.up_axis == "Z" and scene.meters_per_unit == 0.01
    assert scene.paths() == [
        "/desk",
        "/desk/lamp",
        "/desk/lamp/cable",
        "/desk/lamp/cable/plug",
        "/desk/lamp/arm",
        "/desk/lamp/arm/head",
        "/desk/lamp/arm/head/bulb",
        "/desk/monitor",
        "/desk/monitor/cable",
    ]
    assert "children:" not in (SAMPLES / "flat.yaml").read_text()


def test_flat_bulb_and_plug_by_hand():
    """In the lamp's frame the arm leans 35 deg about Y from (0, 0, 2), the head 40 cm up it
    turns back 70 deg, the bulb 8 cm down the head's -Z:
    bulb = (40 sin 35 + 8 sin 35, 0, 2 + 40 cos 35 - 8 cos 35). The plug is 50 cm along a
    cable leaving (0, 8, 0) at 60 deg: (25, 8 + 50 sin 60, 0). The lamp sits at
    (-50, 15, 75) turned 30 deg about Z on the desk, the desk at (200, 150, 0) turned 90."""
    s35, c35 = math.sin(math.radians(35)), math.cos(math.radians(35))
    lamp = rigid(rz(30), (-50, 15, 75))
    desk = rigid(rz(90), (200, 150, 0))
    scene = load("flat")
    bulb = desk @ lamp @ np.array([48 * s35, 0, 2 + 32 * c35, 1])
    np.testing.assert_allclose(
        scene.world_of("/desk/lamp/arm/head/bulb")[:3, 3], bulb[:3], atol=1e-9
    )
    plug = desk @ lamp @ np.array([25, 8 + 50 * math.sin(math.radians(60)), 0, 1])
    np.testing.assert_allclose(scene.world_of("/desk/lamp/cable/plug")[:3, 3], plug[:3], atol=1e-9)
    # the bulb's frame is turned 35 - 70 = -35 deg about Y in the lamp's frame
    rel = scene.relative("/desk/lamp/arm/head/bulb", "/desk/lamp")
    np.testing.assert_allclose(rel[:3, :3], ry(-35), atol=1e-12)
    # the monitor's cable: its own frame turned 90 deg about Z on the monitor's foot
    cable = scene.world_of("/desk/monitor/cable")
    monitor = rigid(rz(-15), (10, 20, 75))
    np.testing.assert_allclose(cable, desk @ monitor @ rigid(rz(90), (0, 0, 0)), atol=1e-9)


# --- check_me -----------------------------------------------------------------------------

CHECK_ME_FINDINGS = {  # frame -> (severity, code)
    "/crate/typed_rotation": ("warning", "non-orthonormal"),
    "/crate/sheared": ("warning", "shear"),
    "/crate/mirrored": ("warning", "mirror"),
    "/crate/gimbal": ("warning", "gimbal-lock"),
    "/crate/unnormalized": ("warning", "non-unit-quaternion"),
    "/crate/lost": ("error", "missing-mesh"),
}


def test_check_me_findings():
    from xformtree.scene.check import check_scene

    found = check_scene(SAMPLES / "check_me.yaml")
    got = {(f.frame, f.severity, f.code) for f in found}
    expected = {(frame, sev, code) for frame, (sev, code) in CHECK_ME_FINDINGS.items()}
    assert got == expected, found
    lines = (SAMPLES / "check_me.yaml").read_text().splitlines()
    for f in found:  # each at its frame's or op's line in the file
        assert f.file is not None and Path(f.file).name == "check_me.yaml", f
        name = f.frame.rsplit("/", 1)[1]
        start = next(i for i, line in enumerate(lines, 1) if f"name: {name}" in line)
        assert start <= f.line <= start + 8, f


def test_check_me_loads_with_a_warning_and_check_exits_1():
    from xformtree_cli.main import main

    result = CliRunner().invoke(main, ["world", str(SAMPLES / "check_me.yaml")])
    assert result.exit_code == 0, result.stderr
    assert "missing.obj" in result.stderr and "xformtree: warning: " in result.stderr
    result = CliRunner().invoke(main, ["check", str(SAMPLES / "check_me.yaml")])
    assert result.exit_code == 1, (result.stdout, result.stderr)
    text = result.stdout + result.stderr
    for frame in CHECK_ME_FINDINGS:
        assert frame.rsplit("/", 1)[1] in text or frame in text, frame


@pytest.mark.parametrize("name", CLEAN)
def test_cli_check_clean_samples_exit_0(name):
    from xformtree_cli.main import main

    result = CliRunner().invoke(main, ["check", str(SAMPLES / f"{name}.yaml")])
    assert result.exit_code == 0, (result.stdout, result.stderr)
    assert "warning" not in result.stderr


# --- meshes -------------------------------------------------------------------------------


def referenced_meshes() -> set[Path]:
    out = set()
    for path in SAMPLES.glob("*.yaml"):
        for m in re.finditer(r"mesh: *(\S+)", path.read_text()):
            out.add((SAMPLES / m.group(1)).resolve())
    return out


def mesh_files() -> list[Path]:
    return sorted(p for p in MESHES.rglob("*") if p.is_file())


def test_meshes_small_and_all_used():
    files = mesh_files()
    assert sum(p.stat().st_size for p in files) < 1_000_000
    assert {p.suffix for p in files} == {".obj", ".ply", ".stl"}
    used = referenced_meshes()
    assert {p.resolve() for p in files} == used - {(MESHES / "check_me" / "missing.obj").resolve()}
    assert not (MESHES / "check_me" / "missing.obj").exists()


@pytest.mark.parametrize("path", mesh_files(), ids=lambda p: str(p.relative_to(MESHES)))
def test_mesh_loads_with_trimesh(path):
    import trimesh

    mesh = trimesh.load(path, force="mesh")
    assert 12 <= len(mesh.faces) <= 500
    assert np.isfinite(mesh.vertices).all()
    assert mesh.is_winding_consistent


def test_meshes_are_modelled_in_their_frames():
    """A few meshes against the dimensions the YAML relies on (each frame's local space)."""
    import trimesh

    def bounds(rel: str) -> np.ndarray:
        return trimesh.load(MESHES / rel, force="mesh").bounds

    # the upper arm: 0.40 m joint to joint along Y, centred; rounded ends of radius 0.045
    np.testing.assert_allclose(bounds("robot_arm/shoulder.obj")[:, 1], [-0.245, 0.245], atol=1e-6)
    np.testing.assert_allclose(bounds("robot_arm/base.stl")[:, 1], [0, BASE_TOP], atol=1e-6)
    # the wheel: radius 0.33 about an X axle, 0.22 wide
    np.testing.assert_allclose(
        bounds("car/wheel.ply"), [[-0.11, -0.33, -0.33], [0.11, 0.33, 0.33]], atol=1e-6
    )
    # the lamp's shade hangs below the head's origin
    np.testing.assert_allclose(bounds("flat/lamp_head.ply")[:, 2], [-10, 0], atol=1e-6)


def test_make_meshes_reproduces_the_committed_files(tmp_path):
    """samples/make_meshes.py regenerates exactly the committed meshes."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run(
        [sys.executable, str(SAMPLES / "make_meshes.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    made = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    assert made == [p.relative_to(MESHES) for p in mesh_files()]
    for rel in made:
        assert (tmp_path / rel).read_bytes() == (MESHES / rel).read_bytes(), rel
