"""xformtree.transform.affine against hand-written matrices, numpy, scipy and transforms3d."""

from __future__ import annotations

import math

import numpy as np
import pytest
import transforms3d.affines as t3d_affines
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from xformtree.errors import XformtreeError
from xformtree.transform.affine import (
    Decomposition,
    check_affine,
    compose,
    decompose,
    invert,
    invert_rigid,
    orthonormalize,
    pivot,
    recompose,
    rotate_x,
    rotate_y,
    rotate_z,
    rotation,
    scale,
    shear,
    transform_normals,
    transform_points,
    transform_vectors,
    translate,
)

RNG_SEED = 20240611


def _affine(lin: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Reference 4x4 builder written with numpy only (not the code under test)."""
    lin = np.asarray(lin, dtype=float)
    t = np.asarray(t, dtype=float)
    shape = np.broadcast_shapes(lin.shape[:-2], t.shape[:-1])
    out = np.zeros(shape + (4, 4))
    out[..., :3, :3] = lin
    out[..., :3, 3] = t
    out[..., 3, 3] = 1.0
    return out


def _random_affine(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return _affine(rng.normal(size=shape + (3, 3)), rng.normal(scale=10.0, size=shape + (3,)))


def _assert_rotation(r: np.ndarray, tol: float = 1e-12) -> None:
    """Proper rotation: RᵀR = I and det = +1 (for every element of a stack)."""
    eye = np.broadcast_to(np.eye(3), r.shape)
    np.testing.assert_allclose(np.swapaxes(r, -1, -2) @ r, eye, atol=tol)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=tol)


# --------------------------------------------------------------------------------------------
# builders


def test_translate_hand() -> None:
    expected = np.array([[1, 0, 0, 1.5], [0, 1, 0, -2], [0, 0, 1, 3], [0, 0, 0, 1]], dtype=float)
    np.testing.assert_array_equal(translate([1.5, -2, 3]), expected)
    stack = translate([[1, 2, 3], [4, 5, 6]])
    assert stack.shape == (2, 4, 4)
    np.testing.assert_array_equal(stack[1, :3, 3], [4, 5, 6])
    np.testing.assert_array_equal(stack[1, :3, :3], np.eye(3))
    assert translate([1, 2, 3]).dtype == np.float64


def test_scale_hand() -> None:
    np.testing.assert_array_equal(scale(2), np.diag([2.0, 2.0, 2.0, 1.0]))
    np.testing.assert_array_equal(scale([1, -2, 3]), np.diag([1.0, -2.0, 3.0, 1.0]))
    stack = scale([[2], [3]])  # a stack of uniform scales
    np.testing.assert_array_equal(stack, [np.diag([2.0, 2, 2, 1]), np.diag([3.0, 3, 3, 1])])
    with pytest.raises(XformtreeError, match="scale"):
        scale([1, 2])


def test_axis_rotations_hand_quarter_turns() -> None:
    # Active, right-handed: Rx(90°) takes y to z, Ry(90°) takes z to x, Rz(90°) takes x to y.
    rx = [[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]]
    ry = [[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]
    rz = [[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    np.testing.assert_allclose(rotate_x(math.pi / 2), rx, atol=1e-16)
    np.testing.assert_allclose(rotate_y(math.pi / 2), ry, atol=1e-16)
    np.testing.assert_allclose(rotate_z(math.pi / 2), rz, atol=1e-16)
    np.testing.assert_allclose(rotate_x(90, degrees=True), rx, atol=1e-16)
    np.testing.assert_allclose(rotate_y(90, degrees=True), ry, atol=1e-16)
    np.testing.assert_allclose(rotate_z(90, degrees=True), rz, atol=1e-16)


def test_rotate_z_hand_30_degrees() -> None:
    c, s = math.sqrt(3) / 2, 0.5
    expected = [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    np.testing.assert_allclose(rotate_z(math.pi / 6), expected, atol=1e-15)


@pytest.mark.parametrize(("fn", "axis"), [(rotate_x, "x"), (rotate_y, "y"), (rotate_z, "z")])
def test_axis_rotations_match_scipy_on_a_stack(fn, axis: str) -> None:
    angles = np.random.default_rng(RNG_SEED).uniform(-7, 7, size=(4, 5))
    expected = Rotation.from_euler(axis, angles.reshape(-1, 1)).as_matrix().reshape(4, 5, 3, 3)
    got = fn(angles)
    assert got.shape == (4, 5, 4, 4)
    np.testing.assert_allclose(got[..., :3, :3], expected, atol=1e-15)
    np.testing.assert_array_equal(got[..., :3, 3], 0.0)
    np.testing.assert_array_equal(got[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], (4, 5, 4)))
    np.testing.assert_allclose(fn(np.rad2deg(angles), degrees=True), got, atol=1e-14)


def test_rotation_embeds_linear_part() -> None:
    r = Rotation.from_euler("zyx", [10, 20, 30], degrees=True).as_matrix()
    np.testing.assert_array_equal(rotation(r), _affine(r, np.zeros(3)))
    stack = Rotation.random(3, random_state=RNG_SEED).as_matrix()
    np.testing.assert_array_equal(rotation(stack), _affine(stack, np.zeros((3, 3))))
    with pytest.raises(XformtreeError, match=r"\(\.\.\., 3, 3\)"):
        rotation(np.eye(4))


def test_shear_hand() -> None:
    # x += 2·y: the point (0, 1, 0) moves to (2, 1, 0).
    m = shear(xy=2.0)
    np.testing.assert_array_equal(m, [[1, 2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_array_equal(m @ [0, 1, 0, 1], [2, 1, 0, 1])
    full = shear(xy=1, xz=2, yx=3, yz=4, zx=5, zy=6)
    np.testing.assert_array_equal(full, [[1, 1, 2, 0], [3, 1, 4, 0], [5, 6, 1, 0], [0, 0, 0, 1]])
    # the reference's example: shear {xy: k, xz: m} is identity with M[x][y] = k, M[x][z] = m.
    np.testing.assert_array_equal(shear(xy=0.5, xz=-0.25)[0], [1, 0.5, -0.25, 0])
    stack = shear(xy=[1.0, 2.0], zy=3.0)
    assert stack.shape == (2, 4, 4)
    np.testing.assert_array_equal(stack[:, 0, 1], [1, 2])
    np.testing.assert_array_equal(stack[:, 2, 1], [3, 3])


def test_pivot_is_conjugation_and_broadcasts() -> None:
    rng = np.random.default_rng(RNG_SEED)
    angles = rng.uniform(-3, 3, size=6)
    points = rng.normal(size=(6, 3))
    got = pivot(rotate_z(angles), points)
    assert got.shape == (6, 4, 4)
    for k in range(6):  # reference: T(p)·R·T(-p) written out with numpy
        r = Rotation.from_euler("z", angles[k]).as_matrix()
        t_p = _affine(np.eye(3), points[k])
        t_mp = _affine(np.eye(3), -points[k])
        np.testing.assert_allclose(got[k], t_p @ _affine(r, np.zeros(3)) @ t_mp, atol=1e-14)
        # The pivot point is fixed.
        np.testing.assert_allclose(got[k] @ np.append(points[k], 1), np.append(points[k], 1))
    # Scale about a point: S(2) about (1, 1, 1) maps (2, 2, 2) to (3, 3, 3).
    np.testing.assert_allclose(pivot(scale(2), [1, 1, 1]) @ [2, 2, 2, 1], [3, 3, 3, 1])


# --------------------------------------------------------------------------------------------
# compose


def test_compose_order_and_frames() -> None:
    a2b = translate([1, 0, 0])
    b2c = rotate_z(90, degrees=True)
    a2c = compose(b2c, a2b)  # a2b acts first: (0,0,0) -> (1,0,0) -> (0,1,0)
    np.testing.assert_allclose(a2c @ [0, 0, 0, 1], [0, 1, 0, 1], atol=1e-15)
    np.testing.assert_allclose(compose(a2b, b2c) @ [0, 0, 0, 1], [1, 0, 0, 1], atol=1e-15)
    rng = np.random.default_rng(RNG_SEED)
    a, b, c = (_random_affine(rng, ()) for _ in range(3))
    np.testing.assert_allclose(compose(a, b, c), a @ b @ c, rtol=1e-14)
    np.testing.assert_array_equal(compose(a), a)
    np.testing.assert_array_equal(compose(), np.eye(4))


def test_compose_broadcasts_stacks() -> None:
    rng = np.random.default_rng(RNG_SEED)
    stack = _random_affine(rng, (5,))
    one = _random_affine(rng, ())
    got = compose(stack, one)
    assert got.shape == (5, 4, 4)
    np.testing.assert_allclose(got, np.einsum("nij,jk->nik", stack, one), rtol=1e-13)
    grid = compose(_random_affine(rng, (2, 1)), _random_affine(rng, (3,)))
    assert grid.shape == (2, 3, 4, 4)


def test_compose_rejects_non_affine() -> None:
    bad = np.eye(4)
    bad[3, 0] = 1.0
    with pytest.raises(XformtreeError, match="argument 1.*not affine"):
        compose(np.eye(4), bad)


# --------------------------------------------------------------------------------------------
# inverses


def test_invert_matches_numpy_on_random_affine_stacks() -> None:
    rng = np.random.default_rng(RNG_SEED)
    m = _random_affine(rng, (4, 25))
    got = invert(m)
    assert got.shape == (4, 25, 4, 4)
    expected = np.linalg.inv(m)
    scale_ = np.abs(expected).max(axis=(-1, -2), keepdims=True)
    np.testing.assert_allclose(got / scale_, expected / scale_, atol=1e-11)
    np.testing.assert_array_equal(got[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], (4, 25, 4)))
    np.testing.assert_allclose(got @ m, np.broadcast_to(np.eye(4), m.shape), atol=1e-9)


def test_invert_hand() -> None:
    # (T(1,2,3)·S(2,4,8))⁻¹ = S(1/2,1/4,1/8)·T(-1,-2,-3): translation (-1/2, -1/2, -3/8).
    m = [[2, 0, 0, 1], [0, 4, 0, 2], [0, 0, 8, 3], [0, 0, 0, 1]]
    expected = [[0.5, 0, 0, -0.5], [0, 0.25, 0, -0.5], [0, 0, 0.125, -0.375], [0, 0, 0, 1]]
    np.testing.assert_allclose(invert(m), expected, rtol=1e-15)


def test_invert_rigid_matches_invert_on_random_rigid() -> None:
    rng = np.random.default_rng(RNG_SEED)
    r = Rotation.random(40, random_state=RNG_SEED).as_matrix()
    m = _affine(r, rng.normal(scale=100.0, size=(40, 3)))
    np.testing.assert_allclose(invert_rigid(m), invert(m), atol=1e-12)
    np.testing.assert_allclose(invert_rigid(m) @ m, np.broadcast_to(np.eye(4), m.shape), atol=1e-12)


def test_invert_rigid_is_wrong_for_scaled_matrices() -> None:
    # Documented limitation: it trusts the linear part to be a rotation.
    assert not np.allclose(invert_rigid(scale(2)), invert(scale(2)))


def test_invert_singular_is_an_error_with_index() -> None:
    with pytest.raises(XformtreeError, match="singular"):
        invert(scale([1, 0, 1]))
    stack = np.stack([np.eye(4), translate([1, 2, 3]), scale([1, 1, 1e-20]), scale([0, 0, 0])])
    with pytest.raises(XformtreeError, match="singular") as info:
        invert(stack)
    assert info.value.index == 2
    # Rank 2 without a zero entry: the third row is the sum of the first two.
    lin = np.array([[1.0, 2, 3], [4, 5, 6], [5, 7, 9]])
    with pytest.raises(XformtreeError, match="singular"):
        invert(_affine(lin, np.zeros(3)))
    # Small but uniform scale is well conditioned and invertible.
    np.testing.assert_allclose(invert(scale(1e-10)), scale(1e10), rtol=1e-15)


# --------------------------------------------------------------------------------------------
# orthonormalize


def _drifted_rotations(n: int, drift: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(RNG_SEED)
    exact = Rotation.random(n, random_state=RNG_SEED).as_matrix()
    return exact, exact + drift * rng.normal(size=(n, 3, 3))


def test_orthonormalize_drifted_rotations_match_scipy() -> None:
    exact, drifted = _drifted_rotations(50, 1e-3)
    got = orthonormalize(drifted)
    assert got.shape == (50, 3, 3)
    _assert_rotation(got, tol=1e-14)
    # scipy projects a non-orthogonal input to the nearest rotation (Procrustes / SVD).
    np.testing.assert_allclose(got, Rotation.from_matrix(drifted).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(got, exact, atol=1e-2)
    # The projection is idempotent on exact rotations.
    np.testing.assert_allclose(orthonormalize(exact), exact, atol=1e-14)


def test_orthonormalize_is_the_nearest_rotation() -> None:
    # The Frobenius distance to the result is no larger than to scipy's, nor to other nearby
    # rotations obtained by small perturbations of the result.
    _, drifted = _drifted_rotations(10, 5e-2)
    got = orthonormalize(drifted)
    dist = np.linalg.norm(got - drifted, axis=(-1, -2))
    for eps_vec in np.eye(3) * 1e-4:
        nearby = Rotation.from_rotvec(np.tile(eps_vec, (10, 1))).as_matrix() @ got
        assert (np.linalg.norm(nearby - drifted, axis=(-1, -2)) > dist).all()


def test_orthonormalize_4x4_keeps_translation_and_handles_mirrors() -> None:
    _, drifted = _drifted_rotations(5, 1e-3)
    t = np.arange(15.0).reshape(5, 3)
    m = _affine(drifted, t)
    got = orthonormalize(m)
    np.testing.assert_array_equal(got[..., :3, 3], t)
    np.testing.assert_array_equal(got[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], (5, 4)))
    np.testing.assert_allclose(got[..., :3, :3], orthonormalize(drifted), atol=1e-15)
    # A mirrored input still gives a proper rotation (det +1), never a reflection.
    _assert_rotation(orthonormalize(np.diag([-1.0, 1.0, 1.0]) @ drifted), tol=1e-13)
    with pytest.raises(XformtreeError, match="shape"):
        orthonormalize(np.eye(2))


# --------------------------------------------------------------------------------------------
# decompose / recompose


def _shear_matrix(xy: float, xz: float, yz: float) -> np.ndarray:
    return np.array([[1.0, xy, xz], [0.0, 1.0, yz], [0.0, 0.0, 1.0]])


_quat = st.tuples(*[st.floats(-1, 1) for _ in range(4)]).filter(
    lambda q: sum(c * c for c in q) > 0.01
)
_scale_component = st.tuples(st.floats(0.1, 10.0), st.booleans()).map(
    lambda v: -v[0] if v[1] else v[0]
)
_vec = st.tuples(*[st.floats(-1000, 1000) for _ in range(3)])
_shears = st.tuples(*[st.floats(-2, 2) for _ in range(3)])


@given(_vec, _quat, st.tuples(*[_scale_component] * 3), _shears)
def test_decompose_recompose_round_trip(t, q, s, sh) -> None:
    r = Rotation.from_quat(q).as_matrix()
    lin = r @ np.diag(s) @ _shear_matrix(*sh)
    m = _affine(lin, t)
    d = decompose(m)
    assert isinstance(d, Decomposition)
    _assert_rotation(d.rotation, tol=1e-13)
    assert (d.scale[1:] > 0).all()
    assert (d.scale[0] < 0) == (np.linalg.det(lin) < 0)
    back = recompose(*d)
    np.testing.assert_array_equal(back[:3, 3], t)
    np.testing.assert_allclose(back[:3, :3], lin, rtol=0, atol=1e-12 * np.abs(lin).max())
    np.testing.assert_array_equal(back[3], [0, 0, 0, 1])
    if s[1] > 0 and s[2] > 0:
        # R·S·H with a proper R and positive y, z scales is unique: the factors come back.
        np.testing.assert_allclose(d.rotation, r, atol=1e-10)
        np.testing.assert_allclose(d.scale, s, rtol=1e-10)
        np.testing.assert_allclose(d.shear, sh, atol=1e-10)


def test_decompose_pure_trs_recovers_exact_factors() -> None:
    t = np.array([1.0, -2.0, 3.5])
    r = Rotation.from_euler("zyx", [30, -40, 70], degrees=True).as_matrix()
    for s in ([2.0, 0.5, 3.0], [-2.0, 0.5, 3.0], [1.0, 1.0, 1.0], [1e-3, 1e3, 7.0]):
        d = decompose(_affine(r @ np.diag(s), t))
        np.testing.assert_array_equal(d.translate, t)
        np.testing.assert_allclose(d.rotation, r, atol=1e-14, err_msg=f"s={s}")
        np.testing.assert_allclose(d.scale, s, rtol=1e-13, err_msg=f"s={s}")
        # Shear is relative to the x scale: its rounding error grows as max|s| / |s_x|.
        shear_tol = 1e-14 * max(map(abs, s)) / abs(s[0])
        np.testing.assert_allclose(d.shear, 0.0, atol=shear_tol, err_msg=f"s={s}")


def test_decompose_mirrors_hand() -> None:
    # Pure x mirror: R = I, scale (-1, 1, 1).
    d = decompose(scale([-1, 1, 1]))
    np.testing.assert_allclose(d.rotation, np.eye(3), atol=1e-16)
    np.testing.assert_allclose(d.scale, [-1, 1, 1])
    # A y mirror is carried by x: diag(1, -1, 1) = Rz(180°)·diag(-1, 1, 1).
    d = decompose(scale([1, -1, 1]))
    np.testing.assert_allclose(d.rotation, np.diag([-1.0, -1.0, 1.0]), atol=1e-16)
    np.testing.assert_allclose(d.scale, [-1, 1, 1])
    np.testing.assert_allclose(d.shear, 0.0, atol=1e-16)
    # Two mirrors are a rotation: diag(-1, -1, 1) has positive scale.
    d = decompose(scale([-1, -1, 1]))
    np.testing.assert_allclose(d.rotation, np.diag([-1.0, -1.0, 1.0]), atol=1e-16)
    np.testing.assert_allclose(d.scale, [1, 1, 1])


def test_decompose_shear_hand() -> None:
    # shear(xy=0.5) is H itself: R = I, S = 1, shear (0.5, 0, 0).
    d = decompose(shear(xy=0.5))
    np.testing.assert_allclose(d.rotation, np.eye(3), atol=1e-16)
    np.testing.assert_allclose(d.scale, [1, 1, 1], rtol=1e-15)
    np.testing.assert_allclose(d.shear, [0.5, 0, 0], atol=1e-16)
    # S(2, 3, 4)·H(xy=0.5, yz=-1): linear part [[2, 1, 0], [0, 3, -3], [0, 0, 4]].
    d = decompose(_affine([[2.0, 1, 0], [0, 3, -3], [0, 0, 4]], [0, 0, 0]))
    np.testing.assert_allclose(d.scale, [2, 3, 4], rtol=1e-15)
    np.testing.assert_allclose(d.shear, [0.5, 0, -1], atol=1e-15)


def test_decompose_matches_transforms3d() -> None:
    # transforms3d.affines.decompose uses the same factor order (R·Z·S, S upper-triangular
    # [xy, xz, yz], a mirror as a negative x zoom), computed another way (Cholesky).
    m = _random_affine(np.random.default_rng(RNG_SEED), (20,))
    d = decompose(m)
    for k in range(20):
        t, r, z, s = t3d_affines.decompose(m[k])
        np.testing.assert_allclose(d.translate[k], t, err_msg=f"k={k}")
        np.testing.assert_allclose(d.rotation[k], r, atol=1e-8, err_msg=f"k={k}")
        np.testing.assert_allclose(d.scale[k], z, rtol=1e-8, err_msg=f"k={k}")
        np.testing.assert_allclose(d.shear[k], s, atol=1e-8, err_msg=f"k={k}")
        np.testing.assert_allclose(recompose(t, r, z, s), m[k], atol=1e-9, err_msg=f"k={k}")


def test_decompose_stack_shapes_and_round_trip() -> None:
    m = _random_affine(np.random.default_rng(RNG_SEED), (2, 3))
    d = decompose(m)
    assert d.translate.shape == (2, 3, 3)
    assert d.rotation.shape == (2, 3, 3, 3)
    assert d.scale.shape == (2, 3, 3)
    assert d.shear.shape == (2, 3, 3)
    _assert_rotation(d.rotation, tol=1e-13)
    np.testing.assert_allclose(recompose(*d), m, atol=1e-12 * np.abs(m).max())
    one = decompose(m[1, 2])
    for a, b in zip(one, d, strict=True):
        np.testing.assert_allclose(a, b[1, 2], atol=1e-14)


def test_recompose_defaults_and_hand() -> None:
    r = Rotation.from_euler("x", 90, degrees=True).as_matrix()
    # T(1,2,3)·Rx(90°)·S(2): the point (0, 1, 0) -> (0, 2, 0) -> (0, 0, 2) -> (1, 2, 5).
    m = recompose([1, 2, 3], r, 2.0)
    np.testing.assert_allclose(m @ [0, 1, 0, 1], [1, 2, 5, 1], atol=1e-15)
    np.testing.assert_allclose(recompose([0, 0, 0], np.eye(3)), np.eye(4))


def test_decompose_singular_is_an_error() -> None:
    with pytest.raises(XformtreeError, match="singular") as info:
        decompose(np.stack([np.eye(4), scale([1, 0, 1])]))
    assert info.value.index == 1


# --------------------------------------------------------------------------------------------
# applying transforms


def test_transform_points_and_vectors_hand() -> None:
    m = [[2, 0, 0, 1], [0, 2, 0, 2], [0, 0, 2, 3], [0, 0, 0, 1]]  # T(1,2,3)·S(2)
    np.testing.assert_array_equal(transform_points(m, [1, 1, 1]), [3, 4, 5])
    np.testing.assert_array_equal(transform_vectors(m, [1, 1, 1]), [2, 2, 2])
    np.testing.assert_array_equal(
        transform_points(m, [[0, 0, 0], [1, 0, 0]]), [[1, 2, 3], [3, 2, 3]]
    )


def test_transform_points_broadcast_against_homogeneous_product() -> None:
    rng = np.random.default_rng(RNG_SEED)
    m = _random_affine(rng, (10,))
    p = rng.normal(size=(10, 3))
    homog = np.einsum("nij,nj->ni", m, np.concatenate([p, np.ones((10, 1))], axis=1))
    np.testing.assert_allclose(transform_points(m, p), homog[:, :3], rtol=1e-13, atol=1e-13)
    vec = np.einsum("nij,nj->ni", m, np.concatenate([p, np.zeros((10, 1))], axis=1))
    np.testing.assert_allclose(transform_vectors(m, p), vec[:, :3], rtol=1e-13, atol=1e-13)
    # One matrix, many points.
    many = transform_points(m[0], p)
    np.testing.assert_allclose(many, p @ m[0, :3, :3].T + m[0, :3, 3], rtol=1e-13, atol=1e-13)


def test_transform_normals_hand_non_uniform_scale() -> None:
    # Plane x + y = 0 under S(2, 1, 1): tangent (1, -1, 0) -> (2, -1, 0); the normal is
    # S⁻ᵀ·(1, 1, 0) = (1/2, 1, 0), i.e. (1, 2, 0)/√5 — not the naive S·n = (2, 1, 0).
    n = transform_normals(scale([2, 1, 1]), np.array([1.0, 1.0, 0.0]) / math.sqrt(2))
    np.testing.assert_allclose(n, np.array([1.0, 2.0, 0.0]) / math.sqrt(5), rtol=1e-15)
    # Translation does not affect normals; a mirror flips them with the geometry.
    np.testing.assert_allclose(transform_normals(translate([5, 6, 7]), [0, 0, 1]), [0, 0, 1])
    np.testing.assert_allclose(transform_normals(scale([-1, 1, 1]), [1, 0, 0]), [-1, 0, 0])
    np.testing.assert_array_equal(transform_normals(scale(3), [0, 0, 0]), [0, 0, 0])


def test_transform_normals_stay_perpendicular_to_tangents() -> None:
    rng = np.random.default_rng(RNG_SEED)
    n = 200
    r = Rotation.random(n, random_state=RNG_SEED).as_matrix()
    s = rng.uniform(0.2, 5.0, size=(n, 3)) * rng.choice([-1.0, 1.0], size=(n, 3))
    sh = np.zeros((n, 3, 3))
    sh[:] = np.eye(3)
    sh[:, 0, 1], sh[:, 0, 2], sh[:, 1, 2] = rng.uniform(-1, 1, size=(3, n))
    m = _affine(r @ (s[:, :, None] * sh), rng.normal(size=(n, 3)))
    tangent = rng.normal(size=(n, 3))
    normal = np.cross(tangent, rng.normal(size=(n, 3)))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    new_n = transform_normals(m, normal)
    new_t = transform_vectors(m, tangent)
    np.testing.assert_allclose(np.linalg.norm(new_n, axis=1), 1.0, rtol=1e-14)
    cos = np.einsum("ni,ni->n", new_n, new_t) / np.linalg.norm(new_t, axis=1)
    np.testing.assert_allclose(cos, 0.0, atol=1e-12)
    # The naive A·n is not perpendicular (so this test can tell the two apart).
    naive = transform_vectors(m, normal)
    naive_cos = np.einsum("ni,ni->n", naive, new_t) / np.linalg.norm(new_t, axis=1)
    naive_cos /= np.linalg.norm(naive, axis=1)
    assert np.abs(naive_cos).max() > 0.1


def test_transform_normals_singular_is_an_error() -> None:
    with pytest.raises(XformtreeError, match="singular"):
        transform_normals(scale([1, 1, 0]), [0, 0, 1])


# --------------------------------------------------------------------------------------------
# validation


def test_check_affine_accepts_and_converts() -> None:
    got = check_affine(np.eye(4, dtype=np.int64))
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, np.eye(4))
    assert check_affine(np.zeros((0, 4, 4)) + np.eye(4)).shape == (0, 4, 4)


@pytest.mark.parametrize(("row", "value"), [((3, 3), 2.0), ((3, 0), 0.1), ((3, 2), -1e-9)])
def test_check_affine_rejects_bad_last_row(row: tuple[int, int], value: float) -> None:
    m = np.eye(4)
    m[row] = value
    with pytest.raises(XformtreeError, match="not affine.*0 0 0 1"):
        check_affine(m)
    stack = np.stack([np.eye(4), np.eye(4), m])
    with pytest.raises(XformtreeError, match="not affine") as info:
        check_affine(stack)
    assert info.value.index == 2
    with pytest.raises(XformtreeError, match="not affine"):
        invert(m)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_is_an_error(value: float) -> None:
    m = np.stack([np.eye(4), np.eye(4)])
    m[1, 0, 3] = value
    with pytest.raises(XformtreeError, match="not finite") as info:
        check_affine(m)
    assert info.value.index == 1
    for fn in (invert, invert_rigid, decompose, orthonormalize):
        with pytest.raises(XformtreeError, match="not finite"):
            fn(m)
    with pytest.raises(XformtreeError, match="not finite"):
        orthonormalize(m[:, :3, :3] + m[:, :3, 3:])
    with pytest.raises(XformtreeError, match="not finite"):
        translate([0, value, 0])
    with pytest.raises(XformtreeError, match="not finite"):
        rotate_y(value)
    with pytest.raises(XformtreeError, match="not finite") as info:
        transform_points(np.eye(4), [[0, 0, 0], [1, 2, 3], [value, 0, 0]])
    assert info.value.index == 2


def test_bad_shapes_are_errors() -> None:
    with pytest.raises(XformtreeError, match=r"\(\.\.\., 4, 4\), got \(3, 3\)"):
        check_affine(np.eye(3))
    with pytest.raises(XformtreeError, match=r"\(\.\.\., 3\), got \(4,\)"):
        translate([1, 2, 3, 4])
    with pytest.raises(XformtreeError, match="points"):
        transform_points(np.eye(4), [1, 2])
    assert issubclass(XformtreeError, ValueError)
