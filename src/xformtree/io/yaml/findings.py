"""Load-time findings: missing mesh files, non-unit quaternions and axes as authored,
each located ``FILE:LINE:COL`` and naming its frame (the path joined on first use: a
finding on every level of a chain d levels deep would otherwise hold O(d²) characters)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ...scene.model import Finding, Scene
from ...scene.op_table import OpTable
from .schema import _show, _Values


class _LazyFinding(Finding):
    """A Finding whose ``frame`` path is joined from its scene on first access. It equals,
    hashes, prints and pickles as the plain Finding."""

    @property  # type: ignore[override]
    def frame(self) -> str | None:
        d = self.__dict__
        at = d.pop("_at", None)
        if at is not None:
            d["_frame"] = at[0].path(at[1])
        return d["_frame"]  # type: ignore[no-any-return]

    @frame.setter
    def frame(self, value: str | None) -> None:
        self.__dict__["_frame"] = value

    def _fields(self) -> tuple[Any, ...]:
        return (self.code, self.message, self.frame, self.file, self.line, self.col)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Finding):
            return self._fields() == (
                other.code, other.message, other.frame, other.file, other.line, other.col
            )  # fmt: skip
        return NotImplemented

    __hash__ = Finding.__hash__

    def __repr__(self) -> str:
        return "Finding(" + Finding.__repr__(self).partition("(")[2]

    def __reduce__(self) -> tuple[Any, ...]:
        return (Finding, self._fields())


def _finding(code: str, message: str, scene: Scene, frame: int, where: tuple) -> Finding:
    f = _LazyFinding(code, message, None, *where)
    if frame >= 0:
        f.__dict__["_at"] = (scene, frame)
    return f


class _Findings(_Values):
    """Places ``pending`` findings and looks for missing mesh files."""

    def _findings(self, scene: Scene, def_of: Any) -> list[Finding]:
        """Load-time findings (missing meshes, non-unit quaternions and axes), by location."""
        out: list[tuple[int, int, Finding]] = []
        file = self.file

        def add(code: str, message: str, frame: int, path: tuple[Any, ...]) -> None:
            line, col = self.doc.loc(path)
            out.append((line, col, _finding(code, message, scene, frame, (file, line, col))))

        for d, path, code, message in self.pending:
            add(code, message, int(self.first_out[d]), path)
        exists: dict[str, bool] = {}

        def missing(mesh: str) -> str | None:
            full = self._mesh_path(mesh)
            ok = exists.get(full)
            if ok is None:
                ok = exists[full] = os.path.isfile(full)
            return None if ok else full

        for p in self.protos.values():
            if p.mesh is not None and (full := missing(p.mesh)) is not None:
                add(
                    "missing-mesh",
                    f"mesh file not found: {_show(p.mesh)} (looked for {_show(full)})",
                    p.first_use,
                    ("prototypes", p.name, "mesh"),
                )
        meshes = [(d, rec.mesh) for d, rec in enumerate(self.defs) if rec.mesh is not None]
        if self.n_virtual:
            meshes += [(self.row_def0 + r, mesh) for r, mesh in self.rows.meshes]
        for d, mesh in meshes:
            if (full := missing(mesh)) is not None:
                add(
                    "missing-mesh",
                    f"mesh file not found: {_show(mesh)} (looked for {_show(full)})",
                    int(self.first_out[d]),
                    self._yp(d) + ("mesh",),
                )
        out.sort(key=lambda t: (t[0], t[1]))
        return [f for _, _, f in out]


class _OpTables(_Values):
    """The defs' ops as arrays, for ``check`` (rows: defs; see
    :mod:`xformtree.scene.op_table`)."""

    def _op_table(self, def_of: list[int]) -> OpTable:
        """The table of the defs' ops (``_evaluate`` must have run): TRS values from the
        reader's columns, ``ops`` lists walked once; missing meshes are findings already."""
        from ...rotation.euler import parse_seq

        defs = self.defs
        n_rows = len(defs) + self.n_virtual  # virtual row r: def row_def0 + r, sample r
        table = OpTable(n_rows, np.asarray(def_of, dtype=np.int64), meshes_checked=True)
        if not n_rows:
            return table
        first = np.fromiter((rec.sample for rec in defs), dtype=np.int64, count=len(defs))
        sample_def = np.asarray(self.sample_def, dtype=np.int64)
        if self.n_virtual:
            rows = np.arange(self.n_virtual)
            first = np.concatenate([first, rows])
            sample_def = sample_def.copy()
            sample_def[rows] = self.row_def0 + rows

        def firsts(samples: Any) -> tuple[np.ndarray, np.ndarray]:
            """(defs, positions) of the samples that are their def's first (its ops)."""
            s = np.asarray(samples, dtype=np.int64)
            d = sample_def[s]
            keep = np.flatnonzero(first[d] == s)
            return d[keep], keep

        scale = self._channels[1]
        if scale is not None:
            d, keep = firsts(scale[0])
            table.add("scale", d, scale[1][keep])
        for key, col in self.rgroups.items():
            d, keep = firsts(col.samples)
            values = self._rvals[key][keep]
            if key[0] == "r":
                table.add("rotate_" + key[1], d, values)
            else:
                proper = np.full(len(d), parse_seq(key[1]).proper)
                table.add("euler", d, values, proper)
        lists: dict[str, tuple[list[int], list[Any]]] = {}
        proper_of: list[bool] = []
        for d_ops in (d for d, rec in enumerate(defs) if rec.form == "ops"):
            stack = list(defs[d_ops].ops or ())
            while stack:
                op = stack.pop()
                kind = op.kind
                if kind == "about":
                    stack.extend(op.ops)
                    continue
                if kind == "euler":
                    proper_of.append(parse_seq(str(op.value["seq"])).proper)
                    value: Any = op.value["angles"]
                elif kind == "shear":
                    value = [*dict(op.value).values(), *[0.0] * (6 - len(op.value))]
                elif kind in _SCREENED or (kind.startswith("rotate_") and len(kind) == 10):
                    value = op.value
                else:
                    continue  # nothing for check but non-finite values (a load error)
                rows, values = lists.setdefault(kind, ([], []))
                rows.append(d_ops)
                shape = _SHAPE.get(kind, (3,))
                values.append(np.broadcast_to(np.asarray(value, dtype=np.float64), shape))
        for kind, (rows, values) in lists.items():
            table.add(kind, rows, np.asarray(values), proper_of if kind == "euler" else None)
        return table


_SCREENED = frozenset({"scale", "matrix", "shear", "euler"})
_SHAPE = {"matrix": (4, 4), "shear": (6,)}
