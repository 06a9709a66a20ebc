"""Squad through quaternion keys: keys hit exactly, angular velocity continuous at interior
keys (finite differences with scipy's Rotation), Shoemake's formula for even spacing
(re-implemented here with scipy), agreement with scipy's Slerp for two keys, and a report
of how far squad is from scipy's RotationSpline mid-interval (information only)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, RotationSpline, Slerp

from xformtree import load
from xformtree.errors import XformtreeError
from xformtree.rotation.squad import SquadKeys
from xformtree.transform.keyframes import Track, TrackSet

XFT = Path(sys.executable).with_name("xft")


def wxyz(r: Rotation) -> np.ndarray:
    return r.as_quat()[..., [3, 0, 1, 2]]


def rot(q_wxyz: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.asarray(q_wxyz)[..., [1, 2, 3, 0]])


def angle_between(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle of q1⁻¹·q2 in degrees (sign-blind), by scipy."""
    return np.degrees((rot(q1).inv() * rot(q2)).magnitude())


def body_rate(spline: SquadKeys, t: float, side: int, h: float = 1e-5) -> np.ndarray:
    """One-sided second-order estimate of q⁻¹·dq/dt as a rotation vector rate, at t."""
    r0 = rot(spline.sample([t]))
    f1 = (r0.inv() * rot(spline.sample([t + side * h]))).as_rotvec()[0]
    f2 = (r0.inv() * rot(spline.sample([t + 2 * side * h]))).as_rotvec()[0]
    return side * (4 * f1 - f2) / (2 * h)


TIMES = np.array([0.0, 1.0, 3.5, 4.0, 7.0, 7.3, 10.0])  # deliberately uneven
KEYS = wxyz(Rotation.random(len(TIMES), random_state=11))


def test_every_key_hit_exactly():
    s = SquadKeys(TIMES, KEYS)
    got = s.sample(TIMES)
    np.testing.assert_array_equal(got, s.keys)  # bit for bit: u = 0 returns the key
    unit = KEYS / np.linalg.norm(KEYS, axis=1, keepdims=True)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", got, unit)), 1.0, atol=1e-15)
    np.testing.assert_allclose(angle_between(got, KEYS), 0.0, atol=1e-6)


def test_angular_velocity_continuous_at_interior_keys():
    s = SquadKeys(TIMES, KEYS)
    for t in TIMES[1:-1]:
        left, right = body_rate(s, t, -1), body_rate(s, t, +1)
        np.testing.assert_allclose(left, right, atol=1e-6, err_msg=f"key at t={t}")
    # The check can fail: piecewise SLERP has a kink at every interior key.
    ts = TrackSet([Track(TIMES, rotation=KEYS)])

    class Slerped:
        def sample(self, at):
            return np.vstack([ts.channels(float(x))["rotation"] for x in at])

    kink = np.linalg.norm(body_rate(Slerped(), TIMES[2], -1) - body_rate(Slerped(), TIMES[2], 1))
    assert kink > 1e-2


def test_signs_made_continuous_first():
    flipped = KEYS * np.array([1, -1, 1, -1, -1, 1, -1])[:, None]
    a = SquadKeys(TIMES, KEYS).sample(np.linspace(0, 10, 101))
    b = SquadKeys(TIMES, flipped).sample(np.linspace(0, 10, 101))
    np.testing.assert_allclose(angle_between(a, b), 0.0, atol=1e-6)
    # Short way: between keys the path never turns more than the slerp arc by much.
    s = SquadKeys(TIMES, flipped)
    dots = np.einsum("ij,ij->i", s.keys[1:], s.keys[:-1])
    assert (dots >= 0).all()


def _shoemake_reference(keys: np.ndarray, u: float, i: int) -> Rotation:
    """Shoemake's squad on segment i of evenly spaced keys, written with scipy only."""
    r = rot(keys)

    def log(x: Rotation) -> np.ndarray:
        return x.as_rotvec() / 2  # the quaternion log is half the rotation vector

    def exp(v: np.ndarray) -> Rotation:
        return Rotation.from_rotvec(2 * v)

    def control(k: int) -> Rotation:
        if k in (0, len(keys) - 1):
            return r[k]
        return r[k] * exp(-(log(r[k].inv() * r[k + 1]) + log(r[k].inv() * r[k - 1])) / 4)

    def slerp(a: Rotation, b: Rotation, t: float) -> Rotation:
        return a * exp(t * log(a.inv() * b))

    outer = slerp(r[i], r[i + 1], u)
    inner = slerp(control(i), control(i + 1), u)
    return slerp(outer, inner, 2 * u * (1 - u))


def test_even_spacing_is_shoemakes_squad():
    # Keys a moderate turn apart, so every log is the principal one.
    keys = wxyz(
        Rotation.from_euler(
            "xyz", [[0, 0, 0], [40, 10, 5], [60, 50, -20], [30, 90, 0]], degrees=True
        )
    )
    s = SquadKeys([0.0, 1.0, 2.0, 3.0], keys)
    for i in range(3):
        for u in (0.1, 0.25, 0.5, 0.8):
            ref = _shoemake_reference(keys, u, i)
            got = rot(s.sample([i + u]))
            assert (ref.inv() * got).magnitude()[0] < 1e-12, f"segment {i} u={u}"


