"""Quaternions.

Conventions: arrays of shape (..., 4) in **w x y z** order (scalar first, as USD's GfQuat and
q = (s, v)); Hamilton product (i·j = k); a unit quaternion q rotates a vector r actively as
q·(0, r)·q⁻¹. ``quat_xyzw_from_wxyz`` / ``quat_wxyz_from_xyzw`` convert to and from the
scalar-last order of scipy, ROS and glTF. Every function broadcasts over leading axes.

Every public function validates its inputs (shape, finite values) and its result (no
overflow to infinity) and raises XformtreeError, never a raw numpy error or a NaN.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError

__all__ = [
    "check_quat",
    "check_finite",
    "check_shape",
    "quat_normalize",
    "quat_multiply",
    "quat_conjugate",
    "quat_inverse",
    "quat_canonical",
    "quat_rotate",
    "quat_xyzw_from_wxyz",
    "quat_wxyz_from_xyzw",
]

Array = NDArray[np.float64]


def _first_bad(mask: NDArray[np.bool_]) -> int | None:
    """Index along axis 0 of the first True in a boolean array (None for a scalar mask)."""
    if mask.ndim == 0:
        return None
    flat = mask.reshape(mask.shape[0], -1).any(axis=1)
    return int(np.argmax(flat))


def check_shape(a: ArrayLike, tail: tuple[int, ...], name: str) -> Array:
    """``a`` as float64 with trailing shape ``tail``; XformtreeError otherwise (also for
    values that are not numbers)."""
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise XformtreeError(f"expected `{name}` to be an array of numbers: {e}") from None
    if arr.ndim < len(tail) or arr.shape[arr.ndim - len(tail) :] != tail:
        want = "(..., " + ", ".join(map(str, tail)) + ")" if tail else "()"
        raise XformtreeError(f"expected `{name}` to have shape {want}, got {arr.shape}")
    return arr


def check_finite(arr: Array, name: str, tail: int = 1) -> Array:
    """``arr`` if every value is finite; else XformtreeError at the first bad element
    (``index`` along axis 0; ``tail`` trailing axes form one element)."""
    finite = np.isfinite(arr)
    if not finite.all():
        bad = ~finite.reshape(finite.shape[: finite.ndim - tail] + (-1,)).all(axis=-1)
        raise XformtreeError(f"`{name}` is not finite", index=_first_bad(bad))
    return arr


def _finite_result(out: Array, what: str) -> Array:
    if not np.isfinite(out).all():
        raise XformtreeError(f"{what}: the result overflows (not finite); the input is too large")
    return out


def _broadcast(name_a: str, a: Array, name_b: str, b: Array, tail_a: int, tail_b: int) -> None:
    try:
        np.broadcast_shapes(a.shape[: a.ndim - tail_a], b.shape[: b.ndim - tail_b])
    except ValueError:
        raise XformtreeError(
            f"`{name_a}` {a.shape} and `{name_b}` {b.shape} do not broadcast together"
        ) from None


def check_quat(q: ArrayLike, name: str = "quat") -> Array:
    """Return ``q`` as float64 (..., 4); raise XformtreeError if not finite or zero."""
    arr = check_shape(q, (4,), name)
    norm2 = np.einsum("...i,...i->...", arr, arr)
    # One pass: a NaN or infinity in any component makes |q|² non-finite.
    ok = np.isfinite(norm2) & (norm2 > 0)
    if not ok.all():
        # |q|² also overflows or underflows for huge or tiny but valid quaternions.
        finite = np.isfinite(arr).all(axis=-1)
        nonzero = (arr != 0).any(axis=-1)
        if not (finite & nonzero).all():
            i = _first_bad(~(finite & nonzero))
            row_finite = finite if i is None else finite[i]
            if not row_finite.all():
                raise XformtreeError(f"{name} is not finite", index=i)
            raise XformtreeError(f"{name} is zero: a rotation needs a non-zero quaternion", index=i)
    return arr


def _prescale(arr: Array) -> Array:
    """``arr`` divided by its largest component where |q|² would leave the normal range."""
    norm2 = np.einsum("...i,...i->...", arr, arr)
    if ((norm2 > 1e-280) & (norm2 < 1e280)).all():
        return arr
    return arr / np.abs(arr).max(axis=-1, keepdims=True)


def quat_normalize(q: ArrayLike) -> Array:
    """Unit quaternion along ``q``; a zero or non-finite quaternion is an error."""
    arr = _prescale(check_quat(q))
    return arr / np.sqrt(np.einsum("...i,...i->...", arr, arr))[..., None]


def quat_multiply(p: ArrayLike, q: ArrayLike) -> Array:
    """Hamilton product p⊗q (w x y z). As rotations, q acts first: R(p⊗q) = R(p)·R(q)."""
    p = check_finite(check_shape(p, (4,), "p"), "p")
    q = check_finite(check_shape(q, (4,), "q"), "q")
    _broadcast("p", p, "q", q, 1, 1)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.stack(
            [
                pw * qw - px * qx - py * qy - pz * qz,
                pw * qx + px * qw + py * qz - pz * qy,
                pw * qy - px * qz + py * qw + pz * qx,
                pw * qz + px * qy - py * qx + pz * qw,
            ],
            axis=-1,
        )
    return _finite_result(out, "quat_multiply")


def quat_conjugate(q: ArrayLike) -> Array:
    """(w, -x, -y, -z): the inverse rotation of a unit quaternion."""
    out = np.array(check_finite(check_shape(q, (4,), "q"), "q"), copy=True)
    out[..., 1:] *= -1.0
    return out


def quat_inverse(q: ArrayLike) -> Array:
    """q⁻¹ = conj(q) / |q|², for any non-zero quaternion."""
    arr = check_quat(q, "q")
    s = np.abs(arr).max(axis=-1, keepdims=True)  # |q|² of a/s neither overflows nor vanishes
    a = arr / s
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        out = quat_conjugate(a) / (np.einsum("...i,...i->...", a, a)[..., None] * s)
    return _finite_result(out, "quat_inverse")


def _canonical_inplace(o: Array) -> None:
    """Canonical sign for components stored as rows o[0..3] = w, x, y, z (shape (4, n))."""
    flip = o[0] < 0
    zero = o[0] == 0
    if zero.any():  # rare: decide by the first non-zero of x, y, z
        x, y, z = o[1], o[2], o[3]
        flip |= zero & ((x < 0) | ((x == 0) & ((y < 0) | ((y == 0) & (z < 0)))))
    np.negative(o, out=o, where=flip)


def quat_canonical(q: ArrayLike) -> Array:
    """The sign of ``q`` (same rotation) with w > 0, or w = 0 and the first non-zero of
    x, y, z positive (scipy's rule)."""
    arr = check_finite(check_shape(q, (4,), "q"), "q")
    o = np.array(np.moveaxis(arr, -1, 0), copy=True)
    _canonical_inplace(o)
    return np.moveaxis(o, 0, -1)


def quat_rotate(q: ArrayLike, v: ArrayLike) -> Array:
    """Rotate vectors ``v`` (..., 3) by q: q·(0, v)·q⁻¹ (``q`` is normalized first)."""
    qn = quat_normalize(q)
    v = check_finite(check_shape(v, (3,), "v"), "v")
    _broadcast("q", qn, "v", v, 1, 1)
    w = qn[..., :1]
    u = qn[..., 1:]
    # Expanded sandwich product: v + 2w(u×v) + 2u×(u×v).
    with np.errstate(over="ignore", invalid="ignore"):
        t = 2.0 * np.cross(u, v)
        out = v + w * t + np.cross(u, t)
    return _finite_result(out, "quat_rotate")


def quat_xyzw_from_wxyz(q: ArrayLike) -> Array:
    """Scalar-first (w x y z) -> scalar-last (x y z w)."""
    return np.roll(check_shape(q, (4,), "q"), -1, axis=-1)


def quat_wxyz_from_xyzw(q: ArrayLike) -> Array:
    """Scalar-last (x y z w) -> scalar-first (w x y z)."""
    return np.roll(check_shape(q, (4,), "q"), 1, axis=-1)
