"""xformtree.io.textrows: the chunked reader of numeric rows behind ``xft rot`` streaming.

Expected values are the numbers the tests write themselves (floats written with repr, so
they must come back bit for bit) and line numbers counted by hand in the test input.
"""

from __future__ import annotations

import io
import os
import threading

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from xformtree.errors import XformtreeError
from xformtree.io import textrows
from xformtree.io.textrows import iter_row_chunks, parse_number, parse_rows


def read_all(data: bytes, width: int, chunk_bytes: int = 1 << 20, **kw):
    """All rows and their line numbers, and the error raised at the end (or None)."""
    values, lines, err = [], [], None
    try:
        for chunk in iter_row_chunks(io.BytesIO(data), width, chunk_bytes=chunk_bytes, **kw):
            values.append(chunk.values)
            lines += [chunk.line_of(i) for i in range(len(chunk))]
    except XformtreeError as e:
        err = e
    arr = np.concatenate(values) if values else np.empty((0, width))
    return arr, lines, err


SAMPLE = (
    b"\xef\xbb\xbf# header comment\n"  # line 1 (with a UTF-8 BOM)
    b"10 20 30\n"  # 2
    b"\n"  # 3
    b"  40,50,60  \r\n"  # 4 (CRLF, padding)
    b"70 , 80 ,\t90 # trailing comment\n"  # 5
    b"   \t \n"  # 6
    b"-1e-3 +2.5E2 .5\n"  # 7
    b"1 2 3"  # 8 (no final newline)
)
SAMPLE_VALUES = [[10, 20, 30], [40, 50, 60], [70, 80, 90], [-0.001, 250, 0.5], [1, 2, 3]]
SAMPLE_LINES = [2, 4, 5, 7, 8]


@pytest.mark.parametrize("chunk_bytes", [1, 2, 7, 64, 1 << 20])
def test_separators_comments_and_line_numbers(chunk_bytes):
    values, lines, err = read_all(SAMPLE, 3, chunk_bytes=chunk_bytes)
    assert err is None
    np.testing.assert_array_equal(values, SAMPLE_VALUES, err_msg=f"chunk_bytes={chunk_bytes}")
    assert lines == SAMPLE_LINES


@pytest.mark.parametrize("chunk_bytes", [5, 1 << 20])
@pytest.mark.parametrize(
    ("bad_line", "message"),
    [
        (b"1 2 x", "'x' is not a number"),
        (b"1 2", "expected 3 numbers (a1 a2 a3), got 2"),
        (b"1 2 3 4", "expected 3 numbers (a1 a2 a3), got 4"),
        (b"1,,2", "empty field"),
        (b"1,2,3,", "empty field"),
        (b",1,2,3", "empty field"),
        (b"1 nan 3", "non-finite value nan in column 2"),
        (b"1 2 -inf", "non-finite value -inf in column 3"),
        (b"1 2 1_0", "'1_0' is not a number"),  # float() would take it; the grammar does not
        (b"0x10 1 2", "'0x10' is not a number"),
    ],
)
def test_bad_line_stops_after_every_good_row(bad_line, message, chunk_bytes):
    data = b"1 2 3\n# comment\n4 5 6\n\n" + bad_line + b"\n7 8 9\n"
    values, lines, err = read_all(data, 3, chunk_bytes=chunk_bytes, columns=["a1", "a2", "a3"])
    np.testing.assert_array_equal(values, [[1, 2, 3], [4, 5, 6]])
    assert lines == [1, 3]
    assert err is not None
    assert (err.file, err.line) == ("<stdin>", 5)
    assert message in err.message
    assert str(err).startswith("<stdin>:5: ")


def test_bad_line_after_many_rows_in_one_block():
    # The bad line sits deep inside one read: the fast parser fails on the whole block,
    # the line scan must still hand out the 999 good rows before it.
    good = "".join(f"{i} {i + 1} {i + 2}\n" for i in range(999))
    values, lines, err = read_all((good + "1 2 three\n4 5 6\n").encode(), 3)
    assert values.shape == (999, 3)
    np.testing.assert_array_equal(values[:, 0], np.arange(999))
    assert lines[-1] == 999
    assert err is not None and err.line == 1000


def test_nonfinite_allowed_on_request():
    values, _, err = read_all(b"nan 1 inf\n", 3, allow_nonfinite=True)
    assert err is None
    assert np.isnan(values[0, 0]) and values[0, 2] == np.inf


