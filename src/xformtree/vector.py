"""Vector algebra on 3-vectors, vectorized over stacks.

Conventions: arrays of shape (..., 3); right-handed axes (x × y = z); angles in radians
unless ``degrees=True``. A 4x4 matrix acts on column vectors (p' = M·p): points carry
w = 1 (the translation applies), directions w = 0 (it does not). A frame given by three
axes X, Y, Z (each expressed in the parent frame) forms the rotation matrix whose
*columns* are X, Y, Z: it maps the unit vectors of the frame to those axes, and its
entries are the direction cosines of the axes.

Every public function validates its inputs (finite, right shape) and raises
:class:`~xformtree.errors.XformtreeError` with ``index`` set to the first bad row.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import XformtreeError

__all__ = [
    "ORTHONORMAL_TOL",
    "apply_matrix",
    "check_vectors",
    "direction_cosines",
    "matrix_from_axes",
    "vec_angle",
    "vec_cross",
    "vec_dot",
    "vec_norm",
    "vec_normalize",
]

Array = NDArray[np.float64]

#: Tolerance of the orthonormality check of :func:`matrix_from_axes` (as for input matrices).
ORTHONORMAL_TOL = 1e-6


def _first(mask: NDArray[np.bool_]) -> int | None:
    if mask.ndim == 0:
        return None
    return int(np.argmax(mask.reshape(mask.shape[0], -1).any(axis=1)))


def check_vectors(v: ArrayLike, name: str = "vector", width: int = 3) -> Array:
    """Return ``v`` as float64 (..., width); raise XformtreeError if not finite or misshapen."""
    arr = np.asarray(v, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != width:
        raise XformtreeError(f"expected `{name}` to have shape (..., {width}), got {arr.shape}")
    finite = np.isfinite(arr).all(axis=-1)
    if not finite.all():
        raise XformtreeError(f"{name} is not finite", index=_first(~finite))
    return arr


def _nonzero_norm(arr: Array, name: str) -> Array:
    """|arr| along the last axis, refusing zero-length vectors (their direction is undefined)."""
    scale = np.max(np.abs(arr), axis=-1, keepdims=True)
    zero = scale[..., 0] == 0
    if zero.any():
        raise XformtreeError(
            f"{name} has zero length: a direction needs a non-zero vector", index=_first(zero)
        )
    # Scaled first, so huge or tiny (but finite, non-zero) vectors neither overflow nor vanish.
    return np.linalg.norm(arr / scale, axis=-1) * scale[..., 0]


def vec_dot(a: ArrayLike, b: ArrayLike) -> Array:
    """a · b, shape (...)."""
    va, vb = check_vectors(a, "a"), check_vectors(b, "b")
    return np.einsum("...i,...i->...", va, vb)


def vec_cross(a: ArrayLike, b: ArrayLike) -> Array:
    """a × b (right-handed: x × y = z), shape (..., 3)."""
    va, vb = check_vectors(a, "a"), check_vectors(b, "b")
    return np.cross(va, vb)


def vec_norm(a: ArrayLike) -> Array:
    """Euclidean length |a|, shape (...); exact for huge and tiny components."""
    va = check_vectors(a, "a")
    scale = np.max(np.abs(va), axis=-1)
    safe = np.where(scale > 0, scale, 1.0)[..., None]
    return np.linalg.norm(va / safe, axis=-1) * scale


def vec_normalize(a: ArrayLike) -> Array:
    """a / |a|, shape (..., 3); a zero vector is an error."""
    return _unit(check_vectors(a, "a"), "a")


def _unit(arr: Array, name: str) -> Array:
    return arr / _nonzero_norm(arr, name)[..., None]


def vec_angle(a: ArrayLike, b: ArrayLike, *, degrees: bool = False) -> Array:
    """The unsigned angle between a and b in [0, π] (or [0, 180] degrees), shape (...).

    Computed as atan2(|a × b|, a · b) on the normalized vectors: accurate near 0 and π,
    where arccos of the dot product loses half the digits. Zero vectors are errors.
    """
    ua = _unit(check_vectors(a, "a"), "a")
    ub = _unit(check_vectors(b, "b"), "b")
    ang = np.arctan2(np.linalg.norm(np.cross(ua, ub), axis=-1), np.einsum("...i,...i->...", ua, ub))
    return np.degrees(ang) if degrees else ang


def direction_cosines(a: ArrayLike, *, degrees: bool = False) -> tuple[Array, Array]:
    """(cos α, cos β, cos γ) of a with the x, y, z axes, and the angles α, β, γ.

    The cosines are a / |a| (their squares sum to 1); the angles are in [0, π] (or degrees).
    Returns two arrays of shape (..., 3). A zero vector is an error.
    """
    u = vec_normalize(a)
    ang = np.arccos(np.clip(u, -1.0, 1.0))
    return u, (np.degrees(ang) if degrees else ang)


def matrix_from_axes(
    x_axis: ArrayLike, y_axis: ArrayLike, z_axis: ArrayLike, *, tol: float = ORTHONORMAL_TOL
) -> Array:
    """The rotation matrix (..., 3, 3) whose columns are the axes X, Y, Z of a frame.

    The axes must be orthonormal within ``tol`` (unit length, pairwise perpendicular) and
    right-handed (det = +1); otherwise an error says which condition fails and by how much.
    """
    cols = [check_vectors(v, n) for v, n in ((x_axis, "X"), (y_axis, "Y"), (z_axis, "Z"))]
    m = np.stack(np.broadcast_arrays(*cols), axis=-1)
    gram = np.swapaxes(m, -1, -2) @ m
    err = np.abs(gram - np.eye(3)).max(axis=(-1, -2))
    bad = err > tol
    if bad.any():
        i = _first(bad)
        worst = float(err.max() if i is None else err.reshape(-1)[i])
        raise XformtreeError(
            "axes X, Y, Z are not orthonormal: expected unit, pairwise perpendicular axes "
            f"within {tol:g}, found a deviation of {worst:.3g} in XᵀX = I",
            index=i,
        )
    det = np.linalg.det(m)
    left = det < 0
    if left.any():
        raise XformtreeError(
            "axes X, Y, Z are left-handed (det = -1): expected X × Y = Z for a rotation",
            index=_first(left),
        )
    return m


def _check_affine(m4: ArrayLike) -> Array:
    m = np.asarray(m4, dtype=np.float64)
    if m.shape[-2:] != (4, 4):
        raise XformtreeError(f"expected a 4x4 matrix of shape (..., 4, 4), got {m.shape}")
    if not np.isfinite(m).all():
        raise XformtreeError("matrix is not finite")
    if not np.array_equal(m[..., 3, :], np.broadcast_to([0.0, 0.0, 0.0, 1.0], m[..., 3, :].shape)):
        raise XformtreeError(
            f"matrix last row is {m[..., 3, :].reshape(-1, 4)[0].tolist()}: expected an affine "
            "matrix with last row 0 0 0 1 (column vectors, translation in the last column)"
        )
    return m


def apply_matrix(m4: ArrayLike, v: ArrayLike, *, points: bool = True) -> Array:
    """M·v for rows v (..., 3) through an affine 4x4 M (rows, column vectors).

    ``points=True``: w = 1, the translation applies; ``points=False``: directions, w = 0.
    """
    m = _check_affine(m4)
    vv = check_vectors(v, "points" if points else "directions")
    out = vv @ np.swapaxes(m[..., :3, :3], -1, -2)
    if points:
        out = out + m[..., :3, 3]
    return out
