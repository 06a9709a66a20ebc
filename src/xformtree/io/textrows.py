"""Chunked reader of numeric text rows (stdin, pipes, files), with ``<stdin>:N`` errors.

Format: one row per line, numbers separated by spaces, tabs or commas (``10 20 30``,
``10,20,30``, ``10, 20, 30``). Blank lines and ``#`` comments (whole-line or trailing) are
skipped. Line numbers are 1-based and count every line, skipped ones included.

Streaming: :func:`iter_row_chunks` reads whatever the source has available (up to
``chunk_bytes``), parses the complete lines of that read as one ``(n, width)`` float64
array and yields it, so output can start before the input ends and a million rows never
become a million Python objects. The fast path reads a block of plain rows (one space or
one comma between numbers, nothing else) as one JSON array with orjson (a correctly
rounded parser several times faster than ``strtod`` on full-precision numbers), checking
the row widths on the bytes; anything else (comments, blank lines, tabs, runs of spaces,
``inf``, ``.5``) goes to numpy's C parser (``np.loadtxt``); when that fails too, the block
is re-scanned line by line to find the first bad line. The rows before
a bad line are yielded first, then :class:`~xformtree.errors.XformtreeError` is raised
with ``file``/``line`` set, so a caller writes every good row before it reports the error.
"""

from __future__ import annotations

import io
import os
import re
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import BinaryIO

import numpy as np

from xformtree.errors import XformtreeError

__all__ = ["RowChunk", "field_decimals", "iter_row_chunks", "parse_number", "parse_rows"]

#: Default read size: whatever is available, at most this many bytes per read.
CHUNK_BYTES = 1 << 20
#: A line longer than this is refused (no row of numbers is that long).
MAX_LINE_BYTES = 1 << 20

# A comma that does not separate two fields: ",," / leading / trailing comma on a line.
_EMPTY_FIELD = re.compile(r",[^\S\n]*(?:[,#]|$)|^[^\S\n]*,", re.MULTILINE)
_FIELD_SPLIT = re.compile(r"\s*,\s*|\s+")
_NUMBER = re.compile(
    r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)",
    re.IGNORECASE | re.ASCII,
)


class RowChunk:
    """A block of parsed rows: ``values`` ``(n, width)`` float64 and their line numbers.

    ``line_of(i)`` is the 1-based line of row ``i``. Without ``lines`` the rows are
    consecutive lines from ``first_line`` when ``dense``; else the line numbers are worked
    out from ``text`` (the block the rows came from) only when asked, by skipping blank
    and comment lines, so the common case costs nothing. ``decimals(rows)`` reads the
    digits the given rows were written with, again only when asked.
    """

    __slots__ = ("values", "first_line", "plain", "_given", "_raw", "_lines", "_dense")

    def __init__(
        self,
        values: np.ndarray,
        first_line: int,
        *,
        text: str | None = None,
        lines: np.ndarray | None = None,
        dense: bool | None = None,
        raw: bytes | None = None,
    ) -> None:
        self.values = values
        self.first_line = first_line
        self.plain = False  # read as plain rows: every line of the block is a row
        self._given = text
        self._raw = raw  # the block as UTF-8 bytes, decoded into text only when asked
        self._lines = lines
        self._dense = (text is None and raw is None) if dense is None else dense

    @property
    def _text(self) -> str | None:
        if self._given is None and self._raw is not None:
            self._given = self._raw.decode("utf-8", errors="replace")
        return self._given

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def line_of(self, index: int) -> int:
        """1-based line number of row ``index`` of this chunk."""
        if self._lines is None:
            if self._dense or self._text is None:
                return self.first_line + int(index)
            self._lines = _data_line_numbers(self._text, self.first_line)
        return int(self._lines[index])

    def head(self, n: int) -> RowChunk:
        """The first ``n`` rows, with the same line numbering."""
        return RowChunk(
            self.values[:n],
            self.first_line,
            text=self._given,
            lines=self._lines,
            dense=self._dense,
            raw=self._raw,
        )

    def decimals(self, rows: Sequence[int] | np.ndarray) -> np.ndarray:
        """``field_decimals`` of the given rows' lines (-1: exact; -1 too without text)."""
        if self._text is None:
            return np.full(len(rows), -1, dtype=np.int64)
        lines = self._text.split("\n")
        out = [
            field_decimals(
                _FIELD_SPLIT.split(_content(lines[self.line_of(int(i)) - self.first_line]))
            )
            for i in rows
        ]
        return np.asarray(out, dtype=np.int64)

    def max_decimals(self) -> int:
        """``field_decimals`` over the whole block (-1 without text)."""
        if self._text is None:
            return -1
        return field_decimals(_DECIMAL_FIELD.findall(self._text))


