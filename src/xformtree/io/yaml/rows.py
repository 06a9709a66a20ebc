"""The regular items of a big flat scene (:class:`~.columns.Rows`) in the reader.

Their TRS numbers go into the reader's columns as whole arrays; row ``r`` is TRS sample
``r`` (samples ``0 … rows.n - 1`` are reserved for them before anything else is read), and
key ``k`` of the keyframes items read as columns is sample ``rows.n + k`` (reserved next).

When no entry of ``frames`` has a ``parent:``, rows are *virtual*: no per-row record is
made; row ``r`` is def ``row_def0 + r``, after every written def, a root without children.
Otherwise every row becomes a :class:`_RowDef` (flat references need their records). Each
ops or keyframes item read as columns is a def of its own (:class:`_OpsDef`, whose ops
are made from the op table when asked for, and :class:`_KeysDef`), made in file order
among the other entries; their local matrices come from the op table at once.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...transform.ops import Op
from .column_items import Items
from .columns import Rows
from .records import _Col, _Def

__all__ = ["RowsDeclined"]


class RowsDeclined(Exception):
    """The columns cannot say what the whole text would (the caller reads it all)."""


class _TopDef(_Def):
    """The record of a top-level ``frames`` item read as columns: what every such item
    has in common is fixed here."""

    __slots__ = ()
    up = -1
    base = ("frames",)
    proto = None
    top = True
    instance = None
    kids: tuple[int, ...] = ()


class _RowDef(_TopDef):
    """A regular item's record."""

    __slots__ = ()
    form = "trs"
    ops = None
    track = None


