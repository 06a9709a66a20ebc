"""The YAML scene reader: what a file means, checked against hand computation.

Expected matrices are written out here from the files' numbers with the rotation matrices
below (column vectors, active rotations, degrees) — never with the library's builders.
Files are in tests/data/yaml/ (their comments say what they contain) or written inline.
"""

from __future__ import annotations

import math
import random
import textwrap
from pathlib import Path

import numpy as np
import pytest

import xformtree
from xformtree.errors import XformtreeError
from xformtree.io.yaml import evaluate as yamleval
from xformtree.io.yaml.parser import load_yaml
from xformtree.io.yaml.read import load_yaml_scene, scene_from_yaml
from xformtree.transform.ops import Op, ops_matrix, trs_ops

DATA = Path(__file__).parent / "data" / "yaml"


# ---- hand-written matrices ---------------------------------------------------------------


def rx(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rot_axis(axis, deg: float) -> np.ndarray:
    """Rodrigues: I + sin θ K + (1 − cos θ) K², K the cross-product matrix of the unit axis."""
    x, y, z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    t = math.radians(deg)
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * (k @ k)


def affine(lin=None, t=(0, 0, 0)) -> np.ndarray:
    m = np.eye(4)
    if lin is not None:
        m[:3, :3] = lin
    m[:3, 3] = t
    return m


def T(x, y, z) -> np.ndarray:
    return affine(t=(x, y, z))


def S(x, y, z) -> np.ndarray:
    return affine(np.diag([x, y, z]))


def trs(t=(0, 0, 0), r=None, s=(1, 1, 1), p=(0, 0, 0)) -> np.ndarray:
    """T(t)·T(p)·R·S·T(-p), as the reference's TRS form, from the hand-written parts."""
    r = np.eye(3) if r is None else r
    return T(*t) @ T(*p) @ affine(r) @ S(*s) @ T(*(-np.asarray(p, dtype=float)))


def close(a, b, tol=1e-12) -> None:
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=0, atol=tol)


