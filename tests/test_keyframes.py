"""keyframes: keys at key times, linear channels, SLERP (against scipy's Slerp and
angles measured here), clamping, many tracks at once."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from xformtree.errors import XformtreeError
from xformtree.transform.keyframes import Track, TrackSet, sample_tracks


def quat_z(deg: float) -> list[float]:
    """w x y z of a rotation by ``deg`` about +z."""
    h = math.radians(deg) / 2
    return [math.cos(h), 0.0, 0.0, math.sin(h)]


def rot_of(m: np.ndarray) -> Rotation:
    return Rotation.from_matrix(m[:3, :3])


def test_keys_at_key_times_equal_the_keys() -> None:
    times = np.array([0.0, 10.0, 24.0])
    t = np.array([[0, 2, -5], [4, 2, -5], [4, 0, 1.0]])
    q = np.array([[1, 0, 0, 0], [0.7071068, 0, 0.7071068, 0], quat_z(-120)])
    s = np.array([[1, 1, 1], [2, 2, 2], [1, 3, 0.5]])
    track = Track(times=times, translate=t, rotation=q, scale=s)
    for k, time in enumerate(times):
        m = sample_tracks([track], time)[0]
        np.testing.assert_allclose(m[:3, 3], t[k], atol=1e-15, err_msg=str(k))
        qk = q[k] / np.linalg.norm(q[k])
        expected = Rotation.from_quat(qk[[1, 2, 3, 0]]).as_matrix() * s[k]  # R·diag(s)
        np.testing.assert_allclose(m[:3, :3], expected, atol=1e-15, err_msg=str(k))
    # No time: the first key.
    np.testing.assert_allclose(sample_tracks([track], None)[0], sample_tracks([track], 0.0)[0])


def test_translate_scale_pivot_interpolate_linearly() -> None:
    track = Track(
        times=np.array([0.0, 4.0]),
        translate=np.array([[0, 0, 0], [8, -4, 2.0]]),
        scale=np.array([[1, 1, 1], [3, 1, 5.0]]),
        pivot=np.array([[0, 0, 0], [0, 2, 0.0]]),
    )
    m = sample_tracks([track], 1.0)[0]  # a quarter of the way
    # t = (2, -1, 0.5), s = (1.5, 1, 2), p = (0, 0.5, 0); M = T(t)·T(p)·S·T(-p):
    # translation = t + p − S·p = (2, -1 + 0.5 − 0.5, 0.5).
    expected = np.array([[1.5, 0, 0, 2], [0, 1, 0, -1], [0, 0, 2, 0.5], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(m, expected, atol=1e-15)


def test_slerp_constant_angular_speed_about_a_fixed_axis() -> None:
    track = Track(times=np.array([2.0, 6.0]), rotation=np.array([quat_z(10), quat_z(130)]))
    r0 = Rotation.from_quat([0, 0, math.sin(math.radians(5)), math.cos(math.radians(5))])
    for u in np.linspace(0, 1, 11):
        m = sample_tracks([track], 2.0 + 4.0 * u)[0]
        r = rot_of(m)
        # The angle from the first key grows linearly: 120°·u, about +z.
        delta = (r0.inv() * r).as_rotvec(degrees=True)
        np.testing.assert_allclose(delta, [0, 0, 120.0 * u], atol=1e-9, err_msg=f"u={u}")


def test_slerp_takes_the_shortest_arc() -> None:
    # 170° -> -170° about z: the short way is 20° through 180°, not 340° back through 0°.
    # The second key is also given with the opposite sign (same rotation).
    for sign in (1.0, -1.0):
        q2 = sign * np.array(quat_z(-170))
        track = Track(times=np.array([0.0, 1.0]), rotation=np.array([quat_z(170), q2]))
        mid = rot_of(sample_tracks([track], 0.5)[0])
        np.testing.assert_allclose(
            mid.as_matrix(), Rotation.from_euler("z", 180, degrees=True).as_matrix(), atol=1e-12
        )
        quarter = rot_of(sample_tracks([track], 0.25)[0])
        np.testing.assert_allclose(
            quarter.as_matrix(),
            Rotation.from_euler("z", 175, degrees=True).as_matrix(),
            atol=1e-12,
        )


def test_general_rotations_match_scipy_slerp() -> None:
    rng = np.random.default_rng(5)
    times = np.array([0.0, 1.5, 2.0, 5.0, 9.0])
    rots = Rotation.random(len(times), random_state=7)
    q_xyzw = rots.as_quat()
    q = q_xyzw[:, [3, 0, 1, 2]] * rng.choice([-1.0, 1.0], size=(len(times), 1))
    track = Track(times=times, rotation=q)
    ref = Slerp(times, rots)
    for t in np.linspace(0, 9, 37):
        got = rot_of(sample_tracks([track], t)[0])
        np.testing.assert_allclose(
            got.as_matrix(), ref([t]).as_matrix()[0], atol=1e-12, err_msg=f"t={t}"
        )


def test_times_outside_the_keys_clamp() -> None:
    track = Track(
        times=np.array([1.0, 3.0]),
        translate=np.array([[1, 0, 0], [5, 0, 0.0]]),
        rotation=np.array([quat_z(0), quat_z(90)]),
    )
    before = sample_tracks([track], -100.0)[0]
    after = sample_tracks([track], 1e9)[0]
    np.testing.assert_allclose(before, sample_tracks([track], 1.0)[0])
    np.testing.assert_allclose(after, sample_tracks([track], 3.0)[0])
    np.testing.assert_allclose(before[:3, 3], [1, 0, 0])
    np.testing.assert_allclose(after[:3, 3], [5, 0, 0])
    np.testing.assert_allclose(after[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


def test_many_tracks_of_different_lengths_match_per_track_references() -> None:
    rng = np.random.default_rng(11)
    tracks = []
    for i in range(40):
        k = int(rng.integers(1, 7))
        times = np.cumsum(rng.uniform(0.1, 3.0, size=k)) + rng.uniform(-5, 5)
        tracks.append(
            Track(
                times=times,
                translate=rng.normal(size=(k, 3)) if i % 3 else None,
                rotation=Rotation.random(k, random_state=i).as_quat()[:, [3, 0, 1, 2]]
                if i % 4
                else None,
                scale=rng.uniform(0.5, 2, size=(k, 3)) if i % 5 else None,
                pivot=rng.normal(size=(k, 3)) if i % 2 else None,
            )
        )
    ts = TrackSet(tracks)
    for time in (-10.0, 0.0, 1.234, 4.0, 30.0):
        got = ts.sample(time)
        for i, tr in enumerate(tracks):
            # Independent per-track reference: np.interp (which clamps) and scipy's Slerp.
            def lerp(
                ch: np.ndarray | None, default: float, tr: Track = tr, time: float = time
            ) -> np.ndarray:
                if ch is None:
                    return np.full(3, default)
                return np.array([np.interp(time, tr.times, ch[:, j]) for j in range(3)])

            t, s, p = lerp(tr.translate, 0.0), lerp(tr.scale, 1.0), lerp(tr.pivot, 0.0)
            if tr.rotation is None:
                r = np.eye(3)
            elif len(tr.times) == 1:
                r = Rotation.from_quat(tr.rotation[0, [1, 2, 3, 0]]).as_matrix()
            else:
                rots = Rotation.from_quat(tr.rotation[:, [1, 2, 3, 0]])
                tc = min(max(time, tr.times[0]), tr.times[-1])
                r = Slerp(tr.times, rots)([tc]).as_matrix()[0]
            lin = r * s
            expected = np.eye(4)
            expected[:3, :3] = lin
            expected[:3, 3] = t + p - lin @ p
            np.testing.assert_allclose(got[i], expected, atol=1e-12, err_msg=f"{i} t={time}")
    assert ts.time_range == (
        min(float(tr.times[0]) for tr in tracks),
        max(float(tr.times[-1]) for tr in tracks),
    )
    assert TrackSet([]).time_range is None
    assert TrackSet([]).sample(3.0).shape == (0, 4, 4)


def test_bad_tracks_are_errors() -> None:
    with pytest.raises(XformtreeError, match="strictly increasing") as e:
        TrackSet([Track(times=np.array([0.0, 1.0])), Track(times=np.array([0.0, 2.0, 2.0]))])
    assert e.value.index == 1
    with pytest.raises(XformtreeError, match=r"translate of shape \(2, 3\)"):
        TrackSet([Track(times=np.array([0.0, 1.0]), translate=np.zeros((3, 3)))])
    with pytest.raises(XformtreeError, match="zero"):
        TrackSet([Track(times=np.array([0.0, 1.0]), rotation=np.zeros((2, 4)))])
    with pytest.raises(XformtreeError, match="not finite"):
        TrackSet([Track(times=np.array([0.0, np.inf]))])
    with pytest.raises(XformtreeError, match="K >= 1"):
        TrackSet([Track(times=np.array([]))])
    with pytest.raises(XformtreeError, match="not finite"):
        sample_tracks([Track(times=np.array([0.0]))], float("nan"))
