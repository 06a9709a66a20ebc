"""Shared pieces of the OBJ, PLY, STL and OFF edits: the transform of points and normals,
numbers parsed and written a block at a time, and line bookkeeping for text formats.

Conventions: column vectors, ``p' = A·p + t`` for points and ``n' = A⁻ᵀ·n`` renormalized
for normals (:mod:`xformtree.mesh.bake`); a mirror (``det(A) < 0``) reverses every face's
winding keeping its first corner. Numbers are written as the shortest text that reads back
as the same float64 (``repr``), or as the same float32 for 32-bit properties.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from ..mesh.bake import (
    check_bakeable,
    check_float32_result,
    transform_normals_fast,
    transform_points_fast,
)
from ..mesh.model import Mesh

__all__ = [
    "Edit",
    "floats",
    "format_rows",
    "split_lines",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Edit:
    """The transform of one edit: ``m`` (4, 4), whether it mirrors (``det < 0``)."""

    m: Array
    mirror: bool

    @classmethod
    def of(cls, matrix: Array) -> Edit:
        m, det = check_bakeable(matrix)
        return cls(m, det < 0)

    def points(self, p: Array) -> Array:
        """``A·p + t``; XformtreeError if the result is not finite, overflows 32-bit floats
        or collapses the points to one (the checks of :func:`check_float32_result`)."""
        out = transform_points_fast(p, self.m)
        empty = np.zeros(0, dtype=np.int64)
        check_float32_result([Mesh("", p, empty, empty)], [Mesh("", out, empty, empty)])
        return out

    def normals(self, n: Array) -> Array:
        return transform_normals_fast(n, self.m)


def split_lines(data: bytes) -> tuple[list[bytes], list[bytes]]:
    """``data`` as lines without their ends, and each line's end (``\\n``, ``\\r\\n`` or
    empty for a last line without one), so that a file is written back byte for byte."""
    raw = data.split(b"\n")
    ends = [b"\n"] * (len(raw) - 1) + [b""]
    lines = []
    for i, line in enumerate(raw):
        if line.endswith(b"\r"):
            lines.append(line[:-1])
            ends[i] = b"\r" + ends[i]
        else:
            lines.append(line)
    return lines, ends


def floats(
    rows: Sequence[Sequence[bytes]], start: int, width: int, path: str, lines: Sequence[int]
) -> Array:
    """Columns ``start:start+width`` of token rows as a float64 (n, width) array, parsed
    in one call. XformtreeError naming the first bad line (1-based numbers in ``lines``)."""
    n = len(rows)
    if n == 0:
        return np.zeros((0, width))
    stop = start + width
    flat = [t for r in rows for t in r[start:stop]]
    if len(flat) == n * width:
        try:
            return np.array(flat, dtype=np.float64).reshape(n, width)
        except ValueError:
            pass
    for r, line in zip(rows, lines, strict=True):  # find the line to name
        cols = r[start:stop]
        try:
            if len(cols) != width:
                raise ValueError
            [float(c) for c in cols]
        except ValueError:
            got = b" ".join(r).decode("utf-8", "replace")
            raise XformtreeError(
                f"expected {width} numbers from column {start + 1}, got {got!r}",
                file=path,
                line=line,
            ) from None
    raise XformtreeError("unreadable numbers", file=path)  # not reached


def format_rows(values: Array, single: bool = False) -> list[bytes]:
    """One text row of space-separated numbers per row of ``values`` (n, k): the shortest
    text that reads back as the same float64, or with ``single`` as the same float32."""
    n, k = values.shape
    if n == 0:
        return []
    if single:
        text = ("%.9g " * (k - 1) + "%.9g\n") * n % tuple(values.ravel().tolist())
    else:
        text = ("%r " * (k - 1) + "%r\n") * n % tuple(values.ravel().tolist())
    return text.encode("ascii").split(b"\n")[:n]
