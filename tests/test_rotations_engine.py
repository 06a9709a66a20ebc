"""The engine behind ``xft rot``: convert_rotations over every (src, dst) pair, vs scipy.

Inputs and expected outputs are built from one stack of scipy rotations; scipy's x y z w
quaternions are reordered here by indexing.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from xformtree.errors import XformtreeError
from xformtree.rotation.registry import REPRESENTATIONS, Conventions, convert_rotations

NAMES = ["euler", "quat", "matrix", "axis-angle", "rotvec"]
WIDTHS = {"euler": 3, "quat": 4, "matrix": 9, "axis-angle": 4, "rotvec": 3}
PAIRS = [(s, d) for s in NAMES for d in NAMES]
N = 64


def scipy_spelling(spec: str, extrinsic: bool | None) -> str:
    """Any accepted spelling (xyz, XYZ, sxyz, rxyz) -> scipy's, written out by hand."""
    if len(spec) == 4:
        axes, ext = spec[1:], spec[0] == "s"
    else:
        axes, ext = spec.lower(), spec.islower()
    if extrinsic is not None:
        ext = extrinsic
    return axes if ext else axes.upper()


CONVENTIONS = {
    "default": Conventions(),
    "deg-xyzw": Conventions(seq="ZYX", to_seq="zxz", degrees=True, xyzw=True),
    "passive-tf": Conventions(seq="ryxz", to_seq="XZX", passive=True),
    "override-ext": Conventions(seq="XYZ", to_seq="YZY", extrinsic=True),
    "deg-passive": Conventions(seq="szxy", to_seq="sxyx", degrees=True, passive=True, xyzw=True),
}


def angle_unit(conv: Conventions, rad):
    return np.degrees(rad) if conv.degrees else np.asarray(rad)


def encode(r: Rotation, rep: str, conv: Conventions, seq: str, rng) -> np.ndarray:
    """The (N, width) input rows for rotations r, written by hand from scipy's values."""
    n = len(r)
    if rep == "euler":
        a = r.as_euler(scipy_spelling(seq, conv.extrinsic))
        a[::2, 0] += 2 * np.pi  # angles outside the principal range are fine as input
        return angle_unit(conv, a)
    if rep == "quat":
        q = r.as_quat()  # x y z w
        q = q * rng.choice([-1.0, 1.0], size=(n, 1)) * rng.uniform(0.2, 5.0, size=(n, 1))
        return q if conv.xyzw else q[:, [3, 0, 1, 2]]
    if rep == "matrix":
        m = r.as_matrix()
        if conv.passive:
            m = np.swapaxes(m, 1, 2)
        return m.reshape(n, 9)
    rv = r.as_rotvec()
    if rep == "axis-angle":
        ang = np.linalg.norm(rv, axis=1)
        axis = rv / ang[:, None] * rng.uniform(0.5, 3.0, size=(n, 1))  # not unit: normalized
        flip = rng.choice([-1.0, 1.0], size=n)  # (-axis, -angle) is the same rotation
        return np.column_stack([axis * flip[:, None], angle_unit(conv, ang * flip)])
    if rep == "rotvec":
        return angle_unit(conv, rv)
    raise AssertionError(rep)


def expected_rows(r: Rotation, rep: str, conv: Conventions, seq: str) -> np.ndarray:
    n = len(r)
    if rep == "euler":
        return angle_unit(conv, r.as_euler(scipy_spelling(seq, conv.extrinsic)))
    if rep == "quat":
        q = r.as_quat(canonical=True)
        return q if conv.xyzw else q[:, [3, 0, 1, 2]]
    if rep == "matrix":
        m = r.as_matrix()
        if conv.passive:
            m = np.swapaxes(m, 1, 2)
        return m.reshape(n, 9)
    rv = r.as_rotvec()
    if rep == "axis-angle":
        ang = np.linalg.norm(rv, axis=1)
        return np.column_stack([rv / ang[:, None], angle_unit(conv, ang)])
    return angle_unit(conv, rv)


