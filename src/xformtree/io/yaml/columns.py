"""Big flat scenes: the regular items of the top-level ``frames:`` block sequence read
straight into columns (names, parents, meshes, translate/rotate/orient/scale/pivot as float
arrays), everything else left to the YAML loader.

A *regular* item is a block mapping of TRS keys written one per line, in this order, each
optional but ``name`` (which opens the item: ``- name: n0``)::

    - name: n0                # plain or quoted identifier
      parent: /a/b            # a frame name or /path
      translate: [x, y, z]
      rotate: [x, y, z]       # then optionally rotate_order: xyz … zyx
      orient: [w, x, y, z]    # (or orient instead of rotate)
      scale: s                # or [x, y, z]
      pivot: [x, y, z]
      mesh: meshes/a.obj      # a plain path that YAML 1.2 core reads as a string

with decimal numbers only (YAML 1.2 core ints and floats, no ``.inf``/``.nan``/``0x``),
ASCII comments after a value or on lines of their own, blank lines, and nothing else:
no anchors, aliases, tags, quotes (but around a name), multi-line scalars or flow
mappings. Such text has one reading in YAML 1.2, the one read here. The items with
``ops:`` or ``keyframes:`` of the regular shapes :mod:`.column_items` describes are read
as columns too (by that module, from the items this module's pattern leaves).

Every other item, and the rest of the document, is parsed by
:func:`~xformtree.io.yaml.parser.load_yaml` from a *placeholder text*: the source with each
run of regular items replaced by one item ``- MARKER`` (a plain string found nowhere in
the source; a run is consecutive items read as columns, of any of the three shapes).
That document must have, as its ``frames`` list, exactly the items counted here, the
marker exactly where the runs were. A marker line is a sequence entry only in
the block context a regular item occupies, and a regular item ends where its mapping must
end (the next line that is not blank or a comment is indented at most as the item), so
the document reads the same with the runs put back; anything else (a run swallowed by a
quoted scalar, a frames list elsewhere) shows as a different list, and :func:`scan` then
returns None. Parse errors are never reported from here: the caller reads the whole text
with the YAML loader instead, which reports them as it always does.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from itertools import compress
from typing import Any

import numpy as np

from ...errors import XformtreeError
from ...transform.ops import ROTATE_ORDERS
from .column_items import _BLANKS, _NUM, _TAIL, Items, NotItems, _columns, _present
from .core_schema import resolve_plain
from .parser import FAST_MIN_BYTES, load_yaml

__all__ = ["Rows", "scan"]

#: Text parsed per regular-expression call (bounded, so its match tuples stay small);
#: the first call looks at FIRST_BYTES, and the split is given up if most items there
#: are not regular.
CHUNK_BYTES = 4 << 20
FIRST_BYTES = 256 << 10

_WORDS = rb"(?:null|Null|NULL|true|True|TRUE|false|False|FALSE)[ \n]"
_ID = rb"[A-Za-z_][A-Za-z0-9_]*"
_NAME = rb'"' + _ID + rb'"|\'' + _ID + rb"'|(?!" + _WORDS + rb")" + _ID
_REF = rb"(?!" + _WORDS + rb")/?" + _ID + rb"(?:/" + _ID + rb")*"
#: A flow sequence, its numbers checked per column afterwards (see :class:`_Gather`); not
#: empty (``[]`` is an empty list: the reader's error, not an absent key).
_VEC = rb"\[([^\]\n]+)\]"
_ORDER = b"|".join(o.encode() for o in ROTATE_ORDERS)
_ORDERS = [o.encode() for o in ROTATE_ORDERS]
#: rotate_order as written -> its index in _ORDERS (none written: xyz)
_ORDER_CODE = {o: i for i, o in enumerate(_ORDERS)} | {b"": _ORDERS.index(b"xyz")}
_MESH = rb"[A-Za-z0-9_./][A-Za-z0-9_./-]*"

#: Group numbers in the item pattern.
NAME, PARENT, T, R, ORDER, Q, SV, SN, P, MESH, OTHER = range(11)


def _item_pattern(k: int) -> re.Pattern[bytes]:
    """One item at indentation ``k``: regular (groups 1-10) or any other (group 11: its
    lines up to the next item)."""
    i = b" " * k
    m = b" " * (k + 2)

    def key(name: bytes, value: bytes) -> bytes:
        return rb"(?:" + m + name + rb":[ ]+" + value + _TAIL + rb")?"

    regular = (
        i + rb"-[ ]name:[ ]+(" + _NAME + rb")" + _TAIL
        + key(b"parent", rb"(" + _REF + rb")")
        + key(b"translate", _VEC)
        + rb"(?:" + m + rb"rotate:[ ]+" + _VEC + _TAIL
        + key(b"rotate_order", rb"(" + _ORDER + rb")")
        + rb"|" + m + rb"orient:[ ]+" + _VEC + _TAIL + rb")?"
        + key(b"scale", rb"(?:" + _VEC + rb"|(" + _NUM + rb"))")
        + key(b"pivot", _VEC)
        + key(b"mesh", rb"(" + _MESH + rb")")
        + _BLANKS
        + rb"(?=\Z|[ ]{0," + str(k).encode() + rb"}[^ \n])"
    )  # fmt: skip
    other = i + rb"(-[ \n][^\n]*\n(?:(?!" + i + rb"-[ \n])[^\n]*\n)*)"
    return re.compile(regular + b"|" + other)


def _rows_pattern(width: int) -> re.Pattern[bytes]:
    """Lines of exactly ``width`` comma-separated numbers (the flow sequences of a column);
    possessive throughout: one pass, no backtracking."""
    num = rb"[-+]?+(?:[0-9]++(?:\.[0-9]*+)?+|\.[0-9]++)(?:[eE][-+]?+[0-9]++)?+"
    row = rb"[ ]*+" + num + rb"[ ]*+" + (rb",[ ]*+" + num + rb"[ ]*+") * (width - 1)
    return re.compile(rb"(?:" + row + rb"\n)*+" + row)


_FRAMES_KEY = re.compile(rb"frames:[ ]*(?:#[^\n]*)?\n")
_NOTHING = re.compile(rb"(?:[ ]*(?:#[^\n]*)?\n)*")
_FIRST_ITEM = re.compile(rb"( *)-[ \n]")
#: An int -0 is 0, not the float -0.0 (in an exponent, e-0 and e0 are the same).
_NEG_ZERO = re.compile(rb"-0+(?![0-9.eE])")


class Rows:
    """The regular items of ``frames`` as columns; ``row`` numbers them in file order.

    ``index``: each row's index in ``frames``; ``names``; ``refs`` and ``meshes``: (row,
    string) pairs of the rows that have them; ``translate``, ``orient``, ``scale``,
    ``pivot``: (rows, values (m, 3 or 4)) of the rows that author them (a number scale is
    three equal numbers); ``rotate``: per rotate order, (rows, angles (m, 3)) in degrees
    as written. ``data`` is the placeholder document's data, whose ``frames`` holds
    :attr:`RUN` where each run of items read as columns was; ``runs``, the (first, end)
    of each in the sequence of those items, whose ``kinds`` say what each is (0 a row,
    ``Items.OPS``, ``Items.KEYS``: an item of :attr:`items`, see :mod:`.column_items`).
    """

    RUN = object()

    def __init__(self) -> None:
        self.n = 0
        self.index: np.ndarray = np.empty(0, dtype=np.int64)
        self.names: list[str] = []
        self.refs: list[tuple[int, str]] = []
        self.meshes: list[tuple[int, str]] = []
        self.translate: tuple[np.ndarray, np.ndarray] | None = None
        self.rotate: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.orient: tuple[np.ndarray, np.ndarray] | None = None
        self.scale: tuple[np.ndarray, np.ndarray] | None = None
        self.pivot: tuple[np.ndarray, np.ndarray] | None = None
        self.runs: list[tuple[int, int]] = []
        self.kinds: np.ndarray = np.empty(0, dtype=np.int8)
        self.items: Items | None = None
        self.data: Any = None

    def mask(self) -> np.ndarray:
        """Per row, the TRS channel bits (1 translate, 2 rotation, 4 scale, 8 pivot)."""
        m = np.zeros(self.n, dtype=np.int64)
        for bit, cols in (
            (1, [self.translate]),
            (2, [self.orient, *self.rotate.values()]),
            (4, [self.scale]),
            (8, [self.pivot]),
        ):
            for c in cols:
                if c is not None:
                    m[c[0]] |= bit
        return m


class _Gather:
    """Per column, the rows and the number texts seen so far (joined once at the end)."""

    def __init__(self) -> None:
        self.rows: list[np.ndarray] = []
        self.text: list[bytes] = []

    def add(self, rows: np.ndarray, present: np.ndarray, col: Sequence[bytes]) -> None:
        if present.any():
            self.rows.append(rows[present])
            self.text.append(b"\n".join(compress(col, present)))  # small objects freed

    def arrays(self, width: int) -> tuple[np.ndarray, np.ndarray] | None:
        if not self.rows:
            return None
        rows = np.concatenate(self.rows)
        text = b"\n".join(self.text)
        if _rows_pattern(width).fullmatch(text) is None:
            raise _NotRows  # not numbers, or not `width` of them
        if b"-0" in text:
            text = _NEG_ZERO.sub(b"0", text)
        vals = np.fromstring(text.replace(b"\n", b","), sep=",")  # type: ignore[call-overload]
        if vals.size != width * len(rows) or not np.isfinite(vals).all():
            raise _NotRows  # too large a number (an error the YAML loader reports)
        return rows, vals.reshape(-1, width)


class _NotRows(Exception):
    pass


def scan(src: bytes, name: str) -> Rows | None:
    """The regular items of the top-level ``frames`` of ``src`` and the rest of the
    document parsed, or None when the text does not have that shape (the caller then
    parses the whole text) or has no regular items worth the split."""
    if len(src) < 2 * FAST_MIN_BYTES or b"\r" in src:
        return None
    at = 0 if src.startswith(b"frames:") else src.find(b"\nframes:") + 1
    if at == 0 and not src.startswith(b"frames:") or src.find(b"\nframes:", at) >= 0:
        return None
    m = _FRAMES_KEY.match(src, at)
    if m is None:
        return None
    start = _NOTHING.match(src, m.end()).end()  # type: ignore[union-attr]
    first = _FIRST_ITEM.match(src, start)
    if first is None:
        return None
    k = len(first.group(1))
    ends = re.compile(rb"\n(?! {%d}-[ \n]| {%d}| *(?:#|\n|\Z))" % (k, k + 1))
    e = ends.search(src, start)
    end = len(src) if e is None else e.start() + 1
    if not src.endswith(b"\n", start, end):
        return None
    try:
        return _scan_items(src, name, k, start, end)
    except (_NotRows, NotItems):
        return None


def _scan_items(src: bytes, name: str, k: int, start: int, end: int) -> Rows | None:
    pattern = _item_pattern(k)
    next_item = re.compile(rb"\n {%d}-[ \n]" % k)
    # inside the block, every line indented k with a dash starts an item (`ends` in scan)
    starts = b"\n" + b" " * k + b"-"
    indent = b" " * k
    marker = _marker(src)
    rows = Rows()
    cols = {c: _Gather() for c in (T, Q, SV, SN, P)}
    rot: dict[bytes, _Gather] = {}
    index: list[np.ndarray] = []
    names: list[bytes] = []
    pieces: list[bytes] = [src[:start]]
    expect: list[bool] = []  # per item of the placeholder's frames: a marker?
    runs = rows.runs
    items = Items(k, _NAME, _REF, _MESH, _Gather)
    kinds: list[np.ndarray] = []
    n_seen = 0  # items read as columns so far
    item = 0
    a = start
    while a < end:
        b = end
        size = FIRST_BYTES if item == 0 else CHUNK_BYTES  # a first look decides quickly
        if end - a > size * 3 // 2:
            n = next_item.search(src, a + size, end)
            if n is not None:
                b = n.start() + 1
        found = pattern.findall(src, a, b)
        count = src.count(starts, a - 1, b - 1)
        if len(found) != count:
            return None
        c = _columns(found, pattern.groups)
        other = c[OTHER]
        regular = ~_present(other)
        row = np.cumsum(regular) - 1 + rows.n
        index.append(np.flatnonzero(regular) + item)
        kind = np.zeros(len(found), dtype=np.int8)  # 0: a row, else Items.OPS, .KEYS or -1
        left = np.flatnonzero(~regular)
        if len(left):
            got = items.classify(list(map(other.__getitem__, left.tolist())), left + item)
            kind[left] = np.where(got == 0, -1, got)
        col = kind >= 0
        n_col = int(col.sum())
        if item == 0 and 2 * n_col < len(found):
            return None  # mostly other items: the split would not pay
        kinds.append(kind[col])
        seq = np.cumsum(col) - 1 + n_seen
        prev = 0
        for j in [*np.flatnonzero(~col).tolist(), len(found)]:
            if j > prev:  # items prev..j-1 are read as columns
                r0, r1 = int(seq[prev]), int(seq[j - 1]) + 1
                if runs and expect[-1] and runs[-1][1] == r0:
                    runs[-1] = (runs[-1][0], r1)
                else:
                    runs.append((r0, r1))
                    expect.append(True)
                    pieces.append(indent + b"- " + marker + b"\n")
            if j < len(found):
                expect.append(False)
                pieces.append(indent + other[j])
            prev = j + 1
        n_seen += n_col
        names.extend(filter(None, c[NAME]))
        for col, g in cols.items():
            g.add(row, _present(c[col]), c[col])
        r_present = _present(c[R])
        if r_present.any():
            orders = c[ORDER]
            if orders.count(b"") == len(orders):  # rotate_order nowhere: all xyz
                rot.setdefault(b"xyz", _Gather()).add(row, r_present, c[R])
            else:
                code = np.fromiter(map(_ORDER_CODE.__getitem__, orders), np.int64, len(orders))
                for o in np.unique(code[r_present]).tolist():
                    sel = r_present & (code == o)
                    rot.setdefault(_ORDERS[o], _Gather()).add(row, sel, c[R])
        if c[PARENT].count(b"") != len(found):
            for j in np.flatnonzero(_present(c[PARENT])).tolist():
                rows.refs.append((int(row[j]), c[PARENT][j].decode("ascii")))
        if c[MESH].count(b"") != len(found):
            for j in np.flatnonzero(_present(c[MESH])).tolist():
                mesh = c[MESH][j].decode("ascii")
                if resolve_plain(mesh) != mesh:
                    return None  # `mesh: 1e5`: a number, the reader's error
                rows.meshes.append((int(row[j]), mesh))
        rows.n += int(regular.sum())
        item += len(found)
        a = b
    if rows.n == 0:
        return None
    items.finish()
    pieces.append(src[end:])
    text = b"".join(pieces)
    del pieces
    try:
        data = load_yaml(text, name).data
    except XformtreeError:
        return None  # the whole text's parse reports it
    del text
    frames = data.get("frames") if type(data) is dict else None
    if type(frames) is not list or len(frames) != len(expect):
        return None
    m = marker.decode("ascii")
    for v, want in zip(frames, expect, strict=True):
        if (type(v) is str and v == m) != want:
            return None
    data["frames"] = [Rows.RUN if want else v for v, want in zip(frames, expect, strict=True)]
    rows.data = data
    rows.index = np.concatenate(index)
    rows.kinds = np.concatenate(kinds)
    rows.items = items
    rows.names = _names(names)
    if len(rows.names) != rows.n:  # pragma: no cover
        return None
    rows.translate = cols[T].arrays(3)
    rows.orient = cols[Q].arrays(4)
    rows.pivot = cols[P].arrays(3)
    rows.scale = _scales(cols[SV].arrays(3), cols[SN].arrays(1))
    rows.rotate = {}
    for o, g in sorted(rot.items()):
        got = g.arrays(3)
        if got is not None:
            rows.rotate[o.decode("ascii")] = got
    return rows


def _names(names: list[bytes]) -> list[str]:
    text = b"\n".join(names).decode("ascii")
    out = text.split("\n") if text else []
    if "'" in text or '"' in text:
        out = [n[1:-1] if n[:1] in ("'", '"') else n for n in out]
    return out


def _scales(
    vec: tuple[np.ndarray, np.ndarray] | None, num: tuple[np.ndarray, np.ndarray] | None
) -> tuple[np.ndarray, np.ndarray] | None:
    if num is not None:
        three = (num[0], np.repeat(num[1], 3, axis=1))
        if vec is None:
            return three
        rows = np.concatenate([vec[0], three[0]])
        order = np.argsort(rows, kind="stable")
        return rows[order], np.concatenate([vec[1], three[1]])[order]
    return vec


def _marker(src: bytes) -> bytes:
    """A plain YAML string found nowhere in ``src``."""
    i = 0
    while True:
        m = b"xformtree_rows_%d" % i
        if m not in src:
            return m
        i += 1
