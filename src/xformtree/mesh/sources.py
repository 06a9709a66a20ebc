"""Mesh files as mesh sources (:class:`xformtree.scene.sources.MeshSource`)."""

from __future__ import annotations

import os
from collections.abc import Callable

from .model import Mesh

__all__ = ["FileMeshSource"]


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
        from .formats import read_mesh_file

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