_DECIMAL_FIELD = re.compile(r"[0-9]*\.[0-9]*(?:[eE][+-]?[0-9]+)?")
_POINT = re.compile(r"\.([0-9]*)(?:[eE]([+-]?[0-9]+))?")


def field_decimals(fields: Sequence[str]) -> int:
    """The digits after the decimal point of the most precise field (less its exponent:
    ``7.07e-01`` has 3), the precision a row was written with (trailing zeros may have been
    trimmed from the others); -1 when no field has a point (exact integers)."""
    best = -1
    for f in fields:
        m = _POINT.search(f)
        if m is not None:
            best = max(best, len(m.group(1)) - int(m.group(2) or 0), 0)
    return best


def _data_line_numbers(text: str, first_line: int) -> np.ndarray:
    """Line numbers of the lines of ``text`` that hold data (not blank, not a comment)."""
    nums = [first_line + k for k, raw in enumerate(text.split("\n")) if _content(raw)]
    return np.asarray(nums, dtype=np.int64)


def _content(raw: str) -> str:
    return raw.split("#", 1)[0].strip()


def parse_number(token: str) -> float:
    """One number in the row grammar (decimal, exponent, inf, nan); ValueError otherwise.

    Stricter than ``float()``: no underscores, no non-ASCII digits, no surrounding space.
    """
    if _NUMBER.fullmatch(token) is None:
        raise ValueError(f"{token!r} is not a number")
    return float(token)


def _describe_width(width: int, columns: Sequence[str] | None) -> str:
    what = f"{width} number{'s' if width != 1 else ''}"
    if columns:
        what += f" ({' '.join(columns)})"
    return what


def _json_table(space_to_comma: bool) -> bytes:
    """bytes.translate table: newline (and space) to comma, the bytes of plain rows kept,
    every other byte to NUL, which no JSON text may hold outside a string (and no string
    is left without its quotes): such a block fails to parse, it cannot read as numbers."""
    table = bytearray(256)
    for byte in b"0123456789+-.eE, \r":
        table[byte] = byte
    table[ord("\n")] = ord(",")
    if space_to_comma:
        table[ord(" ")] = ord(",")
    return bytes(table)


_TO_JSON = _json_table(False)  # comma-separated rows: lines become one array
_TO_JSON_SPACES = _json_table(True)
_INT_ENDS = np.frombuffer(b", \r]", dtype=np.uint8)  # what may follow a number in the text


def _parse_json(raw: bytes, width: int) -> np.ndarray | None:
    """Plain rows as one orjson array; None when the block is not plain rows of ``width``
    numbers (JSON numbers are a subset of the row grammar, so None means "look closer").

    Separators are one space, or commas (spaces around them allowed) when the block has
    any. A block with an integer ``-0`` is sent on (JSON reads it as 0, losing the sign).
    """
    import orjson

    if not raw or width < 1:
        return None
    closed = raw.endswith(b"\n")  # then the last newline's comma takes a 0 (read, dropped)
    comma = b"," in raw
    doc = b"[" + raw.translate(_TO_JSON if comma else _TO_JSON_SPACES) + (b"0]" if closed else b"]")
    try:
        values = orjson.loads(doc)
    except orjson.JSONDecodeError:
        return None
    data = np.frombuffer(raw, dtype=np.uint8)
    ends = np.flatnonzero(data == 10)  # where each row ends
    if not closed:
        ends = np.append(ends, len(raw))
    n = len(ends)
    if len(values) != n * width + closed:
        return None
    if width > 1:  # width - 1 separators on every line: between the row's end and the last
        seps = np.flatnonzero(data == (44 if comma else 32))
        if len(seps) != n * (width - 1):
            return None
        seps = seps.reshape(n, width - 1)
        if not ((seps[:, -1] < ends).all() and (seps[1:, 0] > ends[:-1]).all()):
            return None
    try:
        arr = np.fromiter(values, dtype=np.float64, count=n * width).reshape(n, width)
    except (TypeError, ValueError, OverflowError):
        return None
    if not arr.all() and _negative_zero_integer(doc):
        return None
    return arr