def assert_rows(actual, expected, rep, conv, msg):
    actual = np.asarray(actual, dtype=float)
    assert actual.shape == expected.shape, f"{msg}: shape {actual.shape} != {expected.shape}"
    if rep == "euler":
        period = 360.0 if conv.degrees else 2 * np.pi
        d = actual - expected
        d[:, [0, 2]] = (d[:, [0, 2]] + period / 2) % period - period / 2
        np.testing.assert_allclose(d, 0.0, atol=1e-7 if conv.degrees else 1e-9, err_msg=msg)
    else:
        atol = 1e-9 if conv.degrees and rep in ("axis-angle", "rotvec") else 1e-12
        np.testing.assert_allclose(actual, expected, rtol=0, atol=atol, err_msg=msg)


def to_seq(conv: Conventions) -> str:
    return conv.to_seq if conv.to_seq is not None else conv.seq


# --- every pair -----------------------------------------------------------------------------


@pytest.mark.parametrize("conv_name", list(CONVENTIONS))
@pytest.mark.parametrize(("src", "dst"), PAIRS, ids=[f"{s}->{d}" for s, d in PAIRS])
def test_every_pair_vs_scipy(src, dst, conv_name):
    conv = CONVENTIONS[conv_name]
    msg = f"src={src} dst={dst} conv={conv_name}"
    rng = np.random.default_rng([NAMES.index(src), NAMES.index(dst), len(conv_name)])
    r = Rotation.random(N, rng=rng)
    values = encode(r, src, conv, conv.seq, rng)
    out = convert_rotations(values, src, dst, conv)
    assert out.values.shape == (N, WIDTHS[dst]), msg
    assert out.gimbal.shape == (N,) and out.gimbal.dtype == bool, msg
    assert out.orthonormalized.shape == (N,) and out.orthonormalized.dtype == bool, msg
    assert not out.gimbal.any() and not out.orthonormalized.any(), msg
    assert_rows(out.values, expected_rows(r, dst, conv, to_seq(conv)), dst, conv, msg)


# --- representations and conventions ---------------------------------------------------------


def test_representation_table():
    assert set(REPRESENTATIONS) == set(NAMES)
    for name, width in WIDTHS.items():
        assert REPRESENTATIONS[name].width == width, name
    wxyz_conv, xyzw_conv = Conventions(), Conventions(xyzw=True)
    cols = {name: list(REPRESENTATIONS[name].columns(wxyz_conv)) for name in NAMES}
    assert cols["quat"] == ["w", "x", "y", "z"]
    assert list(REPRESENTATIONS["quat"].columns(xyzw_conv)) == ["x", "y", "z", "w"]
    assert cols["euler"] == ["a1", "a2", "a3"]
    assert cols["matrix"] == [f"m{i}{j}" for i in range(3) for j in range(3)]
    assert cols["axis-angle"] == ["ax", "ay", "az", "angle"]
    assert cols["rotvec"] == ["x", "y", "z"]
    keys = {name: REPRESENTATIONS[name].json_key(wxyz_conv) for name in NAMES}
    assert keys == {
        "euler": "euler",
        "quat": "quat_wxyz",
        "matrix": "matrix",
        "axis-angle": "axis_angle",
        "rotvec": "rotvec",
    }
    assert REPRESENTATIONS["quat"].json_key(xyzw_conv) == "quat_xyzw"


def test_conventions_defaults_and_describe():
    conv = Conventions()
    assert (conv.seq, conv.to_seq, conv.extrinsic) == ("xyz", None, None)
    assert not (conv.passive or conv.degrees or conv.xyzw or conv.strict or conv.orthonormalize)
    assert conv.canonical is True
    with pytest.raises(dataclasses.FrozenInstanceError):
        conv.seq = "zyx"  # type: ignore[misc]
    desc = conv.describe("euler", "quat")
    assert isinstance(desc, dict) and desc
    json.dumps(desc)


