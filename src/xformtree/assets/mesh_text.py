"""Shared pieces of the OBJ, PLY, STL and OFF edits: the transform of points and normals,
numbers parsed and written a block at a time, and line bookkeeping for text formats.

Conventions: column vectors, ``p' = A·p + t`` for points and ``n' = A⁻ᵀ·n`` renormalized
for normals (:mod:`xformtree.mesh.bake`); a mirror (``det(A) < 0``) reverses every face's
winding keeping its first corner. Numbers are written as the shortest text that reads back
as the same float64 (``repr``), or with 9 significant digits (which read back as the same
float32) for 32-bit properties.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import chain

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
    "Text",
    "floats",
    "join_rows",
    "keep_indent",
    "reversed_columns",
    "Block",
    "reverse_faces",
    "rewrite",
    "split_lines",
    "table",
    "words",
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
    if b"\r" not in data:
        return raw, ends
    lines = []
    for i, line in enumerate(raw):
        if line.endswith(b"\r"):
            lines.append(line[:-1])
            ends[i] = b"\r" + ends[i]
        else:
            lines.append(line)
    return lines, ends


class Text:
    """A text file as an array of lines (numpy objects, without their ends) that edits
    replace a block of rows at a time; :meth:`join` gives the bytes back, every line end
    as it was. ``head`` (n, 3) holds each line's first three bytes (0 past its end), so
    statements are found with array comparisons, not a Python test per line."""

    def __init__(self, data: bytes) -> None:
        lines, ends = split_lines(data)
        self.lines = np.empty(len(lines), dtype=object)
        self.lines[:] = lines
        uniform = len(set(ends[:-1])) <= 1
        self.ends: list[bytes] | bytes = (ends[0] if len(ends) > 1 else b"\n") if uniform else ends
        self.last = ends[-1]
        lens = np.fromiter(map(len, lines), dtype=np.int64, count=len(lines))
        end_len = np.array([len(e) for e in ends]) if not uniform else len(self.ends)
        starts = np.cumsum(lens + end_len) - (lens + end_len)
        buf = np.frombuffer(data + b"\0\0\0", dtype=np.uint8)
        self.head = np.zeros((len(lines), 3), dtype=np.uint8)
        for j in range(3):
            self.head[:, j] = np.where(lens > j, buf[starts + j], 0)

    def __len__(self) -> int:
        return int(self.lines.shape[0])

    def starting(self, word: bytes) -> NDArray[np.int64]:
        """Indices of the lines whose first word is ``word`` (up to 2 bytes) at column 1;
        indented lines are found by :meth:`indented`."""
        h = self.head
        hit = np.ones(len(self), dtype=bool)
        for j, c in enumerate(word):
            hit &= h[:, j] == c
        sep = h[:, len(word)]
        return np.flatnonzero(hit & ((sep == 32) | (sep == 9)))

    def indented(self) -> NDArray[np.int64]:
        """Indices of the lines that start with a space or a tab."""
        return np.flatnonzero((self.head[:, 0] == 32) | (self.head[:, 0] == 9))

    def join(self) -> bytes:
        if isinstance(self.ends, bytes):
            return self.ends.join(self.lines.tolist()[:-1]) + (
                self.ends + self.lines[-1] + self.last if len(self) > 1 else self.lines[-1]
            )
        return b"".join(a + b for a, b in zip(self.lines.tolist(), self.ends, strict=True))


def table(rows: Sequence[bytes]) -> np.ndarray | None:
    """Rows of words as an (n, w) object array of bytes when every row has w words;
    None otherwise. The words are split in one call over all rows and counted per row
    with array code (a word starts where a non-space follows a space)."""
    n = len(rows)
    if n == 0:
        return None
    joined = b"\n".join(rows)
    flat = joined.split()
    if len(flat) % n:
        return None
    buf = np.frombuffer(joined, dtype=np.uint8)
    space = (buf == 32) | (buf == 9) | (buf == 10) | (buf == 13) | (buf == 11) | (buf == 12)
    starts = ~space
    starts[1:] &= space[:-1]
    row = np.searchsorted(np.flatnonzero(buf == 10), np.flatnonzero(starts))
    per_row = np.bincount(row, minlength=n)
    w = len(flat) // n
    if not np.all(per_row == w):
        return None
    out = np.empty(len(flat), dtype=object)
    out[:] = flat
    return out.reshape(n, w)


def _objects(rows: list[list[bytes]], w: int) -> np.ndarray:
    """Word rows of one width w as an (n, w) object array."""
    flat = list(chain.from_iterable(rows))
    out = np.empty(len(flat), dtype=object)
    out[:] = flat
    return out.reshape(len(rows), w)


def words(values: Array, fmt: str = "%r") -> np.ndarray:
    """Numbers (n, k) as an (n, k) object array of texts: ``%r`` (the shortest text that
    reads back as the same float64), ``%.9g`` (reads back as the same float32) or ``%d``."""
    n, k = values.shape
    flat = ((fmt + "\n") * (n * k) % tuple(values.ravel().tolist())).encode("ascii")
    out = np.empty(n * k, dtype=object)
    out[:] = flat.split(b"\n")[: n * k]
    return out.reshape(n, k)


def join_rows(tab: np.ndarray) -> list[bytes]:
    """Each row of an (n, w) object array of words joined by single spaces."""
    n, w = tab.shape
    if n == 0:
        return []
    fmt = b" ".join([b"%b"] * w) + b"\n"
    return (fmt * n % tuple(tab.ravel().tolist())).split(b"\n")[:n]


def reversed_columns(w: int, first: int, k: int) -> list[int]:
    """Column order reversing the k corner columns from ``first`` (the first one kept)."""
    cols = list(range(w))
    cols[first : first + k] = [first, *range(first + k - 1, first, -1)]
    return cols


class Block:
    """The words of some lines of a :class:`Text`: an (n, w) object array when every line
    has w words, else a list of word lists."""

    def __init__(self, text: Text, idx: NDArray[np.int64], cols: Sequence[int], path: str):
        self.text, self.idx, self.path = text, idx, path
        sel = text.lines[idx].tolist()
        tab = table(sel)
        self.tab = tab if tab is not None and tab.shape[1] > max(cols) else None
        self.rows = None if self.tab is not None else [r.split() for r in sel]

    def numbers(self, cols: Sequence[int]) -> Array:
        """Columns ``cols`` as float64 (n, len(cols)); XformtreeError naming a bad line."""
        if self.tab is not None:
            try:
                return self.tab[:, list(cols)].astype(np.float64)
            except ValueError:
                self.rows = [list(r) for r in self.tab]
        lines = (self.idx + 1).tolist()
        return np.concatenate(
            [floats(self.rows, c, 1, self.path, lines) for c in cols],
            axis=1,  # type: ignore[arg-type]
        )

    def put(self, cols: Sequence[int], texts: np.ndarray) -> None:
        """Columns ``cols`` replaced by ``texts`` (n, len(cols)) words."""
        if self.tab is not None:
            self.tab[:, list(cols)] = texts
            return
        for r, w in zip(self.rows or [], texts.tolist(), strict=True):
            for j, c in enumerate(cols):
                r[c] = w[j]

    def store(self) -> None:
        """The lines written back (single spaces, each line's indentation kept)."""
        if self.tab is not None:
            out = join_rows(self.tab)
        else:
            out = [b" ".join(r) for r in self.rows or []]
        new_lines = np.empty(len(out), dtype=object)
        new_lines[:] = out
        keep_indent(self.text, self.idx, new_lines)


def rewrite(
    text: Text,
    idx: NDArray[np.int64],
    cols: Sequence[int],
    fn: Callable[[Array], Array],
    path: str,
    fmt: str = "%r",
) -> None:
    """Replace columns ``cols`` of the lines ``idx`` (numbers) with ``fn(values)`` (an
    (n, len(cols)) float64 array in, the same shape out) written with ``fmt`` (see
    :func:`words`), keeping the other words and each line's indentation."""
    if idx.size == 0:
        return
    block = Block(text, idx, cols, path)
    new = fn(block.numbers(cols))
    if not np.isfinite(new).all():
        raise XformtreeError("the transformed values are not finite", file=path)
    block.put(cols, words(new, fmt))
    block.store()


def reverse_faces(text: Text, idx: NDArray[np.int64], first: int, counted: bool) -> None:
    """Reverse the corner words of face lines (first corner kept): corners start at word
    ``first``; ``counted``: word 0 says how many (OFF, PLY), else every word from
    ``first`` on is a corner (OBJ). Words after the corners are kept."""
    if idx.size == 0:
        return
    sel = text.lines[idx].tolist()
    whole = table(sel)
    if whole is not None:
        split: list[list[bytes]] = []
        widths = np.full(len(sel), whole.shape[1], dtype=np.int64)
    else:
        split = list(map(bytes.split, sel))
        widths = np.fromiter(map(len, split), dtype=np.int64, count=len(split))
    for w in np.unique(widths).tolist():
        g = np.flatnonzero(widths == w)
        if whole is not None:
            tab = whole
        else:
            tab = _objects([split[j] for j in g.tolist()], w)
        if counted:
            try:
                ks = tab[:, 0].astype(np.int64)
            except ValueError:
                raise XformtreeError(
                    "expected a face row: a vertex count, then the indices",
                    file=None,
                    line=int(idx[g[0]]) + 1,
                ) from None
        else:
            ks = np.full(g.size, w - first, dtype=np.int64)
        for k in np.unique(ks).tolist():
            if k < 3 or first + k > w:
                continue
            sub = np.flatnonzero(ks == k)
            rows = tab[sub][:, reversed_columns(w, first, k)]
            new_lines = np.empty(sub.size, dtype=object)
            new_lines[:] = join_rows(rows)
            keep_indent(text, idx[g[sub]], new_lines)


def keep_indent(text: Text, idx: NDArray[np.int64], new_lines: np.ndarray) -> None:
    """Put ``new_lines`` at ``idx``, each with the indentation its old line had."""
    ind = (text.head[idx, 0] == 32) | (text.head[idx, 0] == 9)
    for j in np.flatnonzero(ind).tolist():
        old = text.lines[idx[j]]
        new_lines[j] = old[: len(old) - len(old.lstrip())] + new_lines[j]
    text.lines[idx] = new_lines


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
