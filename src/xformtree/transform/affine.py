"""Affine 4x4 transforms: builders, products, inverses, decomposition.

Conventions (docs/reference.md):

- Column vectors: ``p' = M·p``. A point has w = 1, a direction w = 0; normals transform by
  the inverse transpose of the linear part.
- Matrices are float64 ``(..., 4, 4)`` with the linear part in ``M[..., :3, :3]``, the
  translation in ``M[..., :3, 3]`` and the last row ``0 0 0 1``.
- In a product ``A·B`` the right-most factor acts first; ``compose(A, B)`` is ``A·B``.
- Rotations are active (they move the point), right-handed; angles are radians unless
  ``degrees=True``.
- Every function accepts one value or a stack and broadcasts over leading axes as numpy does.
  Public functions validate their inputs and raise :class:`~xformtree.errors.XformtreeError`
  with ``index`` = the first offending element along axis 0 of a stacked input.
- ``decompose`` factors ``M = T(translate) · R · S · H``: ``R`` a proper rotation (det +1),
  ``S = diag(scale)``, ``H`` unit upper-triangular shear ``[[1, xy, xz], [0, 1, yz], [0, 0, 1]]``
  (the same matrix as ``shear(xy=, xz=, yz=)``: x += xy·y + xz·z, y += yz·z). A mirror
  (det < 0) is carried by a negative x scale; y and z scales are positive.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError

__all__ = [
    "Decomposition",
    "check_affine",
    "translate",
    "scale",
    "rotate_x",
    "rotate_y",
    "rotate_z",
    "rotation",
    "shear",
    "pivot",
    "compose",
    "invert",
    "invert_rigid",
    "orthonormalize",
    "decompose",
    "recompose",
    "transform_points",
    "transform_vectors",
    "transform_normals",
    "SINGULAR_RTOL",
    "singular",
    "check_nonsingular",
    "normal_matrix",
]

Array = NDArray[np.float64]

#: A linear part whose smallest singular value is at most this times its largest is singular
#: (numpy.linalg.matrix_rank's default tolerance for a 3x3 matrix).
SINGULAR_RTOL = 3 * np.finfo(np.float64).eps


# --------------------------------------------------------------------------------------------
# validation helpers


def _first_bad(mask: NDArray[np.bool_]) -> int | None:
    """Index along axis 0 of the first True in ``mask`` (None for a scalar mask)."""
    if mask.ndim == 0:
        return None
    return int(np.argmax(mask.reshape(mask.shape[0], -1).any(axis=1)))


def _check_finite(arr: Array, name: str, n_tail: int) -> None:
    """Raise if any element of ``arr`` is non-finite (``n_tail`` trailing axes per element)."""
    finite = np.isfinite(arr)
    if n_tail:
        finite = finite.all(axis=tuple(range(-n_tail, 0)))
    if not finite.all():
        raise XformtreeError(f"{name} is not finite", index=_first_bad(~finite))


def _check_vec3(v: ArrayLike, name: str) -> Array:
    """``v`` as float64 (..., 3), finite."""
    arr = np.asarray(v, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise XformtreeError(f"expected `{name}` to have shape (..., 3), got {arr.shape}")
    _check_finite(arr, name, 1)
    return arr


def _check_mat3(m: ArrayLike, name: str) -> Array:
    """``m`` as float64 (..., 3, 3), finite."""
    arr = np.asarray(m, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-2:] != (3, 3):
        raise XformtreeError(f"expected `{name}` to have shape (..., 3, 3), got {arr.shape}")
    _check_finite(arr, name, 2)
    return arr


def _check_scalar(a: ArrayLike, name: str) -> Array:
    """``a`` as a float64 array of any shape (each element one number), finite."""
    arr = np.asarray(a, dtype=np.float64)
    _check_finite(arr, name, 0)
    return arr


def check_affine(m: ArrayLike, name: str = "matrix") -> Array:
    """Return ``m`` as float64 (..., 4, 4); raise XformtreeError unless it is affine.

    Affine means finite entries and a last row of exactly ``0 0 0 1``. ``index`` in the error
    is the first offending matrix along axis 0 of a stack.
    """
    arr = np.asarray(m, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-2:] != (4, 4):
        raise XformtreeError(f"expected `{name}` to have shape (..., 4, 4), got {arr.shape}")
    _check_finite(arr, name, 2)
    bad_row = (arr[..., 3, :] != np.array([0.0, 0.0, 0.0, 1.0])).any(axis=-1)
    if bad_row.any():
        i = _first_bad(bad_row)
        row = " ".join(repr(float(x)) for x in arr[..., 3, :][bad_row][0])
        raise XformtreeError(
            f"{name} is not affine: expected last row 0 0 0 1, got {row}",
            index=i,
        )
    return arr


def singular(lin: ArrayLike) -> NDArray[np.bool_]:
    """Whether each (..., 3, 3) linear part is singular: non-finite, or its smallest singular
    value is at most :data:`SINGULAR_RTOL` times its largest (a zero matrix included). The
    one rule for every "has no inverse" check (a bool array of the leading shape)."""
    a = np.asarray(lin, dtype=np.float64)
    finite = np.isfinite(a).all(axis=(-2, -1))
    sv = np.linalg.svd(np.where(finite[..., None, None], a, 0.0), compute_uv=False)
    return ~finite | ~(sv[..., -1] > SINGULAR_RTOL * sv[..., 0])


def check_nonsingular(lin: ArrayLike, name: str = "matrix") -> None:
    """Raise XformtreeError (``index`` = first singular element of a stack) if a (..., 3, 3)
    linear part is :func:`singular`."""
    bad = singular(lin)
    if bad.any():
        raise XformtreeError(
            f"{name} is singular: its linear part has no inverse", index=_first_bad(bad)
        )


def normal_matrix(m: ArrayLike, name: str = "matrix") -> Array:
    """``A⁻ᵀ`` (..., 3, 3) for affine m (..., 4, 4): the matrix normals transform by (then
    renormalized), so they stay perpendicular to transformed tangents under non-uniform
    scale and shear. XformtreeError if the linear part is singular."""
    lin = check_affine(m, name)[..., :3, :3]
    check_nonsingular(lin, name)
    return np.swapaxes(np.linalg.inv(lin), -1, -2)


def _embed(lin: Array, trans: Array | None = None) -> Array:
    """4x4 affine stack with linear part ``lin`` (..., 3, 3) and translation ``trans``."""
    shape = lin.shape[:-2]
    if trans is not None:
        shape = np.broadcast_shapes(shape, trans.shape[:-1])
    out = np.zeros(shape + (4, 4))
    out[..., :3, :3] = lin
    if trans is not None:
        out[..., :3, 3] = trans
    out[..., 3, 3] = 1.0
    return out


# --------------------------------------------------------------------------------------------
# builders


def translate(t: ArrayLike) -> Array:
    """Translation ``T(t)``: t (..., 3) -> (..., 4, 4), identity with ``M[:3, 3] = t``."""
    tt = _check_vec3(t, "translate")
    return _embed(np.broadcast_to(np.eye(3), tt.shape[:-1] + (3, 3)), tt)


def scale(s: ArrayLike) -> Array:
    """Scale ``S(s)`` = diag(sx, sy, sz, 1).

    ``s`` is one number (uniform), (..., 3) per axis, or (..., 1) for a stack of uniform
    scales (a plain (3,) array is always per-axis).
    """
    arr = _check_scalar(s, "scale")
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    elif arr.shape[-1] == 1:
        arr = np.broadcast_to(arr, arr.shape[:-1] + (3,))
    elif arr.shape[-1] != 3:
        raise XformtreeError(
            f"expected `scale` to be one number or have shape (..., 3), got {arr.shape}"
        )
    lin = arr[..., :, None] * np.eye(3)
    return _embed(lin)


def _axis_rotation(angle: ArrayLike, degrees: bool, i: int, j: int, name: str) -> Array:
    """Rotation in the (i, j) plane: M[i,i] = M[j,j] = c, M[j,i] = s, M[i,j] = -s."""
    a = _check_scalar(angle, name)
    if degrees:
        a = np.deg2rad(a)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (4, 4))
    out[...] = np.eye(4)
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., j, i] = s
    out[..., i, j] = -s
    return out


def rotate_x(angle: ArrayLike, *, degrees: bool = False) -> Array:
    """Active rotation about +X: [[1,0,0],[0,c,-s],[0,s,c]]. angle (...) -> (..., 4, 4)."""
    return _axis_rotation(angle, degrees, 1, 2, "rotate_x")


def rotate_y(angle: ArrayLike, *, degrees: bool = False) -> Array:
    """Active rotation about +Y: [[c,0,s],[0,1,0],[-s,0,c]]. angle (...) -> (..., 4, 4)."""
    return _axis_rotation(angle, degrees, 2, 0, "rotate_y")


def rotate_z(angle: ArrayLike, *, degrees: bool = False) -> Array:
    """Active rotation about +Z: [[c,-s,0],[s,c,0],[0,0,1]]. angle (...) -> (..., 4, 4)."""
    return _axis_rotation(angle, degrees, 0, 1, "rotate_z")


def rotation(r: ArrayLike) -> Array:
    """Embed a 3x3 linear part (..., 3, 3) into a 4x4 affine (zero translation).

    The matrix is taken as given (column vectors, active); it is not checked for
    orthonormality, so a linear part carrying scale or shear is embedded unchanged.
    """
    return _embed(_check_mat3(r, "rotation"))


def shear(
    xy: ArrayLike = 0.0,
    xz: ArrayLike = 0.0,
    yx: ArrayLike = 0.0,
    yz: ArrayLike = 0.0,
    zx: ArrayLike = 0.0,
    zy: ArrayLike = 0.0,
) -> Array:
    """Shear: identity with ``M[x][y] = xy``, ``M[x][z] = xz``, … (the reference's ``shear`` op).

    So x' = x + xy·y + xz·z, y' = y + yx·x + yz·z, z' = z + zx·x + zy·y. Each coefficient is
    a number or an array; they broadcast together to the stack shape.
    """
    names = ("xy", "xz", "yx", "yz", "zx", "zy")
    coeffs = (xy, xz, yx, yz, zx, zy)
    vals = [_check_scalar(v, f"shear {n}") for n, v in zip(names, coeffs, strict=True)]
    shape = np.broadcast_shapes(*(v.shape for v in vals))
    out = np.zeros(shape + (4, 4))
    out[...] = np.eye(4)
    for (i, j), v in zip(((0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)), vals, strict=True):
        out[..., i, j] = v
    return out


# --------------------------------------------------------------------------------------------
# products and inverses


def compose(*mats: ArrayLike) -> Array:
    """Matrix product of the arguments, written left to right: ``compose(A, B) = A·B``.

    The right-most factor acts on the point first. With frame names (``a2b`` maps
    coordinates in A to B) the middle frames cancel out::

        compose(c2d, b2c, a2b) -> a2d        # p_d = c2d · b2c · a2b · p_a

    Stacks broadcast; no argument gives the identity.
    """
    if not mats:
        return np.eye(4)
    out = check_affine(mats[0], "compose argument 0")
    for k, m in enumerate(mats[1:], start=1):
        out = out @ check_affine(m, f"compose argument {k}")
    return out if len(mats) > 1 else out.copy()


def pivot(m: ArrayLike, p: ArrayLike) -> Array:
    """``m`` applied about the point ``p``: ``T(p) · m · T(-p)`` (p (..., 3))."""
    mm = check_affine(m)
    pp = _check_vec3(p, "pivot")
    return translate(pp) @ mm @ translate(-pp)


def invert(m: ArrayLike) -> Array:
    """General affine inverse ``[A⁻¹ | -A⁻¹·t]``.

    Raises XformtreeError (``index`` = first singular element of a stack) when the linear
    part is singular: smallest singular value <= 3·eps·largest (numpy's matrix_rank rule).
    """
    mm = check_affine(m)
    lin = mm[..., :3, :3]
    check_nonsingular(lin, "matrix")
    inv = np.linalg.inv(lin)
    return _embed(inv, -np.einsum("...ij,...j->...i", inv, mm[..., :3, 3]))


def invert_rigid(m: ArrayLike) -> Array:
    """Inverse of a rigid transform ``[R | t]`` as ``[Rᵀ | -Rᵀ·t]``.

    Fast, and only correct when the linear part is a rotation; it is not checked (use
    :func:`invert` for anything carrying scale or shear).
    """
    mm = check_affine(m)
    rt = np.swapaxes(mm[..., :3, :3], -1, -2)
    return _embed(rt, -np.einsum("...ij,...j->...i", rt, mm[..., :3, 3]))


def _nearest_rotation(lin: Array) -> Array:
    """Nearest proper rotation (Frobenius norm) to each (..., 3, 3): U·diag(1, 1, d)·Vᵀ."""
    u, _, vt = np.linalg.svd(lin)
    d = np.sign(np.linalg.det(u @ vt))
    d = np.where(d == 0, 1.0, d)
    u = u.copy()
    u[..., :, 2] *= d[..., None]
    return u @ vt


def orthonormalize(m: ArrayLike) -> Array:
    """Nearest proper rotation (SVD, det +1) to a drifted rotation.

    ``m`` is (..., 3, 3), or (..., 4, 4) affine, whose linear part is replaced and whose
    translation is kept. For det < 0 the result is the nearest rotation, not a mirror.
    """
    arr = np.asarray(m, dtype=np.float64)
    if arr.ndim >= 2 and arr.shape[-2:] == (4, 4):
        mm = check_affine(arr)
        out = mm.copy()
        out[..., :3, :3] = _nearest_rotation(mm[..., :3, :3])
        return out
    if arr.ndim >= 2 and arr.shape[-2:] == (3, 3):
        return _nearest_rotation(_check_mat3(arr, "rotation"))
    raise XformtreeError(
        f"expected `matrix` to have shape (..., 3, 3) or (..., 4, 4), got {arr.shape}"
    )


# --------------------------------------------------------------------------------------------
# decomposition


class Decomposition(NamedTuple):
    """``M = T(translate) · rotation · diag(scale) · H(shear)`` (see the module docstring).

    translate (..., 3); rotation (..., 3, 3) proper (det +1); scale (..., 3), negative x for a
    mirror; shear (..., 3) as (xy, xz, yz) of the unit upper-triangular H.
    """

    translate: Array
    rotation: Array
    scale: Array
    shear: Array


def decompose(m: ArrayLike) -> Decomposition:
    """Factor an affine ``m`` (..., 4, 4) into translate, rotation, scale, shear.

    QR of the linear part ``A = Q·U`` (Householder, backward stable), signs fixed so that
    ``U`` has a positive diagonal; ``scale = diag(U)``, ``H = diag(scale)⁻¹·U``. When
    det A < 0 the x row of U and the x column of Q are negated, so the rotation stays proper
    and the x scale is negative. ``recompose`` of the result reproduces ``m`` to rounding.
    A singular linear part is an error (``index`` = first singular element).
    """
    mm = check_affine(m)
    lin = mm[..., :3, :3]
    check_nonsingular(lin, "matrix")
    q, u = np.linalg.qr(lin)
    d = np.sign(np.diagonal(u, axis1=-2, axis2=-1)).copy()  # never 0: lin is non-singular
    # Q·U = (Q·D)·(D·U) for D = diag(d), d = ±1: make D·U's diagonal positive.
    # Then move a mirror, if any, to the x axis: flip d[0] once more when det(Q·D) < 0.
    det_qd = np.linalg.det(q) * np.prod(d, axis=-1)
    d[..., 0] *= np.sign(det_qd)
    r = q * d[..., None, :]
    u = u * d[..., :, None]
    s = np.diagonal(u, axis1=-2, axis2=-1).copy()
    h = u / s[..., :, None]
    shear_xyz = np.stack([h[..., 0, 1], h[..., 0, 2], h[..., 1, 2]], axis=-1)
    return Decomposition(mm[..., :3, 3].copy(), r, s, shear_xyz)


def recompose(
    translate: ArrayLike,
    rotation: ArrayLike,
    scale: ArrayLike = 1.0,
    shear: ArrayLike = (0.0, 0.0, 0.0),
) -> Array:
    """Inverse of :func:`decompose`: ``T(translate) · rotation · diag(scale) · H(shear)``.

    translate (..., 3); rotation (..., 3, 3) (used as given); scale one number or (..., 3);
    shear (..., 3) as (xy, xz, yz). ``recompose(*decompose(m))`` reproduces ``m``.
    """
    t = _check_vec3(translate, "translate")
    r = _check_mat3(rotation, "rotation")
    s = _check_scalar(scale, "scale")
    if s.ndim == 0:
        s = np.full(3, float(s))
    elif s.shape[-1] != 3:
        raise XformtreeError(f"expected `scale` to be one number or (..., 3), got {s.shape}")
    sh = _check_vec3(shear, "shear")
    zero = np.zeros(sh.shape[:-1])
    one = np.ones(sh.shape[:-1])
    h = np.stack(
        [
            np.stack([one, sh[..., 0], sh[..., 1]], axis=-1),
            np.stack([zero, one, sh[..., 2]], axis=-1),
            np.stack([zero, zero, one], axis=-1),
        ],
        axis=-2,
    )
    lin = r @ (s[..., :, None] * h)
    return _embed(lin, t)


# --------------------------------------------------------------------------------------------
# applying transforms


def transform_points(m: ArrayLike, p: ArrayLike) -> Array:
    """Points (w = 1): ``A·p + t`` for m (..., 4, 4), p (..., 3), broadcast together."""
    mm = check_affine(m)
    pp = _check_vec3(p, "points")
    return np.einsum("...ij,...j->...i", mm[..., :3, :3], pp) + mm[..., :3, 3]


def transform_vectors(m: ArrayLike, v: ArrayLike) -> Array:
    """Directions (w = 0): ``A·v`` for m (..., 4, 4), v (..., 3); translation ignored."""
    mm = check_affine(m)
    vv = _check_vec3(v, "vectors")
    return np.einsum("...ij,...j->...i", mm[..., :3, :3], vv)


def transform_normals(m: ArrayLike, n: ArrayLike) -> Array:
    """Normals: ``A⁻ᵀ·n`` renormalized to unit length (a zero normal stays zero).

    Stays perpendicular to transformed tangents under any invertible linear part (non-uniform
    scale, shear). A singular linear part is an error.
    """
    mm = check_affine(m)
    nn = _check_vec3(n, "normals")
    out = np.einsum("...ij,...j->...i", normal_matrix(mm), nn)
    norm = np.linalg.norm(out, axis=-1, keepdims=True)
    return np.divide(out, norm, out=np.zeros_like(out), where=norm > 0)
