"""The mesh of a glTF node as a mesh source: every primitive as a
:class:`~xformtree.mesh.formats.Mesh`, in the node's local coordinates.

Primitives with ``mode`` 4 (triangles, the default), 5 (strip) and 6 (fan) become
triangle meshes; points and lines have no faces and are left out. POSITION (float or
quantized integers, KHR_mesh_quantization), NORMAL and TEXCOORD_0 are read; UVs are
flipped to the bottom-left origin the rest of the library uses (v' = 1 − v, as trimesh
does). Morph targets and skins are not applied: the mesh is the bind pose.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import XformtreeError
from .document import GltfDocument

if TYPE_CHECKING:
    from ...mesh.formats import Mesh

__all__ = ["GltfMeshSource"]


class GltfMeshSource:
    """``meshes[index]`` of ``document``, as used by node ``node`` (and, for an
    EXT_mesh_gpu_instancing instance, which one). ``label`` is "mesh 3 (body)"; ``file``
    the .gltf/.glb path."""

    def __init__(
        self, document: GltfDocument, index: int, node: int, instance: int | None = None
    ) -> None:
        self.document = document
        self.index = index
        self.node = node
        self.instance = instance
        mesh = document.item("meshes", index, f"nodes[{node}].mesh")
        self.name = mesh.get("name") if isinstance(mesh.get("name"), str) else None
        self.label = f"mesh {index}" + (f" ({self.name})" if self.name else "")
        self.file: str | None = document.file

    def __repr__(self) -> str:
        return f"<GltfMeshSource {self.label} of {self.file}>"

    def _primitives(self) -> list[dict[str, Any]]:
        mesh = self.document.item("meshes", self.index, f"nodes[{self.node}].mesh")
        prims = mesh.get("primitives", [])
        if not isinstance(prims, list) or not all(isinstance(p, dict) for p in prims):
            raise self.document.error(f"meshes[{self.index}].primitives", "expected objects")
        return prims

    def _buffers(self) -> set[int]:
        doc = self.document
        out: set[int] = set()
        accessors = doc.items("accessors")
        views = doc.items("bufferViews")
        for p in self._primitives():
            refs = list((p.get("attributes") or {}).values()) + [p.get("indices")]
            for a in refs:
                if isinstance(a, int) and 0 <= a < len(accessors):
                    v = accessors[a].get("bufferView") if isinstance(accessors[a], dict) else None
                    if isinstance(v, int) and 0 <= v < len(views) and isinstance(views[v], dict):
                        b = views[v].get("buffer")
                        if isinstance(b, int):
                            out.add(b)
        return out

    def exists(self) -> bool:
        """Whether every buffer the primitives read from can be read."""
        try:
            return all(self.document.buffer_exists(b) for b in self._buffers())
        except XformtreeError:
            return False

    def load(self, time: float | None = None) -> list[Mesh]:
        """Every triangle primitive as a Mesh (node-local coordinates). ``time`` is
        accepted for the mesh-source interface; glTF geometry is not time-sampled here."""
        from ...mesh.formats import Mesh

        doc = self.document
        out: list[Mesh] = []
        prims = self._primitives()
        base = self.name or f"mesh_{self.index}"
        for k, p in enumerate(prims):
            here = f"meshes[{self.index}].primitives[{k}]"
            if "KHR_draco_mesh_compression" in (p.get("extensions") or {}):
                raise doc.error(here, "Draco-compressed primitives are not read")
            mode = p.get("mode", 4)
            if mode not in (4, 5, 6):
                continue
            attrs = p.get("attributes")
            if not isinstance(attrs, dict) or "POSITION" not in attrs:
                raise doc.error(f"{here}.attributes", "expected a POSITION attribute")
            pos = doc.accessor(attrs["POSITION"], f"{here}.attributes.POSITION")
            if pos.shape[1] != 3:
                raise doc.error(f"{here}.attributes.POSITION", "expected VEC3 positions")
            if "indices" in p:
                idx = doc.accessor(p["indices"], f"{here}.indices")[:, 0].astype(np.int64)
                if len(idx) and (idx.min() < 0 or idx.max() >= len(pos)):
                    raise doc.error(f"{here}.indices", f"an index is not below {len(pos)}")
            else:
                idx = np.arange(len(pos), dtype=np.int64)
            tri = _triangles(idx, mode)
            normals = uvs = None
            if "NORMAL" in attrs:
                normals = doc.accessor(attrs["NORMAL"], f"{here}.attributes.NORMAL")
            if "TEXCOORD_0" in attrs:
                uvs = doc.accessor(attrs["TEXCOORD_0"], f"{here}.attributes.TEXCOORD_0").copy()
                uvs[:, 1] = 1.0 - uvs[:, 1]
            name = base if len(prims) == 1 else f"{base}_{k}"
            out.append(
                Mesh(
                    name=name,
                    vertices=np.ascontiguousarray(pos, dtype=np.float64),
                    face_counts=np.full(len(tri), 3, dtype=np.int64),
                    face_indices=tri.reshape(-1),
                    normals=normals if normals is not None and len(normals) == len(pos) else None,
                    uvs=uvs if uvs is not None and len(uvs) == len(pos) else None,
                )
            )
        return out


def _triangles(idx: np.ndarray, mode: int) -> np.ndarray:
    """(F, 3) triangles of an index list in glTF ``mode`` 4, 5 (strip) or 6 (fan)."""
    if mode == 4:
        n = len(idx) // 3
        return idx[: n * 3].reshape(n, 3)
    if len(idx) < 3:
        return np.zeros((0, 3), dtype=np.int64)
    k = np.arange(len(idx) - 2)
    if mode == 5:  # strip: every other triangle flips its winding back
        even = k % 2 == 0
        a = np.where(even, idx[k], idx[k + 1])
        b = np.where(even, idx[k + 1], idx[k])
        return np.stack([a, b, idx[k + 2]], axis=1)
    return np.stack([np.full(len(k), idx[0]), idx[k + 1], idx[k + 2]], axis=1)