def write(tmp_path: Path, text: str, name: str = "scene.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


# ---- the reference's example ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def spec_scene():
    return load_yaml_scene(DATA / "spec_example.yaml")


def test_spec_example_tree(spec_scene):
    assert spec_scene.paths() == ["/car", "/car/wheel_fl", "/car/camera", "/drone"]
    assert spec_scene.parents.tolist() == [-1, 0, 0, -1]
    assert [f.form for f in spec_scene] == ["trs", "trs", "ops", "keyframes"]
    assert [f.instance_of for f in spec_scene] == [None, "wheel", None, None]
    assert spec_scene.up_axis == "Y" and spec_scene.meters_per_unit == 1.0
    assert spec_scene.source == str(DATA / "spec_example.yaml")
    meshes = [f.mesh and f.mesh.file for f in spec_scene]
    assert meshes == [str(DATA / "meshes/body.obj"), str(DATA / "meshes/wheel.obj"), None, None]


def test_spec_example_world_matrices_by_hand(spec_scene):
    car = affine(rz(90))  # rotate [0, 0, 90]: Rz(90) = [[0,-1,0],[1,0,0],[0,0,1]]
    close(car[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    # wheel_fl: Rz90 · T(1, 0, 1): translation Rz90·(1, 0, 1) = (0, 1, 1)
    wheel = affine(rz(90), (0, 1, 1))
    # camera (flat child of car): T(0,2,-5) · [T(0,1,0)·Ry30·T(0,-1,0)] · I. The pivot lies
    # on the Y axis, so the about op is Ry30 itself; world = Rz90·[Ry30 | (0,2,-5)]
    camera = affine(rz(90) @ ry(30), (-2, 0, -5))
    drone = T(0, 2, -5)  # no --time: the first key
    w = spec_scene.world()
    close(w, np.stack([car, wheel, camera, drone]))
    close(spec_scene.world_of("/car/camera")[:3, 3], [-2, 0, -5])


def test_spec_example_drone_keys(spec_scene):
    # key 2: orient (0.7071068, 0, 0.7071068, 0) = 90° about Y (normalized); halfway 45°
    close(spec_scene.world_of("/drone", time=0), T(0, 2, -5))
    close(spec_scene.world_of("/drone", time=24), affine(ry(90), (4, 2, -5)), tol=2e-7)
    close(spec_scene.world_of("/drone", time=12), affine(ry(45), (2, 2, -5)), tol=2e-7)
    close(spec_scene.world_of("/drone", time=-5), T(0, 2, -5))  # clamps
    close(spec_scene.world_of("/drone", time=99), affine(ry(90), (4, 2, -5)), tol=2e-7)
    assert spec_scene.time_range == (0.0, 24.0)


def test_spec_example_findings_and_sources(spec_scene):
    # meshes/body.obj exists next to the file, meshes/wheel.obj does not: a finding
    [f] = spec_scene.findings
    assert (f.code, f.frame, f.file, f.line, f.col) == (
        "missing-mesh",
        "/car/wheel_fl",
        str(DATA / "spec_example.yaml"),
        8,
        11,
    )
    camera = spec_scene.frames[2]
    assert tuple(camera.source) == (str(DATA / "spec_example.yaml"), 19, 5)
    assert [op.kind for op in camera.ops] == ["translate", "about", "matrix"]
    assert [tuple(op.source)[1:] for op in camera.ops] == [(22, 9), (23, 9), (25, 9)]
    about = camera.ops[1]
    assert about.value == (0.0, 1.0, 0.0)
    assert [(op.kind, op.value) for op in about.ops] == [("rotate_y", 30.0)]
    assert tuple(about.ops[0].source)[1:] == (24, 15)


def test_load_dispatches_on_extension(tmp_path):
    text = (DATA / "mixed.yaml").read_text()
    for ext in (".yaml", ".yml", ".YAML"):
        path = tmp_path / f"scene{ext}"
        path.write_text(text)
        assert xformtree.load(path).paths()[:2] == ["/a", "/a/b"]
    usda = tmp_path / "scene.usda"  # USD goes to the USD reader
    usda.write_text('#usda 1.0\ndef Xform "a" {\n    def Xform "b" {\n    }\n}\n')
    assert xformtree.load(usda).paths()[:2] == ["/a", "/a/b"]
    for ext in (".yaml", ".usda"):
        with pytest.raises(FileNotFoundError):
            xformtree.load(tmp_path / f"missing{ext}")
    with pytest.raises(
        XformtreeError, match=r"unknown scene format '\.txt': expected one of .*\.yaml"
    ):
        xformtree.load(tmp_path / "scene.txt")


# ---- prototypes ------------------------------------------------------------------------------


def test_four_instanced_wheels_at_their_four_places():
    scene = load_yaml_scene(DATA / "four_wheels.yaml")
    names = ["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"]
    expected_paths = ["/car"]
    for n in names:
        expected_paths += [f"/car/{n}", f"/car/{n}/hub"]
    assert scene.paths() == expected_paths
    # car = T(10,0,0)·Ry90, Ry90 = [[0,0,1],[0,1,0],[-1,0,0]]: car +X is world -Z, +Z is +X.
    # wheel at car-local (x, y, z) -> world (10 + z, y, -x); right wheels turn Ry180 more.
    # hub = wheel · T(0.1, 0, 0): 0.1 along the wheel's X, outwards on both sides.
    places = {
        "wheel_fl": ((11.4, 0.3, -0.8), ry(90), (11.4, 0.3, -0.9)),
        "wheel_fr": ((11.4, 0.3, 0.8), ry(270), (11.4, 0.3, 0.9)),
        "wheel_rl": ((8.8, 0.3, -0.8), ry(90), (8.8, 0.3, -0.9)),
        "wheel_rr": ((8.8, 0.3, 0.8), ry(270), (8.8, 0.3, 0.9)),
    }
    for name, (pos, rot, hub) in places.items():
        close(scene.world_of(f"/car/{name}"), affine(rot, pos), tol=1e-14)
        close(scene.world_of(f"/car/{name}/hub"), affine(rot, hub), tol=1e-14)
        frame = scene.frames[scene.index(f"/car/{name}")]
        assert frame.instance_of == "wheel"
        assert frame.mesh.file == str(DATA / "meshes/body.obj")
        assert scene.frames[scene.index(f"/car/{name}/hub")].instance_of is None
    assert scene.findings == []
    # one prototype, four subtrees: the hub's source is the prototype's entry each time
    hubs = [f for f in scene.frames if f.name == "hub"]
    assert len({tuple(f.source) for f in hubs}) == 1
    assert tuple(hubs[0].source)[1:] == (7, 9)


def test_prototypes_within_prototypes():
    scene = load_yaml_scene(DATA / "nested_protos.yaml")
    assert scene.paths() == [
        "/car",
        "/car/wl",
        "/car/wl/hub",
        "/car/wl/hub/bolt_a",
        "/car/wl/hub/bolt_b",
        "/car/wr",
        "/car/wr/hub",
        "/car/wr/hub/bolt_a",
        "/car/wr/hub/bolt_b",
    ]
    assert scene.parents.tolist() == [-1, 0, 1, 2, 2, 0, 5, 6, 6]
    assert [f.instance_of for f in scene] == [
        None, "wheel", "hub", "bolt", "bolt", "wheel", "hub", "bolt", "bolt"
    ]  # fmt: skip
    # left: translations add up; right: T(-1,0,0)·Ry180, Ry180 = diag(-1, 1, -1)
    flip = ry(180)
    expected = [
        affine(),
        T(1, 0, 0),
        T(1.1, 0, 0),
        T(1.1, 0.05, 0),
        T(1.1, -0.05, 0),
        affine(flip, (-1, 0, 0)),
        affine(flip, (-1.1, 0, 0)),
        affine(flip, (-1.1, 0.05, 0)),
        affine(flip, (-1.1, -0.05, 0)),
    ]
    close(scene.world(), np.stack(expected), tol=1e-15)
    bolt_mesh = str(DATA / "meshes/bolt.obj")
    assert [f.mesh.file for f in scene.frames[3:5]] == [bolt_mesh, bolt_mesh]
    # meshes/bolt.obj is missing: one finding, at the prototype's mesh, first use named
    [f] = scene.findings
    assert (f.code, f.frame, f.line, f.col) == ("missing-mesh", "/car/wl/hub/bolt_a", 4, 11)


def test_instance_frame_keeps_its_own_children_after_the_prototypes(tmp_path):
    path = write(
        tmp_path,
        """
        prototypes:
          wheel:
            children: [{name: hub, translate: [0, 0, 1]}]
        frames:
          - name: w
            instance: wheel
            translate: [5, 0, 0]
            children: [{name: light, translate: [0, 2, 0]}]
          - {name: cap, parent: /w, translate: [0, 0, 3]}
        """,
    )
    scene = load_yaml_scene(path)
    assert scene.paths() == ["/w", "/w/hub", "/w/light", "/w/cap"]
    close(scene.world()[:, :3, 3], [[5, 0, 0], [5, 0, 1], [5, 2, 0], [5, 0, 3]])


# ---- nested and flat mixed ---------------------------------------------------------------------


def test_flat_and_nested_mixed_order_and_matrices():
    scene = load_yaml_scene(DATA / "mixed.yaml")
    assert scene.paths() == [
        "/a", "/a/b", "/a/c", "/a/c/d", "/a/c/e", "/a/c/e/g", "/a/z", "/f", "/f/h"
    ]  # fmt: skip
    assert scene.parents.tolist() == [-1, 0, 0, 2, 2, 4, 0, -1, 7]
    # a = T(1,0,0); c = a·Rz90; d = c·T(0,2,0): (1,0,0) + Rz90·(0,2,0) = (-1, 0, 0);
    # e = c·T(1,0,0): (1, 1, 0); g = e·T(0,0,1): (1, 1, 1); z = a·T(0,0,3): (1, 0, 3)
    w = scene.world()
    close(w[:, :3, 3], [[1, 0, 0], [1, 1, 0], [1, 0, 0], [-1, 0, 0], [1, 1, 0], [1, 1, 1],
                        [1, 0, 3], [0, 0, 0], [0, 0, 0]], tol=1e-15)  # fmt: skip
    for i in (2, 3, 4, 5):
        close(w[i, :3, :3], rz(90), tol=1e-15)
    for i in (0, 1, 6, 7, 8):
        close(w[i, :3, :3], np.eye(3))


def test_parent_by_unique_name_or_path_forward_references(tmp_path):
    # the same tree written four ways: nested, flat by name, flat by path, backwards
    nested = """
        frames:
          - name: a
            translate: [1, 0, 0]
            children:
              - name: b
                rotate: [90, 0, 0]
                children: [{name: c, translate: [0, 1, 0]}]
        """
    by_name = """
        frames:
          - {name: c, parent: b, translate: [0, 1, 0]}
          - {name: b, parent: a, rotate: [90, 0, 0]}
          - {name: a, translate: [1, 0, 0]}
        """
    by_path = """
        frames:
          - {name: c, parent: /a/b, translate: [0, 1, 0]}
          - {name: a, translate: [1, 0, 0]}
          - {name: b, parent: /a, rotate: [90, 0, 0]}
        """
    # c = T(1,0,0)·Rx90·T(0,1,0): (1, 0, 0) + Rx90·(0, 1, 0) = (1, 0, 1)
    for i, text in enumerate((nested, by_name, by_path)):
        scene = load_yaml_scene(write(tmp_path, text, f"s{i}.yaml"))
        assert scene.paths() == ["/a", "/a/b", "/a/b/c"], i
        close(scene.world_of("/a/b/c"), affine(rx(90), (1, 0, 1)), tol=1e-15)


def test_aliases_share_values(tmp_path):
    path = write(
        tmp_path,
        """
        frames:
          - {name: a, translate: &t [1, 2, 3]}
          - {name: b, translate: *t, scale: 2}
        """,
    )
    scene = load_yaml_scene(path)
    close(scene.local(), np.stack([T(1, 2, 3), T(1, 2, 3) @ S(2, 2, 2)]))


# ---- TRS form and ops -------------------------------------------------------------------------


TRS_BY_HAND = {
    # rotate [10, 20, 30] with rotate_order zyx: Z first, so R = Rx(10)·Ry(20)·Rz(30)
    "a": trs((1, 2, 3), rx(10) @ ry(20) @ rz(30), (2, 3, 4), (0.5, -1, 2)),
    # euler ZXZ (intrinsic, moving axes) [30, 45, 60]: Rz(30)·Rx(45)·Rz(60)
    "b": trs((-1, 0, 2), rz(30) @ rx(45) @ rz(60), (2, 2, 2)),
    # orient (0.5, 0.5, 0.5, 0.5): 120° about (1,1,1), x -> y -> z -> x; the pivot is on the axis
    "c": affine(np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]])),
    # 120° about (1,1,0)/√2 (normalized), then a mirror in y
    "d": trs((0, 0, -4), rot_axis((1, 1, 0), 120), (1, -1, 1)),
    # sxyz = extrinsic xyz: R = Rz(30)·Ry(-20)·Rx(10)
    "e": affine(rz(30) @ ry(-20) @ rx(10)),
    # rotate [15, 25, 35], default rotate_order xyz (X first): Rz(35)·Ry(25)·Rx(15)
    "f": affine(rz(35) @ ry(25) @ rx(15)),
}


