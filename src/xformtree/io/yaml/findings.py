"""Load-time findings: missing mesh files, non-unit quaternions and axes as authored,
each located ``FILE:LINE:COL`` and naming its frame."""

from __future__ import annotations

import os
from typing import Any

from ...scene.model import Finding, Scene
from .schema import _show, _Values


class _Findings(_Values):
    """Places ``pending`` findings and looks for missing mesh files."""

    def _findings(self, scene: Scene, def_of: list[int]) -> list[Finding]:
        """Load-time findings (missing meshes, non-unit quaternions and axes), by location."""
        out: list[tuple[int, int, Finding]] = []
        file = self.file

        def add(code: str, message: str, frame: int, path: tuple[Any, ...]) -> None:
            line, col = self.doc.loc(path)
            where = scene.path(frame) if frame >= 0 else None
            out.append((line, col, Finding(code, message, where, file, line, col)))

        for d, path, code, message in self.pending:
            add(code, message, self.first_out[d], path)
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
        for d, rec in enumerate(self.defs):
            if rec.mesh is not None and (full := missing(rec.mesh)) is not None:
                add(
                    "missing-mesh",
                    f"mesh file not found: {_show(rec.mesh)} (looked for {_show(full)})",
                    self.first_out[d],
                    self._yp(d) + ("mesh",),
                )
        out.sort(key=lambda t: (t[0], t[1]))
        return [f for _, _, f in out]
