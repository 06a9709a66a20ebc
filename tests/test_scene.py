"""xformtree.scene.model: paths, globs, locals/worlds at a time, frame changes, read-only caches."""

from __future__ import annotations

import math
import re
from dataclasses import asdict

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hand import rz, tr
from xformtree.errors import XformtreeError
from xformtree.scene.model import Finding, Frame, Scene, _LazyFrame, glob_regex
from xformtree.transform.keyframes import Track
from xformtree.transform.ops import Op

CAR_PATHS = [
    "/car",
    "/car/body",
    "/car/body/wheel_spare",
    "/car/wheel_fl",
    "/car/wheel_fr",
    "/car/wheel_rl",
    "/car/wheel_rr",
    "/camera",
    "/camera/lens",
]
CAR_PARENTS = [-1, 0, 1, 0, 0, 0, 0, -1, 7]


def car(lazy: bool = False) -> Scene:
    """The car scene from paths (from_arrays), or (``lazy``) from names and parents only:
    frames without paths, which the scene joins on demand (as the YAML reader builds it)."""
    local = np.stack([tr(i, 0, 0) for i in range(len(CAR_PATHS))])
    if not lazy:
        return Scene.from_arrays(CAR_PATHS, CAR_PARENTS, local)
    names = [p.rsplit("/", 1)[1] for p in CAR_PATHS]
    frames = [_LazyFrame(None, nm, par) for nm, par in zip(names, CAR_PARENTS, strict=True)]
    return Scene(frames, local)


# --------------------------------------------------------------------------------------------
# paths and globs


@pytest.mark.parametrize("lazy", [False, True], ids=["paths", "names"])
def test_index_paths_children(lazy: bool) -> None:
    s = car(lazy)
    assert len(s) == 9 and s.paths() == CAR_PATHS
    assert s.index("/car/wheel_fr") == 4
    assert s.index("car/wheel_fr") == 4  # the leading slash is implied
    with pytest.raises(XformtreeError, match="no frame at '/car/wheel_xx'.*did you mean"):
        s.index("/car/wheel_xx")
    assert s.children(0) == [1, 3, 4, 5, 6]
    assert s.children(1) == [2]
    assert s.children(8) == []
    assert [f.name for f in s] == [p.rsplit("/", 1)[1] for p in CAR_PATHS]
    assert s.frames[8].parent == 7 and s.frames[0].parent == -1
    np.testing.assert_array_equal(s.depths, [0, 1, 2, 1, 1, 1, 1, 0, 1])


@pytest.mark.parametrize(
    ("pattern", "expected"),
    [
        ("/car/wheel_fl", ["/car/wheel_fl"]),
        ("/car/wheel*", ["/car/wheel_fl", "/car/wheel_fr", "/car/wheel_rl", "/car/wheel_rr"]),
        ("/car/wheel_?l", ["/car/wheel_fl", "/car/wheel_rl"]),
        ("/car/wheel_[fr]r", ["/car/wheel_fr", "/car/wheel_rr"]),
        ("/car/wheel_[!f]?", ["/car/wheel_rl", "/car/wheel_rr"]),
        (
            "/car/**/wheel*",
            [
                "/car/body/wheel_spare",
                "/car/wheel_fl",
                "/car/wheel_fr",
                "/car/wheel_rl",
                "/car/wheel_rr",
            ],
        ),
        ("/*", ["/car", "/camera"]),
        ("/*/*", [p for p in CAR_PATHS if p.count("/") == 2]),
        ("/**", CAR_PATHS),
        ("/camera/**", ["/camera", "/camera/lens"]),
        ("/**/lens", ["/camera/lens"]),
        ("/c*", ["/car", "/camera"]),
        ("**/body", ["/car/body"]),
    ],
)
@pytest.mark.parametrize("lazy", [False, True], ids=["paths", "names"])
def test_select_globs(pattern: str, expected: list[str], lazy: bool) -> None:
    s = car(lazy)
    got = s.select([pattern])
    assert [CAR_PATHS[i] for i in got] == expected
    assert got.dtype == np.int64


