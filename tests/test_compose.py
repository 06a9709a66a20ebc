"""xformtree.scene.compose: world = world[parent]·local, against hand computation, a per-node
reference loop written here, and USD's UsdGeom.XformCache."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from xformtree.errors import XformtreeError
from xformtree.scene.compose import ComposePlan, depths, world_from_local


def reference_world(parents: np.ndarray, local: np.ndarray) -> np.ndarray:
    """One node at a time, parents before children (found by repeated passes)."""
    n = len(parents)
    world = np.full((n, 4, 4), np.nan)
    done = np.zeros(n, dtype=bool)
    while not done.all():
        progressed = False
        for i in range(n):
            p = parents[i]
            if not done[i] and (p < 0 or done[p]):
                world[i] = local[i] if p < 0 else world[p] @ local[i]
                done[i] = progressed = True
        assert progressed, "cycle"
    return world


def random_affine(rng: np.random.Generator, n: int) -> np.ndarray:
    m = np.zeros((n, 4, 4))
    m[:, :3, :] = rng.uniform(-1.2, 1.2, size=(n, 3, 4))
    m[:, 3, 3] = 1.0
    return m


def random_parents(rng: np.random.Generator, n: int, shuffle: bool) -> np.ndarray:
    """A random forest: frame i's parent is an earlier frame or -1, then optionally
    relabelled so that parents may come after their children."""
    par = np.array([-1] + [int(rng.integers(-1, i)) for i in range(1, n)], dtype=np.int64)
    if not shuffle:
        return par
    perm = rng.permutation(n)  # new index of old frame i is inv[i]
    inv = np.empty(n, dtype=np.int64)
    inv[perm] = np.arange(n)
    return np.where(par[perm] >= 0, inv[np.maximum(par[perm], 0)], -1)


# --------------------------------------------------------------------------------------------
# by hand


def test_two_level_chain_non_uniform_scale_under_rotation_by_hand() -> None:
    # parent: Rz(90°)·S(2, 1, 1); child: T(1, 0, 0)·S(1, 3, 1).
    parent = np.array([[0, -1, 0, 0], [2, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    child = np.array([[1, 0, 0, 1], [0, 3, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    # Child's origin: S(2,1,1)·(1,0,0) = (2,0,0), then Rz90 -> (0, 2, 0).
    # Child's x axis: (1,0,0) -> (2,0,0) -> (0,2,0); y axis: (0,3,0) -> (0,3,0) -> (-3,0,0).
    expected_child = np.array([[0, -3, 0, 0], [2, 0, 0, 2], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    w = world_from_local([-1, 0], np.stack([parent, child]))
    np.testing.assert_allclose(w[0], parent, atol=1e-15)
    np.testing.assert_allclose(w[1], expected_child, atol=1e-15)
    # A point at (0, 1, 0) in the child: child y axis scaled by 3 -> parent (1, 3, 0)
    # -> parent scale (2, 3, 0) -> Rz90 (-3, 2, 0).
    np.testing.assert_allclose(w[1] @ [0, 1, 0, 1], [-3, 2, 0, 1], atol=1e-15)
    # The shear that non-uniform scale under rotation creates is visible in a 45° case:
    # parent S(2, 1, 1), child Rz(45°): world = S·Rz, columns no longer orthogonal.
    c = math.sqrt(0.5)
    rz45 = np.array([[c, -c, 0, 0], [c, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    w = world_from_local([-1, 0], np.stack([np.diag([2.0, 1, 1, 1]), rz45]))
    expected = np.array([[2 * c, -2 * c, 0, 0], [c, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(w[1], expected, atol=1e-15)
    assert abs(np.dot(w[1][:3, 0], w[1][:3, 1])) > 1  # sheared: axes not perpendicular


def test_mirrored_parent_flips_child_and_det() -> None:
    mirror = np.diag([-1.0, 1, 1, 1])
    child = np.eye(4)
    child[:3, 3] = [1, 2, 3]
    w = world_from_local([-1, 0], np.stack([mirror, child]))
    np.testing.assert_array_equal(w[1][:3, 3], [-1, 2, 3])
    assert np.linalg.det(w[1][:3, :3]) == pytest.approx(-1.0)


def test_depths_by_hand() -> None:
    #      0        5
    #    1   2      |
    #    3          6 - 7
    par = [-1, 0, 0, 1, -1, -1, 5, 6]
    np.testing.assert_array_equal(depths(par), [0, 1, 1, 2, 0, 0, 1, 2])
    np.testing.assert_array_equal(depths([]), [])
    np.testing.assert_array_equal(depths([2, 2, -1]), [1, 1, 0])  # parent after child


def test_cycles_and_bad_parents_are_errors() -> None:
    with pytest.raises(XformtreeError, match=r"cycle .*: frames 1 -> 3 -> 2 -> 1"):
        depths([-1, 3, 1, 2, 0])
    with pytest.raises(XformtreeError, match=r"cycle .*: frames 1 -> 1$"):
        depths([-1, 1])
    with pytest.raises(XformtreeError, match="outside"):
        ComposePlan([-1, 5])
    with pytest.raises(XformtreeError, match="shape"):
        world_from_local([-1, 0], np.eye(4)[None])
    bad = np.stack([np.eye(4), np.eye(4)])
    bad[1, 3, 0] = 0.5
    with pytest.raises(XformtreeError, match="not affine") as e:
        world_from_local([-1, 0], bad)
    assert e.value.index == 1
    bad[1, 3, 0] = np.nan
    with pytest.raises(XformtreeError, match="not finite"):
        world_from_local([-1, 0], bad)


def test_every_bad_local_is_found_wherever_the_frame_is_composed() -> None:
    """Roots, a chain run, wide levels, leaves; frame order and level order."""
    chain = np.arange(40) - 1  # 0 root, 1..39 a chain (scanned), 39 a leaf
    tree = np.array([3, 3, 3, -1, 0, 0])  # parents after children: reordered
    for parents in (chain, tree):
        n = len(parents)
        for i in range(n):
            for bad_value, what in ((np.inf, "not finite"), (0.25, "not affine")):
                local = np.tile(np.eye(4), (n, 1, 1))
                local[i, 3, 1 if what == "not affine" else 2] = bad_value
                if what == "not finite":
                    local[i, 1, 2] = bad_value
                with pytest.raises(XformtreeError, match=what) as e:
                    world_from_local(parents, local)
                assert e.value.index == i
    # Two bad frames: the first in frame order is named, whatever the composition order.
    local = np.tile(np.eye(4), (6, 1, 1))
    local[[1, 4], 3, 0] = 2.0
    with pytest.raises(XformtreeError) as e:
        world_from_local(tree, local)
    assert e.value.index == 1
    # Huge but finite entries overflow a sum: still accepted.
    local = np.tile(np.eye(4), (6, 1, 1))
    local[:, 0, 3] = 1e308
    with np.errstate(over="ignore"):
        w = world_from_local([-1, 0, 0, -1, 3, 3], local)
    assert np.isinf(w[1, 0, 3]) and w[3, 0, 3] == 1e308


# --------------------------------------------------------------------------------------------
# properties


@settings(max_examples=60)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 120), shuffle=st.booleans())
def test_world_of_child_is_world_of_parent_times_local(seed: int, n: int, shuffle: bool) -> None:
    rng = np.random.default_rng(seed)
    par = random_parents(rng, n, shuffle)
    local = random_affine(rng, n)
    w = world_from_local(par, local)
    has = par >= 0
    np.testing.assert_allclose(w[~has], local[~has], rtol=0, atol=0)
    expected = np.matmul(w[par[has]], local[has])
    np.testing.assert_allclose(w[has], expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(w, reference_world(par, local), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("run", [3, 15, 16, 17, 63, 64, 65, 200, 1000])
def test_chains_and_combs_match_the_reference(run: int) -> None:
    """Chain runs of every length around the scan's thresholds, with side branches."""
    rng = np.random.default_rng(run)
    par = [-1, 0, 0, 1]
    for _ in range(run):  # a chain below frame 3
        par.append(len(par) - 1 if len(par) > 4 else 3)
    spine_end = len(par) - 1
    for k in range(4, spine_end, 3):  # leaves along the chain (a comb)
        par.append(k)
    par += [spine_end, spine_end]  # a fork at the end, then a second chain
    for _ in range(run // 2):
        par.append(len(par) - 1)
    par = np.array(par)
    local = random_affine(rng, len(par))
    local[:, :3, :3] /= np.abs(np.linalg.det(local[:, :3, :3]))[:, None, None] ** (1 / 3)
    np.testing.assert_allclose(
        world_from_local(par, local), reference_world(par, local), rtol=1e-10, atol=1e-10
    )
    # Relabelled so that parents come after their children: the same matrices.
    perm = rng.permutation(len(par))
    inv = np.empty(len(par), dtype=np.int64)
    inv[perm] = np.arange(len(par))
    par2 = np.where(par[perm] >= 0, inv[np.maximum(par[perm], 0)], -1)
    np.testing.assert_allclose(
        world_from_local(par2, local[perm]), world_from_local(par, local)[perm], atol=1e-12
    )


def test_plan_is_reusable() -> None:
    rng = np.random.default_rng(0)
    par = random_parents(rng, 300, shuffle=True)
    plan = ComposePlan(par)
    for _ in range(3):
        local = random_affine(rng, 300)
        np.testing.assert_allclose(
            world_from_local(par, local, plan=plan), reference_world(par, local), atol=1e-12
        )
    assert world_from_local([], np.empty((0, 4, 4))).shape == (0, 4, 4)


# --------------------------------------------------------------------------------------------
# depth


def test_chain_of_100000_levels() -> None:
    n = 100_000
    theta = 1e-4  # radians per level
    c, s = math.cos(theta), math.sin(theta)
    local = np.tile(np.eye(4), (n, 1, 1))
    local[:, :2, :2] = [[c, -s], [s, c]]
    local[:, 0, 3] = 1.0  # each link: T(1, 0, 0)·Rz(θ)
    par = np.arange(n) - 1
    w = world_from_local(par, local)
    # By hand: link k's frame is rotated by (k+1)θ, and its origin is
    # sum_{j=0..k} Rz(jθ)·(1, 0, 0) = (sum cos jθ, sum sin jθ).
    k = np.arange(n)
    angle = (k + 1) * theta
    np.testing.assert_allclose(w[:, 0, 0], np.cos(angle), atol=1e-9)
    np.testing.assert_allclose(w[:, 1, 0], np.sin(angle), atol=1e-9)
    x, y = np.cumsum(np.cos(k * theta)), np.cumsum(np.sin(k * theta))
    size = np.hypot(x, y).max()  # ~1.8e4: errors relative to the size of the curve
    np.testing.assert_allclose(w[:, 0, 3], x, rtol=0, atol=1e-10 * size)
    np.testing.assert_allclose(w[:, 1, 3], y, rtol=0, atol=1e-10 * size)
    np.testing.assert_array_equal(depths(par), k)
    # Reversed numbering (every parent after its child): the same matrices.
    par_rev = np.r_[np.arange(1, n), -1]
    w_rev = world_from_local(par_rev, local[::-1])
    np.testing.assert_allclose(w_rev[::-1], w, atol=1e-9)


def test_comb_of_100000_levels_with_a_leaf_per_level() -> None:
    n = 100_000
    par = np.r_[np.arange(n) - 1, np.arange(n)]  # spine 0..n-1, leaf n+k under spine k
    local = np.tile(np.eye(4), (2 * n, 1, 1))
    local[:n, 2, 3] = 1.0  # spine links move up z by 1
    local[n:, 0, 3] = 5.0  # leaves sit 5 along x
    w = world_from_local(par, local)
    k = np.arange(n)
    np.testing.assert_array_equal(w[:n, 2, 3], k + 1)
    np.testing.assert_array_equal(w[n:, 2, 3], k + 1)
    np.testing.assert_array_equal(w[n:, 0, 3], 5.0)


# --------------------------------------------------------------------------------------------
# USD


def test_world_from_local_matches_usd_xformcache() -> None:
    from pxr import Gf, Sdf, Usd, UsdGeom

    rng = np.random.default_rng(42)
    n = 400
    par = random_parents(rng, n, shuffle=False)
    local = random_affine(rng, n)
    stage = Usd.Stage.CreateInMemory()
    paths: list[str] = []
    for i in range(n):
        base = "" if par[i] < 0 else paths[par[i]]
        path = f"{base}/f{i}"
        paths.append(path)
        xf = UsdGeom.Xform.Define(stage, Sdf.Path(path))
        # USD's GfMatrix4d uses row vectors: the transpose of our column-vector matrix.
        xf.AddTransformOp().Set(Gf.Matrix4d(local[i].T.tolist()))
    cache = UsdGeom.XformCache()
    usd = np.stack(
        [np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(p))).T for p in paths]
    )
    ours = world_from_local(par, local)
    scale = np.maximum(1.0, np.abs(usd).max(axis=(1, 2)))[:, None, None]
    np.testing.assert_allclose(ours / scale, usd / scale, rtol=0, atol=1e-9)
    # Parents after children in our numbering: same answer.
    perm = rng.permutation(n)
    inv = np.empty(n, dtype=np.int64)
    inv[perm] = np.arange(n)
    par2 = np.where(par[perm] >= 0, inv[np.maximum(par[perm], 0)], -1)
    np.testing.assert_allclose(
        world_from_local(par2, local[perm]) / scale[perm], usd[perm] / scale[perm], atol=1e-9
    )


def test_concurrent_world_calls_on_one_plan() -> None:
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(9)
    par = random_parents(rng, 20_000, shuffle=True)
    plan = ComposePlan(par)
    locals_ = [random_affine(rng, 20_000) * 0.5 + np.eye(4) * 0.5 for _ in range(4)]
    for lo in locals_:
        lo[:, 3] = [0, 0, 0, 1]
    expected = [world_from_local(par, lo) for lo in locals_]
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(plan.world, locals_ * 3))
    for k, w in enumerate(got):
        np.testing.assert_array_equal(w, expected[k % 4])