def _negative_zero_integer(doc: bytes) -> bool:
    """Whether the JSON text of numbers ``doc`` holds the integer ``-0`` (not ``-0.5``,
    ``-0e1``, ``1e-0``): a '-' then '0' then the end of the number, after no exponent."""
    d = np.frombuffer(doc, dtype=np.uint8)
    minus = np.flatnonzero(d == 45)
    minus = minus[d[minus + 1] == 48]  # valid JSON: a digit follows '-', ']' ends the text
    if not len(minus):
        return False
    ends = np.isin(d[minus + 2], _INT_ENDS)
    signed = (d[minus - 1] == 101) | (d[minus - 1] == 69)  # e-0, E-0: an exponent
    return bool((ends & ~signed).any())


def _parse_fast(text: str, width: int) -> np.ndarray | None:
    """``np.loadtxt`` on the whole block; None when anything is off (then scan slowly)."""
    if "," in text:
        if _EMPTY_FIELD.search(text):
            return None
        text = text.replace(",", " ")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data"
            arr = np.loadtxt(io.StringIO(text), dtype=np.float64, comments="#", ndmin=2)
    except ValueError:
        return None
    if arr.shape[0] == 0:
        return np.empty((0, width))
    if arr.shape[1] != width:
        return None
    return arr


def _parse_slow(
    text: str, width: int, first_line: int, name: str, columns: Sequence[str] | None
) -> tuple[RowChunk, XformtreeError | None]:
    """Line-by-line parse that stops at the first bad line (the reference for errors)."""
    rows: list[list[float]] = []
    lines: list[int] = []
    err: XformtreeError | None = None
    for k, raw in enumerate(text.split("\n")):
        content = _content(raw)
        if not content:
            continue
        line = first_line + k
        fields = _FIELD_SPLIT.split(content)
        if "" in fields:
            msg = "empty field (two commas in a row, or a comma at the start or end)"
            err = XformtreeError(msg, file=name, line=line)
            break
        if len(fields) != width:
            msg = f"expected {_describe_width(width, columns)}, got {len(fields)}"
            err = XformtreeError(msg, file=name, line=line)
            break
        try:
            row = [parse_number(f) for f in fields]
        except ValueError as exc:
            err = XformtreeError(str(exc), file=name, line=line)
            break
        rows.append(row)
        lines.append(line)
    values = np.array(rows, dtype=np.float64).reshape(len(rows), width)
    chunk = RowChunk(values, first_line, text=text, lines=np.asarray(lines, dtype=np.int64))
    return chunk, err


def parse_rows(
    text: str,
    width: int,
    *,
    first_line: int = 1,
    name: str = "<stdin>",
    columns: Sequence[str] | None = None,
    allow_nonfinite: bool = False,
) -> tuple[RowChunk, XformtreeError | None]:
    """Parse a block of complete lines into rows of ``width`` numbers.

    Returns the good rows (all of them, or every row before the first bad line) and the
    error for the first bad line (``file=name``, ``line=N``), or None. ``first_line`` is
    the line number of the block's first line. Non-finite values (nan, inf) are errors
    unless ``allow_nonfinite``. ``columns`` names the expected fields in messages.
    """
    raw = text.encode() if text.isascii() else None
    return _parse_block(raw, text, width, first_line, name, columns, allow_nonfinite)


