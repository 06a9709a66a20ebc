"""transform ops: every op kind against hand-written matrices, scipy, transforms3d and USD."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from hand import rx, ry, rz, sc, tr
from xformtree.errors import XformtreeError
from xformtree.transform.ops import (
    ROTATE_ORDERS,
    Op,
    euler_quat_about_xyz,
    ops_matrices,
    ops_matrix,
    trs_matrices,
    trs_ops,
)

# --------------------------------------------------------------------------------------------
# hand-written elemental matrices (column vectors, active, degrees)


def embed(r3: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = r3
    return m


ELEMENTAL = {"x": rx, "y": ry, "z": rz}

# --------------------------------------------------------------------------------------------
# the seed's pivot rotation


@pytest.mark.parametrize(
    ("px", "py", "theta"),
    [(1.0, 0.0, 90.0), (0.0, 2.0, 90.0), (3.0, -1.0, 30.0), (-2.5, 4.0, 135.0), (5.0, 5.0, -60.0)],
)
def test_about_pivot_rotation_by_hand(px: float, py: float, theta: float) -> None:
    # T(p)·Rz(θ)·T(-p) written out: the translation column is p − R·p.
    c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
    expected = np.array(
        [
            [c, -s, 0.0, px - (c * px - s * py)],
            [s, c, 0.0, py - (s * px + c * py)],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    op = Op("about", (px, py, 0.0), ops=(Op("rotate_z", theta),))
    np.testing.assert_allclose(op.matrix(), expected, atol=1e-14)
    # The same through the TRS form with a pivot (quaternion of Rz(θ): cos θ/2, 0, 0, sin θ/2).
    q = [math.cos(math.radians(theta) / 2), 0.0, 0.0, math.sin(math.radians(theta) / 2)]
    m = trs_matrices([[0, 0, 0]], [q], [[1, 1, 1]], [[px, py, 0.0]])[0]
    np.testing.assert_allclose(m, expected, atol=1e-14)
    # The pivot point does not move.
    np.testing.assert_allclose(expected @ [px, py, 0, 1], [px, py, 0, 1], atol=1e-14)


def test_quarter_turn_about_1_1_moves_2_1_to_1_2() -> None:
    op = Op("about", (1, 1, 0), ops=(Op("rotate_z", 90),))
    np.testing.assert_allclose(op.matrix() @ [2, 1, 0, 1], [1, 2, 0, 1], atol=1e-14)


def test_trs_pivot_scale_by_hand() -> None:
    # T(t)·T(p)·S·T(-p) with S = diag(2, 3, 1), p = (1, 1, 0), t = (5, 0, 0):
    # x -> 5 + 1 + 2(x − 1), y -> 1 + 3(y − 1).
    m = trs_matrices([[5, 0, 0]], [[1, 0, 0, 0]], [[2, 3, 1]], [[1, 1, 0]])[0]
    expected = np.array([[2, 0, 0, 4], [0, 3, 0, -2], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(m, expected, atol=1e-15)


# --------------------------------------------------------------------------------------------
# every op kind


def test_translate_scale_shear_matrix_by_hand() -> None:
    np.testing.assert_array_equal(Op("translate", (1, -2, 3)).matrix(), tr(1, -2, 3))
    np.testing.assert_array_equal(Op("scale", (2, 3, -4)).matrix(), sc(2, 3, -4))
    np.testing.assert_array_equal(Op("scale", 2.5).matrix(), sc(2.5, 2.5, 2.5))
    # shear {xy: k, xz: m}: identity with M[x][y] = k, M[x][z] = m, so x += k·y + m·z.
    sh = Op("shear", {"xy": 0.5, "xz": -2.0, "zy": 3.0}).matrix()
    expected = np.array([[1, 0.5, -2.0, 0], [0, 1, 0, 0], [0, 3.0, 1, 0], [0, 0, 0, 1.0]])
    np.testing.assert_array_equal(sh, expected)
    np.testing.assert_allclose(sh @ [1, 2, 3, 1], [1 + 1 - 6, 2, 3 + 6, 1])
    for key, (i, j) in {"xy": (0, 1), "xz": (0, 2), "yx": (1, 0), "yz": (1, 2)}.items():
        m = Op("shear", {key: 7.0}).matrix()
        e = np.eye(4)
        e[i, j] = 7.0
        np.testing.assert_array_equal(m, e, err_msg=key)
    rows = [[1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 12, 12], [0, 0, 0, 1]]
    np.testing.assert_array_equal(Op("matrix", rows).matrix(), np.array(rows, dtype=float))


def test_single_axis_rotations_by_hand() -> None:
    # 90° written out: Rx maps y -> z, Ry maps z -> x, Rz maps x -> y.
    np.testing.assert_allclose(
        Op("rotate_x", 90).matrix()[:3, :3], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-15
    )
    np.testing.assert_allclose(
        Op("rotate_y", 90).matrix()[:3, :3], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15
    )
    np.testing.assert_allclose(
        Op("rotate_z", 90).matrix()[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15
    )
    for axis, fn in ELEMENTAL.items():
        np.testing.assert_allclose(Op(f"rotate_{axis}", -37.5).matrix(), fn(-37.5), atol=1e-15)


@pytest.mark.parametrize("order", ROTATE_ORDERS)
def test_rotate_three_axes_name_says_which_applies_first(order: str) -> None:
    x, y, z = 10.0, -25.0, 70.0
    angle = {"x": x, "y": y, "z": z}
    a, b, c = order
    # The first letter acts on the point first, so it is the right-most factor.
    expected = ELEMENTAL[c](angle[c]) @ ELEMENTAL[b](angle[b]) @ ELEMENTAL[a](angle[a])
    np.testing.assert_allclose(Op(f"rotate_{order}", (x, y, z)).matrix(), expected, atol=1e-14)
    # scipy: extrinsic sequence `order` with the angles in that sequence's order.
    sp = Rotation.from_euler(order, [angle[a], angle[b], angle[c]], degrees=True).as_matrix()
    np.testing.assert_allclose(Op(f"rotate_{order}", (x, y, z)).matrix()[:3, :3], sp, atol=1e-14)


def test_rotate_xyz_and_zyx_as_the_spec_writes_them() -> None:
    v = (30.0, 45.0, 60.0)
    np.testing.assert_allclose(
        Op("rotate_xyz", v).matrix(), rz(60) @ ry(45) @ rx(30), atol=1e-14
    )  # USD rotateXYZ
    np.testing.assert_allclose(Op("rotate_zyx", v).matrix(), rx(30) @ ry(45) @ rz(60), atol=1e-14)


def test_rotate_ops_match_usd() -> None:
    from pxr import Gf, Usd, UsdGeom

    stage = Usd.Stage.CreateInMemory()
    v = (12.0, -48.0, 133.0)
    for order in ROTATE_ORDERS:
        xf = UsdGeom.Xform.Define(stage, f"/r_{order}")
        add = getattr(xf, f"AddRotate{order.upper()}Op")
        add(precision=UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*v))
        usd = np.array(xf.GetLocalTransformation()).T  # GfMatrix4d is the transpose
        np.testing.assert_allclose(
            Op(f"rotate_{order}", v).matrix(), usd, atol=1e-12, err_msg=order
        )
        q = euler_quat_about_xyz(np.array([v]), order)
        r = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()[0]
        np.testing.assert_allclose(r, usd[:3, :3], atol=1e-12, err_msg=order)
    for axis in "xyz":
        xf = UsdGeom.Xform.Define(stage, f"/single_{axis}")
        add = getattr(xf, f"AddRotate{axis.upper()}Op")
        add(precision=UsdGeom.XformOp.PrecisionDouble).Set(-71.0)
        usd = np.array(xf.GetLocalTransformation()).T
        np.testing.assert_allclose(Op(f"rotate_{axis}", -71.0).matrix(), usd, atol=1e-12)


SCIPY_SEQS = ["xyz", "zyx", "xzx", "zyz", "XYZ", "ZYX", "ZXZ", "YXY", "yzx", "XZY"]


@pytest.mark.parametrize("seq", SCIPY_SEQS)
def test_euler_op_matches_scipy(seq: str) -> None:
    angles = (30.0, 45.0, 60.0)
    expected = Rotation.from_euler(seq, angles, degrees=True).as_matrix()
    m = Op("euler", {"angles": angles, "seq": seq}).matrix()
    np.testing.assert_allclose(m[:3, :3], expected, atol=1e-14, err_msg=seq)
    np.testing.assert_array_equal(m[3], [0, 0, 0, 1])
    np.testing.assert_array_equal(m[:3, 3], 0)


@pytest.mark.parametrize("axes", ["sxyz", "szxz", "rzyx", "rxyz", "syzy", "rzxz"])
def test_euler_op_transformations_spellings_match_transforms3d(axes: str) -> None:
    from transforms3d.euler import euler2mat

    angles = (20.0, -35.0, 110.0)
    expected = euler2mat(*np.radians(angles), axes=axes)
    m = Op("euler", {"angles": angles, "seq": axes}).matrix()
    np.testing.assert_allclose(m[:3, :3], expected, atol=1e-14, err_msg=axes)


def test_orient_and_axis_angle_match_scipy() -> None:
    q = np.array([0.3, -0.5, 0.2, 0.7])  # w x y z, not normalized on purpose
    expected = Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix()  # scipy: x y z w, normalizes
    np.testing.assert_allclose(Op("orient", tuple(q)).matrix()[:3, :3], expected, atol=1e-14)
    axis = np.array([1.0, 2.0, -2.0])
    expected = Rotation.from_rotvec(axis / 3.0 * 75.0, degrees=True).as_matrix()
    m = Op("axis_angle", {"axis": tuple(axis), "angle": 75.0}).matrix()
    np.testing.assert_allclose(m[:3, :3], expected, atol=1e-14)


def test_about_nests_and_composes_in_written_order() -> None:
    # ops = [translate, about p: [rotate_y 90, scale 2]]: T·(T(p)·Ry·S·T(-p)) by hand.
    p = (1.0, 0.0, 0.0)
    ops = [
        Op("translate", (0, 5, 0)),
        Op("about", p, ops=(Op("rotate_y", 90), Op("scale", (2, 2, 2)))),
    ]
    expected = tr(0, 5, 0) @ tr(*p) @ ry(90) @ sc(2, 2, 2) @ tr(-1, 0, 0)
    np.testing.assert_allclose(ops_matrix(ops), expected, atol=1e-14)
    # The point (2, 0, 0): 1 from the pivot along x, scaled to 2, turned to −z, then + p + t.
    np.testing.assert_allclose(ops_matrix(ops) @ [2, 0, 0, 1], [1, 5, -2, 1], atol=1e-14)
    # Deep nesting goes through an explicit stack (no recursion limit).
    op = Op("rotate_z", 0.01)
    for _ in range(3000):
        op = Op("about", (0, 0, 0), ops=(op,))
    np.testing.assert_allclose(op.matrix(), rz(0.01), atol=1e-14)
    assert np.array_equal(ops_matrix([]), np.eye(4))


INVERTIBLE = [
    Op("translate", (1, 2, 3)),
    Op("scale", (2, -4, 0.5)),
    Op("rotate_x", 33),
    Op("rotate_zxy", (10, 20, 30)),
    Op("euler", {"angles": (1, 2, 3), "seq": "ZXZ"}),
    Op("orient", (0.5, 0.5, -0.5, 0.5)),
    Op("axis_angle", {"axis": (0, 1, 1), "angle": 200}),
    Op("shear", {"yz": 0.3}),
    Op("matrix", [[2, 0, 1, 4], [0, 1, 0, 0], [1, 0, 3, 1], [0, 0, 0, 1]]),
    Op("about", (1, 2, 0), ops=(Op("rotate_z", 45), Op("scale", 3))),
]


@pytest.mark.parametrize("op", INVERTIBLE, ids=lambda op: op.kind)
def test_invert_gives_the_inverse(op: Op) -> None:
    inv = Op(op.kind, op.value, invert=True, ops=op.ops)
    np.testing.assert_allclose(inv.matrix() @ op.matrix(), np.eye(4), atol=1e-13)
    assert inv.label().startswith("invert(")


def test_invert_by_hand() -> None:
    np.testing.assert_array_equal(Op("translate", (1, 2, 3), invert=True).matrix(), tr(-1, -2, -3))
    np.testing.assert_allclose(Op("rotate_y", 30, invert=True).matrix(), ry(-30), atol=1e-15)
    np.testing.assert_allclose(Op("scale", (2, 4, 8), invert=True).matrix(), sc(0.5, 0.25, 0.125))


def test_mirror_scale_has_det_minus_one() -> None:
    m = Op("scale", (-1, 1, 1)).matrix()
    assert np.linalg.det(m[:3, :3]) == pytest.approx(-1.0)
    np.testing.assert_array_equal(m @ [3, 4, 5, 1], [-3, 4, 5, 1])
    t = trs_matrices([[1, 0, 0]], [[1, 0, 0, 0]], [[-1, 1, 1]], None)[0]
    assert np.linalg.det(t[:3, :3]) == pytest.approx(-1.0)
    np.testing.assert_array_equal(t @ [3, 4, 5, 1], [-2, 4, 5, 1])


# --------------------------------------------------------------------------------------------
# TRS form == the equivalent op list


finite = st.floats(-50, 50, allow_nan=False)
nonzero_scale = st.floats(0.1, 5) | st.floats(-5, -0.1)


@given(
    t=st.tuples(finite, finite, finite),
    q=st.tuples(finite, finite, finite, finite).filter(lambda q: sum(x * x for x in q) > 1e-2),
    s=st.tuples(nonzero_scale, nonzero_scale, nonzero_scale),
    p=st.tuples(finite, finite, finite),
)
def test_trs_equals_equivalent_ops(t, q, s, p) -> None:  # type: ignore[no-untyped-def]
    m = trs_matrices([t], [q], [s], [p])[0]
    # Written out as ops: translate t, translate p, orient q, scale s, translate −p.
    written = [
        Op("translate", t),
        Op("translate", p),
        Op("orient", q),
        Op("scale", s),
        Op("translate", tuple(-x for x in p)),
    ]
    scale = max(1.0, np.abs(m).max())
    np.testing.assert_allclose(m, ops_matrix(written), atol=1e-12 * scale)
    np.testing.assert_allclose(m, ops_matrix(trs_ops(t, Op("orient", q), s, p)), atol=1e-12 * scale)
    # And against scipy for the rotation part: R·S·v for a test vector.
    r = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    np.testing.assert_allclose(m[:3, :3], r * np.array(s), atol=1e-12 * scale)


def test_trs_matrices_vectorized_and_broadcast() -> None:
    rng = np.random.default_rng(3)
    n = 50
    t, s, p = rng.normal(size=(3, n, 3))
    q = rng.normal(size=(n, 4))
    m = trs_matrices(t, q, s, p)
    for i in range(n):
        written = [
            Op("translate", tuple(t[i])),
            Op("about", tuple(p[i]), ops=(Op("orient", tuple(q[i])), Op("scale", tuple(s[i])))),
        ]
        np.testing.assert_allclose(m[i], ops_matrix(written), atol=1e-12)
    one = trs_matrices(t, None, 2.0, None)
    np.testing.assert_allclose(one[:, :3, :3], np.broadcast_to(2 * np.eye(3), (n, 3, 3)))
    np.testing.assert_allclose(one[:, :3, 3], t)


def test_trs_ops_leaves_out_missing_parts() -> None:
    assert trs_ops(None, None, None, None) == []
    ops = trs_ops((1, 2, 3), None, (2, 2, 2), None)
    assert [o.kind for o in ops] == ["translate", "scale"]
    ops = trs_ops(None, Op("rotate_x", 5), None, (0, 1, 0))
    assert [o.kind for o in ops] == ["about"] and ops[0].ops[0].kind == "rotate_x"


def test_ops_matrices_batched_equals_one_by_one() -> None:
    lists = [
        [],
        [INVERTIBLE[0], INVERTIBLE[3]],
        [INVERTIBLE[9], Op("rotate_y", 12, invert=True), INVERTIBLE[1]],
        [Op("euler", {"angles": (1, 2, 3), "seq": "xyz"}), INVERTIBLE[4], INVERTIBLE[7]],
        [INVERTIBLE[8]],
        [Op("translate", (0, 0, 1)), Op("rotate_x", 90)],
    ]
    got = ops_matrices(lists)
    for i, ops in enumerate(lists):
        np.testing.assert_allclose(got[i], ops_matrix(ops), atol=1e-14, err_msg=str(i))
    # last one by hand: T(0, 0, 1)·Rx(90)
    np.testing.assert_allclose(got[5], tr(0, 0, 1) @ rx(90), atol=1e-15)
    assert ops_matrices([]).shape == (0, 4, 4)


# --------------------------------------------------------------------------------------------
# labels and errors


def test_labels() -> None:
    assert Op("rotate_y", 30).label() == "rotate_y 30°"
    assert Op("about", (1, 0, 0)).label() == "about (1, 0, 0)"
    assert Op("translate", (1.5, -0.0, 2)).label() == "translate (1.5, 0, 2)"
    assert Op("scale", (2, 2, 2)).label() == "scale 2"
    assert Op("rotate_xyz", (10, 20, 30)).label() == "rotate_xyz (10°, 20°, 30°)"
    assert Op("euler", {"angles": (30, 45, 60), "seq": "ZXZ"}).label() == (
        "euler ZXZ (30°, 45°, 60°)"
    )
    assert Op("axis_angle", {"axis": (0, 0, 1), "angle": 90}).label() == (
        "axis_angle 90° about (0, 0, 1)"
    )
    assert Op("shear", {"xy": 0.5}).label() == "shear xy=0.5"
    assert Op("scale", 0.5, invert=True).label() == "invert(scale 0.5)"
    assert Op("matrix", np.eye(4)).label().startswith("matrix [1 0 0 0; 0 1 0 0;")


def test_errors_are_located_at_the_op() -> None:
    src = ("scene.yaml", 7, 9)
    with pytest.raises(XformtreeError) as e:
        Op("scale", (0, 1, 1), invert=True, source=src).matrix()
    assert (e.value.file, e.value.line, e.value.col) == src
    assert "singular" in str(e.value) and str(e.value).startswith("scene.yaml:7:9:")
    with pytest.raises(XformtreeError, match="not affine"):
        Op("matrix", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]).matrix()
    with pytest.raises(XformtreeError, match="unknown shear key 'xx'"):
        Op("shear", {"xx": 1.0}).matrix()
    with pytest.raises(XformtreeError, match="unknown op kind"):
        Op("spin", 3).matrix()
    with pytest.raises(XformtreeError, match="unknown Euler sequence"):
        Op("euler", {"angles": (1, 2, 3), "seq": "xxy"}).matrix()
    with pytest.raises(XformtreeError, match="zero"):
        Op("orient", (0, 0, 0, 0), source=src).matrix()
    with pytest.raises(XformtreeError, match="expected 3 numbers"):
        Op("translate", (1, 2)).matrix()
    with pytest.raises(XformtreeError, match="not finite"):
        Op("rotate_x", float("nan")).matrix()
    with pytest.raises(XformtreeError, match="unknown rotate order"):
        euler_quat_about_xyz([1, 2, 3], "xyx")


def test_batched_ops_mixed_values_and_the_bad_one_is_named() -> None:
    got = ops_matrices([[Op("scale", 2)], [Op("scale", (1, 2, 3))], [Op("scale", -1.0)]])
    np.testing.assert_array_equal(got, np.stack([sc(2, 2, 2), sc(1, 2, 3), sc(-1, -1, -1)]))
    good = Op("euler", {"angles": (1, 2, 3), "seq": "xyz"}, source=("s.yaml", 2, 5))
    bad = Op("euler", {"angles": (1, 2), "seq": "xyz"}, source=("s.yaml", 9, 7))
    with pytest.raises(XformtreeError, match=r"expected 3 angles") as e:
        ops_matrices([[good], [bad]])
    assert (e.value.line, e.value.col) == (9, 7)
    zero_axis = Op("axis_angle", {"axis": (0, 0, 0), "angle": 5}, source=("s.yaml", 4, 1))
    ok_axis = Op("axis_angle", {"axis": (0, 0, 1), "angle": 5}, source=("s.yaml", 3, 1))
    with pytest.raises(XformtreeError, match="zero length") as e:
        ops_matrices([[ok_axis], [zero_axis]])
    assert e.value.line == 4
