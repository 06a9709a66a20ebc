"""The YAML reader's records: one per frame entry as written (:class:`_Def`), prototype
and TRS column records, lazy source locations (:class:`_Where`), and :class:`_ReaderBase`,
the state every part of the reader shares plus its location and error helpers.

Defs are numbered in reading order: the entries of `frames` depth-first, then each
prototype's. A def's YAML path is rebuilt on demand from (nested parent, list, index), so
deep nesting stores no long paths.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import XformtreeError
from ...transform.ops import Op
from .parser import YamlDoc


class _Def:
    """One frame entry as written (in `frames` or in a prototype's children)."""

    __slots__ = (
        "name",
        "up",
        "base",
        "idx",
        "proto",
        "top",
        "ref",
        "fp",
        "instance",
        "mesh",
        "kids",
        "flat",
        "form",
        "sample",
        "mask",
        "ops",
        "track",
    )

    def __init__(self, up: int, base: tuple[Any, ...], idx: int, proto: str | None, top: bool):
        self.name = ""
        self.up = up  # the def it is nested in, -1 at the top of its list
        self.base = base  # YAML path of the list holding it (when up == -1)
        self.idx = idx  # its index in that list
        self.proto = proto  # the prototype it belongs to, None for `frames`
        self.top = top  # a top-level entry of `frames`
        self.ref: str | None = None  # `parent:` as written
        self.fp = -1  # the def `parent:` names (by name), once resolved
        self.instance: str | None = None
        self.mesh: str | None = None  # as written
        self.kids: list[int] = []  # nested children, in file order
        self.flat: list[int] | None = None  # top-level entries naming it as `parent:`
        self.form = "trs"
        self.sample = -1  # its TRS sample (static frames) or first key's sample
        self.mask = 0  # TRS channels authored: 1 translate, 2 rotation, 4 scale, 8 pivot
        self.ops: list[Op] | None = None  # `ops` form only
        self.track: tuple[int, list[float], int] | None = None  # (n keys, times, channels)


class _Locator:
    """What a frame's or op's source location needs once the load is over: the document
    and, per def, where it sits (its nested parent, the list holding it, its index)."""

    __slots__ = ("doc", "up", "base", "idx", "rows")

    def __init__(self, doc: YamlDoc):
        self.doc = doc
        self.up: list[int] = []
        self.base: list[tuple[Any, ...]] = []
        self.idx: list[int] = []
        self.rows: np.ndarray | None = None  # virtual rows: their index in `frames`

    def freeze(self, defs: list[_Def]) -> None:
        self.up = [r.up for r in defs]
        self.base = [r.base for r in defs]
        self.idx = [r.idx for r in defs]

    def add_rows(self, index: np.ndarray) -> None:
        """Virtual rows (defs after the written ones): top-level entries at ``index``."""
        self.rows = index

    def resolve(self, d: int, rel: tuple[Any, ...]) -> tuple[str, int, int]:
        if self.rows is not None and d >= len(self.idx):
            line, col = self.doc.loc(("frames", int(self.rows[d - len(self.idx)])) + rel)
            return (self.doc.name, line, col)
        parts: list[Any] = []
        while d >= 0:
            parts.append(self.idx[d])
            up = self.up[d]
            if up < 0:
                parts.reverse()
                rel = self.base[d] + tuple(parts) + rel
                break
            parts.append("children")
            d = up
        line, col = self.doc.loc(rel)
        return (self.doc.name, line, col)


class _Where:
    """A (file, line, col) source location computed on first use.

    yamlio computes locations lazily (on its fast path the first ``loc()`` parses the text
    a second time), so a load that reports nothing never pays for them. Indexing,
    unpacking (``file, line, col = where``), ``len``, equality and ``repr`` behave as the
    tuple's.
    """

    __slots__ = ("_locator", "_d", "_rel", "_value")

    def __init__(self, locator: _Locator, d: int, rel: tuple[Any, ...]):
        self._locator = locator
        self._d = d
        self._rel = rel
        self._value: tuple[str, int, int] | None = None

    def get(self) -> tuple[str, int, int]:
        """The location as a plain tuple."""
        v = self._value
        if v is None:
            v = self._value = self._locator.resolve(self._d, self._rel)
        return v

    def __getitem__(self, i: Any) -> Any:
        return self.get()[i]

    def __iter__(self) -> Iterator[Any]:
        return iter(self.get())

    def __len__(self) -> int:
        return 3

    def __bool__(self) -> bool:
        return True

    def __eq__(self, other: object) -> bool:
        if isinstance(other, _Where):
            other = other.get()
        return self.get() == other

    def __hash__(self) -> int:
        return hash(self.get())

    def __repr__(self) -> str:
        return repr(self.get())


Sequence.register(_Where)


class _Col:
    """Numbers of one TRS field collected over samples (static frames and keys): the
    values read one by one (``vals``), and optionally arrays of values of many samples
    at once (``bulk``), which follow them (``n_list`` of them) once evaluated."""

    __slots__ = ("samples", "rels", "vals", "bulk", "n_list")

    def __init__(self) -> None:
        self.samples: list[int] = []
        self.rels: list[tuple[Any, ...]] = []
        self.vals: list[Any] = []
        self.bulk: list[tuple[np.ndarray, np.ndarray, Any]] = []
        self.n_list = 0

    def add_bulk(self, samples: np.ndarray, vals: np.ndarray, rel: Any) -> None:
        """The values (m, n) of samples ``samples`` (m,), all at ``rel`` in their defs (a
        tuple), or each at its own (a list of m tuples); after the bulks added before."""
        self.bulk.append((samples, vals, rel))

    def __bool__(self) -> bool:
        return bool(self.vals) or bool(self.bulk)

    def take_bulk(self, a: np.ndarray) -> np.ndarray:
        """``a`` (the values read one by one) followed by the bulk values; the bulk
        samples and rels join the lists."""
        self.n_list = len(self.vals)
        if not self.bulk:
            return a
        bulks, self.bulk = self.bulk, []
        self.samples = np.concatenate(
            [np.asarray(self.samples, dtype=np.int64), *(b[0] for b in bulks)]
        )
        self.rels = _Rels(self.rels, [(b[2], len(b[0])) for b in bulks])  # type: ignore[assignment]
        if len(a) == 0 and len(bulks) == 1:
            return bulks[0][1]
        return np.concatenate([a, *(b[1] for b in bulks)])


class _Rels:
    """The rels of a column whose values read one by one are followed by bulk values
    (per bulk one rel for all its values, or a list of them)."""

    __slots__ = ("head", "segments")

    def __init__(self, head: list[tuple[Any, ...]], segments: list[tuple[Any, int]]):
        self.head = head
        self.segments = segments

    def __getitem__(self, i: int) -> tuple[Any, ...]:
        if i < len(self.head):
            return self.head[i]
        i -= len(self.head)
        for rel, m in self.segments:
            if i < m:
                return rel if type(rel) is tuple else rel[i]  # type: ignore[no-any-return]
            i -= m
        raise IndexError(i)


class _Proto:
    __slots__ = ("name", "order", "mesh", "kids", "first_use")

    def __init__(self, name: str, order: int):
        self.name = name
        self.order = order
        self.mesh: str | None = None
        self.kids: list[int] = []
        self.first_use = -1


class _ReaderBase:
    """The reader's state (filled by its parts in the order _Reader.read runs them) and
    where things are: YAML paths of defs, located errors, lazy source locations."""

    def __init__(self, doc: YamlDoc, base_dir: Path):
        self.doc = doc
        self.file = doc.name
        self.locator = _Locator(doc)
        self.base_dir = base_dir
        self.defs: list[_Def] = []
        self.protos: dict[str, _Proto] = {}
        self.sample_def: list[int] = []  # the def of each TRS sample
        self.rot_ref: list[Any] = []  # per sample: (group key, index) of its rotation
        self.T = _Col()
        self.S = _Col()
        self.P = _Col()
        self.rgroups: dict[Any, _Col] = {}  # ("r", order) rotate lists, ("e", seq) euler
        self.orient = _Col()
        self.axis = _Col()
        self.angles: list[float] = []  # aligned with self.axis
        self.seqs: set[str] = set()
        self.pending: list[tuple[int, tuple[Any, ...], str, str]] = []  # findings to place
        self.top_defs: list[int] = []  # top-level entries of `frames`, in file order
        self.proto_size: dict[str, int] = {}
        self.mesh_paths: dict[str, str] = {}
        self.interpolation = "slerp"  # the document's default for keyed frames
        # regular items read as columns (rows.py): row r is sample r; virtual rows are
        # defs row_def0 + r, with no record
        self.rows: Any = None
        self.row_virtual = False
        self.row_def0 = 0
        self.n_virtual = 0
        self.top_items: list[Any] = []
        self.col_ops: list[int] = []  # the defs of ops items read as columns (rows.py)

    def _def_name(self, d: int) -> str:
        return self.rows.names[d - self.row_def0] if d >= len(self.defs) else self.defs[d].name

    def _def_of_sample(self, s: int) -> int:
        """The def whose TRS sample ``s`` is (rows' samples come first)."""
        if self.n_virtual and s < self.n_virtual:
            return self.row_def0 + int(s)
        return self.sample_def[s]

    def _yp(self, d: int) -> tuple[Any, ...]:
        """The YAML path of def ``d`` (rebuilt on demand: deep nesting stores no long paths)."""
        parts: list[Any] = []
        defs = self.defs
        if d >= len(defs):  # a virtual row
            return ("frames", int(self.rows.index[d - self.row_def0]))
        while True:
            rec = defs[d]
            parts.append(rec.idx)
            if rec.up < 0:
                parts.reverse()
                return rec.base + tuple(parts)
            parts.append("children")
            d = rec.up

    def _at(self, path: tuple[Any, ...], message: str, *, key: bool = False) -> XformtreeError:
        return self.doc.error(path, message, key=key)

    def _err(self, d: int, rel: tuple[Any, ...], message: str, *, key: bool = False):
        return self.doc.error(self._yp(d) + rel, message, key=key)

    def _src(self, path: tuple[Any, ...]) -> _Where:
        return _Where(self.locator, -1, path)
