"""Euler angles: all 12 sequences, intrinsic and extrinsic, against scipy and transforms3d.

Expected values come from ``scipy.spatial.transform.Rotation`` (quaternions x y z w, converted
explicitly to w x y z here), from ``transforms3d.euler`` (w x y z) and from hand computation.
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
import transforms3d.euler as t3d_euler
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quat_helpers import assert_quat_equiv, wxyz
from xformtree.errors import XformtreeError
from xformtree.rotation.euler import (
    SEQUENCES,
    EulerSeq,
    euler_from_matrix,
    euler_from_quat,
    matrix_from_euler,
    parse_seq,
    quat_from_euler,
)
from xformtree.rotation.quaternion import quat_wxyz_from_xyzw, quat_xyzw_from_wxyz

SEQS = ["xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "xyx", "xzx", "yxy", "yzy", "zxz", "zyz"]
CASES = [(seq, ext) for seq in SEQS for ext in (True, False)]
CASE_IDS = [f"{seq}-{'ext' if ext else 'int'}" for seq, ext in CASES]
TF_AXES = sorted(t3d_euler._AXES2TUPLE)  # the 24 transforms3d spellings: sxyz ... rzyz

PI = np.pi
NEAR = 5e-8  # inside the 1e-7 rad gimbal neighbourhood
FAR = 1e-6  # well outside it


# --- helpers (hand-written, independent of the code under test) --------------------------


def scipy_seq(seq: str, ext: bool) -> str:
    """scipy's spelling: lowercase = extrinsic, uppercase = intrinsic."""
    return seq.lower() if ext else seq.upper()


def tf_seq(seq: str, ext: bool) -> str:
    """transformations.py spelling: s = static (extrinsic), r = rotating (intrinsic)."""
    return ("s" if ext else "r") + seq


def wrap(a):
    """Angle to [-pi, pi)."""
    return (np.asarray(a) + PI) % (2 * PI) - PI


def assert_angles_equal(actual, expected, atol, err_msg):
    """First and third angles compared modulo 2 pi (the -pi/pi seam), the middle directly."""
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{err_msg}: shape {actual.shape} != {expected.shape}"
    d = actual - expected
    d[..., 0] = wrap(d[..., 0])
    d[..., 2] = wrap(d[..., 2])
    np.testing.assert_allclose(d, 0.0, rtol=0, atol=atol, err_msg=err_msg)