def test_trs_forms_by_hand():
    scene = load_yaml_scene(DATA / "trs.yaml")
    assert scene.paths() == [f"/{n}" for n in TRS_BY_HAND]
    for name, m in TRS_BY_HAND.items():
        close(scene.local_of(f"/{name}"), m, tol=1e-14)


def test_trs_equals_the_equivalent_ops_file():
    a = load_yaml_scene(DATA / "trs.yaml")
    b = load_yaml_scene(DATA / "ops.yaml")
    assert a.paths() == b.paths()
    assert [f.form for f in a] == ["trs"] * 6 and [f.form for f in b] == ["ops"] * 6
    close(a.world(), b.world(), tol=1e-14)
    for name, m in TRS_BY_HAND.items():
        close(b.local_of(f"/{name}"), m, tol=1e-14)


def test_trs_frames_ops_describe_their_matrix():
    scene = load_yaml_scene(DATA / "trs.yaml")
    for frame, local in zip(scene.frames, scene.local(), strict=True):
        close(ops_matrix(frame.ops), local, tol=1e-14)
    a = scene.frames[0]
    assert [op.kind for op in a.ops] == ["translate", "about"]
    assert a.ops[1].value == (0.5, -1.0, 2.0)
    assert [(op.kind, op.value) for op in a.ops[1].ops] == [
        ("rotate_zyx", (10.0, 20.0, 30.0)),
        ("scale", (2.0, 3.0, 4.0)),
    ]
    b = scene.frames[1]
    assert [(op.kind, op.value) for op in b.ops] == [
        ("translate", (-1.0, 0.0, 2.0)),
        ("euler", {"angles": (30.0, 45.0, 60.0), "seq": "ZXZ"}),
        ("scale", (2.0, 2.0, 2.0)),
    ]
    d = scene.frames[3]
    r = 1 / math.sqrt(2)
    assert d.ops[1].kind == "axis_angle" and d.ops[1].value["angle"] == 120.0
    close(d.ops[1].value["axis"], (r, r, 0), tol=1e-16)
    # the rotation op points at where the rotation was authored
    assert tuple(a.ops[1].ops[0].source)[1:] == (5, 13)