def test_two_keys_is_slerp():
    keys = wxyz(Rotation.random(2, random_state=4))
    at = np.linspace(2.0, 5.0, 31)
    ref = Slerp([2.0, 5.0], rot(keys))(at)
    got = rot(SquadKeys([2.0, 5.0], keys).sample(at))
    assert (ref.inv() * got).magnitude().max() < 1e-12


def _walk(n: int, step: float, seed: int) -> Rotation:
    """A smooth-ish key sequence: each key a random turn of about ``step`` rad from the last."""
    rng = np.random.default_rng(seed)
    keys = [Rotation.identity()]
    for rv in rng.normal(size=(n - 1, 3)) * step:
        keys.append(keys[-1] * Rotation.from_rotvec(rv))
    return Rotation.concatenate(keys)


@pytest.mark.parametrize("times", [np.arange(7.0), TIMES], ids=["even", "uneven"])
def test_compare_with_scipy_rotation_spline(times):
    """Both pass through the keys; mid-interval they differ (different splines): the
    difference is reported, next to how far each strays from piecewise SLERP."""
    keys = _walk(len(times), 0.3, seed=0)
    ref = RotationSpline(times, keys)
    s = SquadKeys(times, wxyz(keys))
    np.testing.assert_allclose(angle_between(wxyz(ref(times)), s.sample(times)), 0, atol=1e-6)
    mid = (times[1:] + times[:-1]) / 2
    diff = angle_between(wxyz(ref(mid)), s.sample(mid))
    arc = wxyz(Slerp(times, keys)(mid))
    print(
        f"\nsquad vs scipy RotationSpline mid-interval: max {diff.max():.2f}°; from slerp: "
        f"squad {angle_between(arc, s.sample(mid)).max():.2f}°, "
        f"RotationSpline {angle_between(arc, wxyz(ref(mid))).max():.2f}°"
    )
    assert np.isfinite(diff).all()


def test_clamps_and_validates():
    s = SquadKeys(TIMES, KEYS)
    np.testing.assert_array_equal(s.sample([-5.0, 99.0]), s.keys[[0, -1]])
    with pytest.raises(XformtreeError, match="strictly increasing"):
        SquadKeys([0.0, 1.0, 1.0], KEYS[:3])
    with pytest.raises(XformtreeError, match="zero"):
        SquadKeys([0.0, 1.0], [[1, 0, 0, 0], [0, 0, 0, 0]])
    with pytest.raises(XformtreeError, match="one per time"):
        SquadKeys([0.0, 1.0], KEYS[:3])


# --- keyframes and YAML --------------------------------------------------------------------


def _yaml(tmp_path: Path, root: str, frame: str) -> Path:
    keys = "\n".join(
        f"      - {{time: {t}, orient: [{', '.join(repr(float(x)) for x in q)}], "
        f"translate: [{t}, 0, 0]}}"
        for t, q in zip(TIMES, KEYS, strict=True)
    )
    text = f"{root}frames:\n  - name: a\n{frame}    keyframes:\n{keys}\n"
    text += "  - name: b\n    parent: a\n    translate: [0, 1, 0]\n"
    p = tmp_path / "scene.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("root", "frame"), [("interpolation: squad\n", ""), ("", "    interpolation: squad\n")]
)
def test_yaml_squad_keyframes(tmp_path, root, frame):
    scene = load(_yaml(tmp_path, root, frame))
    s = SquadKeys(TIMES, KEYS)
    for t in (0.5, 2.0, 3.5, 6.0, 8.9):
        w = scene.world(t)
        r = rot(s.sample([t]))[0].as_matrix()
        np.testing.assert_allclose(w[0][:3, :3], r, atol=1e-12)
        np.testing.assert_allclose(w[0][:3, 3], [t, 0, 0], atol=1e-12)  # linear translate
        np.testing.assert_allclose(w[1][:3, 3], [t, 0, 0] + r @ [0, 1, 0], atol=1e-12)


def test_yaml_default_is_slerp(tmp_path):
    scene = load(_yaml(tmp_path, "", ""))
    ref = Slerp(TIMES[1:3], rot(KEYS[1:3]))([2.0])[0]
    np.testing.assert_allclose(scene.world(2.0)[0][:3, :3], ref.as_matrix(), atol=1e-12)
    scene = load(_yaml(tmp_path, "interpolation: squad\n", "    interpolation: slerp\n"))
    np.testing.assert_allclose(scene.world(2.0)[0][:3, :3], ref.as_matrix(), atol=1e-12)