class _Rows:
    """Reads ``frames`` when its regular items come as :class:`Rows`."""

    rows: Rows | None
    defs: list[_Def]

    def _read_frames_rows(self, frames: list, rows: Rows) -> int:
        """Read the placeholder ``frames`` list (``Rows.RUN`` where runs of items read as
        columns are); the other entries as ever, with their index in the file's list.
        Returns the number of defs made."""
        n = rows.n
        got = rows.items
        assert got is not None
        keys = getattr(got, "keys_table", None)
        nk = 0 if keys is None else int(keys.start[-1])
        # samples: the rows', then the keys of the keyframes items (make.keys)
        self.sample_def.extend([0] * (n + nk))  # type: ignore[attr-defined]
        self.rot_ref.extend([None] * (n + nk))  # type: ignore[attr-defined]
        refs = dict(rows.refs)
        virtual = (
            not refs
            and not got.ops.refs
            and not got.keys.refs
            and not any(type(e) is dict and "parent" in e for e in frames)
        )
        self.row_virtual = virtual
        if not virtual:
            masks = rows.mask().tolist()
            meshes = dict(rows.meshes)
            names = rows.names
            index = rows.index.tolist()
        make = _ItemDefs(self, got)
        items: list[Any] = []
        runs = iter(rows.runs)
        segments = iter(_segments(rows.kinds, rows.runs))
        at = 0
        defs = self.defs
        top_defs: list[int] = self.top_defs  # type: ignore[attr-defined]
        others: list[Any] = []  # consecutive other entries, read in one call
        for e in [*frames, Rows.RUN]:
            if e is not Rows.RUN:
                others.append(e)
                continue
            if others:
                k = len(top_defs)
                self._read_entries(others, ("frames",), None, top=True, first=at)  # type: ignore[attr-defined]
                items += top_defs[k:]
                at += len(others)
                others = []
            c0, c1 = next(runs, (0, 0))
            at += c1 - c0
            c = c0
            while c < c1:
                kind, r0, r1, c = next(segments)
                if kind:
                    d = make.ops(r0) if kind == Items.OPS else make.keys(r0)
                    top_defs.append(d)
                    items.append(d)
                    continue
                if virtual:
                    items.append(range(r0, r1))
                    continue
                new = _RowDef.__new__
                for r in range(r0, r1):
                    rec = new(_RowDef)
                    rec.name = names[r]
                    rec.idx = index[r]
                    rec.ref = refs.get(r)
                    rec.mesh = meshes.get(r)
                    rec.sample = r
                    rec.mask = masks[r]
                    rec.fp = -1
                    rec.flat = None
                    d = len(defs)
                    self.sample_def[r] = d  # type: ignore[attr-defined]
                    defs.append(rec)
                    top_defs.append(d)
                    items.append(d)
        self.top_items = items
        self.col_ops = make.ops_defs
        self._row_columns(rows)
        if keys is not None:
            self._key_columns(keys, n)
        return len(defs)

    def _row_columns(self, rows: Rows) -> None:
        """The rows' numbers into the reader's columns (samples = rows)."""
        for col, got, rel in (
            (self.T, rows.translate, ("translate",)),  # type: ignore[attr-defined]
            (self.S, rows.scale, ("scale",)),  # type: ignore[attr-defined]
            (self.P, rows.pivot, ("pivot",)),  # type: ignore[attr-defined]
            (self.orient, rows.orient, ("orient",)),  # type: ignore[attr-defined]
        ):
            if got is not None:
                col.add_bulk(got[0], got[1], rel)
        n = rows.n
        code = np.full(n, -1, dtype=np.int64)
        at = np.zeros(n, dtype=np.int64)
        keys: list[tuple[Any, ...]] = []
        for order, (r, vals) in rows.rotate.items():
            key = ("r", order)
            col = self.rgroups.get(key)  # type: ignore[attr-defined]
            if col is None:
                col = self.rgroups[key] = _Col()  # type: ignore[attr-defined]
            col.add_bulk(r, vals, ("rotate",))
            code[r] = len(keys)
            at[r] = np.arange(len(r))
            keys.append(key)
        if rows.orient is not None:
            r = rows.orient[0]
            code[r] = len(keys)
            at[r] = np.arange(len(r))
            keys.append(("o",))
        self._row_rot = (keys, code, at)
        self._row_masks = rows.mask()
        # the columns hold the values now
        rows.translate = rows.orient = rows.scale = rows.pivot = None
        rows.rotate = {}

    def _key_columns(self, keys: Any, n: int) -> None:
        """The keys' numbers into the reader's columns (samples ``n …``, after the rows')."""
        counts = np.diff(keys.start)
        q = np.arange(int(keys.start[-1])) - np.repeat(keys.start[:-1], counts)
        mask = np.repeat(keys.mask, counts)
        names = ("translate", "rotate", "scale", "pivot")
        rels = [tuple(("keyframes", j, c) for c in names) for j in range(int(q.max()) + 1)]
        for bit, col, vals, c in (
            (1, self.T, keys.T, 0),  # type: ignore[attr-defined]
            (2, None, keys.R, 1),
            (4, self.S, keys.S, 2),  # type: ignore[attr-defined]
            (8, self.P, keys.P, 3),  # type: ignore[attr-defined]
        ):
            sel = np.flatnonzero(mask & bit)
            if not len(sel):
                continue
            rel = [rels[j][c] for j in q[sel].tolist()]
            if col is None:  # rotate: angles about X, Y, Z applied in xyz order
                key = ("r", "xyz")
                col = self.rgroups.get(key)  # type: ignore[attr-defined]
                if col is None:
                    col = self.rgroups[key] = _Col()  # type: ignore[attr-defined]
                self._key_rot_refs(key, sum(len(b[0]) for b in col.bulk), n + sel, q[sel])
            col.add_bulk(n + sel, vals[sel], rel)

    def _key_rot_refs(self, key: Any, before: int, samples: np.ndarray, q: np.ndarray) -> None:
        """Keys' rotations for :meth:`_row_rot_ref`: after ``before`` bulk values of ``key``."""
        keys, code, at = self._row_rot
        size = int(samples.max()) + 1
        if len(code) < size:
            code = np.concatenate([code, np.full(size - len(code), -1, dtype=np.int64)])
            at = np.concatenate([at, np.zeros(size - len(at), dtype=np.int64)])
        if key not in keys:
            keys.append(key)
        code[samples] = keys.index(key)
        at[samples] = before + np.arange(len(samples))
        self._row_rot = (keys, code, at)
        self._key_q = (q, samples)

    def _column_ops(self, n_defs: int) -> tuple[np.ndarray, np.ndarray] | None:
        """The local matrices of the ops items read as columns: (per def, its row in the
        matrices or -1; the matrices), or None when there are none."""
        ops = self.col_ops  # type: ignore[attr-defined]
        if not ops:
            return None
        table = self.rows.items.ops_table  # type: ignore[union-attr]
        pos = np.full(n_defs, -1, dtype=np.int64)
        pos[np.asarray(ops, dtype=np.int64)] = np.arange(len(ops))
        return pos, table.locals()

    def _row_rot_ref(self, s: int) -> tuple[Any, int, tuple[Any, ...]]:
        """``rot_ref`` of row or column key sample ``s``: (group key, index in the group's
        values, rel); a group's values are the ones read one by one, then the rows', then
        the keys'."""
        keys, code, at = self._row_rot
        key = keys[int(code[s])]
        if key[0] == "o":
            return key, self.orient.n_list + int(at[s]), ("orient",)  # type: ignore[attr-defined]
        rel: tuple[Any, ...] = ("rotate",)
        if s >= self.rows.n:  # type: ignore[union-attr]
            q, samples = self._key_q
            j = int(np.searchsorted(samples, s))
            rel = ("keyframes", int(q[j]), "rotate")
        return key, self.rgroups[key].n_list + int(at[s]), rel  # type: ignore[attr-defined]

    def _virtual_row(self, d: int) -> _RowDef:
        """The record of virtual row def ``d`` (made when a frame asks for it)."""
        r = d - self.row_def0  # type: ignore[attr-defined]
        rows = self.rows
        assert rows is not None
        rec = _RowDef.__new__(_RowDef)
        rec.name = rows.names[r]
        rec.idx = int(rows.index[r])
        rec.ref = None
        rec.mesh = self._row_meshes().get(r)
        rec.sample = r
        rec.fp = -1
        rec.flat = None
        return rec

    def _row_meshes(self) -> dict[int, str]:
        got = getattr(self, "_meshes_of_rows", None)
        if got is None:
            got = self._meshes_of_rows = dict(self.rows.meshes)  # type: ignore[union-attr]
        return got