def test_empty_and_comment_only_input():
    for data in (b"", b"\n\n", b"# only a comment\n   \n"):
        values, lines, err = read_all(data, 4)
        assert values.shape == (0, 4) and lines == [] and err is None


def test_invalid_utf8_is_reported_as_a_bad_value():
    values, _, err = read_all(b"1 2 3\n\xff\xfe 2 3\n", 3)
    assert values.shape == (1, 3)
    assert err is not None and err.line == 2 and "is not a number" in err.message


def test_overlong_line_is_refused(monkeypatch):
    monkeypatch.setattr(textrows, "MAX_LINE_BYTES", 100)
    values, _, err = read_all(b"1 2 3\n" + b"1" * 500, 3, chunk_bytes=64)
    assert values.shape == (1, 3)
    assert err is not None and err.line == 2 and "longer than" in err.message


def test_parse_rows_block_offsets_line_numbers():
    chunk, err = parse_rows("# c\n1 2\n\n3 4\n", 2, first_line=41)
    assert err is None
    assert [chunk.line_of(i) for i in range(len(chunk))] == [42, 44]
    chunk, err = parse_rows("1 2\n3 4\n", 2, first_line=41)
    assert [chunk.line_of(i) for i in range(len(chunk))] == [41, 42]


@pytest.mark.parametrize(
    ("token", "value"),
    [("1", 1.0), ("-2.5", -2.5), ("+.5", 0.5), ("5.", 5.0), ("1e-3", 1e-3), ("2E+2", 200.0)],
)
def test_parse_number_accepts(token, value):
    assert parse_number(token) == value


def test_parse_number_special_values():
    assert parse_number("inf") == np.inf and parse_number("-Infinity") == -np.inf
    assert np.isnan(parse_number("NaN"))


@pytest.mark.parametrize("token", ["", " 1", "1_000", "0x1", "1e", "e5", "--1", "1.2.3", "١", "."])
def test_parse_number_rejects(token):
    with pytest.raises(ValueError):
        parse_number(token)


# --- streaming from a file descriptor --------------------------------------------------


def test_fd_source_yields_a_chunk_before_the_writer_closes():
    r, w = os.pipe()
    rows = iter_row_chunks(r, 3)
    got = []
    reader = threading.Thread(target=lambda: got.append(next(rows)), daemon=True)
    try:
        os.write(w, b"1 2 3\n4 5")  # one complete line, one partial
        reader.start()
        reader.join(timeout=10)  # the writer is still open: the first line must come now
        assert got, "no chunk before the end of input"
        np.testing.assert_array_equal(got[0].values, [[1, 2, 3]])
        os.write(w, b" 6\n")
        os.close(w)
        w = -1
        rest = list(rows)
        assert len(rest) == 1
        np.testing.assert_array_equal(rest[0].values, [[4, 5, 6]])
        assert rest[0].line_of(0) == 2
    finally:
        if w >= 0:
            os.close(w)  # unblocks the reader thread if the assertion failed
        reader.join(timeout=10)
        os.close(r)


# --- property: whatever the layout and the read size, the numbers come back exactly ----

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
separators = st.sampled_from([" ", "  ", "\t", ",", ", ", " , "])
fillers = st.sampled_from(["", "\n", "# note\n", "   \n", "\t# x, y\n"])


@given(
    rows=st.lists(st.lists(finite, min_size=3, max_size=3), max_size=30),
    seps=st.lists(separators, min_size=1),
    fill=st.lists(fillers, min_size=1),
    crlf=st.booleans(),
    chunk_bytes=st.sampled_from([1, 3, 17, 256, 1 << 20]),
)
def test_roundtrip_any_layout(rows, seps, fill, crlf, chunk_bytes):
    text, expected_lines, line = [], [], 1
    for i, row in enumerate(rows):
        extra = fill[i % len(fill)]
        text.append(extra)
        line += extra.count("\n")
        sep = seps[i % len(seps)]
        text.append(sep.join(repr(v) for v in row) + ("\r\n" if crlf else "\n"))
        expected_lines.append(line)
        line += 1
    values, lines, err = read_all("".join(text).encode(), 3, chunk_bytes=chunk_bytes)
    assert err is None
    np.testing.assert_array_equal(values, np.array(rows, dtype=float).reshape(-1, 3))
    assert lines == expected_lines


