"""The in-memory mesh model: :class:`Mesh` (one polygon mesh as arrays) and :class:`Asset`
(the meshes of one file), and array helpers on them.

Conventions: column vectors (``v' = M·v``). Faces are polygons as in USD: ``face_counts``
(F,) and ``face_indices`` (sum of counts,), counter-clockwise seen from outside
(right-handed); triangles are the case ``face_counts == 3``. Per-element data carries its
USD interpolation: ``vertex`` (one per vertex), ``faceVarying`` (one per face corner, in
``face_indices`` order), ``uniform`` (one per face) or ``constant`` (one).
An Asset's meshes are in the file's root space (any transforms inside the file, glTF nodes
or USD xformOps, already baked in), plus the up axis and units when the format says them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError

__all__ = ["INTERPOLATIONS", "Asset", "Mesh", "fan_triangulate", "merge_meshes"]

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: USD's interpolation names for per-element data of a mesh.
INTERPOLATIONS = ("vertex", "faceVarying", "uniform", "constant")


@dataclass
class Mesh:
    """One polygon mesh (see the module docstring for conventions).

    ``normals`` (K, 3), ``uvs`` (K, 2) and ``colors`` (K, 4) RGBA in [0, 1] are optional;
    K follows each one's interpolation. ``groups`` maps a face-group name to face indices.
    ``material`` is an opaque trimesh material carried between trimesh formats.
    ``extras`` carries format details through a round trip (``subdivisionScheme``, the
    GeomSubset family of each group).
    """

    name: str
    vertices: Array
    face_counts: IntArray
    face_indices: IntArray
    normals: Array | None = None
    normals_interp: str = "vertex"
    uvs: Array | None = None
    uvs_interp: str = "vertex"
    colors: Array | None = None
    colors_interp: str = "vertex"
    groups: dict[str, IntArray] = field(default_factory=dict)
    material: Any = None
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.face_counts.shape[0])

    @property
    def bounds(self) -> Array | None:
        """(2, 3): the axis-aligned box [min, max] of the vertices; None without vertices."""
        if self.n_vertices == 0:
            return None
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    @property
    def is_triangles(self) -> bool:
        return bool(np.all(self.face_counts == 3))

    def triangles(self) -> IntArray:
        """(T, 3) vertex indices of the fan triangulation (the faces themselves if they are
        all triangles)."""
        if self.is_triangles:
            return self.face_indices.reshape(-1, 3)
        corners, _ = fan_triangulate(self.face_counts)
        return self.face_indices[corners]

    def replace(self, **changes: Any) -> Mesh:
        """A shallow copy with some fields replaced (arrays are shared, not copied)."""
        return dataclasses.replace(self, **changes)

    def check(self, where: str | None = None, prim: str | None = None) -> Mesh:
        """Validate shapes and indices; raise XformtreeError naming ``where``/``prim``."""

        def fail(msg: str) -> XformtreeError:
            return XformtreeError(msg, file=where, prim=prim)

        v = self.vertices
        if v.ndim != 2 or v.shape[1] != 3:
            raise fail(f"expected vertices of shape (V, 3), got {v.shape}")
        if not np.isfinite(v).all():
            raise fail("vertex positions are not finite")
        if self.face_counts.ndim != 1 or self.face_indices.ndim != 1:
            raise fail("face counts and indices must be flat integer arrays")
        if (self.face_counts < 0).any():
            raise fail("a face has a negative vertex count")
        total = int(self.face_counts.sum())
        if total != self.face_indices.shape[0]:
            raise fail(
                f"face vertex counts add up to {total} but there are "
                f"{self.face_indices.shape[0]} face vertex indices"
            )
        if total and (self.face_indices.min() < 0 or self.face_indices.max() >= v.shape[0]):
            raise fail(f"a face vertex index is outside 0..{v.shape[0] - 1}")
        for attr, width in (("normals", 3), ("uvs", 2), ("colors", 4)):
            data = getattr(self, attr)
            if data is None:
                continue
            interp = getattr(self, f"{attr}_interp")
            if interp not in INTERPOLATIONS:
                raise fail(f"unknown {attr} interpolation {interp!r}")
            want = self.element_count(interp)
            if data.ndim != 2 or data.shape != (want, width):
                raise fail(
                    f"expected {attr} of shape ({want}, {width}) for {interp} interpolation, "
                    f"got {data.shape}"
                )
        for gname, idx in self.groups.items():
            if idx.size and (idx.min() < 0 or idx.max() >= self.n_faces):
                raise fail(f"face group {gname!r} names a face outside 0..{self.n_faces - 1}")
        return self

    def element_count(self, interp: str) -> int:
        """How many values an attribute with this interpolation has."""
        return {
            "vertex": self.n_vertices,
            "faceVarying": int(self.face_indices.shape[0]),
            "uniform": self.n_faces,
            "constant": 1,
        }[interp]

    def corner_values(self, attr: str) -> Array | None:
        """An attribute as one value per face corner (faceVarying), whatever its
        interpolation."""
        data = getattr(self, attr)
        if data is None:
            return None
        interp = getattr(self, f"{attr}_interp")
        if interp == "vertex":
            return data[self.face_indices]
        if interp == "uniform":
            return np.repeat(data, self.face_counts, axis=0)
        if interp == "constant":
            return np.broadcast_to(data, (self.face_indices.shape[0], data.shape[1])).copy()
        return data


@dataclass
class Asset:
    """The meshes of one file, in the file's root space.

    ``up_axis`` ("Y" or "Z") and ``meters_per_unit`` are None where the format does not say.
    """

    meshes: list[Mesh]
    up_axis: str | None = None
    meters_per_unit: float | None = None
    source: str | None = None

    @property
    def n_vertices(self) -> int:
        return sum(m.n_vertices for m in self.meshes)

    @property
    def n_faces(self) -> int:
        return sum(m.n_faces for m in self.meshes)

    @property
    def bounds(self) -> Array | None:
        """(2, 3) [min, max] over every mesh; None when there is no vertex."""
        boxes = [b for b in (m.bounds for m in self.meshes) if b is not None]
        if not boxes:
            return None
        stacked = np.stack(boxes)
        return np.stack([stacked[:, 0].min(axis=0), stacked[:, 1].max(axis=0)])


# --------------------------------------------------------------------------------------------


def fan_triangulate(face_counts: IntArray) -> tuple[IntArray, IntArray]:
    """Fan triangulation of polygons with these vertex counts.

    Returns ``corners`` (T, 3): positions in the face-corner list (``face_indices`` order)
    of each triangle ``(c0, c_k, c_k+1)``, and ``face_of`` (T,): the polygon of each
    triangle. Faces with fewer than 3 corners give no triangle. Winding is kept.
    """
    counts = np.asarray(face_counts, dtype=np.int64)
    offsets = np.cumsum(counts) - counts
    n_tri = np.maximum(counts - 2, 0)
    face_of = np.repeat(np.arange(counts.shape[0], dtype=np.int64), n_tri)
    first_tri = np.cumsum(n_tri) - n_tri
    k = np.arange(face_of.shape[0], dtype=np.int64) - first_tri[face_of]
    base = offsets[face_of]
    corners = np.stack([base, base + k + 1, base + k + 2], axis=1)
    return corners, face_of


def _weld_corners(mesh: Mesh) -> Mesh:
    """A mesh whose attributes are all per vertex: every distinct corner (position and
    attribute values) becomes a vertex, in order of first use. Used before writing to
    formats that store only per-vertex data. Uniform colours are kept as they are."""
    attrs = [
        a
        for a in ("normals", "uvs", "colors")
        if getattr(mesh, a) is not None
        and getattr(mesh, f"{a}_interp") != "vertex"
        and not (a == "colors" and mesh.colors_interp == "uniform")
    ]
    if not attrs:
        return mesh
    keep = [
        a
        for a in ("normals", "uvs", "colors")
        if getattr(mesh, a) is not None
        and a not in attrs
        and getattr(mesh, f"{a}_interp") == "vertex"
    ]
    cols = [mesh.vertices[mesh.face_indices]]
    cols += [mesh.corner_values(a) for a in attrs]  # type: ignore[misc]
    cols += [getattr(mesh, a)[mesh.face_indices] for a in keep]
    key = np.concatenate([np.asarray(c, dtype=np.float64) for c in cols], axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.shape[0])
    rows = first[order]
    changes: dict[str, Any] = {
        "vertices": key[rows, :3],
        "face_indices": rank[inverse.reshape(-1)].astype(np.int64),
    }
    col = 3
    for a in attrs + keep:
        width = getattr(mesh, a).shape[1]
        changes[a] = key[rows, col : col + width]
        changes[f"{a}_interp"] = "vertex"
        col += width
    return mesh.replace(**changes)


def merge_meshes(meshes: Sequence[Mesh], name: str) -> Mesh:
    """One mesh holding all of ``meshes`` (vertex indices offset, faces concatenated).

    An attribute survives only if every mesh has it; mixed interpolations are promoted to
    faceVarying. Face groups keep their names (the same name in two meshes is one group).
    The material is kept if all meshes share one.
    """
    if len(meshes) == 1:
        return meshes[0].replace(name=name)
    v_off = np.cumsum([0] + [m.n_vertices for m in meshes])
    f_off = np.cumsum([0] + [m.n_faces for m in meshes])
    changes: dict[str, Any] = {
        "vertices": np.concatenate([m.vertices for m in meshes]),
        "face_counts": np.concatenate([m.face_counts for m in meshes]),
        "face_indices": np.concatenate(
            [m.face_indices + v_off[i] for i, m in enumerate(meshes)]
        ).astype(np.int64),
    }
    for a in ("normals", "uvs", "colors"):
        if any(getattr(m, a) is None for m in meshes):
            changes[a] = None
            continue
        interps = {getattr(m, f"{a}_interp") for m in meshes}
        if len(interps) == 1 and interps != {"constant"}:
            changes[a] = np.concatenate([getattr(m, a) for m in meshes])
            changes[f"{a}_interp"] = interps.pop()
        else:
            changes[a] = np.concatenate([m.corner_values(a) for m in meshes])  # type: ignore[misc]
            changes[f"{a}_interp"] = "faceVarying"
    groups: dict[str, list[IntArray]] = {}
    for i, m in enumerate(meshes):
        for g, idx in m.groups.items():
            groups.setdefault(g, []).append(idx + f_off[i])
    materials = {id(m.material) for m in meshes}
    return Mesh(
        name=name,
        groups={g: np.concatenate(parts) for g, parts in groups.items()},
        material=meshes[0].material if len(materials) == 1 else None,
        **changes,
    )


def _float(a: Any, width: int) -> Array:
    arr = np.asarray(a, dtype=np.float64)
    return arr.reshape(-1, width)


def _ints(a: Any) -> IntArray:
    return np.asarray(a, dtype=np.int64).reshape(-1)


def _is_identity(m: Array) -> bool:
    return bool(np.array_equal(m, np.eye(4)))
