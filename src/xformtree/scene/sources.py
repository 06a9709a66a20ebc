"""Where a frame's geometry comes from: the mesh-source contract every reader fills.

``Frame.mesh`` is a :class:`MeshSource` (or None). Consumers (apply, plot, convert, check,
tree, explain) use only this interface, never the format the scene was read from:

- ``label``: for people (``meshes/wheel.ply``, ``prim /car/body``, ``mesh 3 (body)``);
- ``file``: the file on disk the geometry is read from (for "never write over an input"
  and missing-file checks), None when it lives in the scene file itself;
- ``exists()``: whether the geometry can be read (its file is there);
- ``load(time)``: the meshes in the FRAME's local coordinates (column vectors; any offset
  such as a visual origin already applied). ``time`` None is the scene's default time.

A world-space mesh is ``bake(mesh, scene.world(time)[i])``: the same composition every
command uses. Heavy modules (trimesh, pxr) are imported inside ``load`` only.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    from ..mesh.model import Mesh

__all__ = ["FileMeshSource", "MeshSource"]


@runtime_checkable
class MeshSource(Protocol):
    """The geometry of one frame (see the module docstring)."""

    label: str
    file: str | None

    def exists(self) -> bool: ...

    def load(self, time: float | None = None) -> list[Mesh]: ...


class FileMeshSource:
    """A mesh file (any format :mod:`xformtree.mesh.formats` reads) whose root space is the
    frame's local space. ``file`` is the path as the reader resolved it (a YAML scene's
    mesh path joined to the scene's folder); ``label`` is that path."""

    __slots__ = ("file", "label")

    def __init__(self, file: str | os.PathLike[str]) -> None:
        self.file: str = os.fspath(file)
        self.label: str = self.file

    def exists(self) -> bool:
        return os.path.isfile(self.file)

    def load(self, time: float | None = None) -> list[Mesh]:
        """The file's meshes (static: ``time`` is ignored)."""
        from ..mesh.formats import read_mesh_file

        return read_mesh_file(self.file).meshes

    def __repr__(self) -> str:
        return f"FileMeshSource({self.file!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, FileMeshSource) and other.file == self.file

    def __hash__(self) -> int:
        return hash(self.file)

    @staticmethod
    def per_file() -> Callable[[str], FileMeshSource]:
        """A factory giving one shared source per distinct path (frames that use the
        same file share it, so consumers read it once)."""
        made: dict[str, FileMeshSource] = {}

        def get(path: str) -> FileMeshSource:
            src = made.get(path)
            if src is None:
                src = made[path] = FileMeshSource(path)
            return src

        return get