def _tokens(rng, n: int, json: bool) -> list[str]:
    """Decimal tokens of every length: long mantissas, integers of more than 64 bits,
    exponents; ``json``: as JSON writes numbers (no '+', no leading zeros, digits on both
    sides of a point), else anything the row grammar allows."""
    out = []
    for _ in range(n):
        digits = "".join(rng.choice(list("0123456789"), rng.integers(1, 40)))
        if json:
            digits = digits.lstrip("0") or "0"
        kind = rng.integers(6)
        cut = int(rng.integers(1, len(digits) + 1)) if json else int(rng.integers(len(digits)))
        if kind == 0 or (json and cut == len(digits)):
            tok = digits
        elif kind in (1, 2):
            tok = digits[:cut] + "." + digits[cut:]
        else:
            tok = digits[:cut] + "." + digits[cut:] + rng.choice(["e", "E"])
            tok += rng.choice(["", "+", "-"]) + str(int(rng.integers(0, 330)))
        if json and digits == "0":  # no integer -0 (JSON reads it as 0)
            tok = "0.5e-3" if kind else "7"
        out.append(rng.choice(["", "-"] if json else ["", "-", "+"]) + tok)
    return out


EDGES = ["-0.0", "-0e3", "0.1", "5e-324", "1.7976931348623157e308", "2e-400", "0", "-1"]
EDGES += ["9007199254740993", "18446744073709551617", "123456789012345678901234567890"]
EDGES += ["0.1000000000000000055511151231257827", "2.2250738585072011e-308", "1E22"]


@pytest.mark.parametrize("json", [True, False], ids=["json-numbers", "any-numbers"])
@pytest.mark.parametrize("sep", [" ", ",", ", "])
def test_block_numbers_are_read_as_float_reads_them(sep, json):
    """Each number bit for bit as Python's float() reads it (correct rounding), whatever
    path reads the block (JSON-style numbers take the orjson one)."""
    rng = np.random.default_rng(3)
    toks = [t for t in _tokens(rng, 30_000, json) + EDGES if np.isfinite(float(t))]
    toks = toks[: len(toks) // 4 * 4]
    want = np.array([float(t) for t in toks]).reshape(-1, 4)
    rows = [sep.join(toks[i : i + 4]) for i in range(0, len(toks), 4)]
    edges = "\n".join(rows[-3:])  # JSON numbers only, no final newline
    for block, n, plain in [("\n".join(rows) + "\n", len(rows), json), (edges, 3, True)]:
        chunk, err = parse_rows(block, 4)
        assert err is None
        assert chunk.values.tobytes() == want[-n:].tobytes()
        fast = textrows._parse_json(block.encode(), 4)
        assert (fast is not None) == plain
        if plain:
            assert fast.tobytes() == want[-n:].tobytes()
    # the sign of zero, which JSON integers lose, is kept
    chunk, err = parse_rows("-0 1\n2 3\n", 2)
    assert err is None and np.signbit(chunk.values[0, 0])


@pytest.mark.parametrize(
    "text, line, message",
    [
        ("1 2 3\n4\n5 6\n", 1, "expected 2 numbers, got 3"),  # the right total, ragged rows
        ("1 2\n3\n4 5 6\n", 2, "expected 2 numbers, got 1"),
        ("1,2\n3,4,5\n6\n", 2, "expected 2 numbers, got 3"),
        ("1 2\n3  4\n5 true\n", 3, "'true' is not a number"),
        ("1 2\n\n3 4\n5 6 7\n", 4, "expected 2 numbers, got 3"),
    ],
)
def test_ragged_blocks_are_caught(text, line, message):
    assert textrows._parse_json(text.encode(), 2) is None
    chunk, err = parse_rows(text, 2)
    assert err is not None and err.line == line and err.message == message
    assert len(chunk) == line - 1 - ("\n\n" in text)


@pytest.mark.parametrize("chunk_bytes", [7, 100, 4096, 1 << 20])
def test_plain_rows_keep_line_numbers_across_reads(chunk_bytes):
    """Plain rows (the fast read) in reads of any size, a final line without a newline,
    then a bad line: its number counts every line before it."""
    rows = [[i, -0.5 * i, 1e-3 * i] for i in range(2000)]
    data = "".join(f"{a} {b!r} {c!r}\n" for a, b, c in rows) + "7 8 9"
    values, lines, err = read_all(data.encode(), 3, chunk_bytes=chunk_bytes)
    assert err is None and lines == list(range(1, 2002))
    np.testing.assert_array_equal(values, np.array([*rows, [7, 8, 9]], dtype=float))
    values, lines, err = read_all((data + "\n1 2\n3 4 5\n").encode(), 3, chunk_bytes=chunk_bytes)
    assert err.line == 2002 and err.message == "expected 3 numbers, got 2"
    assert lines == list(range(1, 2002))