def is_canonical(q):
    """scipy's rule: w > 0, or w == 0 and the first non-zero of x, y, z positive."""
    q = np.asarray(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    first = np.where(x != 0, x, np.where(y != 0, y, z))
    return (w > 0) | ((w == 0) & (first > 0))


def check_ranges(angles, seq, err_msg):
    a = np.asarray(angles)
    assert np.all((a[..., 0] >= -PI) & (a[..., 0] < PI)), f"{err_msg}: first angle range"
    assert np.all((a[..., 2] >= -PI) & (a[..., 2] < PI)), f"{err_msg}: third angle range"
    if seq[0] == seq[2]:
        assert np.all((a[..., 1] >= 0) & (a[..., 1] <= PI)), f"{err_msg}: middle angle range"
    else:
        assert np.all(np.abs(a[..., 1]) <= PI / 2), f"{err_msg}: middle angle range"


def random_angles(seq: str, ext: bool, n: int = 400) -> np.ndarray:
    rng = np.random.default_rng([SEQS.index(seq), int(ext), 7])
    return rng.uniform(-2 * PI, 2 * PI, size=(n, 3))


EDGE_VALUES = [
    0.0,
    1e-9,
    -1e-9,
    PI / 2,
    -PI / 2,
    PI / 2 - 1e-7,
    -(PI / 2 - 1e-7),
    PI,
    -PI,
    2 * PI,
    np.radians(400.0),
    np.radians(-725.0),
    0.3,
]
EDGE_ANGLES = np.array(list(itertools.product(EDGE_VALUES, repeat=3)))


def scipy_middle_distance(r: Rotation, seq: str, ext: bool) -> np.ndarray:
    """Distance of scipy's middle angle to the gimbal singularity (rad)."""
    mid = r.as_euler(scipy_seq(seq, ext), suppress_warnings=True)[..., 1]
    if seq[0] == seq[2]:
        return np.minimum(np.abs(mid), np.abs(PI - mid))
    return PI / 2 - np.abs(mid)


def gimbal_angles(seq: str, ext: bool, offset: float) -> np.ndarray:
    """Rows with the middle angle `offset` inside the singularity, first/third random."""
    rng = np.random.default_rng([SEQS.index(seq), int(ext), 11])
    n_each = 25
    if seq[0] == seq[2]:
        mids = [0.0 + offset, PI - offset]
    else:
        mids = [PI / 2 - offset, -PI / 2 + offset]
    rows = []
    for mid in mids:
        a = rng.uniform(-PI, PI, size=(n_each, 3))
        a[:, 1] = mid
        rows.append(a)
    return np.concatenate(rows)


# --- parse_seq -----------------------------------------------------------------------------


def test_sequences_constant():
    assert set(SEQUENCES) == set(SEQS)
    assert len(SEQUENCES) == 12


@pytest.mark.parametrize(
    ("spec", "axes", "extrinsic"),
    [
        ("xyz", "xyz", True),
        ("XYZ", "xyz", False),
        ("zyx", "zyx", True),
        ("ZYX", "zyx", False),
        ("ZXZ", "zxz", False),
        ("sxyz", "xyz", True),
        ("rzyx", "zyx", False),
        ("rxyz", "xyz", False),
        ("szxz", "zxz", True),
        ("ryzy", "yzy", False),
    ],
)
def test_parse_seq_spellings(spec, axes, extrinsic):
    got = parse_seq(spec)
    assert isinstance(got, EulerSeq)
    assert got == EulerSeq(axes, extrinsic), f"spec={spec}"
    assert got.axes == axes and got.extrinsic is extrinsic
    assert got.scipy == (axes if extrinsic else axes.upper())
    assert got.tf == ("s" if extrinsic else "r") + axes
    assert got.proper == (axes[0] == axes[2])


@pytest.mark.parametrize("spec", ["xyz", "XYZ", "sxyz", "rxyz"])
@pytest.mark.parametrize("override", [True, False])
def test_parse_seq_override(spec, override):
    assert parse_seq(spec, extrinsic=override) == EulerSeq("xyz", override), f"spec={spec}"


@pytest.mark.parametrize(
    "spec", ["", "xy", "xyzx", "xxy", "xyy", "abc", "xyw", "txyz", "sxy", "xYz", "sXYZ?", "r"]
)
def test_parse_seq_rejects(spec):
    with pytest.raises(XformtreeError):
        parse_seq(spec)


@pytest.mark.parametrize("axes", TF_AXES)
def test_parse_seq_all_tf_spellings(axes):
    got = parse_seq(axes)
    assert got == EulerSeq(axes[1:], axes[0] == "s"), f"axes={axes}"
    assert got.tf == axes


# --- forward: angles -> quaternion / matrix ------------------------------------------------


@pytest.mark.parametrize(("seq", "ext"), CASES, ids=CASE_IDS)
def test_quat_from_euler_random_vs_scipy(seq, ext):
    msg = f"seq={seq} extrinsic={ext}"
    angles = random_angles(seq, ext)
    expected = wxyz(Rotation.from_euler(scipy_seq(seq, ext), angles).as_quat())
    for spelling, override in [
        (scipy_seq(seq, ext), None),
        (tf_seq(seq, ext), None),
        (seq, ext),
        (seq.upper(), ext),
    ]:
        q = quat_from_euler(angles, spelling, extrinsic=override)
        assert q.shape == (len(angles), 4), msg
        assert_quat_equiv(q, expected, 1e-12, f"{msg} spelling={spelling} override={override}")
        assert np.all(is_canonical(q)), f"{msg}: output not canonical"
    # degrees
    qd = quat_from_euler(np.degrees(angles), scipy_seq(seq, ext), degrees=True)
    assert_quat_equiv(qd, expected, 1e-12, f"{msg} degrees")
    # one value in, one value out
    q1 = quat_from_euler(angles[3], scipy_seq(seq, ext))
    assert q1.shape == (4,), msg
    assert_quat_equiv(q1, expected[3], 1e-12, f"{msg} single")


@pytest.mark.parametrize(("seq", "ext"), CASES, ids=CASE_IDS)
def test_quaternion_orders_via_swap_helpers(seq, ext):
    msg = f"seq={seq} extrinsic={ext}"
    angles = random_angles(seq, ext, 50)
    r = Rotation.from_euler(scipy_seq(seq, ext), angles)
    q = quat_from_euler(angles, scipy_seq(seq, ext))
    assert_quat_equiv(quat_xyzw_from_wxyz(q), r.as_quat(), 1e-12, f"{msg} wxyz->xyzw")
    assert_quat_equiv(quat_wxyz_from_xyzw(r.as_quat()), q, 1e-12, f"{msg} xyzw->wxyz")
    assert_quat_equiv(q, r.as_quat(scalar_first=True), 1e-12, f"{msg} scalar_first")


@pytest.mark.parametrize(("seq", "ext"), CASES, ids=CASE_IDS)
def test_matrix_from_euler_random_vs_scipy(seq, ext):
    msg = f"seq={seq} extrinsic={ext}"
    angles = random_angles(seq, ext)
    expected = Rotation.from_euler(scipy_seq(seq, ext), angles).as_matrix()
    m = matrix_from_euler(angles, scipy_seq(seq, ext))
    assert m.shape == (len(angles), 3, 3), msg
    np.testing.assert_allclose(m, expected, rtol=0, atol=1e-12, err_msg=msg)
    m_tf = matrix_from_euler(angles, tf_seq(seq, ext))
    np.testing.assert_allclose(m_tf, expected, rtol=0, atol=1e-12, err_msg=f"{msg} tf spelling")
    m_deg = matrix_from_euler(np.degrees(angles), seq, extrinsic=ext, degrees=True)
    np.testing.assert_allclose(m_deg, expected, rtol=0, atol=1e-12, err_msg=f"{msg} degrees")


@pytest.mark.parametrize(("seq", "ext"), CASES, ids=CASE_IDS)
def test_forward_edge_angles_vs_scipy(seq, ext):
    """0, ±90°, 90° − 1e-7 rad, ±180°, 360°, over 360°, 1e-9: every combination."""
    msg = f"seq={seq} extrinsic={ext}"
    r = Rotation.from_euler(scipy_seq(seq, ext), EDGE_ANGLES)
    q = quat_from_euler(EDGE_ANGLES, scipy_seq(seq, ext))
    assert_quat_equiv(q, wxyz(r.as_quat()), 1e-12, f"{msg} quat")
    assert np.all(is_canonical(q)), f"{msg}: output not canonical"
    m = matrix_from_euler(EDGE_ANGLES, scipy_seq(seq, ext))
    np.testing.assert_allclose(m, r.as_matrix(), rtol=0, atol=1e-12, err_msg=f"{msg} matrix")
    qd = quat_from_euler(np.degrees(EDGE_ANGLES), scipy_seq(seq, ext), degrees=True)
    assert_quat_equiv(qd, wxyz(r.as_quat()), 1e-12, f"{msg} quat degrees")


def test_forward_hand_values():
    """Hand-computed: 90° about x extrinsic; intrinsic ZYX (30°, 0, 0) is Rz(30°)."""
    s = np.sqrt(0.5)
    np.testing.assert_allclose(quat_from_euler([PI / 2, 0, 0], "xyz"), [s, s, 0, 0], atol=1e-15)
    np.testing.assert_allclose(
        quat_from_euler([90.0, 0, 0], "xyz", degrees=True), [s, s, 0, 0], atol=1e-15
    )
    c, sn = np.cos(PI / 6), np.sin(PI / 6)
    np.testing.assert_allclose(
        matrix_from_euler([PI / 6, 0, 0], "ZYX"),
        [[c, -sn, 0], [sn, c, 0], [0, 0, 1]],
        atol=1e-15,
    )
    # extrinsic xyz (a, b, c) = Rz(c) Ry(b) Rx(a) = intrinsic ZYX (c, b, a)
    a = np.array([0.1, 0.2, 0.3])
    np.testing.assert_allclose(
        matrix_from_euler(a, "xyz"), matrix_from_euler(a[::-1], "ZYX"), atol=1e-15
    )
    # the same seq string with extrinsic= overriding its case
    np.testing.assert_allclose(
        matrix_from_euler(a, "XYZ", extrinsic=True), matrix_from_euler(a, "xyz"), atol=1e-15
    )


def test_forward_broadcasting():
    angles = np.random.default_rng(3).uniform(-PI, PI, size=(2, 5, 3))
    expected = Rotation.from_euler("ZXZ", angles.reshape(-1, 3)).as_matrix().reshape(2, 5, 3, 3)
    m = matrix_from_euler(angles, "ZXZ")
    assert m.shape == (2, 5, 3, 3)
    np.testing.assert_allclose(m, expected, atol=1e-12)
    assert quat_from_euler(angles, "ZXZ").shape == (2, 5, 4)


# --- inverse: quaternion / matrix -> angles -------------------------------------------------


@pytest.mark.parametrize(("seq", "ext"), CASES, ids=CASE_IDS)
def test_euler_from_quat_random_vs_scipy(seq, ext):
    msg = f"seq={seq} extrinsic={ext}"
    r = Rotation.random(500, rng=np.random.default_rng([SEQS.index(seq), int(ext), 1]))
    expected = r.as_euler(scipy_seq(seq, ext))
    q = wxyz(r.as_quat())
    angles = euler_from_quat(q, scipy_seq(seq, ext))
    assert angles.shape == (500, 3), msg
    assert_angles_equal(angles, expected, 1e-9, msg)
    check_ranges(angles, seq, msg)
    # antipodal and non-unit quaternions describe the same rotation
    assert_angles_equal(euler_from_quat(-2.5 * q, seq, extrinsic=ext), expected, 1e-9, msg)
    deg = euler_from_quat(q, tf_seq(seq, ext), degrees=True)
    assert_angles_equal(np.radians(deg), expected, 1e-9, f"{msg} degrees")
    angles_g, gimbal = euler_from_quat(q, scipy_seq(seq, ext), return_gimbal=True)
    assert_angles_equal(angles_g, expected, 1e-9, msg)
    assert gimbal.shape == (500,) and gimbal.dtype == bool, msg
    assert not gimbal.any(), f"{msg}: gimbal flagged on random rotations"


@pytest.mark.parametrize(("seq", "ext"), CASES, ids=CASE_IDS)
def test_euler_from_matrix_random_vs_scipy(seq, ext):
    msg = f"seq={seq} extrinsic={ext}"
    r = Rotation.random(500, rng=np.random.default_rng([SEQS.index(seq), int(ext), 2]))
    expected = r.as_euler(scipy_seq(seq, ext))
    m = r.as_matrix()
    angles = euler_from_matrix(m, scipy_seq(seq, ext))
    assert angles.shape == (500, 3), msg
    assert_angles_equal(angles, expected, 1e-9, msg)
    check_ranges(angles, seq, msg)
    deg, gimbal = euler_from_matrix(m, seq, extrinsic=ext, degrees=True, return_gimbal=True)
    assert_angles_equal(np.radians(deg), expected, 1e-9, f"{msg} degrees")
    assert not gimbal.any(), f"{msg}: gimbal flagged on random rotations"


@pytest.mark.parametrize(("seq", "ext"), CASES, ids=CASE_IDS)
@pytest.mark.parametrize("source", ["quat", "matrix"])
def test_euler_edge_angles_reproduce_rotation(seq, ext, source):
    """Every edge combination: the returned triple rebuilds the rotation, in range."""
    msg = f"seq={seq} extrinsic={ext} source={source}"
    r = Rotation.from_euler(scipy_seq(seq, ext), EDGE_ANGLES)
    if source == "quat":
        angles = euler_from_quat(wxyz(r.as_quat()), scipy_seq(seq, ext))
    else:
        angles = euler_from_matrix(r.as_matrix(), scipy_seq(seq, ext))
    assert np.all(np.isfinite(angles)), msg
    check_ranges(angles, seq, msg)
    rebuilt = Rotation.from_euler(scipy_seq(seq, ext), angles).as_matrix()
    err = np.abs(rebuilt - r.as_matrix()).max(axis=(1, 2))
    far = scipy_middle_distance(r, seq, ext) > 1e-6
    bad = np.flatnonzero((err > 1e-6) | (far & (err > 1e-12)))
    assert bad.size == 0, (
        f"{msg}: input angles {EDGE_ANGLES[bad[0]]} -> {angles[bad[0]]}, error {err[bad[0]]:.3g}"
    )


@pytest.mark.parametrize(("seq", "ext"), CASES, ids=CASE_IDS)
@pytest.mark.parametrize("source", ["quat", "matrix"])
@pytest.mark.parametrize("offset", [0.0, NEAR], ids=["exact", "within-1e-7"])
def test_gimbal_lock(seq, ext, source, offset):
    """Third angle 0, flag set, the triple rebuilds the rotation, scipy's angles."""
    msg = f"seq={seq} extrinsic={ext} source={source} offset={offset}"
    input_angles = gimbal_angles(seq, ext, offset)
    r = Rotation.from_euler(scipy_seq(seq, ext), input_angles)
    if source == "quat":
        angles, gimbal = euler_from_quat(wxyz(r.as_quat()), scipy_seq(seq, ext), return_gimbal=True)
    else:
        angles, gimbal = euler_from_matrix(r.as_matrix(), scipy_seq(seq, ext), return_gimbal=True)
    assert gimbal.all(), f"{msg}: gimbal not flagged for rows {np.flatnonzero(~gimbal)}"
    np.testing.assert_array_equal(angles[:, 2], 0.0, err_msg=f"{msg}: third angle")
    check_ranges(angles, seq, msg)
    rebuilt = Rotation.from_euler(scipy_seq(seq, ext), angles).as_matrix()
    tol = 1e-12 if offset == 0 else 1e-6
    np.testing.assert_allclose(rebuilt, r.as_matrix(), rtol=0, atol=tol, err_msg=msg)
    with pytest.warns(UserWarning, match="[Gg]imbal"):
        expected = r.as_euler(scipy_seq(seq, ext))
    assert_angles_equal(angles, expected, 1e-7 if offset == 0 else 1e-6, f"{msg} vs scipy")


@pytest.mark.parametrize(("seq", "ext"), CASES, ids=CASE_IDS)
def test_gimbal_flag_clear_just_outside(seq, ext):
    msg = f"seq={seq} extrinsic={ext}"
    r = Rotation.from_euler(scipy_seq(seq, ext), gimbal_angles(seq, ext, FAR))
    angles, gimbal = euler_from_quat(wxyz(r.as_quat()), scipy_seq(seq, ext), return_gimbal=True)
    assert not gimbal.any(), f"{msg}: flagged at {FAR} rad from the singularity"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        expected = r.as_euler(scipy_seq(seq, ext))
    # away from the singularity by 1e-6 rad, angles are still determined to ~1e-10
    assert_angles_equal(angles, expected, 1e-8, msg)


# --- transforms3d: the 24 axes strings -----------------------------------------------------


@pytest.mark.parametrize("axes", TF_AXES)
def test_vs_transforms3d(axes):
    msg = f"axes={axes}"
    rng = np.random.default_rng(TF_AXES.index(axes))
    angles = rng.uniform(-PI, PI, size=(40, 3))
    t3d_q = np.array([t3d_euler.euler2quat(*a, axes=axes) for a in angles])  # w x y z
    t3d_m = np.array([t3d_euler.euler2mat(*a, axes=axes) for a in angles])
    assert_quat_equiv(quat_from_euler(angles, axes), t3d_q, 1e-12, f"{msg} euler2quat")
    spec = parse_seq(axes)
    assert_quat_equiv(
        quat_from_euler(angles, spec.axes, extrinsic=spec.extrinsic), t3d_q, 1e-12, msg
    )
    np.testing.assert_allclose(
        matrix_from_euler(angles, axes), t3d_m, rtol=0, atol=1e-12, err_msg=f"{msg} euler2mat"
    )
    # mat2euler: same unique triple, except that transforms3d puts the middle angle of the
    # odd-parity proper sequences in [-pi, 0]; (a, b, c) == (a + pi, -b, c + pi) for those.
    back = np.array([t3d_euler.mat2euler(m, axes=axes) for m in t3d_m])
    flip = back[:, 1] < 0 if axes[1] == axes[3] else np.zeros(len(back), bool)
    back[flip] = back[flip] * [1, -1, 1] + [PI, 0, PI]
    ours = euler_from_matrix(t3d_m, axes)
    assert_angles_equal(ours, back, 1e-9, f"{msg} mat2euler")
    assert_angles_equal(euler_from_quat(t3d_q, axes), back, 1e-9, f"{msg} quat2euler")


# --- property: euler -> quat -> euler -> matrix --------------------------------------------

angle = st.floats(-2 * PI, 2 * PI, allow_nan=False)


@given(
    case=st.sampled_from(CASES),
    a=st.tuples(angle, angle, angle),
    spelling=st.sampled_from(["scipy", "tf", "override"]),
)
def test_round_trip_property(case, a, spelling):
    seq, ext = case
    msg = f"seq={seq} extrinsic={ext} angles={a} spelling={spelling}"
    mid = a[1]
    dist = abs(np.sin(mid)) if seq[0] == seq[2] else abs(np.cos(mid))
    assume(dist > 1e-4)
    spec, override = {
        "scipy": (scipy_seq(seq, ext), None),
        "tf": (tf_seq(seq, ext), None),
        "override": (seq.upper(), ext),
    }[spelling]
    original = Rotation.from_euler(scipy_seq(seq, ext), a).as_matrix()
    q = quat_from_euler(np.array(a), spec, extrinsic=override)
    back = euler_from_quat(q, spec, extrinsic=override)
    check_ranges(back, seq, msg)
    m = matrix_from_euler(back, spec, extrinsic=override)
    np.testing.assert_allclose(m, original, rtol=0, atol=1e-10, err_msg=msg)
    m2 = matrix_from_euler(
        euler_from_matrix(original, spec, extrinsic=override), spec, extrinsic=override
    )
    np.testing.assert_allclose(m2, original, rtol=0, atol=1e-10, err_msg=f"{msg} via matrix")


# --- large stacks (evaluated in row blocks inside the library) -----------------------------


@pytest.mark.parametrize(("seq", "ext"), [("zyx", False), ("xzx", True)])
def test_large_stack_vs_scipy(seq, ext):
    msg = f"seq={seq} extrinsic={ext}"
    n = 20_003
    rng = np.random.default_rng(99)
    angles = rng.uniform(-PI, PI, size=(n, 3))
    lock = PI / 2 if seq[0] != seq[2] else 0.0
    angles[[5, 9000, 17000, n - 1], 1] = lock  # gimbal rows in several blocks
    r = Rotation.from_euler(scipy_seq(seq, ext), angles)
    q = quat_from_euler(angles.reshape(1, n, 3), scipy_seq(seq, ext))
    assert q.shape == (1, n, 4), msg
    assert_quat_equiv(q[0], wxyz(r.as_quat()), 1e-12, msg)
    back, gimbal = euler_from_quat(q[0], scipy_seq(seq, ext), return_gimbal=True)
    np.testing.assert_array_equal(np.flatnonzero(gimbal), [5, 9000, 17000, n - 1], err_msg=msg)
    with pytest.warns(UserWarning, match="[Gg]imbal"):
        expected = r.as_euler(scipy_seq(seq, ext))
    assert_angles_equal(back, expected, 1e-9, msg)
    np.testing.assert_allclose(
        matrix_from_euler(back, scipy_seq(seq, ext)), r.as_matrix(), atol=1e-12, err_msg=msg
    )


def test_empty_stack():
    assert quat_from_euler(np.empty((0, 3)), "xyz").shape == (0, 4)
    assert euler_from_quat(np.empty((0, 4)), "XYZ").shape == (0, 3)
    assert matrix_from_euler(np.empty((0, 3)), "zxz").shape == (0, 3, 3)


def test_non_finite_angles_are_errors():
    a = np.zeros((5, 3))
    a[3, 1] = np.nan
    a[4, 0] = np.inf
    for fn in (quat_from_euler, matrix_from_euler):
        with pytest.raises(XformtreeError) as exc:
            fn(a, "xyz")
        assert exc.value.index == 3, fn.__name__


def test_passive_matrix_is_the_transpose_of_scipy_active():
    """Passive (change of basis) = transpose of active; Rz passive = [[c, s], [-s, c]]."""
    rng = np.random.default_rng(77)
    angles = rng.uniform(-180, 180, (50, 3))
    for seq in ("xyz", "ZYX", "zxz"):
        active = Rotation.from_euler(seq, angles, degrees=True).as_matrix()
        passive = matrix_from_euler(angles, seq, degrees=True, passive=True)
        np.testing.assert_allclose(passive, active.swapaxes(-1, -2), atol=1e-14, err_msg=seq)
        back = euler_from_matrix(passive, seq, degrees=True, passive=True)
        np.testing.assert_allclose(
            matrix_from_euler(back, seq, degrees=True), active, atol=1e-12, err_msg=seq
        )
    c, s = np.cos(np.deg2rad(30)), np.sin(np.deg2rad(30))
    np.testing.assert_allclose(
        matrix_from_euler([0, 0, 30], "xyz", degrees=True, passive=True),
        [[c, s, 0], [-s, c, 0], [0, 0, 1]],
        atol=1e-15,
    )
