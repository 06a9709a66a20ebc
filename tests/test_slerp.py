"""SLERP: endpoints, unit norm, constant angular speed, shortest arc, against scipy's Slerp."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from quat_helpers import assert_quat_equiv, wxyz
from xformtree.rotation.slerp import slerp


def rotation_angle_between(p, q):
    """Angle of the rotation taking p to q (rad), in [0, pi]; robust near 0."""
    sign = np.where(np.sum(p * q, axis=-1) < 0, -1.0, 1.0)[..., None]
    chord = np.linalg.norm(p - sign * q, axis=-1)  # = 2·sin(phi / 2), phi = half the angle
    return 4 * np.arcsin(np.clip(chord / 2, 0, 1))


PI8 = np.pi / 8


def random_quats(n, seed):
    return wxyz(Rotation.random(n, rng=np.random.default_rng(seed)).as_quat())


def test_endpoints():
    q1, q2 = random_quats(200, 1), random_quats(200, 2)
    np.testing.assert_allclose(slerp(q1, q2, 0.0), q1, atol=1e-15)
    # at t = 1 the result is q2 or, when the arc went the short way round, -q2
    assert_quat_equiv(slerp(q1, q2, 1.0), q2, 1e-14)
    # non-unit inputs are normalized
    np.testing.assert_allclose(slerp(2 * q1, 5 * q2, 0.0), q1, atol=1e-15)
    assert_quat_equiv(slerp(2 * q1, 5 * q2, 1.0), q2, 1e-14)


def test_hand_value():
    s = np.sqrt(0.5)
    qz90 = np.array([s, 0, 0, s])
    half = slerp([1.0, 0, 0, 0], qz90, 0.5)
    np.testing.assert_allclose(half, [np.cos(PI8), 0, 0, np.sin(PI8)], atol=1e-15)
    third = slerp([1.0, 0, 0, 0], [0.0, 0, 0, 1], 1 / 3)  # 180° about z, a third of the way
    np.testing.assert_allclose(third, [np.cos(np.pi / 6), 0, 0, np.sin(np.pi / 6)], atol=1e-15)


def test_unit_norm_and_constant_speed():
    q1, q2 = random_quats(100, 3), random_quats(100, 4)
    t = np.linspace(0.0, 1.0, 21)
    out = slerp(q1[None, :, :], q2[None, :, :], t[:, None])
    assert out.shape == (21, 100, 4)
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-15)
    steps = rotation_angle_between(out[1:], out[:-1])  # (20, 100)
    total = rotation_angle_between(q1, q2)  # the short way round, <= pi
    np.testing.assert_allclose(steps, np.broadcast_to(total / 20, steps.shape), atol=1e-12)
    assert np.all(total <= np.pi + 1e-12)


def test_shortest_arc():
    q1, q2 = random_quats(200, 5), random_quats(200, 6)
    t = np.linspace(0.0, 1.0, 7)[:, None]
    a = slerp(q1, q2, t)
    b = slerp(q1, -q2, t)
    assert_quat_equiv(a, b, 1e-14, "q2 and -q2")
    # the path never turns further than pi from q1
    dist = rotation_angle_between(a, q1[None])
    np.testing.assert_allclose(dist, t * rotation_angle_between(q1, q2)[None], atol=1e-12)


def test_vs_scipy_slerp():
    r1 = Rotation.random(150, rng=np.random.default_rng(7))
    r2 = Rotation.random(150, rng=np.random.default_rng(8))
    t = np.linspace(0, 1, 9)
    ours = slerp(wxyz(r1.as_quat())[None], wxyz(r2.as_quat())[None], t[:, None])
    for i in range(0, 150, 15):  # scipy's Slerp takes one key sequence per object
        key = Rotation.concatenate([r1[i], r2[i]])
        expected = wxyz(Slerp([0.0, 1.0], key)(t).as_quat())
        assert_quat_equiv(ours[:, i], expected, 1e-12, f"pair {i}")


@pytest.mark.parametrize(
    "theta",
    [np.arccos(1 - 1e-15), np.arccos(1 - 1e-13), 1e-7, 1e-6, 2e-6, 1e-5, 1e-3, 1e-2, 0.3, 0.0],
)
def test_nearly_equal(theta):
    """q1·q2 = cos(theta) down to 1 - 1e-15: no NaN, unit norm, on the great circle."""
    q1 = random_quats(50, 9)
    # q2 at quaternion angle theta from q1, along a unit direction d ⟂ q1
    rng = np.random.default_rng(10)
    d = rng.normal(size=(50, 4))
    d -= np.sum(d * q1, axis=-1, keepdims=True) * q1
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    q2 = np.cos(theta) * q1 + np.sin(theta) * d
    t = np.array([0.0, 0.25, 0.5, 0.9, 1.0])[:, None, None]
    expected = np.cos(t * theta) * q1 + np.sin(t * theta) * d  # the great circle, by hand
    for sign in (1.0, -1.0):
        out = slerp(q1, sign * q2, t[..., 0])
        msg = f"theta={theta:.3g} sign={sign}"
        assert np.all(np.isfinite(out)), f"{msg}: NaN"
        np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-15, err_msg=msg)
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-14, err_msg=msg)


def test_identical_and_antipodal_inputs():
    q = random_quats(20, 11)
    t = np.linspace(0, 1, 5)[:, None]
    np.testing.assert_allclose(slerp(q, q, t), np.broadcast_to(q, (5, 20, 4)), atol=1e-15)
    np.testing.assert_allclose(slerp(q, -q, t), np.broadcast_to(q, (5, 20, 4)), atol=1e-15)


def test_shapes():
    q1, q2 = random_quats(6, 12), random_quats(6, 13)
    assert slerp(q1[0], q2[0], 0.5).shape == (4,)
    assert slerp(q1[0], q2[0], np.linspace(0, 1, 7)).shape == (7, 4)
    assert slerp(q1, q2, 0.3).shape == (6, 4)
    assert slerp(q1, q2, np.linspace(0, 1, 6)).shape == (6, 4)
    assert slerp(q1, q2, np.linspace(0, 1, 5)[:, None]).shape == (5, 6, 4)
    assert slerp(q1[0], q2, 0.5).shape == (6, 4)
    # array t elementwise: row i uses t[i]
    t = np.linspace(0, 1, 6)
    out = slerp(q1, q2, t)
    for i in (0, 3, 5):
        assert_quat_equiv(out[i], slerp(q1[i], q2[i], t[i]), 1e-15)
