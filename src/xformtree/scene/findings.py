"""Findings: what a reader or ``check`` says about a scene, with where it is authored."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import XformtreeError, location_text

if TYPE_CHECKING:
    from .model import Scene

__all__ = ["Finding", "missing_meshes", "refuse_missing_meshes"]


@dataclass(frozen=True)
class Finding:
    """Something legal but worth saying at load time, or a problem for ``check``.

    ``code`` is a stable identifier ("missing-mesh", "non-unit-quaternion", …); where: the
    frame path and the authored file:line:col, as far as known. ``severity`` is "warning"
    or "error" (``check`` decides it for what readers report).
    """

    code: str
    message: str
    frame: str | None = None
    file: str | None = None
    line: int | None = None
    col: int | None = None
    severity: str = "warning"

    def location(self) -> str:
        """``FILE:LINE:COL`` (or as much of it as is known), else the frame path, else ""."""
        return location_text(self.file, self.line, self.col, self.frame or "")

    def as_dict(self) -> dict[str, Any]:
        return {
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
            "frame": self.frame,
            "location": self.location() or None,
            "file": self.file,
            "line": self.line,
            "col": self.col,
        }


def missing_meshes(scene: Scene, frames: Iterable[int] | None = None) -> list[Finding]:
    """A "missing-mesh" finding for every frame whose mesh source does not exist: the
    reader's own findings (located where the mesh is authored) and, for sources no finding
    names, one at the first frame that uses it. ``frames``: look only at these frame
    indices (the ones known to have a mesh), in order; None: every frame."""
    found = [f for f in scene.findings if f.code == "missing-mesh"]
    named = {f.frame for f in found}
    seen: set[int] = set()
    chosen = scene.frames if frames is None else (scene.frame(i) for i in frames)
    for frame in chosen:
        m = frame.mesh
        if m is None or id(m) in seen:
            continue
        seen.add(id(m))
        if frame.path in named or m.exists():
            continue
        file, line, col = frame.source or (scene.source, None, None)
        found.append(
            Finding("missing-mesh", f"mesh not found: {m.label}", frame.path, file, line, col)
        )
    return found


def refuse_missing_meshes(scene: Scene, why: str) -> None:
    """Raise for the first missing mesh of ``scene`` (commands that need geometry).

    ``why`` completes the message: "apply bakes every mesh".
    """
    missing = missing_meshes(scene)
    if not missing:
        return
    first = missing[0]
    more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
    raise XformtreeError(
        f"{first.message}{more}: {why}, so every mesh file must exist",
        file=first.file,
        line=first.line,
        col=first.col,
        prim=first.frame if first.line is None else None,
    )
