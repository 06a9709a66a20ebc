"""Worked examples of the seed lecture, with the numbers checked by hand and written here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xformtree.transform.affine import compose, invert_rigid, pivot, rotate_z


def _embed_linear(a: list[list[float]]) -> np.ndarray:
    """A 4x4 affine matrix whose linear block starts with the rows of ``a`` (zero padded)."""
    out = np.eye(4)
    out[:3, :3] = 0.0
    arr = np.asarray(a, dtype=float)
    out[: arr.shape[0], : arr.shape[1]] = arr
    return out


def test_matrix_product_2x3_times_3x2() -> None:
    a = [[2, 3, 1], [1, -4, 0]]
    b = [[1, -1], [1, 3], [2, 0]]
    # By hand: row 1: 2·1 + 3·1 + 1·2 = 7,   2·(-1) + 3·3 + 1·0 = 7
    #          row 2: 1·1 - 4·1 + 0·2 = -3,  1·(-1) - 4·3 + 0·0 = -13
    expected = np.array([[7, 7], [-3, -13]], dtype=float)
    np.testing.assert_array_equal(np.array(a) @ np.array(b), expected)
    # compose is the same product once both are padded into a 4x4 linear block.
    product = compose(_embed_linear(a), _embed_linear(b))
    np.testing.assert_array_equal(product[:2, :2], expected)
    np.testing.assert_array_equal(product[:3, 2:], 0.0)
    np.testing.assert_array_equal(product[2, :3], 0.0)
    # And the order matters: B·A is 3x3, a different matrix.
    assert not np.allclose(compose(_embed_linear(b), _embed_linear(a))[:2, :2], expected)


@pytest.mark.parametrize(
    ("px", "py", "theta_deg"),
    [(1.0, 0.0, 90.0), (0.0, 2.0, 90.0), (3.0, -1.0, 30.0), (-2.5, 4.0, 135.0), (5.0, 5.0, -60.0)],
)
def test_pivot_rotation_about_point(px: float, py: float, theta_deg: float) -> None:
    th = math.radians(theta_deg)
    c, s = math.cos(th), math.sin(th)
    expected = np.array(
        [
            [c, -s, 0.0, px - px * c + py * s],
            [s, c, 0.0, py - px * s - py * c],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    m = pivot(rotate_z(th), [px, py, 0.0])
    np.testing.assert_allclose(m, expected, atol=1e-14)
    # The pivot itself does not move.
    np.testing.assert_allclose(m @ [px, py, 0.0, 1.0], [px, py, 0.0, 1.0], atol=1e-14)


def test_pivot_hand_example_quarter_turn_about_1_1() -> None:
    # Rotating (2, 1) by +90° about (1, 1): relative (1, 0) -> (0, 1), so (1, 2).
    m = pivot(rotate_z(90.0, degrees=True), [1.0, 1.0, 0.0])
    np.testing.assert_allclose(m @ [2.0, 1.0, 0.0, 1.0], [1.0, 2.0, 0.0, 1.0], atol=1e-14)
    np.testing.assert_allclose(m[:3, 3], [2.0, 0.0, 0.0], atol=1e-14)


def test_rigid_inverse_times_matrix_is_identity() -> None:
    # R = Rz(30°), written out: cos 30° = sqrt(3)/2, sin 30° = 1/2.
    c, s = math.sqrt(3.0) / 2.0, 0.5
    r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    t = np.array([4.0, -2.0, 7.0])
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = t
    # [Rᵀ | -Rᵀ·T], with -Rᵀ·T by hand: Rᵀ·T = (c·4 + s·(-2), -s·4 + c·(-2), 7)
    expected = np.eye(4)
    expected[:3, :3] = r.T
    expected[:3, 3] = [-(4 * c - 2 * s), -(-4 * s - 2 * c), -7.0]
    inv = invert_rigid(m)
    np.testing.assert_allclose(inv, expected, atol=1e-15)
    np.testing.assert_allclose(inv @ m, np.eye(4), atol=1e-15)
    np.testing.assert_allclose(m @ inv, np.eye(4), atol=1e-15)


def test_quaternion_product_j_times_k_is_i() -> None:
    from xformtree.rotation.quaternion import quat_multiply

    # (0, (0, 1, 0)) · (0, (0, 0, 1)) = (0·0 - j·k, 0·k + 0·j + j × k) = (0, (1, 0, 0)),  w x y z
    np.testing.assert_allclose(quat_multiply([0, 0, 1, 0], [0, 0, 0, 1]), [0, 1, 0, 0])


def test_quaternion_product_i_times_j_is_k_like_cross_product() -> None:
    from xformtree.rotation.quaternion import quat_multiply

    i, j, k = [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]
    np.testing.assert_allclose(quat_multiply(i, j), k)
    np.testing.assert_allclose(quat_multiply(j, i), [0, 0, 0, -1])  # Hamilton: ji = -k
    np.testing.assert_allclose(quat_multiply(i, i), [-1, 0, 0, 0])  # i² = -1
    # The vector part of a product of pure quaternions is the cross product: i × j = k.
    np.testing.assert_array_equal(np.cross([1, 0, 0], [0, 1, 0]), [0, 0, 1])