def test_default_is_extrinsic_xyz_hand():
    """SPEC: `xft rot euler quat 90 0 0` -> 0.707107 0.707107 0 0 (w x y z), in degrees."""
    out = convert_rotations(np.array([[90.0, 0, 0]]), "euler", "quat", Conventions(degrees=True))
    s = np.sqrt(0.5)
    np.testing.assert_allclose(out.values, [[s, s, 0, 0]], atol=1e-15)
    # default xyz extrinsic == intrinsic ZYX with the angles reversed
    a = np.array([[0.1, 0.2, 0.3]])
    q1 = convert_rotations(a, "euler", "quat", Conventions()).values
    q2 = convert_rotations(a[:, ::-1], "euler", "quat", Conventions(seq="ZYX")).values
    np.testing.assert_allclose(q1, q2, atol=1e-15)


def test_passive_is_transpose_hand():
    th = 0.4
    c, s = np.cos(th), np.sin(th)
    rows = np.array([[0.0, 0.0, th]])  # extrinsic xyz: only z
    active = convert_rotations(rows, "euler", "matrix", Conventions()).values
    passive = convert_rotations(rows, "euler", "matrix", Conventions(passive=True)).values
    np.testing.assert_allclose(active, [[c, -s, 0, s, c, 0, 0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(passive, [[c, s, 0, -s, c, 0, 0, 0, 1]], atol=1e-15)


def test_passive_matrix_transpose_random():
    r = Rotation.random(N, rng=np.random.default_rng(1))
    a = r.as_euler("ZXY")
    passive = convert_rotations(a, "euler", "matrix", Conventions(seq="ZXY", passive=True))
    np.testing.assert_allclose(
        passive.values.reshape(N, 3, 3), np.swapaxes(r.as_matrix(), 1, 2), atol=1e-14
    )
    # quaternions, axes and angles describe the same rotation either way
    for dst in ("quat", "axis-angle", "rotvec", "euler"):
        act = convert_rotations(a, "euler", dst, Conventions(seq="ZXY")).values
        pas = convert_rotations(a, "euler", dst, Conventions(seq="ZXY", passive=True)).values
        np.testing.assert_allclose(pas, act, atol=1e-14, err_msg=dst)
    # a passive matrix read back gives the same rotation
    back = convert_rotations(passive.values, "matrix", "quat", Conventions(passive=True)).values
    np.testing.assert_allclose(back, r.as_quat(canonical=True)[:, [3, 0, 1, 2]], atol=1e-14)


# --- canonical, xyzw, degrees ----------------------------------------------------------------


def test_canonical_vs_no_canonical():
    r = Rotation.random(N, rng=np.random.default_rng(2))
    q = r.as_quat(canonical=True)[:, [3, 0, 1, 2]]
    q[::2] *= -1  # half of them with w < 0
    scaled = q * 2.0
    canon = convert_rotations(scaled, "quat", "quat", Conventions()).values
    np.testing.assert_allclose(canon, r.as_quat(canonical=True)[:, [3, 0, 1, 2]], atol=1e-15)
    assert np.all(canon[:, 0] >= 0)
    raw = convert_rotations(scaled, "quat", "quat", Conventions(canonical=False)).values
    np.testing.assert_allclose(raw, q, atol=1e-15)  # normalized, sign as given
    a = r.as_euler("xyz")
    e_raw = convert_rotations(a, "euler", "quat", Conventions(canonical=False)).values
    sign = np.where(np.sum(e_raw * canon, axis=1) < 0, -1.0, 1.0)[:, None]
    np.testing.assert_allclose(e_raw * sign, canon, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(e_raw, axis=1), 1.0, atol=1e-15)


def test_xyzw_hand():
    s = np.sqrt(0.5)
    out = convert_rotations(np.array([[s, 0, 0, s]]), "quat", "matrix", Conventions(xyzw=True))
    np.testing.assert_allclose(out.values, [[1, 0, 0, 0, 0, -1, 0, 1, 0]], atol=1e-15)  # 90° x
    out = convert_rotations(np.array([[s, 0, 0, s]]), "quat", "matrix", Conventions())
    np.testing.assert_allclose(out.values, [[0, -1, 0, 1, 0, 0, 0, 0, 1]], atol=1e-15)  # 90° z
    out = convert_rotations(
        np.array([[0, 0, 90.0]]), "euler", "quat", Conventions(xyzw=True, degrees=True)
    )
    np.testing.assert_allclose(out.values, [[0, 0, s, s]], atol=1e-15)


def test_degrees_hand():
    conv = Conventions(degrees=True)
    out = convert_rotations(np.array([[0, 0, 2.0, 90.0]]), "axis-angle", "rotvec", conv)
    np.testing.assert_allclose(out.values, [[0, 0, 90.0]], atol=1e-12)
    out = convert_rotations(np.array([[0, 0, 90.0]]), "rotvec", "euler", conv)
    np.testing.assert_allclose(out.values, [[0, 0, 90.0]], atol=1e-12)
    out = convert_rotations(np.array([[0, 0, np.pi / 2]]), "rotvec", "euler", Conventions())
    np.testing.assert_allclose(out.values, [[0, 0, np.pi / 2]], atol=1e-15)


# --- gimbal lock -----------------------------------------------------------------------------


def gimbal_stack():
    r = Rotation.random(3, rng=np.random.default_rng(3))
    lock = Rotation.from_euler("xyz", [0.3, np.pi / 2, -0.2])  # middle angle 90°
    return Rotation.concatenate([r[0], r[1], lock, r[2]])


def test_gimbal_flag_and_strict():
    rots = gimbal_stack()
    m = rots.as_matrix().reshape(4, 9)
    out = convert_rotations(m, "matrix", "euler", Conventions(seq="xyz"))
    np.testing.assert_array_equal(out.gimbal, [False, False, True, False])
    assert out.values[2, 2] == 0.0
    np.testing.assert_allclose(
        Rotation.from_euler("xyz", out.values).as_matrix(), rots.as_matrix(), atol=1e-12
    )
    with pytest.raises(XformtreeError) as exc:
        convert_rotations(m, "matrix", "euler", Conventions(seq="xyz", strict=True))
    assert exc.value.index == 2
    q = rots.as_quat()[:, [3, 0, 1, 2]]
    with pytest.raises(XformtreeError) as exc:
        convert_rotations(q, "quat", "euler", Conventions(seq="xyz", strict=True))
    assert exc.value.index == 2
    # euler -> euler: the target sequence decides
    a = rots.as_euler("ZXZ")
    with pytest.raises(XformtreeError) as exc:
        convert_rotations(a, "euler", "euler", Conventions(seq="ZXZ", to_seq="xyz", strict=True))
    assert exc.value.index == 2


def test_strict_only_concerns_euler_output():
    """Gimbal-locked *input* angles are a valid rotation: converting them elsewhere is fine."""
    a = np.array([[0.3, np.pi / 2, -0.2], [0.1, 0.2, 0.3]])
    out = convert_rotations(a, "euler", "quat", Conventions(strict=True))
    expected = Rotation.from_euler("xyz", a).as_quat(canonical=True)[:, [3, 0, 1, 2]]
    np.testing.assert_allclose(out.values, expected, atol=1e-15)
    assert not out.gimbal.any()


# --- bad rows ---------------------------------------------------------------------------------


def _good(rep, n, conv=None):
    conv = conv or Conventions()
    rng = np.random.default_rng(4)
    return encode(Rotation.random(n, rng=rng), rep, conv, conv.seq, rng)


@pytest.mark.parametrize(
    ("src", "row", "bad", "why"),
    [
        ("euler", 3, [np.nan, 0, 0], "NaN angle"),
        ("euler", 0, [0, np.inf, 0], "inf angle"),
        ("quat", 1, [0, 0, 0, 0], "zero quaternion"),
        ("quat", 2, [1, 0, np.nan, 0], "NaN quaternion"),
        ("matrix", 2, [1, 0, 0, 0, 1, 0, 0, 0, -1], "reflection"),
        ("matrix", 1, [1, 0, 0, 0, 1, 0, 0, 0, 0], "singular"),
        ("matrix", 4, [1, 1e-3, 0, 0, 1, 0, 0, 0, 1], "not orthonormal"),
        ("matrix", 3, [1, 0, 0, 0, 1, 0, 0, 0, np.nan], "NaN matrix"),
        ("axis-angle", 0, [0, 0, 0, 1.0], "zero axis"),
        ("axis-angle", 2, [0, 0, 1, np.nan], "NaN angle"),
        ("rotvec", 4, [np.inf, 0, 0], "inf rotvec"),
    ],
)
@pytest.mark.parametrize("dst", ["quat", "euler"])
def test_bad_row_index(src, row, bad, why, dst):
    values = _good(src, 6)
    values[row] = bad
    with pytest.raises(XformtreeError) as exc:
        convert_rotations(values, src, dst, Conventions())
    assert exc.value.index == row, f"{why} {src}->{dst}: index {exc.value.index} != {row}"


def test_first_bad_row_wins():
    values = _good("quat", 6)
    values[4] = [0, 0, 0, 0]
    values[2] = [np.nan, 0, 0, 0]
    with pytest.raises(XformtreeError) as exc:
        convert_rotations(values, "quat", "matrix", Conventions())
    assert exc.value.index == 2


def test_orthonormalize():
    rng = np.random.default_rng(5)
    r = Rotation.random(5, rng=rng)
    m = r.as_matrix()
    m[1] = m[1] + rng.normal(scale=1e-2, size=(3, 3))
    m[3] = m[3] + 1e-8  # drift inside the 1e-6 tolerance is not "orthonormalized"
    with pytest.raises(XformtreeError) as exc:
        convert_rotations(m.reshape(5, 9), "matrix", "quat", Conventions())
    assert exc.value.index == 1
    out = convert_rotations(m.reshape(5, 9), "matrix", "matrix", Conventions(orthonormalize=True))
    np.testing.assert_array_equal(out.orthonormalized, [False, True, False, False, False])
    u, _, vt = np.linalg.svd(m[1])  # det(m[1]) > 0: the polar factor is u·vt
    assert np.linalg.det(m[1]) > 0
    np.testing.assert_allclose(out.values[1].reshape(3, 3), u @ vt, atol=1e-12)
    np.testing.assert_allclose(out.values[[0, 2, 4]].reshape(3, 3, 3), m[[0, 2, 4]], atol=1e-14)


@pytest.mark.parametrize(("src", "width"), [("quat", 3), ("euler", 4), ("matrix", 8)])
def test_wrong_width(src, width):
    with pytest.raises(ValueError):
        convert_rotations(np.zeros((2, width)), src, "quat", Conventions())


# --- sizes ---------------------------------------------------------------------------------


def test_large_stack_and_late_bad_row():
    n = 20_000
    rng = np.random.default_rng(6)
    r = Rotation.random(n, rng=rng)
    conv = Conventions(seq="YXZ", to_seq="zyz")
    out = convert_rotations(r.as_euler("YXZ"), "euler", "euler", conv)
    assert_rows(out.values, r.as_euler("zyz"), "euler", conv, "20000 rows")
    q = r.as_quat()[:, [3, 0, 1, 2]]
    q[18_500] = 0.0
    with pytest.raises(XformtreeError) as exc:
        convert_rotations(q, "quat", "rotvec", conv)
    assert exc.value.index == 18_500


@pytest.mark.parametrize(("src", "dst"), PAIRS, ids=[f"{s}->{d}" for s, d in PAIRS])
def test_empty_input(src, dst):
    out = convert_rotations(np.empty((0, WIDTHS[src])), src, dst, Conventions())
    assert out.values.shape == (0, WIDTHS[dst])
    assert out.gimbal.shape == (0,) and out.orthonormalized.shape == (0,)
