"""Number formatting shared by every command: text, csv and json, a whole block at once.

- text: rounded to ``precision`` decimals, trailing zeros trimmed, ``-0`` printed as ``0``
  (``0.707107 0.707107 0 0``), values separated by one space, one row per line; a value
  of magnitude ``BIG`` (1e15) or more in scientific notation with ``precision + 1``
  significant digits (``1e+308``, not 309 digits).
- csv / json: full precision, the shortest repr that round-trips (Python's ``repr``).

Blocks are formatted with one ``%``-format of a row template repeated per row: no Python
call per value (the full-precision digits of a whole block come from one call, see
:func:`repr_tokens`).
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "BIG",
    "exact_json",
    "csv_block",
    "csv_header",
    "csv_lines",
    "csv_rows",
    "format_number",
    "json_document",
    "json_lines",
    "plain",
    "repr_rows",
    "repr_tokens",
    "text_lines",
    "text_rows",
]


def _clean(values: np.ndarray) -> np.ndarray:
    """float64 copy with -0.0 turned into 0.0 (-0.0 + 0.0 == +0.0)."""
    return np.asarray(values, dtype=np.float64) + 0.0


def _trim(text: str, precision: int, sep: str = " ") -> str:
    """Trim a block of ``%.{precision}f`` tokens, each followed by ``sep`` or a newline.

    The reference rule (used for odd cases; ``_decimals`` gets the same result faster).
    """
    # A negative value that rounds to zero prints as "-0.000000": a '-' directly before
    # the zero token can only be that token's sign, so plain replaces are exact.
    zero = "0." + "0" * precision if precision > 0 else "0"
    if "-" + zero in text:
        text = text.replace("-" + zero + sep, zero + sep).replace("-" + zero + "\n", zero + "\n")
    if precision > 0:
        # Every token has a '.', so a run of zeros that ends a token comes after it.
        text = re.sub("0+(?=" + re.escape(sep) + "|\n)", "", text)
        text = text.replace("." + sep, sep).replace(".\n", "\n")
    return text


#: From this magnitude on, text output is scientific (%g-like).
BIG = 1e15

# Exactness limit of the vectorized path: |v|·10^p must stay well inside float64's integers.
_MAX_FAST_PRECISION = 12
_MAX_SCALED = 2.0**50


def _decimals(v: np.ndarray, precision: int) -> np.ndarray:
    """Decimals each value needs so ``%.{d}f`` equals ``%.{precision}f`` trimmed.

    Rounds ``|v|·10^p`` to an integer and counts its trailing zeros. Near a rounding tie
    (where the float product could round the other way) or for huge values, the exact
    formatter decides, one value at a time; such values are rare. Values that round to
    zero are set to 0.0 in ``v`` (so none prints as ``-0``).
    """
    with np.errstate(over="ignore", invalid="ignore"):  # huge values: the exact path below
        scaled = np.abs(v) * (10.0**precision)
        frac = scaled - np.floor(scaled)
        suspect = (np.abs(frac - 0.5) <= scaled * 1e-15 + 1e-12) | ~(scaled < _MAX_SCALED)
    k = np.rint(np.where(suspect, 0.0, scaled)).astype(np.int64)
    d = np.full(v.shape, precision, dtype=np.intp)
    for _ in range(precision):
        z = (k % 10 == 0) & (d > 0)
        d -= z
        k = np.where(z, k // 10, k)
    zero = k == 0
    for i in np.flatnonzero(suspect):
        s = f"{v.flat[i]:.{precision}f}"  # exactly `precision` digits after any '.'
        zero.flat[i] = float(s) == 0.0
        if precision:
            d.flat[i] = precision - (len(s) - len(s.rstrip("0")))
    v[zero] = 0.0
    return d


def text_rows(values: np.ndarray, precision: int = 6, sep: str = " ") -> str:
    """Rows ``(n, w)`` as text lines, ``precision`` decimals, trailing zeros trimmed."""
    v = _clean(values)
    if v.ndim == 1:
        v = v[None, :]
    n, w = v.shape
    if n == 0:
        return ""
    with np.errstate(invalid="ignore"):
        big = np.abs(v) >= BIG
    if big.any():
        return _text_rows_big(v, big & np.isfinite(v), precision, sep)
    if precision > _MAX_FAST_PRECISION or not np.isfinite(v).all():
        template = sep.join([f"%.{precision}f"] * w) + "\n"
        return _trim((template * n) % tuple(v.ravel().tolist()), precision, sep)
    # One "%.{d}f" per value, picked from a table of shared strings, joined into one
    # template: the digits come out trimmed, with no regex pass over the output.
    d = _decimals(v, precision)
    specs = np.empty((2, precision + 1), dtype=object)
    specs[0] = [f"%.{i}f{sep}" for i in range(precision + 1)]
    specs[1] = [f"%.{i}f\n" for i in range(precision + 1)]
    last = np.zeros(w, dtype=np.intp)
    last[-1] = 1
    template = "".join(specs[last, d].ravel().tolist())
    return template % tuple(v.ravel().tolist())


def text_lines(
    values: np.ndarray, precision: int = 6, prefix: bytes = b"", suffix: bytes = b""
) -> bytes:
    """Rows ``(n, w)`` as lines ``prefix`` + :func:`text_rows`' numbers + ``suffix`` +
    newline, as bytes; ``prefix`` ends with a space (the one before the first number).

    The rounded values ``±k·10^-precision`` (k an integer of at most 15 digits, so the
    nearest double's shortest repr is that decimal) are written by one orjson call, its
    brackets and commas replaced, ``.0`` of whole numbers dropped; rows holding a value
    near a rounding tie, one that large or one orjson writes with an exponent (below
    1e-5) are written by :func:`text_rows`.
    """
    import orjson

    v = _clean(values)
    n = v.shape[0]
    if n == 0:
        return b""
    if not prefix.endswith(b" ") or precision > _MAX_FAST_PRECISION:
        lines = text_rows(v, precision).encode().splitlines(keepends=True)
        return b"".join(prefix + line[:-1] + suffix + b"\n" for line in lines)
    with np.errstate(over="ignore", invalid="ignore"):
        scaled = np.abs(v) * (10.0**precision)
        frac = scaled - np.floor(scaled)
        k = np.rint(scaled)
        plain = (np.abs(frac - 0.5) > scaled * 1e-15 + 1e-12) & (scaled < 1e15)
        plain &= (k == 0.0) | (k >= 10.0 ** (precision - 5))
        whole = (np.fmod(k, 10.0**precision) == 0.0).any(axis=1)  # rows with a ".0" to drop
    rounded = np.copysign(k, v) / (10.0**precision) + 0.0  # -0.0 (rounds to zero) as 0.0
    good = plain.all(axis=1)
    joint = suffix + b"\n" + prefix[:-1]
    parts: list[bytes] = []
    start = 0
    for i in [*np.flatnonzero(~good).tolist(), n]:
        if i > start:
            doc = orjson.dumps(rounded[start:i], option=orjson.OPT_SERIALIZE_NUMPY)
            doc = doc.translate(_COMMA_TO_SPACE)  # [[a b] [c d]]
            if whole[start:i].any():
                doc = doc.replace(b".0 ", b" ").replace(b".0]", b"]")
            text = doc.replace(b"]", joint).replace(b"[", b"")
            parts.append(prefix + memoryview(text)[: len(text) - 2 * len(joint) + len(suffix) + 1])
        if i < n:
            parts.append(prefix + text_rows(v[i : i + 1], precision)[:-1].encode() + suffix + b"\n")
        start = i + 1
    return b"".join(parts)


_COMMA_TO_SPACE = bytes.maketrans(b",", b" ")


def _text_rows_big(v: np.ndarray, big: np.ndarray, precision: int, sep: str) -> str:
    """``text_rows`` for a block holding huge values (rare): one value at a time."""
    fixed = f"%.{precision}f"
    sci = f"%.{min(precision + 1, 17)}g"
    lines = []
    for row, row_big in zip(v.tolist(), big.tolist(), strict=True):
        tokens = [
            sci % x if b else _trim(fixed % x + sep, precision, sep)[: -len(sep)]
            for x, b in zip(row, row_big, strict=True)
        ]
        lines.append(sep.join(tokens) + "\n")
    return "".join(lines)


def format_number(x: float, precision: int = 6) -> str:
    """One number in the text style (``0.5``, ``90``, ``0`` for ``-0.0000001``)."""
    return text_rows(np.array([[float(x)]]), precision)[:-1]


def plain(x: float) -> str:
    """One number at full precision (shortest round-trip repr, no ``-0``)."""
    return repr(float(x) + 0.0)


def csv_header(columns: Sequence[str]) -> str:
    """The header line of a csv block."""
    return ",".join(columns) + "\n"


#: Where the shortest round-trip digits of orjson (ryu) are written as ``repr`` writes
#: them: positional notation, ``.0`` on integers. Outside it (and for nan, inf) ``repr``
#: switches to exponents (``1e-05``, ``1e+16``), which orjson writes otherwise.
_POSITIONAL = (1e-4, 1e16)


def _odd(v: np.ndarray) -> np.ndarray:
    """Where ``repr`` writes an exponent or a word (outside ``_POSITIONAL``, non-finite)."""
    with np.errstate(invalid="ignore"):
        a = np.abs(v)
        return ~(((a >= _POSITIONAL[0]) & (a < _POSITIONAL[1])) | (a == 0.0))


def repr_rows(values: np.ndarray, sep: str = ",") -> list[str]:
    """Each row of ``values`` (n, w) as its numbers' ``repr(float(x))`` joined by ``sep``
    (-0.0 as 0.0): ``["0.5,1.0,1e-05", …]``.

    The shortest round-trip digits of a whole block come from one ``orjson.dumps`` call
    (its ryu formatter, several times faster than a ``repr`` per value), cut into rows at
    the brackets; a row holding a value ``repr`` writes with an exponent, or a non-finite
    one, is written by ``repr`` itself.
    """
    import orjson

    v = np.ascontiguousarray(_clean(values))
    n = v.shape[0]
    if n == 0:
        return []
    if v.ndim != 2 or v.shape[1] == 0:
        raise ValueError(f"expected rows (n, w) with w > 0, got {v.shape}")
    text = orjson.dumps(v, option=orjson.OPT_SERIALIZE_NUMPY)[2:-2].decode()
    if sep != ",":
        text = text.replace(",", sep)
    rows = text.split("]" + sep + "[")
    for i in np.flatnonzero(_odd(v).any(axis=1)).tolist():
        rows[i] = sep.join(map(repr, v[i].tolist()))
    return rows


def exact_json(values: np.ndarray) -> bytes:
    """``values`` (n, …) as one compact JSON array (no spaces, -0.0 as 0.0) whose numbers
    are written as ``repr`` writes them: orjson's text of the runs of rows that hold no
    value ``repr`` writes with an exponent, and ``repr`` for the rows that do (rare: they
    cost a Python call each)."""
    import orjson

    v = np.ascontiguousarray(_clean(values))
    n = v.shape[0]
    opt = orjson.OPT_SERIALIZE_NUMPY
    odd = np.flatnonzero(_odd(v).reshape(n, -1).any(axis=1)) if v.size else []
    if not len(odd):
        return orjson.dumps(v, option=opt)
    parts: list[bytes | memoryview] = [b"["]
    start = 0
    for i in [*odd.tolist(), n]:
        if i > start:
            parts += [memoryview(orjson.dumps(v[start:i], option=opt))[1:-1], b","]
        if i < n:
            parts += [repr(v[i].tolist()).replace(" ", "").encode(), b","]
        start = i + 1
    parts[-1] = b"]"
    return b"".join(parts)


def csv_lines(values: np.ndarray, prefix: bytes = b"", suffix: bytes = b"") -> bytes:
    """Rows ``(n, w)`` as lines ``prefix`` + the row's numbers (``repr``, comma-separated)
    + ``suffix`` + newline, as bytes: :func:`exact_json` with its row brackets replaced."""
    v = np.asarray(values)
    if v.shape[0] == 0:
        return b""
    if v.ndim != 2 or v.shape[1] == 0:
        raise ValueError(f"expected rows (n, w) with w > 0, got {v.shape}")
    doc = exact_json(v)  # [[a,b],[c,d]]
    if not prefix.endswith(b","):
        return prefix + doc[2:-2].replace(b"],[", suffix + b"\n" + prefix) + suffix + b"\n"
    # Each ']' becomes the end of its line and the next line's prefix (less the comma that
    # follows it in the text), each '[' goes: one-byte replaces run on memchr, several
    # times faster than replacing "],[" (and no copy is made for the slices).
    joint = suffix + b"\n" + prefix[:-1]
    text = doc.replace(b"]", joint).replace(b"[", b"")  # a,b<joint>,c,d<joint><joint>
    return prefix + memoryview(text)[: len(text) - 2 * len(joint) + len(suffix) + 1]


def csv_block(values: np.ndarray, prefix: str = "", suffix: str = "") -> str:
    """:func:`csv_lines` as text."""
    return csv_lines(values, prefix.encode(), suffix.encode()).decode()


def repr_tokens(values: np.ndarray) -> list[str]:
    """Every value of ``values`` (flattened, -0.0 as 0.0) as ``repr(float(x))`` writes it
    (see :func:`repr_rows`)."""
    v = _clean(values).reshape(-1)
    return ",".join(repr_rows(v[None])).split(",") if len(v) else []


_SLOT = re.compile(r"%(.)")


def _repeat(values: np.ndarray, row_template: str) -> str:
    """``row_template`` (one ``%r`` per value of a row) filled for every row at once."""
    v = _clean(values)
    n = v.shape[0]
    if n == 0:
        return ""
    template = _SLOT.sub(lambda m: "%s" if m.group(1) == "r" else m.group(0), row_template)
    return (template * n) % tuple(repr_tokens(v))


def csv_rows(values: np.ndarray) -> str:
    """Rows ``(n, w)`` as csv lines at full precision (shortest round-trip repr)."""
    return csv_block(np.atleast_2d(values))


def _nested_template(shape: tuple[int, ...]) -> str:
    """JSON-style list template for one value of ``shape``: ``[[%r, %r], [%r, %r]]``."""
    if not shape:
        return "%r"
    inner = _nested_template(shape[1:])
    return "[" + ", ".join([inner] * shape[0]) + "]"


def json_lines(values: np.ndarray, key: str, extra: dict[str, Any] | None = None) -> str:
    """JSON Lines, one object per row: ``{"<key>": [...], **extra}``, full precision.

    ``values`` is ``(n, ...)``; each object's list keeps the row's shape (``(n, 3, 3)``
    gives lists of rows). ``extra`` is serialized once and appended to every object.
    """
    v = np.asarray(values)
    tail = "" if not extra else ", " + json.dumps(extra)[1:-1].replace("%", "%%")
    template = "{" + json.dumps(key) + ": " + _nested_template(v.shape[1:]) + tail + "}\n"
    return _repeat(v, template)


def json_document(obj: Any) -> str:
    """One JSON document (full-precision floats, ``-0.0`` written as ``0.0``)."""
    return json.dumps(_json_clean(obj)) + "\n"


def _json_clean(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return _clean(obj).tolist()
    if isinstance(obj, float | np.floating):
        return float(obj) + 0.0
    if isinstance(obj, dict):
        return {k: _json_clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_clean(v) for v in obj]
    if isinstance(obj, np.integer | np.bool_):
        return obj.item()
    return obj
