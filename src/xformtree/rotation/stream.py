"""Rotations given as text: one row of fields, or a stream of rows (``xft rot``).

The numbers come with the precision they were written with, and that decides the
tolerance: a matrix (or quaternion) printed with n decimals is judged against
max(1e-6, 3·10^-n) (``input_tolerance``), so this tool's own 6-decimal output converts
back. Only rows beyond 1e-6 have their decimals read, so exact input costs nothing extra.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import BinaryIO

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from ..io.textrows import RowChunk, field_decimals, iter_row_chunks
from .matrix import ORTHONORMAL_TOL, input_tolerance
from .registry import REPRESENTATIONS, Conventions, Converted, convert_rotations, input_deviation

__all__ = ["convert_fields", "convert_stream", "fields_tolerance"]

#: Above this many rows beyond 1e-6 in one block, the block's finest precision is used
#: for all of them (one regex pass) instead of reading each row's own decimals.
_PER_ROW_LIMIT = 256


def fields_tolerance(fields: Sequence[str]) -> float:
    """The tolerance for one rotation written as ``fields`` (see ``input_tolerance``)."""
    if isinstance(fields, str) or not all(isinstance(f, str) for f in fields):
        raise XformtreeError(f"expected `fields` to be a sequence of strings, got {fields!r}")
    return float(input_tolerance(field_decimals(fields)))


def convert_fields(
    values: NDArray[np.float64], fields: Sequence[str], src: str, dst: str, conv: Conventions
) -> Converted:
    """One rotation: ``values`` (width,) parsed from the text ``fields``."""
    return convert_rotations(values[None, :], src, dst, conv, tol=fields_tolerance(fields))


def _tolerances(
    chunk: RowChunk, values: NDArray[np.float64], src: str, conv: Conventions
) -> NDArray[np.float64] | float:
    suspect = input_deviation(values, src, conv) > ORTHONORMAL_TOL
    if not suspect.any():
        return ORTHONORMAL_TOL
    tol = np.full(len(chunk), ORTHONORMAL_TOL)
    idx = np.flatnonzero(suspect)
    if idx.size <= _PER_ROW_LIMIT:
        tol[idx] = input_tolerance(chunk.decimals(idx))
    else:
        tol[idx] = input_tolerance(chunk.max_decimals())
    return tol


def convert_stream(
    source: int | BinaryIO | None,
    src: str,
    dst: str,
    conv: Conventions,
    *,
    name: str = "<stdin>",
    chunks: Iterable[RowChunk] | None = None,
    pick: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = None,
) -> Iterator[tuple[Converted, RowChunk]]:
    """Convert the rows of ``source`` block by block, as soon as lines arrive.

    Yields (converted rows, the input block: its ``line_of`` locates a flagged row). At
    the first bad row the good rows before it are yielded first, then XformtreeError (or
    its subclass) is raised with ``file=name`` and the row's line.

    ``chunks`` replaces reading ``source`` (rows opened elsewhere, e.g. with a header and
    picked columns: :func:`xformtree.io.columns.open_columns`); ``pick`` takes the
    rotation's columns out of each block's rows.
    """
    rep = REPRESENTATIONS[src]
    if chunks is None:
        chunks = iter_row_chunks(source, rep.width, name=name, columns=rep.columns(conv))
    for chunk in chunks:
        values = chunk.values if pick is None else pick(chunk.values)
        tol = _tolerances(chunk, values, src, conv)
        try:
            res = convert_rotations(values, src, dst, conv, tol=tol)
        except XformtreeError as e:
            if e.index is None:
                raise
            if e.index > 0:  # every good row before the bad one goes out first
                head = np.broadcast_to(tol, (len(chunk),))[: e.index]
                good = convert_rotations(values[: e.index], src, dst, conv, tol=head)
                yield good, chunk.head(e.index)
            raise type(e)(e.message, file=name, line=chunk.line_of(e.index)) from None
        yield res, chunk
