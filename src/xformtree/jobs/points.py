"""Transforming streamed rows of x, y, z between frames (``xft points``).

Conventions (docs/reference.md): column vectors, ``a2b`` maps coordinates in frame A to frame B.
Points have w = 1 (``A·p + t``), vectors w = 0 (``A·v``, translation ignored), normals
transform by the inverse transpose of the linear part and are renormalized (a zero normal
stays zero), so they stay perpendicular to transformed tangents under non-uniform scale
and shear.

Rows stream in chunks from :func:`xformtree.io.textrows.iter_row_chunks`: each chunk is one
(n, 3) array transformed at once, so output can start before the input ends; at a bad row
every good row before it is yielded first, then the error names ``NAME:LINE``.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, BinaryIO

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from ..io.textrows import iter_row_chunks
from ..transform.affine import check_affine, normal_matrix

if TYPE_CHECKING:
    from ..scene.model import Scene

__all__ = ["KINDS", "RowTransform", "frame_change", "iter_transformed_rows"]

Array = NDArray[np.float64]

#: What the rows are: points (w = 1), vectors (directions, w = 0), normals.
KINDS = ("points", "vectors", "normals")


def frame_change(scene: Scene, from_path: str, to_path: str, time: float | None = None) -> Array:
    """``W_TO⁻¹·W_FROM`` (see :func:`xformtree.scene.queries.relative_matrix`), refused
    with an error naming the prim when a projective local (USD's transform ops allow one)
    makes it projective: rows are transformed by affine matrices only."""
    from ..scene.queries import relative_matrix

    a2b = relative_matrix(scene, from_path, to_path, time)
    if not (a2b[3] != (0.0, 0.0, 0.0, 1.0)).any():
        return a2b
    for path in (from_path, to_path):
        src = scene.projective_source(scene.index(path), time)
        if src is not None:
            raise XformtreeError(
                "its local matrix is projective (last row "
                f"{' '.join(f'{x:g}' for x in scene.local(time)[src, 3])}), so the frame change "
                f"from {from_path} to {to_path} is too: rows are transformed by affine matrices "
                "only",
                file=scene.source,
                prim=scene.path(src),
            )
    raise XformtreeError(f"the frame change from {from_path} to {to_path} is not affine")


class RowTransform:
    """One a2b matrix prepared for a kind of row: ``apply(rows (n, 3)) -> (n, 3)``.

    For normals the inverse transpose is computed once here; a singular linear part is an
    error (normals have no image under it).
    """

    def __init__(self, a2b: ArrayLike, kind: str = "points") -> None:
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        m = check_affine(a2b, "frame change")
        self.kind = kind
        self.translation = m[:3, 3].copy()
        if kind == "normals":
            self.linear = normal_matrix(m, "the frame change")
        else:
            self.linear = m[:3, :3].copy()

    def apply(self, rows: ArrayLike) -> Array:
        """Transform (n, 3) rows (row vectors in the array; the math is column vectors:
        out_i = L·row_i, computed as rows·Lᵀ)."""
        r = np.asarray(rows, dtype=np.float64).reshape(-1, 3)
        out = r @ self.linear.T
        if self.kind == "points":
            out += self.translation
        elif self.kind == "normals":
            norm = np.linalg.norm(out, axis=1, keepdims=True)
            out = np.divide(out, norm, out=np.zeros_like(out), where=norm > 0)
        return out


def iter_transformed_rows(
    source: int | BinaryIO, a2b: ArrayLike, kind: str = "points", *, name: str = "<stdin>"
) -> Iterator[Array]:
    """Transformed (n, 3) blocks of the rows of ``source`` (a file descriptor or a binary
    file), one per chunk as it arrives. The matrix is checked here, before anything is
    read; iterating raises XformtreeError at a bad row after every good row before it."""
    transform = RowTransform(a2b, kind)
    return _blocks(source, transform, name)


def _blocks(source: int | BinaryIO, transform: RowTransform, name: str) -> Iterator[Array]:
    for chunk in iter_row_chunks(source, 3, name=name, columns=("x", "y", "z")):
        yield transform.apply(chunk.values)
