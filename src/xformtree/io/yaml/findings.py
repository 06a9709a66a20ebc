"""Load-time findings: missing mesh files, non-unit quaternions and axes as authored,
each located ``FILE:LINE:COL`` and naming its frame (the path joined on first use: a
finding on every level of a chain d levels deep would otherwise hold O(d²) characters)."""

from __future__ import annotations

import os
from typing import Any

from ...scene.model import Finding, Scene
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
