"""Quaternions (w x y z, Hamilton product) against hand values and scipy's Rotation.

scipy's quaternions are x y z w (scalar last); they are converted here by indexing.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quat_helpers import assert_quat_equiv, wxyz, xyzw
from xformtree.errors import XformtreeError
from xformtree.rotation.axis_angle import (
    axis_angle_from_quat,
    quat_from_axis_angle,
    quat_from_rotvec,
    rotvec_from_quat,
)
from xformtree.rotation.euler import euler_from_quat, quat_from_euler
from xformtree.rotation.matrix import matrix_from_quat, quat_from_matrix
from xformtree.rotation.quaternion import (
    check_quat,
    quat_canonical,
    quat_conjugate,
    quat_inverse,
    quat_multiply,
    quat_normalize,
    quat_rotate,
    quat_wxyz_from_xyzw,
    quat_xyzw_from_wxyz,
)

ONE = np.array([1.0, 0, 0, 0])
I = np.array([0.0, 1, 0, 0])  # noqa: E741
J = np.array([0.0, 0, 1, 0])
K = np.array([0.0, 0, 0, 1])

SEQS = ["xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "xyx", "xzx", "yxy", "yzy", "zxz", "zyz"]


def random_quats(n, seed):
    return wxyz(Rotation.random(n, rng=np.random.default_rng(seed)).as_quat())


# --- Hamilton product ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("p", "q", "expected", "name"),
    [
        (I, J, K, "i*j=k"),
        (J, K, I, "j*k=i"),
        (K, I, J, "k*i=j"),
        (J, I, -K, "j*i=-k"),
        (K, J, -I, "k*j=-i"),
        (I, K, -J, "i*k=-j"),
        (I, I, -ONE, "i*i=-1"),
        (J, J, -ONE, "j*j=-1"),
        (K, K, -ONE, "k*k=-1"),
        (ONE, I, I, "1*i=i"),
        (J, ONE, J, "j*1=j"),
    ],
)
def test_hamilton_table(p, q, expected, name):
    np.testing.assert_array_equal(quat_multiply(p, q), expected, err_msg=name)


def test_ijk_is_minus_one():
    np.testing.assert_array_equal(quat_multiply(quat_multiply(I, J), K), -ONE)


def test_product_hand_value():
    # (1 + 2i + 3j + 4k)(5 + 6i + 7j + 8k), expanded by hand:
    # w = 5 - 12 - 21 - 32 = -60; x = 6 + 10 + 24 - 28 = 12
    # y = 7 - 16 + 15 + 24 = 30;  z = 8 + 14 - 18 + 20 = 24
    got = np.asarray(quat_multiply([1.0, 2, 3, 4], [5.0, 6, 7, 8]))
    expected = np.array([-60.0, 12, 30, 24])
    # whether or not the product normalizes, the direction is fixed
    np.testing.assert_allclose(
        got / np.linalg.norm(got), expected / np.linalg.norm(expected), atol=1e-15
    )


def test_product_vs_scipy_composition():
    p = random_quats(300, 1)
    q = random_quats(300, 2)
    pq = quat_multiply(p, q)
    assert pq.shape == (300, 4)
    rp, rq = Rotation.from_quat(xyzw(p)), Rotation.from_quat(xyzw(q))
    # R(p ⊗ q) = R(p) · R(q): q acts first
    np.testing.assert_allclose(
        Rotation.from_quat(xyzw(pq)).as_matrix(), rp.as_matrix() @ rq.as_matrix(), atol=1e-14
    )
    assert_quat_equiv(pq, wxyz((rp * rq).as_quat()), 1e-14)


def test_product_broadcasts():
    p = random_quats(5, 3)
    q = random_quats(7, 4)
    pq = quat_multiply(p[:, None, :], q[None, :, :])
    assert pq.shape == (5, 7, 4)
    expected = (Rotation.from_quat(xyzw(p))[2] * Rotation.from_quat(xyzw(q))).as_quat()
    assert_quat_equiv(pq[2], wxyz(expected), 1e-14)
    one = quat_multiply(p[0], q)
    assert one.shape == (7, 4)


# --- conjugate / inverse / normalize -------------------------------------------------------


def test_conjugate_hand():
    np.testing.assert_array_equal(quat_conjugate([1.0, 2, -3, 4]), [1.0, -2, 3, -4])
    q = random_quats(10, 5)
    np.testing.assert_array_equal(quat_conjugate(q), q * [1, -1, -1, -1])


def test_inverse():
    q = random_quats(200, 6)
    inv = quat_inverse(q)
    assert_quat_equiv(inv, wxyz(Rotation.from_quat(xyzw(q)).inv().as_quat()), 1e-15)
    np.testing.assert_allclose(quat_multiply(q, inv), np.tile(ONE, (200, 1)), atol=1e-15)
    np.testing.assert_allclose(quat_multiply(inv, q), np.tile(ONE, (200, 1)), atol=1e-15)
    # a non-unit quaternion: q⁻¹ = conj(q) / |q|², so that q ⊗ q⁻¹ = 1 (by hand: |q|² = 30)
    r = np.array([1.0, 2, 3, 4])
    np.testing.assert_allclose(quat_inverse(r), [1 / 30, -2 / 30, -3 / 30, -4 / 30], atol=1e-16)
    np.testing.assert_allclose(quat_multiply(r, quat_inverse(r)), ONE, atol=1e-15)


def test_normalize():
    np.testing.assert_allclose(quat_normalize([0.0, 3, 0, 4]), [0, 0.6, 0, 0.8], atol=1e-16)
    q = random_quats(50, 7) * np.linspace(0.1, 30, 50)[:, None]
    n = quat_normalize(q)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-15)
    np.testing.assert_allclose(n * np.linalg.norm(q, axis=-1, keepdims=True), q, rtol=1e-14)


def test_normalize_wide_range_of_scales():
    q = np.array([0.5, -0.5, 0.5, 0.5])
    for scale in (1e-150, 1e-100, 1e-10, 1e10, 1e100, 1e150):
        np.testing.assert_allclose(quat_normalize(q * scale), q, atol=1e-15, err_msg=f"{scale}")


def test_normalize_never_returns_a_non_unit_quaternion():
    """Any finite non-zero input: a unit quaternion, or an XformtreeError (never a silently
    non-unit result)."""
    q = np.array([0.5, -0.5, 0.5, 0.5])
    for exponent in range(-320, 309, 4):
        scale = 10.0**exponent
        try:
            n = quat_normalize(q * scale)
        except XformtreeError:
            continue
        np.testing.assert_allclose(
            np.linalg.norm(n), 1.0, rtol=0, atol=1e-15, err_msg=f"q = {q} * {scale:g}"
        )
        np.testing.assert_allclose(n, q, rtol=0, atol=1e-15, err_msg=f"q = {q} * {scale:g}")


# --- rotate vectors --------------------------------------------------------------------------


def test_rotate_vs_scipy_apply():
    rng = np.random.default_rng(8)
    q = random_quats(300, 9)
    v = rng.normal(size=(300, 3)) * 10
    expected = Rotation.from_quat(xyzw(q)).apply(v)
    np.testing.assert_allclose(quat_rotate(q, v), expected, atol=1e-13)
    # q·(0,v)·q⁻¹ does not depend on the scale or sign of q
    np.testing.assert_allclose(quat_rotate(-3.5 * q, v), expected, atol=1e-12)
    # one rotation, many vectors
    np.testing.assert_allclose(
        quat_rotate(q[0], v), Rotation.from_quat(xyzw(q[0])).apply(v), atol=1e-13
    )


def test_rotate_hand():
    s = np.sqrt(0.5)
    qz90 = np.array([s, 0, 0, s])  # 90° about z
    np.testing.assert_allclose(quat_rotate(qz90, [1.0, 0, 0]), [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(quat_rotate(qz90, [0.0, 1, 0]), [-1, 0, 0], atol=1e-15)
    qx180 = np.array([0.0, 1, 0, 0])
    np.testing.assert_allclose(quat_rotate(qx180, [1.0, 2, 3]), [1, -2, -3], atol=1e-15)


# --- canonical sign ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("q", "expected"),
    [
        ([1.0, 0, 0, 0], [1.0, 0, 0, 0]),
        ([-1.0, 0, 0, 0], [1.0, 0, 0, 0]),
        ([-0.5, 0.5, -0.5, 0.5], [0.5, -0.5, 0.5, -0.5]),
        ([0.5, -0.5, -0.5, -0.5], [0.5, -0.5, -0.5, -0.5]),
        ([0.0, -1, 0, 0], [0.0, 1, 0, 0]),
        ([0.0, 1, 0, 0], [0.0, 1, 0, 0]),
        ([0.0, 0, -1, 0], [0.0, 0, 1, 0]),
        ([0.0, 0, 0, -1], [0.0, 0, 0, 1]),
        ([0.0, 0, -0.6, 0.8], [0.0, 0, 0.6, -0.8]),
        ([0.0, 0, 0.6, -0.8], [0.0, 0, 0.6, -0.8]),
        ([0.0, -0.6, 0.8, 0], [0.0, 0.6, -0.8, 0]),
        ([-0.0, 0.6, -0.8, 0], [0.0, 0.6, -0.8, 0]),
        ([0.0, -0.0, -0.0, -1], [0.0, 0, 0, 1]),
    ],
)
def test_canonical_hand(q, expected):
    got = np.asarray(quat_canonical(np.array(q)))
    np.testing.assert_allclose(got, expected, atol=1e-16, err_msg=f"q={q}")


def test_canonical_vs_scipy_stacked():
    q = random_quats(200, 10)
    w0 = np.array(
        [[0, -1, 0, 0], [0, 0, -1, 0], [0, 0, 0, -1], [0, -0.6, 0, 0.8], [0, 0, 0.6, -0.8]],
        dtype=float,
    )
    q = np.concatenate([q, -q, w0, -w0])
    got = quat_canonical(q)
    expected = wxyz(Rotation.from_quat(xyzw(q)).as_quat(canonical=True))
    np.testing.assert_allclose(got, expected, atol=1e-15)


# --- validation -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("bad", "index"),
    [
        ([[1.0, 0, 0, 0], [0, 0, 0, 0], [np.nan, 0, 0, 0]], 1),
        ([[1.0, 0, 0, 0], [0.5, 0.5, 0.5, 0.5], [np.nan, 0, 0, 0], [0, 0, 0, 0]], 2),
        ([[0.0, 0, 0, 0]], 0),
        ([[1.0, 0, 0, 0], [1.0, np.inf, 0, 0]], 1),
        ([[1.0, 0, 0, 0], [1.0, 0, 0, 0], [1.0, 0, -np.inf, 0]], 2),
    ],
)
def test_check_quat_bad_rows(bad, index):
    bad = np.array(bad)
    for fn in (check_quat, quat_normalize, matrix_from_quat):
        with pytest.raises(XformtreeError) as exc:
            fn(bad)
        assert exc.value.index == index, f"{fn.__name__}: index {exc.value.index} != {index}"
    with pytest.raises(XformtreeError) as exc:
        euler_from_quat(bad, "xyz")
    assert exc.value.index == index


def test_check_quat_scalar_errors():
    for bad in ([0.0, 0, 0, 0], [np.nan, 1, 0, 0]):
        with pytest.raises(XformtreeError):
            check_quat(np.array(bad))


@pytest.mark.parametrize("shape", [(3,), (4, 3), (2, 5), ()])
def test_check_quat_bad_shape(shape):
    with pytest.raises(XformtreeError):
        check_quat(np.ones(shape))


def test_check_quat_returns_float64():
    got = check_quat(np.array([[1, 0, 0, 0], [0, 1, 0, 0]], dtype=np.int32))
    assert got.dtype == np.float64 and got.shape == (2, 4)
    got = check_quat([1, 0, 0, 0])
    assert got.dtype == np.float64 and got.shape == (4,)


# --- order swaps ---------------------------------------------------------------------------


def test_order_swaps_hand():
    np.testing.assert_array_equal(quat_xyzw_from_wxyz([1.0, 2, 3, 4]), [2.0, 3, 4, 1])
    np.testing.assert_array_equal(quat_wxyz_from_xyzw([2.0, 3, 4, 1]), [1.0, 2, 3, 4])
    q = np.arange(24.0).reshape(2, 3, 4)
    np.testing.assert_array_equal(quat_wxyz_from_xyzw(quat_xyzw_from_wxyz(q)), q)
    np.testing.assert_array_equal(quat_xyzw_from_wxyz(q)[..., 3], q[..., 0])


# --- property: quaternion -> every representation -> back -----------------------------------

component = st.floats(-1.0, 1.0, allow_nan=False)


@given(
    st.tuples(component, component, component, component).filter(lambda c: 0.1 < np.linalg.norm(c))
)
def test_quat_every_representation_round_trip(components):
    q = np.array(components)
    unit = q / np.linalg.norm(q)
    r = Rotation.from_quat(xyzw(unit))
    msg = f"q={components}"
    # matrix
    assert_quat_equiv(quat_from_matrix(matrix_from_quat(q)), unit, 1e-12, f"{msg} matrix")
    # axis-angle and rotation vector
    axis, ang = axis_angle_from_quat(q)
    assert_quat_equiv(quat_from_axis_angle(axis, ang), unit, 1e-12, f"{msg} axis-angle")
    assert_quat_equiv(quat_from_rotvec(rotvec_from_quat(q)), unit, 1e-12, f"{msg} rotvec")
    # every Euler sequence, both kinds
    for seq in SEQS:
        for spec in (seq, seq.upper()):
            angles = euler_from_quat(q, spec)
            mid = r.as_euler(spec, suppress_warnings=True)[1]
            dist = min(abs(mid), abs(np.pi - mid)) if seq[0] == seq[2] else np.pi / 2 - abs(mid)
            tol = 1e-6 if dist < 1e-6 else 1e-10
            assert_quat_equiv(quat_from_euler(angles, spec), unit, tol, f"{msg} seq={spec}")
