"""URDF world matrices against independent references: a hand-written chain (the XML read
with xml.etree, rotations from scipy), yourdfpy and pytransform3d, at zero and random
configurations, through the scene reader and the batched ``link_poses``."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import xformtree
from xformtree.io.urdf.kinematics import KinematicModel, link_poses
from xformtree.io.urdf.read import load_robot

DATA = Path(__file__).parent / "data" / "urdf"
ROBOTS = ["ur5_robot", "franka", "06-flexible", "robot_with_visuals", "simple_mechanism"]
MOVING = ("revolute", "continuous", "prismatic")


def _vec(el, attr, default):
    if el is None or el.get(attr) is None:
        return np.array(default, dtype=float)
    return np.array([float(x) for x in el.get(attr).split()])


class HandChain:
    """The URDF's kinematics written out: T(xyz)·R(rpy)·motion, rpy as scipy's extrinsic
    xyz (= Rz·Ry·Rx), revolute motion from a rotation vector, mimic q = m·q_other + o."""

    def __init__(self, path: Path) -> None:
        root = ET.parse(path).getroot()
        self.joints = {}
        for j in root.findall("joint"):
            o = j.find("origin")
            ax = _vec(j.find("axis"), "xyz", [1, 0, 0])
            mimic = j.find("mimic")
            self.joints[j.find("child").get("link")] = {
                "name": j.get("name"),
                "type": j.get("type"),
                "parent": j.find("parent").get("link"),
                "xyz": _vec(o, "xyz", [0, 0, 0]),
                "rpy": _vec(o, "rpy", [0, 0, 0]),
                "axis": ax / np.linalg.norm(ax) if np.linalg.norm(ax) else ax,
                "mimic": None
                if mimic is None
                else (
                    mimic.get("joint"),
                    float(mimic.get("multiplier", 1)),
                    float(mimic.get("offset", 0)),
                ),
            }
        self.by_name = {v["name"]: v for v in self.joints.values()}

    def value(self, joint, cfg):
        if joint["mimic"] is not None:
            other, m, o = joint["mimic"]
            return m * self.value(self.by_name[other], cfg) + o
        return cfg.get(joint["name"], 0.0)

    def local(self, j, cfg):
        m = np.eye(4)
        m[:3, :3] = Rotation.from_euler("xyz", j["rpy"]).as_matrix()
        m[:3, 3] = j["xyz"]
        motion = np.eye(4)
        q = self.value(j, cfg)
        if j["type"] in ("revolute", "continuous"):
            motion[:3, :3] = Rotation.from_rotvec(j["axis"] * q).as_matrix()
        elif j["type"] == "prismatic":
            motion[:3, 3] = j["axis"] * q
        return m @ motion

    def world(self, link, cfg):
        m = np.eye(4)
        while link in self.joints:
            j = self.joints[link]
            m = self.local(j, cfg) @ m
            link = j["parent"]
        return m


def _random_cfg(model: KinematicModel, rng) -> dict[str, float]:
    lo = np.where(np.isfinite(model.lower), model.lower, -np.pi)
    hi = np.where(np.isfinite(model.upper), model.upper, np.pi)
    return dict(zip(model.joint_names, rng.uniform(lo, hi).tolist(), strict=True))


def _configs(model, seed=0):
    rng = np.random.default_rng(seed)
    return [dict.fromkeys(model.joint_names, 0.0)] + [_random_cfg(model, rng) for _ in range(4)]


@pytest.mark.parametrize("name", ROBOTS)
def test_scene_worlds_match_hand_chain(name):
    path = DATA / f"{name}.urdf"
    hand = HandChain(path)
    model = KinematicModel(load_robot(path))
    for cfg in _configs(model):
        with _no_check():
            scene = xformtree.load(path, joints=cfg)
        world = scene.world()
        for i, p in enumerate(scene.paths()):
            link = p.rsplit("/", 1)[-1]
            np.testing.assert_allclose(
                world[i], hand.world(link, cfg), atol=1e-9, err_msg=f"{name} {link} {cfg}"
            )


class _no_check:
    """Out-of-limit warnings are fine here (franka's joint 4 excludes 0)."""

    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore")

    def __exit__(self, *exc):
        self._w.__exit__(*exc)


@pytest.mark.parametrize("name", ROBOTS)
def test_link_poses_batched_match_yourdfpy(name):
    yourdfpy = pytest.importorskip("yourdfpy")
    path = DATA / f"{name}.urdf"
    ref = yourdfpy.URDF.load(
        str(path), load_meshes=False, build_collision_scene_graph=False, load_collision_meshes=False
    )
    model = KinematicModel(load_robot(path))
    rng = np.random.default_rng(1)
    cfgs = [_random_cfg(model, rng) for _ in range(20)]
    q = np.array([[c[n] for n in model.joint_names] for c in cfgs])
    root = model.links[0]
    for link in model.links:
        got = link_poses(model, link, q)
        for k, cfg in enumerate(cfgs):
            ref.update_cfg(cfg)
            want = ref.get_transform(frame_to=link, frame_from=root)
            np.testing.assert_allclose(got[k], want, atol=1e-9, err_msg=f"{name} {link} {k}")


@pytest.mark.parametrize("name", ROBOTS)
def test_link_poses_match_pytransform3d(name):
    urdf = pytest.importorskip("pytransform3d.urdf")
    path = DATA / f"{name}.urdf"
    tm = urdf.UrdfTransformManager()
    tm.load_urdf(path.read_text())
    hand = HandChain(path)
    model = KinematicModel(load_robot(path))
    rng = np.random.default_rng(2)
    cfgs = [_random_cfg(model, rng) for _ in range(5)]
    q = np.array([[c[n] for n in model.joint_names] for c in cfgs])
    root = model.links[0]
    for k, cfg in enumerate(cfgs):
        for j in hand.by_name.values():  # pytransform3d has no mimic: set those by hand
            if j["type"] in MOVING:
                tm.set_joint(j["name"], hand.value(j, cfg))
        for link in model.links:
            got = link_poses(model, link, q[k : k + 1])[0]
            want = tm.get_transform(link, root)
            np.testing.assert_allclose(got, want, atol=1e-9, err_msg=f"{name} {link} {k}")


def test_degrees_and_mimic_by_hand():
    """franka's finger 2 mimics finger 1; revolute values in degrees with degrees=True."""
    path = DATA / "franka.urdf"
    model = KinematicModel(load_robot(path))
    q_deg = np.zeros((3, len(model.joint_names)))
    q_deg[:, 1] = [10.0, -20.0, 35.0]  # panda_joint2, degrees
    q_deg[:, 7] = [0.01, 0.02, 0.03]  # panda_finger_joint1, meters (never converted)
    q_rad = q_deg.copy()
    q_rad[:, 1] = np.radians(q_deg[:, 1])
    a = link_poses(model, "panda_rightfinger", q_deg, degrees=True)
    b = link_poses(model, "panda_rightfinger", q_rad)
    np.testing.assert_allclose(a, b, atol=1e-12)
    hand = HandChain(path)
    for k in range(3):
        cfg = {"panda_joint2": q_rad[k, 1], "panda_finger_joint1": q_rad[k, 7]}
        np.testing.assert_allclose(b[k], hand.world("panda_rightfinger", cfg), atol=1e-9)
    # the two fingers move apart symmetrically: both at +q along their own y axes
    left = link_poses(model, "panda_leftfinger", q_rad)
    hand_w = link_poses(model, "panda_hand", q_rad)
    for k in range(3):
        rel_l = np.linalg.inv(hand_w[k]) @ left[k]
        rel_r = np.linalg.inv(hand_w[k]) @ b[k]
        assert abs(rel_l[1, 3] - q_rad[k, 7]) < 1e-12
        assert abs(rel_r[1, 3] + q_rad[k, 7]) < 1e-12


def test_link_poses_across_blocks_match_hand_chain():
    """More configurations than one block: every block's rows land where they belong."""
    from xformtree.io.urdf import kinematics

    path = DATA / "ur5_robot.urdf"
    model = KinematicModel(load_robot(path))
    rng = np.random.default_rng(5)
    n = 2 * kinematics.BLOCK + 7
    q = rng.uniform(-np.pi, np.pi, (n, len(model.joint_names)))
    got = link_poses(model, "tool0", q)
    hand = HandChain(path)
    for k in [*range(0, n, 13), n - 2, n - 1]:  # blocks of any size: rows all through
        cfg = dict(zip(model.joint_names, q[k].tolist(), strict=True))
        np.testing.assert_allclose(got[k], hand.world("tool0", cfg), atol=1e-9, err_msg=str(k))


_OBLIQUE = """<robot name="oblique">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <link name="e"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.7 1.1"/><axis xyz="1 2 -2"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0 0.5 0" rpy="0 1.5707963267948966 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j3" type="continuous"><parent link="b"/><child link="c"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 0 -1"/></joint>
  <joint name="fixed" type="fixed"><parent link="c"/><child link="d"/>
    <origin xyz="0 0 0.25" rpy="3.141592653589793 0 0.5"/></joint>
  <joint name="m" type="revolute"><parent link="d"/><child link="e"/>
    <origin rpy="0 0 -0.4"/><axis xyz="0 1 1"/><mimic joint="j1" multiplier="-1.5" offset="0.2"/>
    <limit lower="-9" upper="9" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.mark.parametrize("n", [1, 5, 3 * 4096 + 11])
def test_oblique_axes_prismatic_mimic_match_hand_chain(tmp_path, n):
    """Axes off the coordinate axes, an oblique prismatic joint, rpy origins and a mimic
    with multiplier and offset; q itself is left untouched."""
    path = tmp_path / "oblique.urdf"
    path.write_text(_OBLIQUE)
    model = KinematicModel(load_robot(path))
    assert model.joint_names == ["j1", "j2", "j3"]
    rng = np.random.default_rng(9)
    q = rng.uniform([-3, -1, -10], [3, 1, 10], (n, 3))
    q[0] = 0.0
    before = q.copy()
    hand = HandChain(path)
    for link in model.links:
        got = link_poses(model, link, q)
        assert np.array_equal(q, before)
        for k in sorted({0, n // 2, n - 1}):
            cfg = dict(zip(model.joint_names, q[k].tolist(), strict=True))
            np.testing.assert_allclose(got[k], hand.world(link, cfg), atol=1e-12, err_msg=link)
