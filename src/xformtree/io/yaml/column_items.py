"""The ``ops`` and ``keyframes`` items of a big flat scene read as columns (see
:mod:`.columns`, which hands over the items its TRS pattern leaves).

An *ops item* is a block mapping written one key per line, in this order::

    - name: n0                # as for a regular item, then optionally parent:
      ops:
        - translate: [x, y, z]    # kind: translate, rotate_x|y|z, rotate_xyz … zyx, scale
        - rotate_y: 30            # a number or a flow sequence, as the kind takes
        - about: [x, y, z]
          ops: [{rotate_y: 30}, {scale: [1, 2, 1]}]   # one-key flow mappings, same kinds
      mesh: meshes/a.obj        # optional

and a *keyframes item* the same with ``keyframes:`` and one flow mapping per key::

      keyframes:
        - {time: 0, translate: [x, y, z], rotate: [x, y, z], scale: s, pivot: [x, y, z]}

(``time`` first, the TRS keys optional but in this order). Numbers as for regular items
(YAML 1.2 core decimals, see :mod:`.columns`); comments after a line's value, blank and
comment lines after the item. Such text has one reading in YAML 1.2, the one read here.
A value the entry reader would refuse (a vector where a kind takes a number, a key
repeating an earlier time, keys with unlike channels) makes the whole text go to the
YAML loader, which reports it.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from itertools import compress
from operator import itemgetter
from typing import Any

import numpy as np

from ...transform.ops import ROTATE_ORDERS, Op, value_matrices
from .records import _Where

__all__ = ["Items"]

#: A YAML 1.2 core decimal (int or float; no .inf/.nan, no 0x), as :mod:`.columns` reads.
_NUM = rb"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
_VEC = rb"\[[^\]\n]+\]"
#: The rest of a line: spaces, a comment after a space.
_TAIL = rb"[ ]*(?:(?<=[ ])#[ -~]*)?\n"
#: Blank and comment lines after an item; possessive, so the end-of-item check sees the
#: next line with content.
_BLANKS = rb"(?:[ ]*(?:#[ -~]*)?\n)*+"
_KIND = rb"translate|rotate_[xyz]|scale|" + b"|".join(
    b"rotate_" + o.encode() for o in ROTATE_ORDERS
)
#: A one-key flow mapping of a nested op list: kind, vector, number.
_FLOW_OP = rb"\{[ ]*(" + _KIND + rb"):[ ]+(?:\[([^\]\n]+)\]|(" + _NUM + rb"))[ ]*\}"


def _nocap(p: bytes) -> bytes:
    """``p`` with its groups made non-capturing."""
    return re.sub(rb"\((?!\?)", b"(?:", p)


_FLOW_OPS = rb"\[[ ]*" + _nocap(_FLOW_OP) + rb"(?:[ ]*,[ ]*" + _nocap(_FLOW_OP) + rb")*[ ]*\]"
#: One line of an op list (the item pattern checked it): kind (empty: ``about``), vector,
#: number, and about's nested flow list.
_OP_LINE = re.compile(
    rb"[ ]*-[ ](?:(" + _KIND + rb")|about):[ ]+(?:\[([^\]\n]+)\]|(" + _NUM + rb"))" + _TAIL
    + rb"(?(1)|[ ]*ops:[ ]+(" + _FLOW_OPS + rb")" + _TAIL + rb")"
)  # fmt: skip
#: Op kinds by code (0: about).
KINDS = ("about", "translate", "scale", "rotate_x", "rotate_y", "rotate_z") + tuple(
    "rotate_" + o for o in ROTATE_ORDERS
)
_CODE = {k.encode(): i for i, k in enumerate(KINDS)} | {b"": 0}
_TRANSLATE = 1
_KEY = (
    rb"\{[ ]*time:[ ]+(" + _NUM + rb")"
    rb"(?:[ ]*,[ ]+translate:[ ]+\[([^\]\n]+)\])?"
    rb"(?:[ ]*,[ ]+rotate:[ ]+\[([^\]\n]+)\])?"
    rb"(?:[ ]*,[ ]+scale:[ ]+(?:\[([^\]\n]+)\]|(" + _NUM + rb")))?"
    rb"(?:[ ]*,[ ]+pivot:[ ]+\[([^\]\n]+)\])?[ ]*\}"
)
#: One line of a keyframes list: time, translate, rotate, scale vector, scale number, pivot.
_KEY_LINE = re.compile(rb"[ ]*-[ ]" + _KEY + _TAIL)
_FLOW_OP_RE = re.compile(_FLOW_OP)

#: Groups of the item pattern: name, parent, ``ops`` (empty: keyframes), the op or key
#: lines (empty: any other item), mesh; any other item's text.
NAME, REF, OPS, LINES, MESH, REST = range(6)


def _item_pattern(k: int, name: bytes, ref: bytes, mesh: bytes) -> re.Pattern[bytes]:
    i = b" " * k
    m = b" " * (k + 2)
    o = b" " * (k + 4)
    strip = rb"[ ]*(?:(?<=[ ])#[ -~]*)?\n"  # `ops:` and `keyframes:` lines: nothing else
    op = (
        o + rb"-[ ](?:(?:" + _KIND + rb"):[ ]+(?:" + _VEC + rb"|" + _NUM + rb")" + _TAIL
        + rb"|about:[ ]+" + _VEC + _TAIL + o + rb"[ ][ ]ops:[ ]+" + _FLOW_OPS + _TAIL + rb")"
    )  # fmt: skip
    key = o + rb"-[ ]" + _nocap(_KEY) + _TAIL
    item = (
        i + rb"-[ ]name:[ ]+(" + name + rb")" + _TAIL
        + rb"(?:" + m + rb"parent:[ ]+(" + ref + rb")" + _TAIL + rb")?"
        + m + rb"(?:(ops)|keyframes):" + strip
        + rb"((?(3)(?:" + op + rb")++|(?:" + key + rb")++))"
        + rb"(?:" + m + rb"mesh:[ ]+(" + mesh + rb")" + _TAIL + rb")?"
        + _BLANKS + rb"(?=\Z|[ ]{0," + str(k).encode() + rb"}[^ \n])"
    )  # fmt: skip
    rest = i + rb"(-[ \n][^\n]*\n(?:(?!" + i + rb"-[ \n])[^\n]*\n)*)"
    return re.compile(item + b"|" + rest)


class NotItems(Exception):
    """The items cannot be read as columns (the caller reads the whole text)."""


class Items:
    """The ops and keyframes items of ``frames`` (``k``: the items' indentation).

    :meth:`classify` sorts the items the TRS pattern left; :meth:`finish` parses the
    numbers. Then ``ops`` and ``keys`` each hold, per item in file order: ``names``,
    ``index`` (in ``frames``), ``refs`` and ``meshes`` ((item, string) pairs).
    """

    OPS, KEYS = 1, 2

    def __init__(self, k: int, name: bytes, ref: bytes, mesh: bytes, gather: Any):
        self._pattern = _item_pattern(k, name, ref, mesh)
        self._col = k + 4  # where an op's or a key's `-` is
        self._indent = b" " * k
        self._gather = gather  # columns._Gather: number texts of a column, checked at once
        self.ops = _Kind()
        self.keys = _Kind()

    def classify(self, texts: list[bytes], index: np.ndarray) -> np.ndarray:
        """Per item text (its lines after the indentation) at ``index`` in ``frames``:
        OPS, KEYS or 0 (left to the YAML loader)."""
        found = self._pattern.findall(self._indent + self._indent.join(texts))
        if len(found) != len(texts):
            raise NotItems
        c = _columns(found, self._pattern.groups)
        kind = np.where(_present(c[LINES]), np.where(_present(c[OPS]), self.OPS, self.KEYS), 0)
        for code, into in ((self.OPS, self.ops), (self.KEYS, self.keys)):
            sel = kind == code
            if sel.any():
                into.add(sel, index[sel], c[NAME], c[REF], c[LINES], c[MESH])
        return kind

    def finish(self) -> None:
        """Parse the numbers of every item found (raises NotItems for a value the entry
        reader would refuse)."""
        if self.ops.n:
            self.ops_table = _OpsTable(self.ops.blocks, self._col, self._gather)
        if self.keys.n:
            self.keys_table = _KeysTable(self.keys.blocks, self._col, self._gather)
        self.ops.blocks = self.keys.blocks = []


class _Kind:
    """Items of one form: names, index in ``frames``, refs, meshes and line blocks."""

    def __init__(self) -> None:
        self.n = 0
        self.names: list[bytes] = []
        self.index: list[np.ndarray] = []
        self.refs: list[tuple[int, str]] = []
        self.meshes: list[tuple[int, str]] = []
        self.blocks: list[bytes] = []

    def add(self, sel: np.ndarray, index: np.ndarray, names, refs, blocks, meshes) -> None:
        """The items at ``sel`` (a mask over the columns of findall's groups)."""
        from .core_schema import resolve_plain

        self.index.append(index)
        mask = sel.tolist()
        self.names.extend(compress(names, mask))
        self.blocks.extend(compress(blocks, mask))
        number = np.cumsum(sel) - 1 + self.n
        for col, into in ((refs, self.refs), (meshes, self.meshes)):
            if col.count(b"") == len(col):
                continue
            for j in np.flatnonzero(sel & _present(col)).tolist():
                text = col[j].decode("ascii")
                if into is self.meshes and resolve_plain(text) != text:
                    raise NotItems  # `mesh: 1e5`: a number, the reader's error
                into.append((int(number[j]), text))
        self.n += int(sel.sum())


def _columns(found: list[tuple[bytes, ...]], n: int) -> list[list[bytes]]:
    """The ``n`` groups of findall's tuples as columns (faster than zip(*found))."""
    return [list(map(itemgetter(g), found)) for g in range(n)]


def _present(col: Sequence[bytes]) -> np.ndarray:
    """Which of a findall column's texts are not empty (the group took part)."""
    return np.asarray(np.array(col, dtype=object) != b"", dtype=bool)


def _counts(blocks: list[bytes], text: bytes, col: int) -> np.ndarray:
    """Entries per block of ``text`` (the blocks joined): its lines with ``-`` at column
    ``col`` (an op's or a key's; a nested ``ops:`` line has a space there)."""
    arr = np.frombuffer(text, dtype=np.uint8)
    nl = np.flatnonzero(arr == 10)  # every block's lines end with one
    starts = np.concatenate([[0], nl[:-1] + 1])
    entry = starts[arr[starts + col] == ord("-")]
    ends = np.cumsum(np.fromiter(map(len, blocks), dtype=np.int64, count=len(blocks)))
    return np.bincount(np.searchsorted(ends, entry, side="right"), minlength=len(blocks))


def _numbers(gather: Any, width: int, texts: Sequence[bytes], present: np.ndarray) -> np.ndarray:
    """The number texts at ``present`` as an (m, width) float array (checked as a column)."""
    g = gather()
    g.add(np.arange(len(texts)), present, texts)
    got = g.arrays(width)
    return np.empty((0, width)) if got is None else got[1]


class _OpsTable:
    """Every op of the ops items: per top-level op its kind code (:data:`KINDS`) and value
    (numbers in column 0 of ``vals``, vectors in all 3; ``about``'s point), per about op
    its nested ops (``nest_start``), the same way."""

    def __init__(self, blocks: list[bytes], col: int, gather: Any):
        text = b"".join(blocks)
        counts = _counts(blocks, text, col)
        lines = _OP_LINE.findall(text)
        if len(lines) != int(counts.sum()):
            raise NotItems  # pragma: no cover (the item pattern matched these lines)
        kind, vec, num, flow = _columns(lines, 4)
        self.start = np.concatenate([[0], np.cumsum(counts)])
        self.code, self.vals, self.is_num = self._values(kind, vec, num, gather)
        # nested ops of the about ops
        is_about = self.code == 0
        texts = [f for f in flow if f]
        nest_counts = np.zeros(len(lines), dtype=np.int64)
        nest_counts[is_about] = [t.count(b"{") for t in texts]
        self.nest_start = np.concatenate([[0], np.cumsum(nest_counts)])
        sub = _FLOW_OP_RE.findall(b"\n".join(texts))
        if len(sub) != int(nest_counts.sum()):
            raise NotItems  # pragma: no cover
        self.sub_code, self.sub_vals, self.sub_is_num = self._values(*_columns(sub, 3), gather)

    @staticmethod
    def _values(
        kind: list[bytes], vec: list[bytes], num: list[bytes], gather: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(kind codes, values (n, 3), is_num) of ops; a kind given the other form of value
        is the entry reader's error."""
        code = np.fromiter(map(_CODE.__getitem__, kind), dtype=np.int64, count=len(kind))
        vec_at = _present(vec)
        rot1 = (code >= 3) & (code <= 5)
        scale = code == 2
        if (rot1 & vec_at).any() or (~rot1 & ~scale & ~vec_at).any():
            raise NotItems  # rotate_x: [..] or translate: 5 (the reader's error)
        vals = np.empty((len(kind), 3))
        vals[vec_at] = _numbers(gather, 3, vec, vec_at)
        num_at = ~vec_at
        if num_at.any():
            vals[num_at] = _numbers(gather, 1, num, num_at)
        vals[num_at & scale] = vals[num_at & scale][:, :1]  # a number scale: (s, s, s)
        return code, vals, num_at & rot1

    def ops_of(self, j: int, locator: Any, base: tuple[Any, ...]) -> list[Op]:
        """The ops of item ``j`` as the entry reader builds them (``base``: the YAML path
        of its list)."""
        out: list[Op] = []
        t0 = int(self.start[j])
        for t in range(t0, int(self.start[j + 1])):
            path = base + (t - t0,)
            code = int(self.code[t])
            if code:
                value = self._value(t, False)
                out.append(Op(KINDS[code], value, source=_Where(locator, -1, path)))
                continue
            sub = []
            s0 = int(self.nest_start[t])
            for s in range(s0, int(self.nest_start[t + 1])):
                src = _Where(locator, -1, path + ("ops", s - s0))
                sub.append(Op(KINDS[int(self.sub_code[s])], self._value(s, True), source=src))
            point = tuple(self.vals[t].tolist())
            out.append(Op("about", point, ops=tuple(sub), source=_Where(locator, -1, path)))
        return out

    def _value(self, t: int, nested: bool) -> Any:
        vals, is_num = (self.sub_vals, self.sub_is_num) if nested else (self.vals, self.is_num)
        return float(vals[t, 0]) if is_num[t] else tuple(vals[t].tolist())

    def locals(self) -> np.ndarray:
        """Each item's local matrix ``ops[0]·ops[1]·…`` (``about p: X`` is
        ``T(p)·X·T(-p)``), computed as :func:`~xformtree.transform.ops.ops_matrices`
        computes it: leaf matrices by kind, products one position at a time."""
        top = self.code
        is_about = top == 0
        nest = np.diff(self.nest_start)
        width = np.where(is_about, nest + 2, 1)  # T(p), the nested ops, T(-p)
        leaf_start = np.concatenate([[0], np.cumsum(width)])
        n_leaf = int(leaf_start[-1])
        code = np.empty(n_leaf, dtype=np.int64)
        vals = np.empty((n_leaf, 3))
        plain = np.flatnonzero(~is_about)
        code[leaf_start[plain]] = top[plain]
        vals[leaf_start[plain]] = self.vals[plain]
        ab = np.flatnonzero(is_about)
        code[leaf_start[ab]] = _TRANSLATE
        vals[leaf_start[ab]] = self.vals[ab]
        code[leaf_start[ab + 1] - 1] = _TRANSLATE
        vals[leaf_start[ab + 1] - 1] = -self.vals[ab]
        if len(ab):  # nested ops, in order, after each about's T(p)
            owner = np.repeat(ab, nest[ab])
            pos = np.arange(len(owner)) - np.repeat(self.nest_start[ab], nest[ab])
            at = leaf_start[owner] + 1 + pos
            code[at] = self.sub_code
            vals[at] = self.sub_vals
        leaf = np.empty((n_leaf, 4, 4))
        for c in np.unique(code).tolist():
            sel = np.flatnonzero(code == c)
            leaf[sel] = _leaf(KINDS[c], vals[sel])
        first = leaf_start[self.start]  # each item's first leaf
        length = np.diff(first)
        out = np.empty((len(length), 4, 4))
        out[:] = np.eye(4)
        with np.errstate(over="ignore", invalid="ignore"):  # not finite: the reader's error
            for p in range(int(length.max(initial=0))):
                rows = np.flatnonzero(length > p)
                out[rows] = np.matmul(out[rows], leaf[first[rows] + p])
        return out


def _leaf(kind: str, v: np.ndarray) -> np.ndarray:
    """(m, 4, 4) matrices of m leaf ops of one kind (``v``: (m, 3), numbers in column 0)."""
    if kind in ("rotate_x", "rotate_y", "rotate_z"):
        return value_matrices(kind, v[:, 0].copy())
    return value_matrices(kind, v)


class _KeysTable:
    """Every key of the keyframes items: ``start`` (item -> first key), ``times``,
    ``mask`` per item (1 translate, 2 rotate, 4 scale, 8 pivot) and the (n, 3) values
    of each channel (rows of the keys that have it)."""

    def __init__(self, blocks: list[bytes], col: int, gather: Any):
        text = b"".join(blocks)
        counts = _counts(blocks, text, col)
        lines = _KEY_LINE.findall(text)
        if len(lines) != int(counts.sum()):
            raise NotItems  # pragma: no cover
        t, tr, rot, sv, sn, piv = _columns(lines, 6)
        self.start = np.concatenate([[0], np.cumsum(counts)])
        n = len(lines)
        self.times = _numbers(gather, 1, t, np.ones(n, dtype=bool))[:, 0]
        present = [_present(tr), _present(rot), _present(sv) | _present(sn), _present(piv)]
        key_mask = sum(p.astype(np.int64) << b for b, p in enumerate(present))
        first = self.start[:-1]
        item = np.repeat(np.arange(len(counts)), counts)
        self.mask = key_mask[first]
        if (key_mask != self.mask[item]).any():
            raise NotItems  # keys with unlike channels (the reader's error)
        later = np.ones(n, dtype=bool)
        later[first] = False
        if (later & ~(self.times > np.concatenate([[np.inf], self.times[:-1]]))).any():
            raise NotItems  # times not strictly increasing (the reader's error)
        self.T = self._col(gather, tr, present[0])
        self.R = self._col(gather, rot, present[1])
        self.P = self._col(gather, piv, present[3])
        S = np.zeros((n, 3))
        vec = _present(sv)
        S[vec] = _numbers(gather, 3, sv, vec)
        num = _present(sn)
        if num.any():
            S[num] = _numbers(gather, 1, sn, num)
        self.S = S

    @staticmethod
    def _col(gather: Any, texts: Sequence[bytes], present: np.ndarray) -> np.ndarray:
        out = np.zeros((len(texts), 3))
        out[present] = _numbers(gather, 3, texts, present)
        return out
