"""Transform operations: the ordered ``ops`` of a frame, and the TRS form.

Conventions: column vectors, matrices (4, 4) with the translation in ``M[:3, 3]``,
quaternions w x y z. Op values are in the units YAML authors them in: **degrees** for every
angle, plain numbers otherwise.

- An op list is written like a matrix product: ``M = ops[0]·ops[1]·…·ops[n-1]``, so the last
  op acts on the point first (USD's xformOpOrder).
- ``rotate_x``/``rotate_y``/``rotate_z``: active rotation by the angle about that axis.
- ``rotate_xyz`` … ``rotate_zyx``: the value is the angles about X, Y, Z (always in that
  order); the name says which rotation applies first, as USD's rotateXYZ…:
  ``rotate_xyz: [x, y, z] = Rz(z)·Ry(y)·Rx(x)``, ``rotate_zyx: [x, y, z] = Rx(x)·Ry(y)·Rz(z)``.
- ``euler``: ``{"angles": (a1, a2, a3), "seq": s}`` with the angles in sequence order and any
  spelling :func:`xformtree.rotation.euler.parse_seq` accepts (``xyz`` extrinsic, ``ZXZ`` intrinsic,
  ``sxyz``, ``rzyx``), as scipy.
- ``orient``: a quaternion (w, x, y, z); ``axis_angle``: ``{"axis": (3,), "angle": deg}``.
- ``shear``: ``{"xy": k, …}``: identity with ``M[x][y] = k`` (x += k·y), keys xy xz yx yz zx zy.
- ``matrix``: 4x4 rows in the column-vector convention (affine: last row 0 0 0 1).
- ``about``: ``T(p)·(ops[0]·…·ops[n-1])·T(-p)``: the nested ops applied about the point p.
- ``invert=True`` on any op replaces its matrix by the inverse.

TRS form (USD XformCommonAPI order): ``M = T(translate)·T(pivot)·R·S·T(-pivot)``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from ..rotation.axis_angle import quat_from_axis_angle
from ..rotation.euler import parse_seq, quat_from_euler
from ..rotation.matrix import matrix_from_quat
from . import affine

__all__ = [
    "KINDS",
    "ROTATE_ORDERS",
    "SHEAR_KEYS",
    "Op",
    "ops_matrix",
    "ops_matrices",
    "euler_quat_about_xyz",
    "trs_matrices",
    "trs_ops",
    "value_matrices",
]

Array = NDArray[np.float64]

ROTATE_ORDERS: tuple[str, ...] = ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx")
SHEAR_KEYS: tuple[str, ...] = ("xy", "xz", "yx", "yz", "zx", "zy")
KINDS: tuple[str, ...] = (
    "translate",
    "scale",
    "rotate_x",
    "rotate_y",
    "rotate_z",
    *(f"rotate_{o}" for o in ROTATE_ORDERS),
    "euler",
    "orient",
    "axis_angle",
    "shear",
    "matrix",
    "about",
)
_KIND_SET = frozenset(KINDS)
_AXIS = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True, slots=True)  # a million-frame scene holds millions of them
class Op:
    """One transform operation (see the module docstring for every kind and its value).

    ``value`` holds the numbers as authored (angles in degrees); ``ops`` the nested ops of an
    ``about`` op; ``source`` the (file, line, col) it was authored at, used in errors.

    The interface every reader's ops share (a reader may subclass Op to say more):
    ``label()``, ``matrix()``, ``contributes`` (False: the op is listed but adds nothing to
    the local matrix) and ``resets`` (True: the op drops the parent's transform, the frame's
    world matrix is its local, as USD's ``!resetXformStack!``).
    """

    kind: str
    value: Any
    invert: bool = False
    ops: tuple[Op, ...] = ()
    source: tuple[str, int, int] | None = None

    def matrix(self) -> Array:
        """The op's 4x4 matrix (a new array), inverted if ``invert``."""
        if self.kind == "about":
            return ops_matrix((self,))
        return _leaf_matrices(self.kind, [self])[0]

    def label(self) -> str:
        """One line for people: ``rotate_y 30°``, ``about (1, 0, 0)``, ``invert(scale 2)``."""
        text = _label(self)
        return f"invert({text})" if self.invert else text

    @property
    def contributes(self) -> bool:
        """Whether the op is part of the local matrix (always, for a plain op)."""
        return True

    @property
    def resets(self) -> bool:
        """Whether the op drops the parent's transform (never, for a plain op)."""
        return False


# --------------------------------------------------------------------------------------------
# labels


def _num(x: Any) -> str:
    """A number in at most 6 significant digits, no trailing zeros, no ``-0``."""
    f = float(x)
    s = f"{f:.6g}"
    return "0" if s in ("-0", "0") else s


def _tuple(v: Any, unit: str = "") -> str:
    return "(" + ", ".join(_num(x) + unit for x in np.asarray(v, dtype=float).ravel()) + ")"


def _label(op: Op) -> str:
    k, v = op.kind, op.value
    try:
        if k in ("translate", "about"):
            return f"{k} {_tuple(v)}"
        if k == "scale":
            arr = np.asarray(v, dtype=float).ravel()
            if arr.size == 1 or (arr.size == 3 and arr[0] == arr[1] == arr[2]):
                return f"scale {_num(arr[0])}"
            return f"scale {_tuple(arr)}"
        if k in ("rotate_x", "rotate_y", "rotate_z"):
            return f"{k} {_num(v)}°"
        if k.startswith("rotate_"):
            return f"{k} {_tuple(v, '°')}"
        if k == "euler":
            return f"euler {v['seq']} {_tuple(v['angles'], '°')}"
        if k == "orient":
            return f"orient (w x y z) {_tuple(v)}"
        if k == "axis_angle":
            return f"axis_angle {_num(v['angle'])}° about {_tuple(v['axis'])}"
        if k == "shear":
            return "shear " + " ".join(f"{key}={_num(val)}" for key, val in v.items())
        if k == "matrix":
            rows = np.asarray(v, dtype=float).reshape(4, 4)
            return "matrix [" + "; ".join(" ".join(_num(x) for x in r) for r in rows) + "]"
    except (TypeError, ValueError, KeyError, AttributeError, IndexError):
        pass
    return f"{k} {v!r}"


# --------------------------------------------------------------------------------------------
# matrices


def _located(err: XformtreeError, op: Op, what: str | None = None) -> XformtreeError:
    """``err`` with the op's authored location (if it has one and err has none)."""
    message = err.message if what is None else f"{what}: {err.message}"
    if op.source is None or err.file is not None:
        return XformtreeError(message, file=err.file, line=err.line, col=err.col, prim=err.prim)
    file, line, col = op.source
    return XformtreeError(message, file=file, line=line, col=col)


def _shape_is(v: Any, shape: tuple[int, ...]) -> bool:
    try:
        return np.asarray(v, dtype=np.float64).shape == shape
    except (TypeError, ValueError):
        return False


def _numbers(ops: Sequence[Op], shape: tuple[int, ...], what: str) -> Array:
    """The ops' values as one float64 array (len(ops), *shape), or an error at the first
    op whose value has another shape."""
    try:
        arr = np.array([op.value for op in ops], dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (len(ops), *shape):
        bad = next((op for op in ops if not _shape_is(op.value, shape)), ops[0])
        raise _located(XformtreeError(f"expected {what}, got {bad.value!r}"), bad, bad.kind)
    return arr


def _field(ops: Sequence[Op], key: str, kind: str) -> list[Any]:
    out = []
    for op in ops:
        if not isinstance(op.value, Mapping) or key not in op.value:
            raise _located(
                XformtreeError(f"expected a mapping with `{key}`, got {op.value!r}"), op, kind
            )
        out.append(op.value[key])
    return out


def _subvalues(ops: Sequence[Op], key: str) -> list[Op]:
    """The ops with ``value`` replaced by ``value[key]`` (kind and source kept), for
    :func:`_numbers` to check; the mapping itself was checked by :func:`_field`."""
    _field(ops, key, ops[0].kind if ops else "")
    return [Op(op.kind, op.value[key], source=op.source) for op in ops]


def _rotation_4x4(q: Array) -> Array:
    out = np.zeros((len(q), 4, 4))
    out[:, :3, :3] = matrix_from_quat(q)
    out[:, 3, 3] = 1.0
    return out


def value_matrices(kind: str, values: Array) -> Array:
    """(n, 4, 4) matrices of n ops of one numeric kind from their values, not inverted:
    ``translate`` and ``scale`` (n, 3) (a scale also (n, 1): uniform), ``rotate_x|y|z``
    (n,) degrees, ``rotate_xyz`` … ``rotate_zyx`` (n, 3) degrees about X, Y, Z."""
    if kind == "translate":
        return affine.translate(values)
    if kind == "scale":
        return affine.scale(values)
    if kind in ("rotate_x", "rotate_y", "rotate_z"):
        return getattr(affine, kind)(values, degrees=True)  # type: ignore[no-any-return]
    return _rotation_4x4(euler_quat_about_xyz(values, kind[7:]))


def _forward_matrices(kind: str, ops: Sequence[Op]) -> Array:
    """(n, 4, 4) matrices of n leaf ops of one kind, not inverted."""
    if kind == "translate":
        return value_matrices(kind, _numbers(ops, (3,), "3 numbers"))
    if kind == "scale":
        if all(np.ndim(op.value) == 0 for op in ops):
            return value_matrices(kind, _numbers(ops, (), "one number or 3 numbers")[:, None])
        uniform = [
            op if np.ndim(op.value) else Op(kind, (op.value,) * 3, source=op.source) for op in ops
        ]
        return value_matrices(kind, _numbers(uniform, (3,), "one number or 3 numbers"))
    if kind in ("rotate_x", "rotate_y", "rotate_z"):
        return value_matrices(kind, _numbers(ops, (), "one angle in degrees"))
    if kind.startswith("rotate_"):
        angles = _numbers(ops, (3,), "3 angles in degrees (about X, Y, Z)")
        return value_matrices(kind, angles)
    if kind == "euler":
        seqs = [parse_seq(s) for s in _field(ops, "seq", kind)]
        angles = _numbers(_subvalues(ops, "angles"), (3,), "3 angles in degrees")
        q = np.empty((len(ops), 4))
        for seq in set(seqs):
            sel = np.array([s == seq for s in seqs])
            q[sel] = quat_from_euler(angles[sel], seq, degrees=True)
        return _rotation_4x4(q)
    if kind == "orient":
        return _rotation_4x4(_numbers(ops, (4,), "a quaternion (w, x, y, z)"))
    if kind == "axis_angle":
        axis = _numbers(_subvalues(ops, "axis"), (3,), "an axis of 3 numbers")
        angle = _numbers(_subvalues(ops, "angle"), (), "one angle in degrees")
        return _rotation_4x4(quat_from_axis_angle(axis, angle, degrees=True))
    if kind == "shear":
        coeffs = np.zeros((len(ops), 6))
        for i, op in enumerate(ops):
            if not isinstance(op.value, Mapping):
                raise _located(XformtreeError(f"expected a mapping, got {op.value!r}"), op, kind)
            for key, val in op.value.items():
                if key not in SHEAR_KEYS:
                    raise _located(
                        XformtreeError(
                            f"unknown shear key {key!r}: expected {', '.join(SHEAR_KEYS)}"
                        ),
                        op,
                        kind,
                    )
                coeffs[i, SHEAR_KEYS.index(key)] = float(val)
        return affine.shear(*coeffs.T)
    if kind == "matrix":
        m = _numbers(ops, (4, 4), "a 4x4 matrix (4 rows of 4 numbers)")
        return affine.check_affine(m, "matrix op")
    raise XformtreeError(f"unknown op kind {kind!r}: expected one of {', '.join(KINDS)}")


def _leaf_matrices(kind: str, ops: Sequence[Op]) -> Array:
    """(n, 4, 4) matrices of n leaf ops of one kind, each inverted if its ``invert``."""
    try:
        m = _forward_matrices(kind, ops)
    except XformtreeError as e:
        bad = ops[e.index] if e.index is not None and e.index < len(ops) else ops[0]
        raise _located(e, bad, f"{kind} op") from e
    inv = np.fromiter((op.invert for op in ops), dtype=bool, count=len(ops))
    if inv.any():
        _invert_where(m, inv, ops)
    return m


def _invert_where(m: Array, inv: NDArray[np.bool_], ops: Sequence[Op]) -> None:
    idx = np.flatnonzero(inv)
    try:
        m[idx] = affine.invert(m[idx])
    except XformtreeError as e:
        bad = ops[int(idx[e.index or 0])]
        raise _located(e, bad, f"invert: {_label(bad)}") from e


def ops_matrix(ops: Sequence[Op]) -> Array:
    """``ops[0]·ops[1]·…·ops[n-1]`` as one (4, 4) matrix; ``[]`` is the identity.

    Nested ``about`` ops are expanded with an explicit stack (no recursion).
    """
    # Each stack entry: [ops, next index, running product, the `about` op or None].
    stack: list[list[Any]] = [[ops, 0, np.eye(4), None]]
    while True:
        entry = stack[-1]
        seq, i, acc, about = entry
        if i == len(seq):
            stack.pop()
            if about is None:
                return acc  # type: ignore[no-any-return]
            p = np.asarray(about.value, dtype=np.float64)
            try:
                m = affine.pivot(acc, p)
            except XformtreeError as e:
                raise _located(e, about, "about op") from e
            if about.invert:
                try:
                    m = affine.invert(m)
                except XformtreeError as e:
                    raise _located(e, about, f"invert: {_label(about)}") from e
            stack[-1][2] = stack[-1][2] @ m
            continue
        entry[1] = i + 1
        op = seq[i]
        if op.kind == "about":
            stack.append([op.ops, 0, np.eye(4), op])
        else:
            entry[2] = acc @ _leaf_matrices(op.kind, [op])[0]


def ops_matrices(op_lists: Sequence[Sequence[Op]]) -> Array:
    """(N, 4, 4): ``ops_matrix`` of each of N op lists, batched.

    Ops of one kind at one position are evaluated in one vectorized call across all lists,
    and the products taken one position at a time over all lists (a Python loop per op
    position and kind, not per frame). ``about`` ops are evaluated one by one.
    """
    n = len(op_lists)
    out = np.empty((n, 4, 4))
    out[:] = np.eye(4)
    if n == 0:
        return out
    lengths = np.fromiter((len(ops) for ops in op_lists), dtype=np.int64, count=n)
    for k in range(int(lengths.max(initial=0))):
        rows = np.flatnonzero(lengths > k)
        by_kind: dict[str, list[int]] = {}
        for r in rows.tolist():
            by_kind.setdefault(op_lists[r][k].kind, []).append(r)
        step = np.empty((len(rows), 4, 4))
        slot = np.empty(n, dtype=np.int64)
        slot[rows] = np.arange(len(rows))
        for kind, members in by_kind.items():
            ops = [op_lists[r][k] for r in members]
            if kind == "about":
                step[slot[members]] = np.stack([ops_matrix((op,)) for op in ops])
            else:
                step[slot[members]] = _leaf_matrices(kind, ops)
        out[rows] = np.matmul(out[rows], step)
    return out


# --------------------------------------------------------------------------------------------
# rotations about X, Y, Z and the TRS form


def euler_quat_about_xyz(angles_xyz_deg: ArrayLike, rotate_order: str) -> Array:
    """Quaternions (..., 4) of USD-style rotations: angles (..., 3) in degrees about X, Y, Z,
    applied in ``rotate_order`` (``xyz`` … ``zyx``: the first letter applies first).

    ``rotate_order="xyz"`` (USD rotateXYZ) is Rz(z)·Ry(y)·Rx(x) = extrinsic xyz. The order
    names an application order, not intrinsic/extrinsic, so its case is ignored (``XYZ`` as
    in USD's op names).
    """
    order = rotate_order.lower() if isinstance(rotate_order, str) else rotate_order
    if order not in ROTATE_ORDERS:
        raise XformtreeError(
            f"unknown rotate order {rotate_order!r}: expected one of {', '.join(ROTATE_ORDERS)}"
        )
    a = np.asarray(angles_xyz_deg, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise XformtreeError(f"expected angles about X, Y, Z of shape (..., 3), got {a.shape}")
    in_seq = a[..., [_AXIS[c] for c in order]]
    return quat_from_euler(in_seq, order, degrees=True)


def _stack3(x: ArrayLike | None, default: float, name: str) -> Array:
    arr = np.full((1, 3), default) if x is None else np.asarray(x, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full((1, 3), float(arr))
    if arr.shape[-1] != 3:
        raise XformtreeError(f"expected `{name}` to have shape (N, 3), got {arr.shape}")
    if not np.isfinite(arr).all():
        bad = ~np.isfinite(arr).reshape(-1, 3).all(axis=1)
        raise XformtreeError(f"{name} is not finite", index=int(np.argmax(bad)))
    return arr.reshape(-1, 3)


def trs_matrices(
    translate: ArrayLike | None,
    quat: ArrayLike | None,
    scale: ArrayLike | None,
    pivot: ArrayLike | None,
) -> Array:
    """(N, 4, 4) TRS locals ``M = T(t)·T(p)·R(q)·S(s)·T(-p)``, vectorized over N frames.

    translate, scale, pivot (N, 3) (or (3,) / one number for scale, broadcast); quat (N, 4)
    w x y z, normalized here (zero is an error). None means the identity part.
    """
    t = _stack3(translate, 0.0, "translate")
    s = _stack3(scale, 1.0, "scale")
    p = _stack3(pivot, 0.0, "pivot")
    if quat is None:
        r = np.eye(3)[None]
        n_q = 1
    else:
        q = np.asarray(quat, dtype=np.float64)
        r = matrix_from_quat(q).reshape(-1, 3, 3)
        n_q = len(r)
    n = max(len(t), len(s), len(p), n_q)
    for arr, name in ((t, "translate"), (s, "scale"), (p, "pivot"), (r, "quat")):
        if len(arr) not in (1, n):
            raise XformtreeError(f"`{name}` has {len(arr)} rows, expected {n}")
    out = np.zeros((n, 4, 4))
    lin = out[:, :3, :3]
    np.multiply(r, s[:, None, :], out=lin)  # R·diag(s): column j scaled by s[j]
    # translation = t + p − (R·S)·p
    out[:, :3, 3] = t + p - np.einsum("nij,nj->ni", lin, np.broadcast_to(p, (n, 3)))
    out[:, 3, 3] = 1.0
    return out


def trs_ops(
    translate: ArrayLike | None,
    rotation_op: Op | None,
    scale: ArrayLike | None,
    pivot: ArrayLike | None,
) -> list[Op]:
    """The TRS transform as an op list (for ``explain``): ``[translate t, about p: [R, S]]``.

    A part given as None is left out (no pivot: ``[translate, R, S]``); ``ops_matrix`` of
    the result equals ``trs_matrices`` of the same parts.
    """
    ops: list[Op] = []
    if translate is not None:
        ops.append(Op("translate", _plain(translate)))
    inner: list[Op] = []
    if rotation_op is not None:
        inner.append(rotation_op)
    if scale is not None:
        inner.append(Op("scale", _plain(scale)))
    if pivot is not None:
        ops.append(Op("about", _plain(pivot), ops=tuple(inner)))
    else:
        ops.extend(inner)
    return ops


def _plain(v: ArrayLike) -> Any:
    """Numbers as a float or a tuple of floats (hashable, comparable)."""
    arr = np.asarray(v, dtype=np.float64)
    return float(arr) if arr.ndim == 0 else tuple(arr.tolist())
