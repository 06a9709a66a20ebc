"""The regular items of a big flat scene (:class:`~.columns.Rows`) in the reader.

Their TRS numbers go into the reader's columns as whole arrays; row ``r`` is TRS sample
``r`` (samples ``0 … rows.n - 1`` are reserved for them before anything else is read).

When no entry of ``frames`` has a ``parent:``, rows are *virtual*: no per-row record is
made; row ``r`` is def ``row_def0 + r``, after every written def, a root without children.
Otherwise every row becomes a :class:`_RowDef` (flat references need their records).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .columns import Rows
from .records import _Col, _Def

__all__ = ["RowsDeclined"]


class RowsDeclined(Exception):
    """The columns cannot say what the whole text would (the caller reads it all)."""


class _RowDef(_Def):
    """A regular item's record: what every row has in common is fixed here."""

    __slots__ = ()
    up = -1
    base = ("frames",)
    proto = None
    top = True
    instance = None
    kids: tuple[int, ...] = ()
    form = "trs"
    ops = None
    track = None


class _Rows:
    """Reads ``frames`` when its regular items come as :class:`Rows`."""

    rows: Rows | None
    defs: list[_Def]

    def _read_frames_rows(self, frames: list, rows: Rows) -> int:
        """Read the placeholder ``frames`` list (``Rows.RUN`` where runs of rows are); the
        other entries as ever, with their index in the file's list. Returns the number of
        defs made."""
        n = rows.n
        self.sample_def.extend([0] * n)  # type: ignore[attr-defined]
        self.rot_ref.extend([None] * n)  # type: ignore[attr-defined]
        refs = dict(rows.refs)
        virtual = not refs and not any(type(e) is dict and "parent" in e for e in frames)
        self.row_virtual = virtual
        if not virtual:
            masks = rows.mask().tolist()
            meshes = dict(rows.meshes)
            names = rows.names
            index = rows.index.tolist()
        items: list[Any] = []
        runs = iter(rows.runs)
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
            r0, r1 = next(runs, (0, 0))
            if r0 == r1:
                continue
            at += r1 - r0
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
        self._row_columns(rows)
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

    def _row_rot_ref(self, s: int) -> tuple[Any, int, tuple[str, ...]]:
        """``rot_ref`` of row sample ``s``: (group key, index in the group's values, rel);
        a group's values are the ones read one by one, then the rows'."""
        keys, code, at = self._row_rot
        key = keys[int(code[s])]
        if key[0] == "r":
            return key, self.rgroups[key].n_list + int(at[s]), ("rotate",)  # type: ignore[attr-defined]
        return key, self.orient.n_list + int(at[s]), ("orient",)  # type: ignore[attr-defined]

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
