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
:class:`xformtree.mesh.sources.FileMeshSource` is the source of a mesh file (YAML scenes);
other readers define their own (``xformtree.io.usd.frames.UsdPrimMeshSource``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    from ..mesh.model import Mesh

__all__ = ["MeshSource"]


@runtime_checkable
class MeshSource(Protocol):
    """The geometry of one frame (see the module docstring)."""

    label: str
    file: str | None

    def exists(self) -> bool: ...

    def load(self, time: float | None = None) -> list[Mesh]: ...