def _parse_block(
    raw: bytes | None,
    text: str | None,
    width: int,
    first_line: int,
    name: str,
    columns: Sequence[str] | None,
    allow_nonfinite: bool,
) -> tuple[RowChunk, XformtreeError | None]:
    """``parse_rows`` of a block given as UTF-8 bytes, as text, or both."""
    arr = _parse_json(raw, width) if raw is not None else None
    if arr is not None:  # plain rows: every line a row, every value finite
        chunk = RowChunk(arr, first_line, text=text, raw=raw, dense=True)
        chunk.plain = True
        return chunk, None
    if text is None:
        assert raw is not None
        text = raw.decode("utf-8", errors="replace")
    arr = _parse_fast(text, width)
    if arr is not None:
        n_lines = text.count("\n") + (0 if text.endswith("\n") else 1)
        # Every line a row: row i is line first_line + i; else locate lines when asked.
        chunk = RowChunk(arr, first_line, text=text, dense=len(arr) == n_lines)
        err = None
    else:
        chunk, err = _parse_slow(text, width, first_line, name, columns)
    if not allow_nonfinite and len(chunk):
        finite = np.isfinite(chunk.values).all(axis=1)
        if not finite.all():
            bad = int(np.argmin(finite))
            row = chunk.values[bad]
            col = int(np.flatnonzero(~np.isfinite(row))[0])
            err = XformtreeError(
                f"non-finite value {float(row[col])!r} in column {col + 1}",
                file=name,
                line=chunk.line_of(bad),
            )
            chunk = chunk.head(bad)
    return chunk, err


def _reader(source: int | BinaryIO) -> Callable[[int], bytes]:
    """A ``read(n)`` that returns what is available now (blocking only for the first byte).

    For a file descriptor: one ``os.read``, then more reads while ``select`` says more is
    already waiting (a pipe hands out at most its buffer, 64 KiB, per read), so a fast
    producer gives few large chunks and a slow one gets each line through at once.
    """
    if isinstance(source, int):
        fd = source
        try:
            import select

            poll = select.poll()
            poll.register(fd, select.POLLIN)
        except (ImportError, AttributeError, OSError, ValueError):  # no poll() (Windows)
            poll = None

        def read_fd(n: int) -> bytes:
            data = os.read(fd, n)
            if poll is None or not data or len(data) >= n:
                return data
            parts, size = [data], len(data)
            while size < n and poll.poll(0):
                more = os.read(fd, n - size)
                if not more:
                    break
                parts.append(more)
                size += len(more)
            return b"".join(parts) if len(parts) > 1 else data

        return read_fd
    read1 = getattr(source, "read1", None)
    return read1 if read1 is not None else source.read


def iter_row_chunks(
    source: int | BinaryIO,
    width: int,
    *,
    name: str = "<stdin>",
    columns: Sequence[str] | None = None,
    chunk_bytes: int = CHUNK_BYTES,
    allow_nonfinite: bool = False,
    first_line: int = 1,
) -> Iterator[RowChunk]:
    """Yield the rows of ``source`` as :class:`RowChunk` blocks, as soon as lines arrive.

    ``source`` is a file descriptor (read with ``os.read``: whatever is available, up to
    ``chunk_bytes``) or a binary file object (``read1``/``read``). Every read's complete
    lines become one chunk; a final line without a newline is parsed at end of input.
    Text is UTF-8 (a leading BOM is ignored). At the first bad line the good rows before
    it are yielded, then :class:`XformtreeError` is raised naming ``name:LINE``.
    Empty chunks (only blank or comment lines) are not yielded. ``first_line`` is the
    line number of the source's first line (for a caller that has read a header itself).
    """
    read = _reader(source)
    pending = b""
    next_line = first_line
    first = True
    while True:
        data = read(chunk_bytes)
        eof = not data
        if eof:
            block, pending = pending, b""
        else:
            cut = data.rfind(b"\n") + 1  # the read's complete lines, joined in one copy
            if not cut:
                block, pending = b"", pending + data
            else:
                head = memoryview(data)[:cut] if cut < len(data) else data
                block = b"".join((pending, head)) if pending else bytes(head)
                pending = data[cut:]
        if block:
            if first:
                block = block.removeprefix(b"\xef\xbb\xbf")
                first = False
            chunk, err = _parse_block(block, None, width, next_line, name, columns, allow_nonfinite)
            if chunk.plain:  # every line a row: no need to count the newlines
                next_line += len(chunk) - (not block.endswith(b"\n"))
            else:
                next_line += block.count(b"\n")
            if len(chunk):
                yield chunk
            if err is not None:
                raise err
        if len(pending) > MAX_LINE_BYTES:
            raise XformtreeError(
                f"line longer than {MAX_LINE_BYTES} bytes", file=name, line=next_line
            )
        if eof:
            return
