"""Rotation matrices and their quaternions.

Conventions: (..., 3, 3) arrays, column vectors (p' = R·p), active rotations (a passive
rotation, a change of basis, is the transpose). Quaternions are w x y z.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from ._blocks import rowwise
from .quaternion import _first_bad, _prescale, check_quat, check_shape, quat_canonical

__all__ = [
    "NotOrthonormalError",
    "input_tolerance",
    "matrix_from_quat",
    "quat_from_matrix",
    "check_rotation_matrix",
    "orthonormal_error",
    "nearest_rotation",
]

Array = NDArray[np.float64]

#: Orthonormality (and unit-norm) tolerance for values known to full precision.
ORTHONORMAL_TOL = 1e-6


class NotOrthonormalError(XformtreeError):
    """A matrix that is not a rotation within the tolerance (the nearest rotation may do)."""


def input_tolerance(decimals: ArrayLike | None) -> Array | float:
    """Tolerance for rotation values written with ``decimals`` digits after the point:
    max(1e-6, 3·10^-n). Rounding each value to n decimals moves MᵀM (or |q|) by up to
    about 3·10^-n, so text with 6 decimals (this tool's own output) is accepted.
    ``None`` or a negative entry means exact values (integers): 1e-6."""
    if decimals is None:
        return ORTHONORMAL_TOL
    n = check_shape(decimals, (), "decimals")
    if np.isnan(n).any():
        raise XformtreeError("`decimals` is not a number")
    tol = np.maximum(ORTHONORMAL_TOL, 3.0 * 10.0 ** -np.where(n < 0, np.inf, n))
    return float(tol) if tol.ndim == 0 else tol


def _matrix_from_quat_block(q: Array) -> Array:
    # s = 2/|q|² folds the normalization in (no square root).
    w, x, y, z = np.ascontiguousarray(q.T)
    s = 2.0 / (w * w + x * x + y * y + z * z)
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    o = np.empty((9, len(w)))
    np.subtract(1.0, yy + zz, out=o[0])
    np.subtract(xy, wz, out=o[1])
    np.add(xz, wy, out=o[2])
    np.add(xy, wz, out=o[3])
    np.subtract(1.0, xx + zz, out=o[4])
    np.subtract(yz, wx, out=o[5])
    np.subtract(xz, wy, out=o[6])
    np.add(yz, wx, out=o[7])
    np.subtract(1.0, xx + yy, out=o[8])
    return o.T.reshape(-1, 3, 3)


def matrix_from_quat(q: ArrayLike) -> Array:
    """Rotation matrix of ``q`` (w x y z; any non-zero length, normalized in effect)."""
    return rowwise(_matrix_from_quat_block, _prescale(check_quat(q)), (4,), (3, 3))


def quat_from_matrix(m: ArrayLike, tol: ArrayLike = ORTHONORMAL_TOL) -> Array:
    """Unit quaternion (w x y z, canonical) of rotation matrices ``m`` (..., 3, 3),
    checked by ``check_rotation_matrix(m, tol)``.

    Accurate for every rotation, 180° included: of the four equivalent formulas the one
    with the largest pivot (trace, m00, m11, m22) is used, so no square root or division
    is taken of a quantity near zero (Shepperd's method; the trace-only formula fails
    near 180°).
    """
    return _quat_from_matrix(check_rotation_matrix(m, tol))


def _quat_from_matrix(m: Array) -> Array:
    """``quat_from_matrix`` for matrices already checked."""
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    choice = np.argmax(np.stack([trace, m00, m11, m22], axis=-1), axis=-1)
    # Candidates (w, x, y, z), each scaled by 4·(its pivot component).
    cand = np.stack(
        [
            np.stack([1 + trace, m21 - m12, m02 - m20, m10 - m01], axis=-1),
            np.stack([m21 - m12, 1 + m00 - m11 - m22, m01 + m10, m02 + m20], axis=-1),
            np.stack([m02 - m20, m01 + m10, 1 - m00 + m11 - m22, m12 + m21], axis=-1),
            np.stack([m10 - m01, m02 + m20, m12 + m21, 1 - m00 - m11 + m22], axis=-1),
        ],
        axis=-2,
    )
    q = np.take_along_axis(cand, choice[..., None, None], axis=-2)[..., 0, :]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return quat_canonical(q)


def orthonormal_error(m: ArrayLike) -> Array:
    """max |MᵀM − I| per matrix: 0 for an exact rotation or reflection (inf when the
    product overflows)."""
    m = check_shape(m, (3, 3), "m")
    finite = np.isfinite(m).all(axis=(-2, -1))
    if not finite.all():
        raise XformtreeError("`m` is not finite", index=_first_bad(~finite))
    gram = np.einsum("...ki,...kj->...ij", m, m)
    return np.abs(gram - np.eye(3)).max(axis=(-2, -1))


def check_rotation_matrix(
    m: ArrayLike, tol: ArrayLike = ORTHONORMAL_TOL, name: str = "matrix"
) -> Array:
    """Return ``m`` as float64 (..., 3, 3) if it is a proper rotation within ``tol``
    (a scalar, or one per matrix: see ``input_tolerance``).

    Raises XformtreeError (``index`` = first bad matrix of a stack) when a value is not
    finite, det <= 0 (a reflection or singular matrix), and NotOrthonormalError when
    max |MᵀM − I| > tol.
    """
    arr = check_shape(m, (3, 3), name)
    finite = np.isfinite(arr).all(axis=(-2, -1))
    if not finite.all():
        raise XformtreeError(f"{name} is not finite", index=_first_bad(~finite))
    with np.errstate(all="ignore"):
        det = np.linalg.det(arr)
    if not np.isfinite(det).all():
        raise XformtreeError(
            f"{name} is not a rotation: its values are too large (det overflows)",
            index=_first_bad(~np.isfinite(det)),
        )
    if not (det > 0).all():
        i = _first_bad(~(det > 0))
        d = float(det if det.ndim == 0 else det[i].ravel()[0])
        what = "a reflection" if d < 0 else "singular"
        raise XformtreeError(
            f"{name} is not a rotation: det = {d:.6g} ({what}); expected det = +1", index=i
        )
    err = orthonormal_error(arr)
    tols = np.broadcast_to(np.asarray(tol, dtype=np.float64), err.shape)
    if not (err <= tols).all():
        i = _first_bad(~(err <= tols))
        e = float(err if err.ndim == 0 else err[i].ravel()[0])
        t = float(tols if tols.ndim == 0 else tols[i].ravel()[0])
        raise NotOrthonormalError(
            f"{name} is not orthonormal: max |MᵀM − I| = {e:.3g} > {t:g}", index=i
        )
    return arr


def nearest_rotation(m: ArrayLike) -> Array:
    """The proper rotation closest to ``m`` in the Frobenius norm (SVD: U·diag(1,1,±1)·Vᵀ)."""
    m = check_shape(m, (3, 3), "m")
    finite = np.isfinite(m).all(axis=(-2, -1))
    if not finite.all():
        raise XformtreeError("`m` is not finite", index=_first_bad(~finite))
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    d = np.where(d == 0, 1.0, d)
    u = u.copy()
    u[..., :, 2] *= d[..., None]
    return u @ vt