def test_select_star_stays_within_a_segment_and_unions_patterns() -> None:
    s = car()
    assert [CAR_PATHS[i] for i in s.select("/car/*")] == [
        "/car/body",
        "/car/wheel_fl",
        "/car/wheel_fr",
        "/car/wheel_rl",
        "/car/wheel_rr",
    ]  # not /car/body/wheel_spare
    got = s.select(["/camera/lens", "/car", "/camera/*"])
    assert got.tolist() == [0, 8]  # frame order, each once
    with pytest.raises(XformtreeError, match=r"no frame matches '/car/door\*'"):
        s.select(["/car/wheel*", "/car/door*"])
    with pytest.raises(XformtreeError, match="no frame at '/truck'"):
        s.select(["/truck"])
    rx = re.compile(glob_regex("/a/**/b"))
    assert all(rx.fullmatch(p) for p in ("/a/b", "/a/x/b", "/a/x/y/b"))
    assert not any(rx.fullmatch(p) for p in ("/a/xb", "/ab", "/a/b/c", "/z/a/b"))


def test_scene_from_names_joins_paths_on_demand() -> None:
    s = car(lazy=True)
    assert s._path_list is None  # nothing joined yet
    assert [s.path(i) for i in range(len(s))] == CAR_PATHS and s.path(-1) == "/camera/lens"
    assert s.frames[2].path == "/car/body/wheel_spare" and s._path_list is None
    assert [s.index(p) for p in CAR_PATHS] == list(range(9))
    for bad in ("/", "/car/", "/car//body", "/body", "/car/body/wheel_fl", "/camera/lens/x"):
        with pytest.raises(XformtreeError, match="no frame at"):
            s.index(bad)
    with pytest.raises(XformtreeError, match="out of range"):
        s.path(9)
    np.testing.assert_array_equal(s.world_of("/car/body/wheel_spare")[:3, 3], [0 + 1 + 2, 0, 0])
    # the same fields as a plain Frame
    assert asdict(s.frames[3]) == asdict(Frame("/car/wheel_fl", "wheel_fl", 0))
    # frames in any order (parents after their children): the same paths
    order = [8, 2, 6, 1, 7, 0, 5, 3, 4]
    where = {old: new for new, old in enumerate(order)}
    frames = [
        _LazyFrame(None, CAR_PATHS[o].rsplit("/", 1)[1], -1 if CAR_PARENTS[o] < 0 else
                   where[CAR_PARENTS[o]])
        for o in order
    ]  # fmt: skip
    shuffled = Scene(frames, np.stack([np.eye(4)] * 9))
    assert shuffled.paths() == [CAR_PATHS[o] for o in order]
    assert shuffled.index("/car/body/wheel_spare") == 1
    assert [f.path for f in frames] == [CAR_PATHS[o] for o in order]


def test_scene_from_names_errors() -> None:
    twins = [_LazyFrame(None, "a", -1), _LazyFrame(None, "b", 0), _LazyFrame(None, "b", 0)]
    with pytest.raises(XformtreeError, match="two frames have the path /a/b"):
        Scene(twins, np.stack([np.eye(4)] * 3))
    loose = _LazyFrame(None, "a", -1)
    with pytest.raises(XformtreeError, match="no path until it is in a Scene"):
        _ = loose.path
    with pytest.raises(XformtreeError, match="cannot be mixed"):
        Scene([loose, Frame("/a/b", "b", 0)], np.stack([np.eye(4)] * 2))
    cycle = [_LazyFrame(None, "a", 1), _LazyFrame(None, "b", 0)]
    with pytest.raises(
        XformtreeError, match="cycle in the parent links: (a -> b -> a|b -> a -> b)"
    ):
        Scene(cycle, np.stack([np.eye(4)] * 2))


# --------------------------------------------------------------------------------------------
# matrices


def two_level_scene() -> Scene:
    """/arm: Rz(90°)·S(2, 1, 1); /arm/hand: T(1, 0, 0); /arm/hand/tip: T(0, 1, 0)."""
    frames = [
        Frame("/arm", "arm", -1, [Op("rotate_z", 90), Op("scale", (2, 1, 1))], form="ops"),
        Frame("/arm/hand", "hand", 0, [Op("translate", (1, 0, 0))]),
        Frame("/arm/hand/tip", "tip", 1, [Op("translate", (0, 1, 0))]),
    ]
    local = np.stack(
        [rz(90) @ np.diag([2.0, 1, 1, 1]), tr(1, 0, 0), tr(0, 1, 0)]
    )  # written out, not from the ops
    return Scene(frames, local, source="arm.yaml")


