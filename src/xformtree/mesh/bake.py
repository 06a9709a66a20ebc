"""Baking a 4x4 transform into a mesh.

Conventions: column vectors, ``v' = M·v`` with M affine (last row 0 0 0 1), the
linear part ``A = M[:3, :3]`` and translation ``t = M[:3, 3]``.

- Vertices (points, w = 1): ``v' = A·v + t``.
- Normals: ``n' = A⁻ᵀ·n``, renormalized to unit length (a zero normal stays zero); they stay
  perpendicular to the transformed surface under non-uniform scale and shear.
- UVs and colours do not change.
- ``det(A) < 0`` (a mirror) reverses the winding of every face, keeping each face's first
  corner (``a b c d`` -> ``a d c b``) and carrying face-varying data along, so faces stay
  counter-clockwise seen from outside and outward normals stay outward.
- Bounds follow the new vertices (``Mesh.bounds`` is computed from them).
- A singular ``A`` (a zero scale) has no inverse transpose: an error.

Array code only: the products run block by block (a few thousand rows at a time, so the
temporaries stay in cache) as one matrix product per block on rows of four vertices
(``(n/4, 12) @ kron(I4, Aᵀ)``), which numpy's BLAS runs faster than ``(n, 3) @ (3, 3)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from ..transform.affine import check_affine, normal_matrix, singular
from .model import Mesh

if TYPE_CHECKING:
    from collections.abc import Sequence

__all__ = [
    "bake",
    "check_bakeable",
    "check_float32_result",
    "reverse_winding",
    "reversed_corner_order",
    "transform_normals_fast",
    "transform_points_fast",
]

Array = NDArray[np.float64]

_GROUP = 4  # vertices per row of the grouped product
_BLOCK = 2048  # grouped rows per block (8192 vertices)
_SMALL = 4096  # below this many rows, one plain (n, 3) @ (3, 3) product is faster


def check_bakeable(matrix: ArrayLike) -> tuple[Array, float]:
    """``matrix`` as a float64 (4, 4) affine transform and ``det`` of its linear part.

    XformtreeError if it is not affine or its linear part is singular.
    """
    m = check_affine(matrix, "transform")
    if m.shape != (4, 4):
        raise XformtreeError(f"expected one (4, 4) transform, got shape {m.shape}")
    lin = m[:3, :3]
    if singular(lin):
        raise XformtreeError(
            "the transform is singular (a zero scale?): its linear part has no inverse, "
            "so normals and winding are undefined"
        )
    return m, float(np.linalg.det(lin))


def _grouped(lin_t: Array) -> Array:
    return np.kron(np.eye(_GROUP), lin_t)


def transform_points_fast(points: ArrayLike, matrix: ArrayLike) -> Array:
    """``A·v + t`` for points (n, 3) and one affine (4, 4): a new float64 (n, 3) array."""
    m = check_affine(matrix, "transform")
    src = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.empty_like(src)
    lin_t = np.ascontiguousarray(m[:3, :3].T)
    t = m[:3, 3]
    n = src.shape[0]
    head = n - n % _GROUP if n >= _SMALL else 0
    if head:
        big = _grouped(lin_t)
        t4 = np.tile(t, _GROUP)
        s4 = src[:head].reshape(-1, 3 * _GROUP)
        o4 = out[:head].reshape(-1, 3 * _GROUP)
        for i in range(0, s4.shape[0], _BLOCK):
            ob = o4[i : i + _BLOCK]
            np.matmul(s4[i : i + _BLOCK], big, out=ob)
            ob += t4
    if head < n:
        np.matmul(src[head:], lin_t, out=out[head:])
        out[head:] += t
    return out


def transform_normals_fast(normals: ArrayLike, matrix: ArrayLike) -> Array:
    """``A⁻ᵀ·n`` renormalized, for normals (n, 3): a new float64 (n, 3) array.

    The inverse is computed once; rows are ``n @ A⁻¹``. Zero normals stay zero. The caller
    has checked that A is invertible (:func:`check_bakeable`).
    """
    m = check_affine(matrix, "transform")
    src = np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 3)
    out = np.empty_like(src)
    inv = normal_matrix(m).T  # rows: n @ A⁻¹ = (A⁻ᵀ·n)ᵀ
    n = src.shape[0]
    head = n - n % _GROUP if n >= _SMALL else 0
    if head:
        big = _grouped(inv)
        sums = np.kron(np.eye(_GROUP), np.ones((3, 1)))  # (12, 4): squared norm per vertex
        spread = np.ascontiguousarray(sums.T)  # (4, 12): one factor back to x, y, z
        s4 = src[:head].reshape(-1, 3 * _GROUP)
        o4 = out[:head].reshape(-1, 3 * _GROUP)
        rows = min(_BLOCK, s4.shape[0])
        sq_buf = np.empty((rows, 3 * _GROUP))
        nrm_buf = np.empty((rows, _GROUP))
        fac_buf = np.empty((rows, 3 * _GROUP))
        for i in range(0, s4.shape[0], _BLOCK):
            ob = o4[i : i + _BLOCK]
            b = ob.shape[0]
            sq, nrm, fac = sq_buf[:b], nrm_buf[:b], fac_buf[:b]
            np.matmul(s4[i : i + _BLOCK], big, out=ob)
            np.multiply(ob, ob, out=sq)
            np.matmul(sq, sums, out=nrm)
            # 1/|n|; a zero normal gives 1/sqrt(tiny) * 0 = 0, no division by zero
            np.maximum(nrm, np.finfo(np.float64).tiny, out=nrm)
            np.sqrt(nrm, out=nrm)
            np.divide(1.0, nrm, out=nrm)
            np.matmul(nrm, spread, out=fac)
            ob *= fac
    if head < n:
        tail = src[head:] @ inv
        norm = np.linalg.norm(tail, axis=1, keepdims=True)
        out[head:] = np.divide(tail, norm, out=np.zeros_like(tail), where=norm > 0)
    return out


def reversed_corner_order(face_counts: ArrayLike) -> NDArray[np.int64]:
    """Permutation of the face-corner list that reverses every face and keeps its first
    corner: corner j of a face of n corners takes corner (n - j) mod n."""
    counts = np.asarray(face_counts, dtype=np.int64)
    total = int(counts.sum())
    if counts.size and np.all(counts == counts[0]) and counts[0] > 0:
        k = int(counts[0])
        local = (k - np.arange(k)) % k
        return (np.arange(total, dtype=np.int64).reshape(-1, k)[:, local]).reshape(-1)
    offsets = np.cumsum(counts) - counts
    face = np.repeat(np.arange(counts.shape[0], dtype=np.int64), counts)
    j = np.arange(total, dtype=np.int64) - offsets[face]
    n = counts[face]
    return offsets[face] + (n - j) % n


def _swap_last_two(tri: NDArray[np.generic]) -> NDArray[np.generic]:
    """A copy of (T, 3, ...) corners as a c b (a block copy and two column moves: faster
    than fancy indexing)."""
    out = tri.copy()
    out[:, 1] = tri[:, 2]
    out[:, 2] = tri[:, 1]
    return out


def reverse_winding(mesh: Mesh) -> Mesh:
    """The mesh with every face's winding reversed (first corner kept); face-varying
    normals, UVs and colours follow their corners. Other arrays are shared."""
    changes: dict[str, object] = {}
    if mesh.is_triangles:
        changes["face_indices"] = _swap_last_two(mesh.face_indices.reshape(-1, 3)).reshape(-1)
        perm = None
    else:
        perm = reversed_corner_order(mesh.face_counts)
        changes["face_indices"] = mesh.face_indices[perm]
    for attr in ("normals", "uvs", "colors"):
        data = getattr(mesh, attr)
        if data is not None and getattr(mesh, f"{attr}_interp") == "faceVarying":
            if perm is None:
                corners = data.reshape(-1, 3, data.shape[1])
                changes[attr] = _swap_last_two(corners).reshape(data.shape)
            else:
                changes[attr] = data[perm]
    return mesh.replace(**changes)


def bake(mesh: Mesh, matrix: ArrayLike) -> Mesh:
    """A new mesh: ``matrix`` (4, 4, column vectors) applied to vertices and normals, the
    winding reversed when det < 0 (see the module docstring). ``mesh`` is not modified."""
    m, det = check_bakeable(matrix)
    changes: dict[str, object] = {"vertices": transform_points_fast(mesh.vertices, m)}
    if mesh.normals is not None:
        changes["normals"] = transform_normals_fast(mesh.normals, m)
    baked = mesh.replace(**changes)
    if det < 0:
        baked = reverse_winding(baked)
    return baked


_F32_MAX = float(np.finfo(np.float32).max)
_F32_TINY = float(np.finfo(np.float32).tiny)


def _box(meshes: Sequence[Mesh]) -> tuple[Array, Array] | None:
    """(min, max) corners of the meshes' joint bounding box (None without vertices); NaN
    coordinates propagate."""
    los, his = [], []
    for m in meshes:
        if m.n_vertices:
            los.append(_columns(np.min, m.vertices))
            his.append(_columns(np.max, m.vertices))
    if not los:
        return None
    return np.min(los, axis=0), np.max(his, axis=0)


_WIDE = 256  # rows per reduction step in _columns


def _columns(fn: object, v: Array) -> Array:
    """``fn(v, axis=0)`` for v (n, 3) with NaN propagating: reduced over rows of 256
    vertices first (numpy reduces a C-ordered (n, 3) array along axis 0 three values at
    a time, many times slower than along rows of 768)."""
    n = v.shape[0]
    head = n - n % _WIDE
    if head == 0 or not v.flags.c_contiguous:
        return fn(v, axis=0)  # type: ignore[operator]
    wide = fn(v[:head].reshape(-1, 3 * _WIDE), axis=0).reshape(_WIDE, 3)  # type: ignore[operator]
    return fn(np.concatenate([wide, v[head:]]), axis=0)  # type: ignore[operator]


def check_float32_result(before: Sequence[Mesh], after: Sequence[Mesh]) -> None:
    """XformtreeError unless baked meshes survive the 32-bit floats mesh files store:
    every coordinate finite and within float32 range (no inf vertices), and the geometry
    not collapsed (the input had an extent, the output's float32 vertices have none: all
    extents 0 or below float32's smallest normal number). Casting is monotonic, so the
    float32 box is the cast of the float64 box: two reductions per mesh, no copy."""
    box = _box(after)
    if box is None:
        return
    lo, hi = box
    top = float(max(np.max(np.abs(lo)), np.max(np.abs(hi))))
    if not top <= _F32_MAX:  # also NaN
        raise XformtreeError(
            f"the transformed vertices overflow 32-bit floats (largest coordinate {top:.3g}, "
            f"the limit is {_F32_MAX:.3g}): the output would hold inf vertices"
        )
    old = _box(before)
    had = float(np.max(old[1] - old[0])) if old is not None else 0.0
    has = float(np.max(hi.astype(np.float32).astype(np.float64) - lo.astype(np.float32)))
    if had > 0 and not has > _F32_TINY:
        raise XformtreeError(
            f"the transform collapses the geometry to a point in 32-bit floats (extent "
            f"{had:.3g} becomes {has:.3g}): the output would have no shape"
        )