@pytest.mark.parametrize("t", [None, (1.0, 2.0, 3.0)])
@pytest.mark.parametrize("rot", [None, Op("rotate_x", 30.0), Op("orient", (0.5, 0.5, 0.5, 0.5))])
@pytest.mark.parametrize("s", [None, (2.0, 1.0, 3.0)])
@pytest.mark.parametrize("p", [None, (0.5, 0.0, -1.0)])
def test_fast_trs_ops_match_ops_trs_ops(t, rot, s, p):
    assert yamleval._trs_ops(t, rot, s, p) == trs_ops(t, rot, s, p)


def test_every_op_kind_by_hand(tmp_path):
    path = write(
        tmp_path,
        """
        frames:
          - name: a
            ops:
              - translate: [1, 2, 3]
              - {rotate_x: 90, invert: true}
              - shear: {xy: 2, zx: 0.5}
              - matrix: [[2, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
              - rotate_yxz: [10, 20, 30]
              - {scale: 4, invert: true}
          - name: b
            ops:
              - about: [1, 0, 0]
                invert: true
                ops:
                  - rotate_z: 90
                  - about: [0, 1, 0]
                    ops: [{scale: [2, 1, 1]}]
          - name: c
            ops: []
          - name: d
            ops:
              - {axis_angle: {axis: [0, 1, 0], angle: 30}}
              - {orient: [0, 1, 0, 0], invert: true}
              - {euler: {angles: [10, 20, 30], seq: rzyx}}
        """,
    )
    scene = load_yaml_scene(path)
    shear = np.eye(4)
    shear[0, 1], shear[2, 0] = 2, 0.5
    matrix = np.array([[2, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
    # rotate_yxz: Y first, then X, then Z: Rz(30)·Rx(10)·Ry(20)
    a = T(1, 2, 3) @ affine(rx(-90)) @ shear @ matrix @ affine(rz(30) @ rx(10) @ ry(20))
    a = a @ S(0.25, 0.25, 0.25)
    inner = affine(rz(90)) @ T(0, 1, 0) @ S(2, 1, 1) @ T(0, -1, 0)
    b = T(1, 0, 0) @ np.linalg.inv(inner) @ T(-1, 0, 0)
    # orient (0, 1, 0, 0): 180° about X (its own inverse); rzyx: intrinsic ZYX in letter
    # order, angles (10, 20, 30) about Z, Y', X'': Rz(10)·Ry(20)·Rx(30)
    d = affine(ry(30)) @ affine(rx(180)) @ affine(rz(10) @ ry(20) @ rx(30))
    close(scene.local(), np.stack([a, b, np.eye(4), d]), tol=1e-13)
    assert [f.form for f in scene] == ["ops"] * 4
    assert scene.frames[2].ops == []


def test_leaf_ops_expansion_equals_nested_about_products():
    # the batched evaluation flattens `about` ops; compare with ops_matrix on random nests
    rng = random.Random(7)

    def leaf() -> Op:
        kind = rng.choice(["translate", "rotate_x", "rotate_z", "scale", "shear"])
        inv = rng.random() < 0.4
        if kind == "translate":
            return Op(kind, tuple(rng.uniform(-2, 2) for _ in range(3)), invert=inv)
        if kind == "scale":
            return Op(kind, tuple(rng.uniform(0.5, 2) for _ in range(3)), invert=inv)
        if kind == "shear":
            return Op(kind, {"xy": rng.uniform(-1, 1), "zx": rng.uniform(-1, 1)}, invert=inv)
        return Op(kind, rng.uniform(-180, 180), invert=inv)

    def nest(depth: int) -> list[Op]:
        ops = []
        for _ in range(rng.randint(0, 3)):
            if depth and rng.random() < 0.5:
                p = tuple(rng.uniform(-1, 1) for _ in range(3))
                ops.append(Op("about", p, invert=rng.random() < 0.5, ops=tuple(nest(depth - 1))))
            else:
                ops.append(leaf())
        return ops

    for _ in range(200):
        ops = nest(3)
        flat = yamleval._leaf_ops(ops)
        assert all(op.kind != "about" for op in flat)
        close(ops_matrix(flat), ops_matrix(ops), tol=1e-11)


def test_rotate_order_changes_the_product(tmp_path):
    text = """
        frames:
          - {name: xyz, rotate: [90, 90, 0]}
          - {name: zyx, rotate: [90, 90, 0], rotate_order: zyx}
          - {name: yxz, rotate: [30, 40, 50], rotate_order: yxz}
        """
    scene = load_yaml_scene(write(tmp_path, text))
    close(scene.local_of("/xyz")[:3, :3], ry(90) @ rx(90), tol=1e-15)  # X first
    close(scene.local_of("/zyx")[:3, :3], rx(90) @ ry(90), tol=1e-15)  # Z first
    close(scene.local_of("/yxz")[:3, :3], rz(50) @ rx(30) @ ry(40), tol=1e-15)
    assert not np.allclose(scene.local()[0], scene.local()[1])


def test_euler_spellings_and_forms(tmp_path):
    text = """
        frames:
          - {name: a, rotate: {euler: [10, 20, 30], seq: xyz}}
          - {name: b, rotate: {euler: [30, 20, 10], seq: ZYX}}
          - {name: c, rotate: {euler: [10, 20, 30], seq: sxyz}}
          - {name: d, euler: {angles: [30, 20, 10], seq: rzyx}}
          - {name: e, rotate: [10, 20, 30]}
        """
    # extrinsic xyz (10, 20, 30) = intrinsic ZYX (30, 20, 10) = USD rotateXYZ: Rz·Ry·Rx
    scene = load_yaml_scene(write(tmp_path, text))
    r = affine(rz(30) @ ry(20) @ rx(10))
    close(scene.local(), np.stack([r] * 5), tol=1e-15)


def test_document_defaults_and_settings(tmp_path):
    empty = load_yaml_scene(write(tmp_path, "frames: []\n", "empty.yaml"))
    assert len(empty) == 0 and empty.paths() == [] and empty.world().shape == (0, 4, 4)
    assert (empty.up_axis, empty.meters_per_unit) == ("Y", 1.0)
    text = "xformtree: 1\nup_axis: Z\nmeters_per_unit: 1e-2\nframes: [{name: a, scale: 3}]\n"
    scene = load_yaml_scene(write(tmp_path, text, "z.yaml"))
    assert (scene.up_axis, scene.meters_per_unit) == ("Z", 0.01)
    close(scene.local()[0], S(3, 3, 3))  # up axis and units never change matrices
    assert [op.kind for op in scene.frames[0].ops] == ["scale"]


def test_scene_from_yaml_resolves_meshes_against_base_dir(tmp_path):
    doc = load_yaml("frames: [{name: a, mesh: m/a.obj}, {name: b, mesh: /abs/b.obj}]\n", "x.yaml")
    scene = scene_from_yaml(doc, tmp_path)
    assert [f.mesh.file for f in scene] == [str(tmp_path / "m" / "a.obj"), "/abs/b.obj"]
    assert [f.code for f in scene.findings] == ["missing-mesh", "missing-mesh"]
    assert scene.source == "x.yaml"


# ---- keyframes ---------------------------------------------------------------------------------


def test_keyframes_first_key_without_time():
    scene = load_yaml_scene(DATA / "keyframes.yaml")
    assert scene.paths() == ["/base", "/base/arm"]
    arm = scene.frames[1]
    assert arm.form == "keyframes"
    # key 1 (t = 10): T(1,0,0)·Rz(90)·S(2) (rotate [0,0,90]: only Z, any rotate_order)
    first = T(1, 0, 0) @ affine(rz(90)) @ S(2, 2, 2)
    close(scene.local(None)[1], first, tol=1e-15)
    close(scene.world()[1], T(0, 1, 0) @ first, tol=1e-15)
    close(ops_matrix(arm.ops), first, tol=1e-15)  # its ops describe the first key
    assert [op.kind for op in arm.ops] == ["translate", "rotate_zyx", "scale"]
    assert scene.time_range == (10.0, 30.0)
    tr = arm.track
    assert tr is not None and tr.times.tolist() == [10.0, 20.0, 30.0]
    assert tr.pivot is None and tr.translate.shape == (3, 3)
    # key 3: axis (0, 0, 2) normalized (a finding), -90°: Rz(-90)
    [f] = scene.findings
    assert (f.code, f.frame, f.line, f.col) == ("non-unit-axis", "/base/arm", 11, 65)


def test_keyframes_between_and_outside_keys():
    scene = load_yaml_scene(DATA / "keyframes.yaml")
    # t = 15: halfway between keys 1 and 2: translate (2,0,0), rotation halfway from Rz90 to
    # identity (Rz45), scale 1.5; t = 25: halfway from identity to Rz(-90): Rz(-45), scale 1
    close(scene.local(15)[1], T(2, 0, 0) @ affine(rz(45)) @ S(1.5, 1.5, 1.5), tol=1e-15)
    close(scene.local(25)[1], T(3, 0, 0) @ affine(rz(-45)), tol=1e-15)
    close(scene.local(0)[1], scene.local(10)[1])
    close(scene.local(31)[1], T(3, 0, 0) @ affine(rz(-90)), tol=1e-15)
    close(scene.local(15)[0], T(0, 1, 0))  # static frames do not move


# ---- depth ------------------------------------------------------------------------------------


def test_nested_children_1000_levels(tmp_path):
    depth = 1000
    lines = ["frames:"]
    for k in range(depth):
        ind = "  " * k
        lines.append(f"{ind}- name: n{k}")
        lines.append(f"{ind}  translate: [1, 0, 0]")
        if k < depth - 1:
            lines.append(f"{ind}  children:")
    scene = load_yaml_scene(write(tmp_path, "\n".join(lines) + "\n"))
    assert len(scene) == depth
    assert scene.parents.tolist() == list(range(-1, depth - 1))
    assert scene.paths()[-1] == "/" + "/".join(f"n{k}" for k in range(depth))
    close(scene.world()[-1], T(depth, 0, 0))
    # a location deep inside still points at the right line (3 lines per level)
    assert tuple(scene.frames[-1].source)[1:] == (3 * (depth - 1) + 2, 2 * (depth - 1) + 3)


_CHAIN_CHILD = """
import json, resource, sys, time
resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))  # O(depth²) paths: ~35 GB
import xformtree
n, file = int(sys.argv[1]), sys.argv[2]
t0 = time.perf_counter()
scene = xformtree.load(file)
t1 = time.perf_counter()
deepest = "/" + "/".join(f"n{k}" for k in range(n))
out = {
    "load_s": t1 - t0,
    "len": len(scene),
    "iter_names": [f.name for f in scene][:3] + [f.name for f in scene][-1:],
    "parents_ok": scene.parents.tolist() == list(range(-1, n - 1)),
    "world_deepest": scene.world_of(deepest).tolist(),
    "index_deepest": scene.index(deepest),
    "index_mid": scene.index(deepest[: deepest.index("/n501/")]),
    "relative": scene.relative(deepest, "/n0").tolist(),
    "children": [scene.children(n - 2), scene.children(n - 1), scene.children(0)],
    "path_len": len(scene.frames[-1].path),
    "path_ok": scene.frames[-1].path == deepest and scene.path(3) == "/n0/n1/n2/n3",
    "findings": len(scene.findings),
    "finding_last": [f.frame for f in scene.findings[-1:]],
    "finding_first_len": [len(f.frame) for f in scene.findings[:1]],
    "total_s": time.perf_counter() - t0,
    "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
}
print(json.dumps(out))
"""


@pytest.mark.parametrize("meshes", [False, True], ids=["plain", "missing-meshes"])
def test_flat_chain_100000_levels_loads_as_a_scene(tmp_path, meshes):
    # Every frame's parent is the previous one, written last-first (all forward references).
    # The paths of a 100,000-level chain would total ~3.5·10^10 characters if every frame
    # held its own: the child process runs under a 4 GB address-space limit, so a reader that
    # builds them fails here instead of swapping the machine. With a missing mesh on every
    # frame, every level has a finding naming its frame: those paths too must not be built
    # at load time.
    import json
    import subprocess
    import sys

    n = 100_000
    mesh = ", mesh: m.obj" if meshes else ""
    lines = ["frames:"]
    lines += [f"  - {{name: n{k}, parent: n{k - 1}, translate: [0, 0, 1]{mesh}}}" for k in
              range(n - 1, 0, -1)]  # fmt: skip
    lines.append(f"  - {{name: n0, translate: [0, 0, 1]{mesh}}}")
    file = write(tmp_path, "\n".join(lines) + "\n")
    run = subprocess.run(
        [sys.executable, "-c", _CHAIN_CHILD, str(n), str(file)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    got = json.loads(run.stdout)
    assert got["len"] == n
    assert got["iter_names"] == ["n0", "n1", "n2", f"n{n - 1}"]  # depth-first: n0 first
    assert got["parents_ok"]
    # n unit steps along z: world of the deepest frame T(0, 0, n); relative to n0 (itself
    # at z = 1): n - 1 steps
    close(np.array(got["world_deepest"]), T(0, 0, n))
    close(np.array(got["relative"]), T(0, 0, n - 1))
    assert got["index_deepest"] == n - 1
    assert got["index_mid"] == 500  # /n0/…/n500
    assert got["children"] == [[n - 1], [], [1]]
    assert got["path_ok"]
    assert got["path_len"] == sum(len(f"/n{k}") for k in range(n))  # ~690 KB
    # findings in file order: the first is on the deepest frame, the last on n0
    assert got["findings"] == (n if meshes else 0)
    if meshes:
        assert got["finding_last"] == ["/n0"]
        assert got["finding_first_len"] == [got["path_len"]]
    # measured on the 2-core test machine: load ~2.2 s, ~300 MB peak (the parsed YAML
    # included); generous bounds, still far below the O(depth²) paths
    assert got["total_s"] < 30, got
    assert got["maxrss_mb"] < 1000, got


def test_flat_chain_loads_as_a_scene(tmp_path):
    n = 2000
    lines = ["frames:", "  - {name: f0, translate: [0, 0, 1]}"]
    lines += [f"  - {{name: f{k}, parent: f{k - 1}, translate: [0, 0, 1]}}" for k in range(1, n)]
    scene = load_yaml_scene(write(tmp_path, "\n".join(lines) + "\n"))
    assert scene.parents.tolist() == list(range(-1, n - 1))
    close(scene.world()[-1], T(0, 0, n))
    assert scene.paths()[-1].count("/") == n


def test_key_rotations_use_the_frames_rotate_order_and_any_form(tmp_path):
    text = """
        frames:
          - name: zyx
            rotate_order: zyx
            keyframes:
              - {time: 0, rotate: [90, 90, 0]}
              - {time: 1, euler: {angles: [90, 90, 0], seq: XYZ}}
              - {time: 2, rotate: {euler: [0, 90, 90], seq: zyx}}
          - name: xyz
            keyframes:
              - {time: 0, rotate: [90, 90, 0]}
        """
    scene = load_yaml_scene(write(tmp_path, text))
    # zyx: Z first, then Y, then X: Rx(90)·Ry(90); default xyz: X first: Ry(90)·Rx(90).
    # XYZ (intrinsic) [90, 90, 0] = Rx(90)·Ry(90); zyx (extrinsic) [0, 90, 90]: Rx(90)·Ry(90)·Rz(0)
    for t in (0, 1, 2):
        close(scene.local(t)[0, :3, :3], rx(90) @ ry(90), tol=1e-15)
    close(scene.local()[1, :3, :3], ry(90) @ rx(90), tol=1e-15)
    assert [op.kind for op in scene.frames[0].ops] == ["rotate_zyx"]
    assert [op.kind for op in scene.frames[1].ops] == ["rotate_xyz"]


@pytest.mark.parametrize(
    "text, where",
    [
        ("", "1:1"),
        ("# only a comment\n", "1:1"),
        ("frames:\n  - {name: a, translate: [1, 2\n", None),
        ("frames: []\nframes: []\n", "2:1"),
    ],
    ids=["empty", "comment-only", "malformed", "duplicate-key"],
)
def test_yaml_level_errors_come_through_located(tmp_path, text, where):
    # the YAML layer (xformtree.io.yaml.parser) refuses these; the scene reader passes them on
    path = write(tmp_path, text) if text else tmp_path / "scene.yaml"
    if not text:
        path.write_text("")
    with pytest.raises(XformtreeError) as info:
        load_yaml_scene(path)
    e = info.value
    assert e.file == str(path) and e.line is not None and e.col is not None
    if where is not None:
        assert f"{e.line}:{e.col}" == where, str(e)
