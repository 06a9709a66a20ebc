"""Axis-angle and rotation vectors against scipy's as_rotvec / from_rotvec and hand values."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quat_helpers import assert_quat_equiv, wxyz
from xformtree.errors import XformtreeError
from xformtree.rotation.axis_angle import (
    axis_angle_from_matrix,
    axis_angle_from_quat,
    matrix_from_axis_angle,
    matrix_from_rotvec,
    quat_from_axis_angle,
    quat_from_rotvec,
    rotvec_from_matrix,
    rotvec_from_quat,
)

PI = np.pi


def random_rotations(n, seed):
    return Rotation.random(n, rng=np.random.default_rng(seed))


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# --- to quaternion / matrix ----------------------------------------------------------------


def test_quat_from_axis_angle_vs_scipy():
    rng = np.random.default_rng(1)
    axis = rng.normal(size=(300, 3)) * rng.uniform(0.01, 10, size=(300, 1))  # not unit
    angle = rng.uniform(-3 * PI, 3 * PI, size=300)
    r = Rotation.from_rotvec(unit(axis) * angle[:, None])
    q = quat_from_axis_angle(axis, angle)
    assert q.shape == (300, 4)
    assert_quat_equiv(q, wxyz(r.as_quat()), 1e-14)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)
    qd = quat_from_axis_angle(axis, np.degrees(angle), degrees=True)
    assert_quat_equiv(qd, wxyz(r.as_quat()), 1e-14, "degrees")
    m = matrix_from_axis_angle(axis, angle)
    np.testing.assert_allclose(m, r.as_matrix(), atol=1e-14)
    md = matrix_from_axis_angle(axis, np.degrees(angle), degrees=True)
    np.testing.assert_allclose(md, r.as_matrix(), atol=1e-14)


def test_axis_angle_hand():
    s = np.sqrt(0.5)
    np.testing.assert_allclose(quat_from_axis_angle([0, 0, 1.0], PI / 2), [s, 0, 0, s], atol=1e-16)
    np.testing.assert_allclose(
        quat_from_axis_angle([0, 0, 2.0], 90.0, degrees=True), [s, 0, 0, s], atol=1e-16
    )
    np.testing.assert_allclose(
        matrix_from_axis_angle([1.0, 0, 0], PI), np.diag([1.0, -1, -1]), atol=1e-15
    )


def test_zero_axis_is_an_error():
    axis = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 0], [0, 0, 0]])
    with pytest.raises(XformtreeError) as exc:
        quat_from_axis_angle(axis, np.ones(4))
    assert exc.value.index == 2
    with pytest.raises(XformtreeError):
        matrix_from_axis_angle([0.0, 0, 0], 1.0)
    with pytest.raises(XformtreeError) as exc:
        quat_from_axis_angle(np.array([[1.0, 0, 0], [np.nan, 0, 1]]), np.ones(2))
    assert exc.value.index == 1


def test_rotvec_to_quat_and_matrix_vs_scipy():
    rng = np.random.default_rng(2)
    rv = rng.normal(size=(300, 3)) * rng.uniform(0, 4, size=(300, 1))  # some |rv| > pi
    rv[:3] = [[0, 0, 0], [1e-9, 0, 0], [0, -1e-12, 2e-12]]
    r = Rotation.from_rotvec(rv)
    q = quat_from_rotvec(rv)
    assert q.shape == (300, 4)
    assert_quat_equiv(q, wxyz(r.as_quat()), 1e-14)
    np.testing.assert_allclose(q[0], [1.0, 0, 0, 0], atol=1e-16)
    # tiny vectors keep their relative accuracy: x ≈ rv / 2
    np.testing.assert_allclose(q[1:3, 1:], rv[1:3] / 2, rtol=1e-9, atol=0)
    assert_quat_equiv(quat_from_rotvec(np.degrees(rv), degrees=True), wxyz(r.as_quat()), 1e-14)
    np.testing.assert_allclose(matrix_from_rotvec(rv), r.as_matrix(), atol=1e-14)
    np.testing.assert_allclose(
        matrix_from_rotvec(np.degrees(rv), degrees=True), r.as_matrix(), atol=1e-14
    )
    assert quat_from_rotvec(rv[5]).shape == (4,)


def test_rotvec_small_angles_vs_scipy():
    """Across the small-angle switch of any Taylor series: 1e-10 .. 1 rad."""
    rng = np.random.default_rng(7)
    rv = unit(rng.normal(size=(400, 3))) * np.logspace(-10, 0, 400)[:, None]
    q = quat_from_rotvec(rv)
    expected = wxyz(Rotation.from_rotvec(rv).as_quat())
    np.testing.assert_allclose(q[:, 0], expected[:, 0], rtol=0, atol=1e-16)
    # vector part relative to the angle: sin(a/2)·n
    norms = np.linalg.norm(rv, axis=1, keepdims=True)
    np.testing.assert_allclose(q[:, 1:] / norms, expected[:, 1:] / norms, rtol=0, atol=1e-15)
    back = rotvec_from_quat(q)
    np.testing.assert_allclose(back / norms, rv / norms, rtol=0, atol=1e-12)


# --- from quaternion / matrix ----------------------------------------------------------------


def test_axis_angle_from_quat_vs_scipy():
    r = random_rotations(500, 3)
    rv = r.as_rotvec()
    q = wxyz(r.as_quat())
    for qq in (q, -q, 3.0 * q):
        axis, angle = axis_angle_from_quat(qq)
        assert axis.shape == (500, 3) and angle.shape == (500,)
        np.testing.assert_allclose(angle, np.linalg.norm(rv, axis=1), atol=1e-14)
        np.testing.assert_allclose(axis, unit(rv), atol=1e-13)
        assert np.all((angle >= 0) & (angle <= PI))
    axis_d, angle_d = axis_angle_from_quat(q, degrees=True)
    np.testing.assert_allclose(angle_d, np.degrees(np.linalg.norm(rv, axis=1)), atol=1e-12)
    np.testing.assert_allclose(axis_d, unit(rv), atol=1e-13)
    axis_m, angle_m = axis_angle_from_matrix(r.as_matrix())
    np.testing.assert_allclose(angle_m, np.linalg.norm(rv, axis=1), atol=1e-13)
    np.testing.assert_allclose(axis_m, unit(rv), atol=1e-12)


def test_rotvec_from_quat_and_matrix_vs_scipy():
    r = random_rotations(500, 4)
    q = wxyz(r.as_quat())
    expected = r.as_rotvec()
    np.testing.assert_allclose(rotvec_from_quat(q), expected, atol=1e-14)
    np.testing.assert_allclose(rotvec_from_quat(-q), expected, atol=1e-14)
    np.testing.assert_allclose(rotvec_from_quat(q, degrees=True), np.degrees(expected), atol=1e-12)
    np.testing.assert_allclose(rotvec_from_matrix(r.as_matrix()), expected, atol=1e-13)
    np.testing.assert_allclose(
        rotvec_from_matrix(r.as_matrix(), degrees=True), np.degrees(expected), atol=1e-11
    )
    assert np.all(np.linalg.norm(rotvec_from_quat(q), axis=1) <= PI)


def test_identity_axis_is_x():
    axis, angle = axis_angle_from_quat([1.0, 0, 0, 0])
    np.testing.assert_array_equal(axis, [1.0, 0, 0])
    assert angle == 0.0
    axis, angle = axis_angle_from_quat(np.array([[1.0, 0, 0, 0], [-2.0, 0, 0, 0]]))
    np.testing.assert_array_equal(axis, [[1.0, 0, 0], [1.0, 0, 0]])
    np.testing.assert_array_equal(angle, [0.0, 0.0])
    axis, angle = axis_angle_from_matrix(np.eye(3))
    np.testing.assert_array_equal(axis, [1.0, 0, 0])
    assert angle == 0.0
    np.testing.assert_array_equal(rotvec_from_quat([1.0, 0, 0, 0]), [0.0, 0, 0])
    np.testing.assert_array_equal(rotvec_from_matrix(np.eye(3)), [0.0, 0, 0])


def test_tiny_angle_keeps_axis():
    n = unit([1.0, -2.0, 0.5])
    for a in (1e-6, 1e-9, 1e-12):
        q = np.concatenate([[np.cos(a / 2)], np.sin(a / 2) * n])
        axis, angle = axis_angle_from_quat(q)
        np.testing.assert_allclose(angle, a, rtol=1e-9, err_msg=f"angle={a}")
        np.testing.assert_allclose(axis, n, atol=1e-9, err_msg=f"angle={a}")
        np.testing.assert_allclose(rotvec_from_quat(q), a * n, rtol=1e-9, err_msg=f"angle={a}")


@pytest.mark.parametrize(
    "axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 1, 1], [-1, 2, 3], [0, -1, 1]]
)
def test_half_turns(axis):
    n = unit(axis)
    q = np.concatenate([[0.0], n])
    m = 2 * np.outer(n, n) - np.eye(3)
    for source, value, fn in [
        ("quat", q, axis_angle_from_quat),
        ("-quat", -q, axis_angle_from_quat),
        ("matrix", m, axis_angle_from_matrix),
    ]:
        got_axis, got_angle = fn(value)
        np.testing.assert_allclose(got_angle, PI, atol=1e-14, err_msg=f"axis={axis} {source}")
        # at 180° the axis sign is free: n and -n give the same rotation
        sign = np.sign(got_axis @ n)
        np.testing.assert_allclose(sign * got_axis, n, atol=1e-14, err_msg=f"axis={axis} {source}")
    rv = rotvec_from_matrix(m)
    np.testing.assert_allclose(np.linalg.norm(rv), PI, atol=1e-14)
    np.testing.assert_allclose(Rotation.from_rotvec(rv).as_matrix(), m, atol=1e-14)
    np.testing.assert_allclose(matrix_from_rotvec(PI * n), m, atol=1e-15)


@pytest.mark.parametrize("delta", [1e-6, 1e-9, 1e-12])
def test_near_half_turn_matrix(delta):
    rng = np.random.default_rng(5)
    rv = unit(rng.normal(size=(100, 3))) * (PI - delta)
    m = Rotation.from_rotvec(rv).as_matrix()
    got = rotvec_from_matrix(m)
    np.testing.assert_allclose(
        Rotation.from_rotvec(got).as_matrix(), m, atol=1e-12, err_msg=f"delta={delta}"
    )
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), PI - delta, atol=1e-12)


def test_round_trips_broadcast():
    r = random_rotations(60, 6)
    q = wxyz(r.as_quat()).reshape(3, 20, 4)
    axis, angle = axis_angle_from_quat(q)
    assert axis.shape == (3, 20, 3) and angle.shape == (3, 20)
    assert_quat_equiv(quat_from_axis_angle(axis, angle), q, 1e-14)
    assert_quat_equiv(quat_from_rotvec(rotvec_from_quat(q)), q, 1e-14)
    m = r.as_matrix().reshape(3, 20, 3, 3)
    axis_m, angle_m = axis_angle_from_matrix(m)
    np.testing.assert_allclose(matrix_from_axis_angle(axis_m, angle_m), m, atol=1e-13)
    np.testing.assert_allclose(matrix_from_rotvec(rotvec_from_matrix(m)), m, atol=1e-13)
