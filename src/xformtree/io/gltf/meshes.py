"""Frames' meshes as glTF meshes, for the writer (:mod:`.write`).

A frame's mesh is read from its mesh source (``frame.mesh_source`` or a ``frame.mesh``
object with ``load()``), a ``usd:<prim path>`` Mesh prim of the scene's stage, or a mesh
file path. Each source becomes one glTF mesh (one triangle primitive per Mesh: polygons
fan-triangulated), shared by every frame that uses it. NORMAL and TEXCOORD_0 are written
when they are per vertex (UVs flipped back to glTF's top-left origin); other
interpolations are dropped with a warning.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MeshWriter"]


class MeshWriter:
    """Collects glTF meshes into ``meshes``, their data into the writer's buffer."""

    def __init__(self, buf: Any, summary: Any) -> None:
        self.buf = buf
        self.summary = summary
        self.meshes: list[Any] = []
        self._index: dict[Any, int] = {}

    def _load(self, scene: Any, frame: Any) -> tuple[Any, list[Any]] | None:
        src = getattr(frame, "mesh_source", None)
        mesh = frame.mesh
        if src is None and mesh is not None and hasattr(mesh, "load"):
            src = mesh
        if src is not None:
            key = ("source", getattr(src, "file", None), getattr(src, "label", id(src)))
            return key, src.load()
        if mesh is None:
            return None
        if mesh.startswith("usd:"):
            from pxr import UsdGeom

            from ...mesh.formats import usd_mesh_from_prim

            prim = scene.stage.GetPrimAtPath(mesh[4:])
            got = usd_mesh_from_prim(UsdGeom.Mesh(prim), Path(scene.source or ""))
            return ("usd", mesh), [] if got is None else [got]
        from ...mesh.formats import read_mesh_file

        return ("file", mesh), read_mesh_file(mesh).meshes

    def mesh_of(self, scene: Any, frame: Any) -> int | None:
        """The glTF mesh index of ``frame``'s mesh (None without one)."""
        key_src = getattr(frame, "mesh_source", None)
        key = None
        if key_src is not None:
            key = ("source", key_src.file, key_src.label)
        elif isinstance(frame.mesh, str):
            key = ("file", frame.mesh) if not frame.mesh.startswith("usd:") else ("usd", frame.mesh)
        if key is not None and key in self._index:
            return self._index[key]
        got = self._load(scene, frame)
        if got is None:
            return None
        key, meshes = got
        if key in self._index:
            return self._index[key]
        import pygltflib as g

        prims = [self._primitive(m, frame.path) for m in meshes]
        self.meshes.append(g.Mesh(name=meshes[0].name if meshes else None, primitives=prims))
        self._index[key] = len(self.meshes) - 1
        return self._index[key]

    def _primitive(self, m: Any, where: str) -> Any:
        import pygltflib as g

        from ...mesh.formats import fan_triangulate

        buf = self.buf
        counts = np.asarray(m.face_counts, dtype=np.int64)
        idx = np.asarray(m.face_indices, dtype=np.int64)
        if counts.size and (counts == 3).all():
            tri = idx
        else:
            corners, _ = fan_triangulate(counts)
            tri = idx[corners].reshape(-1)
        attrs = g.Attributes(POSITION=buf.add(np.asarray(m.vertices), "VEC3", 5126, 34962))
        dropped = []
        if m.normals is not None:
            if m.normals_interp == "vertex":
                attrs.NORMAL = buf.add(np.asarray(m.normals), "VEC3", 5126, 34962)
            else:
                dropped.append(f"normals ({m.normals_interp})")
        if m.uvs is not None:
            if m.uvs_interp == "vertex":
                uv = np.asarray(m.uvs, dtype=np.float64).copy()
                uv[:, 1] = 1.0 - uv[:, 1]
                attrs.TEXCOORD_0 = buf.add(uv, "VEC2", 5126, 34962)
            else:
                dropped.append(f"UVs ({m.uvs_interp})")
        if dropped:
            self.summary.warnings.append(
                f"{where}: mesh {m.name!r}: {', '.join(dropped)} not written (glTF holds "
                "per-vertex attributes only)"
            )
        return g.Primitive(attributes=attrs, indices=buf.add(tri, "SCALAR", 5125, 34963), mode=4)
