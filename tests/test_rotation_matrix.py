"""Rotation matrices <-> quaternions, validation and the nearest rotation.

References: scipy's Rotation (x y z w, converted by indexing), scipy.linalg.polar, and
matrices written out by hand (R = 2·n·nᵀ − I is the 180° rotation about the unit axis n;
Rodrigues' formula for the others).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quat_helpers import assert_quat_equiv, wxyz, xyzw
from xformtree.errors import XformtreeError
from xformtree.rotation.matrix import (
    check_rotation_matrix,
    matrix_from_quat,
    nearest_rotation,
    quat_from_matrix,
)


def is_canonical(q):
    q = np.asarray(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    first = np.where(x != 0, x, np.where(y != 0, y, z))
    return (w > 0) | ((w == 0) & (first > 0))


def rodrigues(axis, angle):
    """R = I + sin(a)·K + (1 − cos(a))·K², K the cross-product matrix of the unit axis."""
    n = np.asarray(axis, dtype=float)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    angle = np.asarray(angle, dtype=float)[..., None, None]
    k = np.zeros(n.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2] = -n[..., 2], n[..., 1]
    k[..., 1, 0], k[..., 1, 2] = n[..., 2], -n[..., 0]
    k[..., 2, 0], k[..., 2, 1] = -n[..., 1], n[..., 0]
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def rebuild(q_wxyz):
    """Matrix of a w x y z quaternion, through scipy."""
    return Rotation.from_quat(xyzw(q_wxyz)).as_matrix()


HALF_TURN_AXES = np.array(
    [
        [1, 0, 0],
        [0, 1, 0],
        [0, 0, 1],
        [-1, 0, 0],
        [1, 1, 0],
        [1, -1, 0],
        [0, 1, 1],
        [1, 0, -1],
        [1, 1, 1],
        [-1, 1, 1],
        [1, -1, 1],
        [1, 1, -1],
        [1, 2, 3],
        [-3, 0.5, 2],
        [1e-9, 0, 1],
        [1, 1e-12, 0],
    ],
    dtype=float,
)


# --- quaternion -> matrix --------------------------------------------------------------------


def test_matrix_from_quat_vs_scipy():
    r = Rotation.random(500, rng=np.random.default_rng(1))
    q = wxyz(r.as_quat())
    m = matrix_from_quat(q)
    assert m.shape == (500, 3, 3)
    np.testing.assert_allclose(m, r.as_matrix(), atol=1e-14)
    # non-unit quaternions are normalized
    scale = np.linspace(0.01, 50, 500)[:, None]
    np.testing.assert_allclose(matrix_from_quat(q * scale), r.as_matrix(), atol=1e-14)
    np.testing.assert_allclose(matrix_from_quat(-q), r.as_matrix(), atol=1e-14)
    assert matrix_from_quat(q[0]).shape == (3, 3)
    assert matrix_from_quat(q.reshape(5, 100, 4)).shape == (5, 100, 3, 3)


def test_matrix_from_quat_hand():
    s = np.sqrt(0.5)
    np.testing.assert_allclose(
        matrix_from_quat([s, 0, 0, s]), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15
    )
    np.testing.assert_allclose(
        matrix_from_quat([0.0, 1, 0, 0]), [[1, 0, 0], [0, -1, 0], [0, 0, -1]], atol=1e-15
    )


# --- matrix -> quaternion --------------------------------------------------------------------


def test_quat_from_matrix_random_vs_scipy():
    r = Rotation.random(1000, rng=np.random.default_rng(2))
    q = quat_from_matrix(r.as_matrix())
    assert q.shape == (1000, 4)
    np.testing.assert_allclose(q, wxyz(r.as_quat(canonical=True)), atol=1e-14)
    assert np.all(is_canonical(q))
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)
    assert quat_from_matrix(r.as_matrix()[0]).shape == (4,)


def test_quat_from_matrix_half_turns():
    """180° about axes, diagonals and random directions: R = 2·n·nᵀ − I."""
    rng = np.random.default_rng(3)
    axes = np.concatenate([HALF_TURN_AXES, rng.normal(size=(300, 3))])
    n = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    m = 2 * n[:, :, None] * n[:, None, :] - np.eye(3)
    q = quat_from_matrix(m)
    # hand: q = (0, n) up to sign
    assert_quat_equiv(q, np.concatenate([np.zeros((len(n), 1)), n], axis=1), 1e-14, "(0, n)")
    assert_quat_equiv(q, wxyz(Rotation.from_matrix(m).as_quat()), 1e-14, "scipy")
    err = np.abs(rebuild(q) - m).max(axis=(1, 2))
    assert err.max() < 1e-12, f"axis {axes[err.argmax()]}: rebuilt error {err.max():.3g}"
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)


def test_quat_from_matrix_half_turns_canonical_sign():
    """w == 0 exactly: the first non-zero of x, y, z is positive."""
    for axis in [[-1, 0, 0], [0, -1, 0], [0, 0, -1], [0, -1, 1], [-1, 1, 0]]:
        n = np.array(axis, float) / np.linalg.norm(axis)
        m = 2 * np.outer(n, n) - np.eye(3)
        q = quat_from_matrix(m)
        first = n[np.flatnonzero(n)[0]]
        expected = np.concatenate([[0.0], n * np.sign(first)])
        np.testing.assert_allclose(q, expected, atol=1e-15, err_msg=f"axis={axis}")
        assert q[0] >= 0, f"axis={axis}: w={q[0]}"


@pytest.mark.parametrize("delta", [1e-6, 1e-7, 1e-9, 1e-12, 0.0])
def test_quat_from_matrix_near_half_turn(delta):
    rng = np.random.default_rng(4)
    axes = np.concatenate([HALF_TURN_AXES, rng.normal(size=(200, 3))])
    angle = np.pi - delta
    m = rodrigues(axes, np.full(len(axes), angle))
    q = quat_from_matrix(m)
    expected = wxyz(
        Rotation.from_rotvec(axes / np.linalg.norm(axes, axis=1, keepdims=True) * angle).as_quat()
    )
    assert_quat_equiv(q, expected, 1e-12, f"delta={delta}")
    err = np.abs(rebuild(q) - m).max(axis=(1, 2))
    assert err.max() < 1e-12, f"delta={delta} axis {axes[err.argmax()]}: error {err.max():.3g}"
    # w = cos(angle / 2) = sin(delta / 2): relative accuracy matters near 180°
    np.testing.assert_allclose(np.abs(q[:, 0]), np.sin(delta / 2), rtol=1e-6, atol=1e-15)


def test_quat_from_matrix_small_angles():
    rng = np.random.default_rng(5)
    axes = rng.normal(size=(100, 3))
    for angle in (0.0, 1e-9, 1e-6, 1e-3):
        m = rodrigues(axes, np.full(100, angle))
        q = quat_from_matrix(m)
        err = np.abs(rebuild(q) - m).max()
        assert err < 1e-13, f"angle={angle}: error {err:.3g}"


@given(
    axis=st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(
        lambda a: np.linalg.norm(a) > 0.1
    ),
    delta=st.floats(0.0, 1e-6, allow_nan=False),
    flip=st.booleans(),
)
def test_property_near_half_turn(axis, delta, flip):
    angle = np.pi - delta if not flip else -(np.pi - delta)
    m = rodrigues(np.array(axis), angle)
    q = quat_from_matrix(m)
    msg = f"axis={axis} angle=pi-{delta}"
    np.testing.assert_allclose(np.linalg.norm(q), 1.0, atol=1e-15, err_msg=msg)
    np.testing.assert_allclose(rebuild(q), m, rtol=0, atol=1e-12, err_msg=msg)
    assert is_canonical(q), msg


# --- check_rotation_matrix -------------------------------------------------------------------


def test_check_accepts_rotations_and_drift():
    r = Rotation.random(50, rng=np.random.default_rng(6)).as_matrix()
    out = check_rotation_matrix(r)
    assert out.dtype == np.float64 and out.shape == (50, 3, 3)
    np.testing.assert_array_equal(out, r)
    drift = r + np.random.default_rng(7).uniform(-1e-8, 1e-8, size=r.shape)
    check_rotation_matrix(drift)
    ints = check_rotation_matrix(np.eye(3, dtype=int))
    assert ints.dtype == np.float64
    check_rotation_matrix(np.diag([1.0, -1.0, -1.0]))  # 180° about x


@pytest.mark.parametrize(
    ("bad", "why"),
    [
        (np.diag([1.0, 1.0, -1.0]), "reflection, det -1"),
        (-np.eye(3), "inversion, det -1"),
        (np.zeros((3, 3)), "det 0"),
        (np.diag([1.0, 1.0, 0.0]), "det 0, singular"),
        (np.eye(3) * (1 + 1e-5), "scaled"),
        (np.eye(3) + np.triu(np.full((3, 3), 5e-6), 1), "sheared by 5e-6"),
        (np.eye(3) * 2, "scaled by 2"),
        (np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, np.nan]]), "NaN"),
        (np.array([[1.0, 0, 0], [0, np.inf, 0], [0, 0, 1]]), "inf"),
    ],
)
def test_check_rejects(bad, why):
    good = Rotation.random(4, rng=np.random.default_rng(8)).as_matrix()
    with pytest.raises(XformtreeError):
        check_rotation_matrix(bad)
    stack = np.concatenate([good[:2], bad[None], good[2:], bad[None]])
    with pytest.raises(XformtreeError) as exc:
        check_rotation_matrix(stack)
    assert exc.value.index == 2, f"{why}: index {exc.value.index}"


def test_check_tolerance_argument():
    m = np.eye(3)
    m[0, 1] = 5e-6
    with pytest.raises(XformtreeError):
        check_rotation_matrix(m)
    check_rotation_matrix(m, tol=1e-4)
    with pytest.raises(XformtreeError):
        check_rotation_matrix(np.eye(3) + 1e-8 * np.eye(3)[::-1], tol=1e-10)


@pytest.mark.parametrize("shape", [(3,), (3, 4), (4, 4), (2, 3), (9,)])
def test_check_bad_shape(shape):
    with pytest.raises(XformtreeError):
        check_rotation_matrix(np.ones(shape))


def test_quat_from_matrix_validates():
    stack = np.stack([np.eye(3), np.eye(3), np.diag([1.0, 1, -1])])
    with pytest.raises(XformtreeError) as exc:
        quat_from_matrix(stack)
    assert exc.value.index == 2


# --- nearest_rotation -------------------------------------------------------------------------


def test_nearest_rotation_vs_polar():
    rng = np.random.default_rng(9)
    r = Rotation.random(100, rng=rng).as_matrix()
    noisy = r + rng.normal(scale=0.05, size=r.shape)
    got = nearest_rotation(noisy)
    assert got.shape == (100, 3, 3)
    expected = np.array([scipy.linalg.polar(m)[0] for m in noisy])  # all det > 0 here
    assert np.all(np.linalg.det(noisy) > 0)
    np.testing.assert_allclose(got, expected, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(got), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        got @ np.swapaxes(got, -1, -2), np.broadcast_to(np.eye(3), got.shape), atol=1e-12
    )


def test_nearest_rotation_of_rotation_is_itself():
    r = Rotation.random(50, rng=np.random.default_rng(10)).as_matrix()
    np.testing.assert_allclose(nearest_rotation(r), r, atol=1e-13)
    np.testing.assert_allclose(nearest_rotation(r[0]), r[0], atol=1e-13)


def test_nearest_rotation_of_reflection():
    """det < 0: the nearest proper rotation is U·diag(1, 1, −1)·Vᵀ (smallest singular value)."""
    m = np.diag([3.0, 2.0, -1.0])
    np.testing.assert_allclose(nearest_rotation(m), np.diag([1.0, 1.0, 1.0]), atol=1e-14)
    m = np.diag([-3.0, 2.0, 1.0])
    np.testing.assert_allclose(nearest_rotation(m), np.diag([-1.0, 1.0, -1.0]), atol=1e-14)
    rng = np.random.default_rng(11)
    a = rng.normal(size=(30, 3, 3))
    a[np.linalg.det(a) > 0, 0] *= -1
    u, _, vt = np.linalg.svd(a)
    d = np.ones((30, 3))
    d[:, 2] = np.sign(np.linalg.det(u @ vt))
    expected = (u * d[:, None, :]) @ vt
    got = nearest_rotation(a)
    np.testing.assert_allclose(np.linalg.det(got), 1.0, atol=1e-12)
    np.testing.assert_allclose(got, expected, atol=1e-10)


def test_large_stack_vs_scipy():
    """More rows than one evaluation block, with half turns in every block."""
    n = 25_001
    r = Rotation.random(n, rng=np.random.default_rng(12))
    rv = r.as_rotvec()
    rv[::997] *= np.pi / np.linalg.norm(rv[::997], axis=1, keepdims=True)  # 180° rows
    r = Rotation.from_rotvec(rv)
    m = matrix_from_quat(wxyz(r.as_quat()))
    assert m.shape == (n, 3, 3)
    np.testing.assert_allclose(m, r.as_matrix(), atol=1e-14)
    q = quat_from_matrix(r.as_matrix())
    assert_quat_equiv(q, wxyz(r.as_quat()), 1e-13)
    assert np.all(is_canonical(q))


def test_empty_stack():
    assert matrix_from_quat(np.empty((0, 4))).shape == (0, 3, 3)
    assert quat_from_matrix(np.empty((0, 3, 3))).shape == (0, 4)