def test_world_by_hand_and_read_only() -> None:
    s = two_level_scene()
    w = s.world()
    # hand: (1, 0, 0) -> S -> (2, 0, 0) -> Rz90 -> (0, 2, 0);
    # tip (0, 1, 0) in hand -> (1, 1, 0) in arm -> S (2, 1, 0) -> Rz90 (-1, 2, 0).
    np.testing.assert_allclose(s.world_of("/arm/hand")[:3, 3], [0, 2, 0], atol=1e-15)
    np.testing.assert_allclose(s.world_of("/arm/hand/tip")[:3, 3], [-1, 2, 0], atol=1e-15)
    assert not w.flags.writeable and not s.local().flags.writeable
    with pytest.raises(ValueError):
        w[0, 0, 0] = 5.0
    with pytest.raises(ValueError):
        s.world_of("/arm")[0, 0] = 1.0
    assert s.world() is w  # cached
    assert s.world(12.0) is w  # static scene: every time is the same
    np.testing.assert_array_equal(s.local_of("/arm/hand"), tr(1, 0, 0))


def test_relative_maps_coordinates_from_to() -> None:
    s = two_level_scene()
    m = s.relative("/arm/hand/tip", "/arm/hand")
    np.testing.assert_allclose(m, tr(0, 1, 0), atol=1e-15)  # tip in hand coordinates
    m = s.relative("/arm/hand", "/arm/hand/tip")
    np.testing.assert_allclose(m @ [0, 0, 0, 1], [0, -1, 0, 1], atol=1e-15)
    # From the tip to the arm: the tip's origin is (1, 1, 0) in arm coordinates.
    np.testing.assert_allclose(
        s.relative("/arm/hand/tip", "/arm") @ [0, 0, 0, 1], [1, 1, 0, 1], atol=1e-15
    )
    assert s.relative("/arm", "/arm/hand").flags.writeable  # a new array


def test_mirrored_frame_det_minus_one() -> None:
    local = np.stack([np.diag([-1.0, 1, 1, 1]), tr(1, 2, 3)])
    s = Scene.from_arrays(["/mirror", "/mirror/child"], [-1, 0], local)
    w = s.world_of("/mirror/child")
    np.testing.assert_array_equal(w[:3, 3], [-1, 2, 3])
    assert np.linalg.det(w[:3, :3]) == pytest.approx(-1.0)
    np.testing.assert_allclose(
        s.relative("/mirror/child", "/mirror") @ [1, 0, 0, 1], [2, 2, 3, 1], atol=1e-15
    )


def random_scene(seed: int, n: int) -> Scene:
    rng = np.random.default_rng(seed)
    parents = np.array([-1] + [int(rng.integers(-1, i)) for i in range(1, n)])
    paths: list[str] = []
    for i in range(n):
        paths.append(("" if parents[i] < 0 else paths[parents[i]]) + f"/n{i}")
    local = np.zeros((n, 4, 4))
    # Well-conditioned: rotation·scale in [0.5, 2] plus a translation.
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    r = np.stack(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    ).transpose(2, 0, 1)
    local[:, :3, :3] = r * rng.uniform(0.5, 2.0, size=(n, 1, 3))
    local[:, :3, 3] = rng.uniform(-3, 3, size=(n, 3))
    local[:, 3, 3] = 1.0
    return Scene.from_arrays(paths, parents, local)


@settings(max_examples=40)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 60), data=st.data())
def test_relative_properties(seed: int, n: int, data: st.DataObject) -> None:
    s = random_scene(seed, n)
    paths = s.paths()
    a = data.draw(st.sampled_from(paths))
    b = data.draw(st.sampled_from(paths))
    ab, ba = s.relative(a, b), s.relative(b, a)
    np.testing.assert_allclose(ab @ ba, np.eye(4), atol=1e-8)
    # A point given in A's coordinates, through the world, lands at ab·p in B's coordinates.
    p = np.array([0.3, -1.2, 2.0, 1.0])
    world_point = s.world_of(a) @ p
    np.testing.assert_allclose(s.world_of(b) @ (ab @ p), world_point, atol=1e-8)
    # world(child) == world(parent) · local(child) for every frame.
    w, loc = s.world(), s.local()
    for i, f in enumerate(s.frames):
        expected = loc[i] if f.parent < 0 else w[f.parent] @ loc[i]
        np.testing.assert_allclose(w[i], expected, atol=1e-9, err_msg=f.path)