def _segments(kinds: np.ndarray, runs: list[tuple[int, int]]) -> list[tuple[int, int, int, int]]:
    """The items read as columns in segments: (kind, first, end, next item) with first
    and end numbered among the items of that kind; a segment is one ops or keyframes
    item, or consecutive rows of one run."""
    n = len(kinds)
    brk = np.zeros(n + 1, dtype=bool)
    brk[[c0 for c0, _ in runs]] = True
    other = kinds != 0
    brk[:n] |= other
    brk[1:] |= other
    brk[n] = True
    bounds = np.flatnonzero(brk)
    at = np.empty(n, dtype=np.int64)
    for code in (0, Items.OPS, Items.KEYS):
        sel = kinds == code
        at[sel] = np.arange(int(sel.sum()))
    a = bounds[:-1]
    b = bounds[1:]
    first = at[a]
    return list(
        zip(
            kinds[a].tolist(),
            first.tolist(),
            (first + (b - a)).tolist(),
            b.tolist(),
            strict=True,
        )
    )


class _OpsDef(_TopDef):
    """An ops item read as columns: its ops are made when asked for (see
    :meth:`~.column_items._OpsTable.ops_of`)."""

    __slots__ = ("_table", "_j")
    form = "ops"
    track = None
    sample = -1
    mask = 0

    @property  # type: ignore[override]
    def ops(self) -> list[Op]:
        table, locator = self._table
        return table.ops_of(self._j, locator, ("frames", self.idx, "ops"))  # type: ignore[no-any-return]


class _KeysDef(_TopDef):
    """A keyframes item read as columns."""

    __slots__ = ()
    form = "keyframes"
    ops = None


class _ItemDefs:
    """Makes the defs of ops and keyframes items; their TRS samples join the reader's
    columns as the entry reader's would."""

    def __init__(self, reader: Any, items: Items):
        self.locator = reader.locator
        self.defs = reader.defs
        self.sample_def = reader.sample_def
        self.n_rows = reader.rows.n
        self.interpolation = reader.interpolation
        self.ops_defs: list[int] = []
        o, k = items.ops, items.keys
        self.o = (_names(o.names), _index(o.index), dict(o.refs), dict(o.meshes))
        self.k = (_names(k.names), _index(k.index), dict(k.refs), dict(k.meshes))
        self.table_of_ops = (getattr(items, "ops_table", None), self.locator)
        keys = getattr(items, "keys_table", None)
        if keys is not None:
            self.kstart = keys.start.tolist()
            self.kmask = keys.mask.tolist()
            self.times = keys.times.tolist()

    def ops(self, j: int) -> int:
        """The def of ops item ``j`` (appended to the reader's)."""
        rec = _new_def(_OpsDef, self.o, j)
        rec._table = self.table_of_ops  # not self: no reference cycle through the defs
        rec._j = j
        defs = self.defs
        d = len(defs)
        defs.append(rec)
        self.ops_defs.append(d)
        return d

    def keys(self, j: int) -> int:
        """The def of keyframes item ``j``; its keys are samples reserved after the rows'
        (their numbers: :meth:`_Rows._key_columns`)."""
        rec = _new_def(_KeysDef, self.k, j)
        defs = self.defs
        d = len(defs)
        defs.append(rec)
        a, b = self.kstart[j], self.kstart[j + 1]
        s0 = self.n_rows + a
        self.sample_def[s0 : s0 + b - a] = [d] * (b - a)
        rec.sample = s0
        rec.mask = mask = self.kmask[j]
        rec.track = (b - a, self.times[a:b], mask, self.interpolation)
        return d


def _new_def(cls: type[_TopDef], columns: tuple[Any, ...], j: int) -> Any:
    """Item ``j``'s def of class ``cls`` from its kind's (names, index, refs, meshes)."""
    names, index, refs, meshes = columns
    rec = cls.__new__(cls)
    rec.name = names[j]
    rec.idx = index[j]
    rec.ref = refs.get(j) if refs else None
    rec.mesh = meshes.get(j) if meshes else None
    rec.fp = -1
    rec.flat = None
    return rec


def _names(names: list[bytes]) -> list[str]:
    out = [n.decode("ascii") for n in names]
    return [n[1:-1] if n[:1] in ("'", '"') else n for n in out]


def _index(index: list[np.ndarray]) -> list[int]:
    return np.concatenate(index).tolist() if index else []