@pytest.mark.parametrize(
    ("text", "where", "words"),
    [
        ("interpolation: cubic\nframes: []\n", "1:16", "expected slerp or squad"),
        (
            "frames:\n  - name: a\n    interpolation: squad\n    translate: [1, 0, 0]\n",
            "3:5",
            "without keyframes",
        ),
        (
            "frames:\n  - name: a\n    interpolation: 3\n"
            "    keyframes:\n      - {time: 0, orient: [1, 0, 0, 0]}\n",
            "3:20",
            "expected slerp or squad",
        ),
    ],
)
def test_yaml_interpolation_errors(tmp_path, text, where, words):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(XformtreeError) as e:
        load(p)
    assert str(e.value).startswith(f"{p}:{where}: "), str(e.value)
    assert words in str(e.value)


def test_yaml_roundtrip_keeps_squad(tmp_path):
    src = _yaml(tmp_path, "interpolation: squad\n", "")
    out = tmp_path / "again.yaml"
    subprocess.run([str(XFT), "convert", str(src), str(out)], check=True, capture_output=True)
    assert "interpolation: squad" in out.read_text()
    np.testing.assert_allclose(load(out).world(5.0), load(src).world(5.0), atol=1e-12)


def test_explain_follows_squad(tmp_path):
    """explain's running product is the world matrix for a squad frame too."""
    from xformtree.scene.queries import explain_chain

    scene = load(_yaml(tmp_path, "interpolation: squad\n", ""))
    for t in (0.5, 2.0, 8.0):
        chain = explain_chain(scene, "/a/b", t)
        np.testing.assert_allclose(chain.nodes[-1].running, scene.world(t)[1], atol=1e-12)
        assert "squad" in chain.nodes[0].notes[0]


def test_usd_convert_refuses_squad_keys(tmp_path):
    """USD has no squad: converting the keys would silently become slerp, so it is refused;
    the scene at one time converts (and USD agrees with the squad sample)."""
    from pxr import Usd, UsdGeom

    src = _yaml(tmp_path, "interpolation: squad\n", "")
    out = tmp_path / "s.usda"
    proc = subprocess.run([str(XFT), "convert", str(src), str(out)], capture_output=True, text=True)
    assert proc.returncode == 1 and "no USD form" in proc.stderr, proc.stderr
    assert not out.exists()
    proc = subprocess.run(
        [str(XFT), "convert", str(src), str(out), "--time", "2"], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    stage = Usd.Stage.Open(str(out))
    got = np.array(
        UsdGeom.XformCache(Usd.TimeCode.Default()).GetLocalToWorldTransform(
            stage.GetPrimAtPath("/a")
        )
    ).T
    ref = rot(SquadKeys(TIMES, KEYS).sample([2.0]))[0].as_matrix()
    np.testing.assert_allclose(got[:3, :3], ref, atol=1e-9)


# --- xft rot spline ------------------------------------------------------------------------


def _spline(*args: str, stdin: str) -> subprocess.CompletedProcess[str]:
    out = subprocess.run(
        [str(XFT), "rot", "spline", *args], input=stdin, capture_output=True, text=True, check=False
    )
    assert "Traceback" not in out.stderr
    return out


def test_cli_spline_hits_keys_and_matches_slerp_for_two():
    rows = "".join(" ".join(repr(float(x)) for x in q) + "\n" for q in KEYS)
    times = ",".join(repr(float(t)) for t in TIMES)
    out = _spline("--times", times, "--at", times, "--format", "csv", stdin=rows)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "t,w,x,y,z"
    got = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    np.testing.assert_array_equal(got[:, 0], TIMES)
    assert (got[:, 1] >= 0).all()  # canonical output by default
    np.testing.assert_allclose(angle_between(got[:, 1:], KEYS), 0.0, atol=1e-6)
    # xyzw in and out; two keys: squad is slerp.
    two = wxyz(Rotation.random(2, random_state=9))
    xyzw_rows = "".join(" ".join(repr(float(x)) for x in q[[1, 2, 3, 0]]) + "\n" for q in two)
    out = _spline("--times", "0,1", "--at", "0.3", "--xyzw", "--format", "csv", stdin=xyzw_rows)
    val = np.array([float(x) for x in out.stdout.splitlines()[1].split(",")[1:]])
    ref = Slerp([0, 1], rot(two))([0.3])
    assert (ref.inv() * Rotation.from_quat(val)).magnitude()[0] < 1e-12


def test_cli_spline_errors():
    bad = _spline("--times", "0,1", "--at", "0.5", stdin="1 0 0 0\n# c\n0 0 0 0\n")
    assert bad.returncode == 1 and bad.stderr.startswith("xformtree: error: <stdin>:3:")
    few = _spline("--times", "0,1,2", "--at", "0.5", stdin="1 0 0 0\n0 1 0 0\n")
    assert few.returncode == 1 and "one row per time" in few.stderr
    order = _spline("--times", "0,2,1", "--at", "0.5", stdin="1 0 0 0\n0 1 0 0\n0 0 1 0\n")
    assert order.returncode == 1 and "strictly increasing" in order.stderr
    assert _spline("--times", "0,x", "--at", "0", stdin="").returncode == 2