def test_keyed_frames_at_a_time() -> None:
    track = Track(
        times=np.array([0.0, 24.0]),
        translate=np.array([[0, 2, -5], [4, 2, -5.0]]),
        rotation=np.array([[1, 0, 0, 0], [math.sqrt(0.5), 0, 0, math.sqrt(0.5)]]),
    )
    frames = [
        Frame("/sun", "sun", -1, [Op("translate", (10, 0, 0))]),
        Frame("/sun/drone", "drone", 0, [], track=track, form="keyframes"),
        Frame("/sun/drone/cam", "cam", 1, [Op("translate", (1, 0, 0))]),
    ]
    local = np.stack([tr(10, 0, 0), np.full((4, 4), np.nan), tr(1, 0, 0)])  # keyed row ignored
    s = Scene(frames, local)
    assert s.time_range == (0.0, 24.0)
    # No time: the first key. Drone at (10, 2, -5), cam 1 further along x.
    np.testing.assert_allclose(s.world_of("/sun/drone/cam")[:3, 3], [11, 2, -5], atol=1e-15)
    # t = 12: halfway, translate (2, 2, -5), rotated 45° about z: cam at drone + (c, c, 0).
    c = math.sqrt(0.5)
    np.testing.assert_allclose(
        s.world_of("/sun/drone/cam", 12.0)[:3, 3], [12 + c, 2 + c, -5], atol=1e-14
    )
    np.testing.assert_allclose(s.local_of("/sun/drone", 12)[:3, :3], rz(45)[:3, :3], atol=1e-15)
    # Clamped after the last key: rotated 90°.
    np.testing.assert_allclose(s.world_of("/sun/drone/cam", 100.0)[:3, 3], [14, 3, -5], atol=1e-14)
    assert not s.world(12.0).flags.writeable and not s.local(12.0).flags.writeable
    assert s.world(12.0) is s.world(12)
    with pytest.raises(XformtreeError, match="finite"):
        s.world(float("nan"))
    assert Scene.from_arrays(["/a"], [-1], np.eye(4)[None]).time_range is None


def test_bad_scenes_are_errors() -> None:
    local = np.stack([np.eye(4)] * 3)
    with pytest.raises(XformtreeError, match="cycle .*/b -> /c -> /b"):
        Scene.from_arrays(["/a", "/b", "/c"], [-1, 2, 1], local)
    with pytest.raises(XformtreeError, match="two frames have the path /a"):
        Scene.from_arrays(["/a", "/a", "/c"], [-1, -1, -1], local)
    bad = local.copy()
    bad[2, 3, 3] = 2.0
    with pytest.raises(XformtreeError, match="frame /c: .*not affine"):
        Scene.from_arrays(["/a", "/b", "/c"], [-1, 0, 0], bad)
    with pytest.raises(XformtreeError, match="up_axis"):
        Scene.from_arrays(["/a"], [-1], local[:1], up_axis="X")
    singular = Scene.from_arrays(["/a", "/b"], [-1, -1], np.stack([np.diag([1.0, 0, 1, 1])] * 2))
    with pytest.raises(XformtreeError, match="singular"):
        singular.relative("/a", "/b")


def test_finding_location_and_scene_metadata() -> None:
    f = Finding("missing-mesh", "mesh not found", "/car", "car.yaml", 4, 11)
    assert f.location() == "car.yaml:4:11"
    assert Finding("x", "m", "/car", "car.yaml", 4).location() == "car.yaml:4"
    assert Finding("x", "m", "/car").location() == "/car"
    assert Finding("x", "m").location() == ""
    s = Scene([], np.empty((0, 4, 4)), up_axis="Z", meters_per_unit=0.01, findings=[f])
    assert len(s) == 0 and s.world().shape == (0, 4, 4)
    assert (s.up_axis, s.meters_per_unit, s.findings) == ("Z", 0.01, [f])
    assert s.frames == []
    fr = car().frames[3]
    assert fr.ops[0].kind == "matrix" and fr.form == "ops"
    np.testing.assert_array_equal(fr.ops[0].matrix(), tr(3, 0, 0))
