"""Column selection for streamed numeric rows: a header line, picked columns, kept columns.

A stream of rows may carry more columns than a conversion reads (a time stamp, an id):
``open_columns`` optionally reads one header line, resolves the picked columns (header
names or 1-based indices) and returns a :class:`ColumnLayout` with the row chunks (read
by :func:`~xformtree.io.textrows.iter_row_chunks`, numbered from the true first line).
The layout picks the converted columns from each chunk and, when the other columns are
kept, puts the converted values in the place of the picked ones: with picked columns
2, 3, 4 of ``t a b c id`` and a 4-number result, the output is ``t w x y z id``.
Every column of a row must be a number (kept ones too).
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from .textrows import MAX_LINE_BYTES, RowChunk, _reader, iter_row_chunks

__all__ = ["ColumnLayout", "open_columns"]

_SPLIT = re.compile(r"\s*,\s*|\s+")


@dataclass(frozen=True)
class ColumnLayout:
    """Where the picked columns are in rows of ``total`` numbers.

    ``picks`` are 0-based column indices in the order the conversion reads them;
    ``names`` the header's names (None without a header); ``keep`` whether the other
    columns are passed through.
    """

    total: int
    picks: tuple[int, ...]
    names: tuple[str, ...] | None = None
    keep: bool = False

    @property
    def kept(self) -> tuple[int, ...]:
        """0-based indices of the columns passed through, in input order ((): none)."""
        if not self.keep:
            return ()
        chosen = set(self.picks)
        return tuple(i for i in range(self.total) if i not in chosen)

    def name(self, i: int) -> str:
        """The header name of column ``i`` (0-based), or ``c<i+1>`` without a header."""
        return self.names[i] if self.names is not None else f"c{i + 1}"

    def pick(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """The picked columns of rows ``(n, total)``, in pick order."""
        if self.picks == tuple(range(self.total)):
            return values
        return values[:, list(self.picks)]

    def _order(self, width: int) -> list[int]:
        """Column order of ``[rows, converted]``: kept columns in place, the converted
        block where the first picked column was."""
        first = min(self.picks)
        order: list[int] = []
        for i in self._slots():
            order += list(range(self.total, self.total + width)) if i == first else [i]
        return order

    def _slots(self) -> list[int]:
        """Output slots in order: kept columns and the first picked one (the block)."""
        first = min(self.picks)
        return sorted({*self.kept, first})

    def assemble(
        self, rows: NDArray[np.float64], converted: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Output rows: the converted values, with the kept columns around them in place."""
        if not self.keep:
            return converted
        both = np.concatenate([rows, converted.reshape(len(converted), -1)], axis=1)
        return both[:, self._order(both.shape[1] - self.total)]

    def out_columns(self, converted: Sequence[str]) -> list[str]:
        """Column names of :meth:`assemble`'s output, given the converted block's names."""
        if not self.keep:
            return list(converted)
        first = min(self.picks)
        out: list[str] = []
        for i in self._slots():
            out += list(converted) if i == first else [self.name(i)]
        return out


def _fields(line: str) -> list[str]:
    content = line.split("#", 1)[0].strip()
    return [f for f in _SPLIT.split(content) if f] if content else []


def _resolve(
    specs: Sequence[str], total: int, names: Sequence[str] | None, width: int, where: dict
) -> tuple[int, ...]:
    if len(specs) != width:
        raise XformtreeError(
            f"{len(specs)} columns picked ({', '.join(specs)}): expected {width}", **where
        )
    picks: list[int] = []
    for spec in specs:
        s = spec.strip()
        if names is not None and s in names:
            if list(names).count(s) > 1:
                raise XformtreeError(f"column name {s!r} appears twice in the header", **where)
            i = list(names).index(s)
        elif s.isdigit() and s.isascii():
            i = int(s) - 1
            if not 0 <= i < total:
                raise XformtreeError(
                    f"column {s}: expected a 1-based index from 1 to {total}", **where
                )
        else:
            have = f"the header has {', '.join(names)}" if names is not None else "no header"
            raise XformtreeError(
                f"column {s!r}: expected a header name or a 1-based index ({have})", **where
            )
        if i in picks:
            raise XformtreeError(f"column {s!r} picked twice", **where)
        picks.append(i)
    return tuple(picks)


class _Prefixed:
    """A binary source that first hands out ``head``, then reads on from ``read``."""

    def __init__(self, head: bytes, read: object) -> None:
        self.head = head
        self.read = read

    def read1(self, n: int) -> bytes:
        if self.head:
            out, self.head = self.head[:n], self.head[n:]
            return out
        return self.read(n)  # type: ignore[operator]


def open_columns(
    source: object,
    width: int,
    *,
    header: bool = False,
    columns: Sequence[str] | None = None,
    keep: bool = False,
    name: str = "<stdin>",
    labels: Sequence[str] | None = None,
) -> tuple[ColumnLayout, Iterator[RowChunk]]:
    """Read the header (if ``header``), resolve ``columns``, return the layout and chunks.

    ``width`` is how many numbers the conversion reads per row (``labels`` names them).
    Without ``columns`` the rows must have exactly ``width`` numbers. With ``columns``
    the row width is the header's (or, without a header, the first data line's) and
    every row must have it. Errors name ``name:LINE``.
    """
    read = _reader(source)  # type: ignore[arg-type]
    head = b""
    names: tuple[str, ...] | None = None
    first_line = 1
    if header or columns:
        # Read up to the header line, or (no header) the first line that holds data.
        while True:
            lines = head.split(b"\n")
            done = len(lines) > 1 if header else any(_fields(x.decode()) for x in lines[:-1])
            if done:
                break
            data = read(1 << 16)
            if not data:
                break
            head += data
            if len(head) > MAX_LINE_BYTES and b"\n" not in head:
                raise XformtreeError(f"line longer than {MAX_LINE_BYTES} bytes", file=name, line=1)
        if head.startswith(b"\xef\xbb\xbf"):
            head = head[3:]
        if header:
            line, _, head = head.partition(b"\n")
            names = tuple(_fields(line.decode("utf-8", errors="replace")))
            first_line = 2
    total = width
    picks = tuple(range(width))
    if columns:
        where = {"file": name, "line": 1}
        if names is not None:
            total = len(names)
        else:
            text = head.decode("utf-8", errors="replace")
            data_lines = [x for x in text.split("\n") if _fields(x)]
            total = len(_fields(data_lines[0])) if data_lines else width
        picks = _resolve(columns, total, names, width, where)
    layout = ColumnLayout(total, picks, names, keep)
    row_labels = list(names) if names is not None and len(names) == total else None
    if row_labels is None and total == width:
        row_labels = list(labels) if labels else None
    chunks = iter_row_chunks(
        _Prefixed(head, read), total, name=name, columns=row_labels, first_line=first_line
    )
    return layout, chunks
