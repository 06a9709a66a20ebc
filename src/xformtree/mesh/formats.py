"""Mesh files: one polygon-mesh model, read and written through trimesh and pxr.

The model
- :class:`Mesh`: one polygon mesh as arrays, in the column-vector convention of the rest of
  the library (``v' = M·v``). Faces are polygons as in USD: ``face_counts`` (F,) and
  ``face_indices`` (sum of counts,), counter-clockwise seen from outside (right-handed);
  triangles are the case ``face_counts == 3``. Per-element data carries its USD
  interpolation: ``vertex`` (one per vertex), ``faceVarying`` (one per face corner, in
  ``face_indices`` order), ``uniform`` (one per face) or ``constant`` (one).
- :class:`Asset`: the meshes of one file in the file's root space (any transforms inside
  the file, glTF nodes or USD xformOps, are already baked in), plus the up axis and units
  when the format says them (USD metadata; glTF is Y-up metres by definition).

Formats (the registry :data:`FORMATS`, one reader and one writer per format)
- ``glb gltf obj ply stl off`` through trimesh (imported only when used). Kept: vertex
  normals, UVs and materials (trimesh's ``TextureVisuals``), vertex or face colours
  (``ColorVisuals``), several meshes per file (glTF nodes, OBJ objects and groups). A file
  with several meshes is written as several meshes by glb, gltf and obj; ply, stl and off
  hold one mesh, so the meshes are merged. Textures need Pillow, which trimesh uses to
  load images; without it the material's factors survive and the images do not.
- ``usda usdc usd`` (read and write) and ``usdz`` (read) through pxr: every UsdGeom.Mesh
  (instance proxies included, abstract classes not) at the default time, baked with
  UsdGeom.XformCache's world matrix; points, polygons, ``normals`` / ``primvars:normals``,
  ``primvars:st`` UVs, ``primvars:displayColor`` (+ ``displayOpacity``), face GeomSubsets
  (the face groups), ``subdivisionScheme``; ``leftHanded`` meshes are flipped to
  right-handed on read. Written meshes keep their prim paths (Xform prims above them).
- Polygons are kept by USD and fan-triangulated where the writer needs triangles (every
  trimesh format: trimesh's mesh is made of triangles).

Errors: an unknown format, a missing, unreadable or corrupt file, or a file with no mesh is
an :class:`~xformtree.errors.XformtreeError` naming the file (and the prim for USD).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import re
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError, XformtreeWarning
from ..io import atomic

__all__ = [
    "FORMATS",
    "INTERPOLATIONS",
    "Asset",
    "Format",
    "Mesh",
    "fan_triangulate",
    "usd_mesh_from_prim",
    "format_of",
    "merge_meshes",
    "read_mesh_file",
    "readable_extensions",
    "write_mesh_file",
]

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: USD's interpolation names for per-element data of a mesh.
INTERPOLATIONS = ("vertex", "faceVarying", "uniform", "constant")


# --------------------------------------------------------------------------------------------
# the model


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
# array helpers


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


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence numpy's RuntimeWarnings raised inside trimesh (colour averaging over empty
    slices and the like): they are not the user's business."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with np.errstate(all="ignore"):
            yield


# --------------------------------------------------------------------------------------------
# registry


@dataclass(frozen=True)
class Format:
    """One file format: its extensions, reader and writer (None: not supported)."""

    name: str
    extensions: tuple[str, ...]
    read: Callable[[Path], Asset] | None
    write: Callable[[Asset, Path, atomic.WriteOptions], None] | None
    multi: bool  # keeps several meshes in one file
    polygons: bool  # keeps polygons (else triangles)
    description: str


def format_of(path: str | os.PathLike[str], override: str | None = None) -> Format:
    """The format named ``override``, or the one of ``path``'s extension."""
    if override is not None:
        key = override.lower().lstrip(".")
        if key not in FORMATS:
            raise XformtreeError(
                f"unknown mesh format {override!r}: expected one of {', '.join(FORMATS)}",
                file=str(path),
            )
        return FORMATS[key]
    ext = Path(path).suffix.lower().lstrip(".")
    if ext not in FORMATS:
        raise XformtreeError(
            f"unknown mesh format {('.' + ext) if ext else '(no extension)'}: expected one of "
            f"{', '.join('.' + e for e in FORMATS)}",
            file=str(path),
        )
    return FORMATS[ext]


def readable_extensions() -> tuple[str, ...]:
    """Extensions (without the dot) of the formats that can be read."""
    return tuple(name for name, f in FORMATS.items() if f.read is not None)


def read_mesh_file(path: str | os.PathLike[str], fmt: str | None = None) -> Asset:
    """Read every mesh of a file (format from the extension unless ``fmt``)."""
    p = Path(path)
    f = format_of(p, fmt)
    if f.read is None:
        raise XformtreeError(f"reading {f.name} files is not supported", file=str(p))
    if not p.exists():
        raise XformtreeError("no such file", file=str(p))
    if p.is_dir():
        raise XformtreeError("is a folder, not a mesh file", file=str(p))
    with _quiet():
        asset = f.read(p)
    if not asset.meshes:
        raise XformtreeError(f"no mesh found in this {f.name} file", file=str(p))
    asset.source = str(p)
    return asset


def write_mesh_file(
    asset: Asset,
    path: str | os.PathLike[str],
    fmt: str | None = None,
    *,
    overwrite: bool = True,
    opts: atomic.WriteOptions | None = None,
) -> None:
    """Write ``asset`` atomically (temporary file beside ``path``, fsync, rename).

    ``overwrite=False`` refuses an existing ``path`` (XformtreeError); ``opts`` (which then
    decides overwriting too) can skip the fsync (see :class:`~xformtree.io.atomic.WriteOptions`).
    """
    if opts is None:
        opts = atomic.WriteOptions(opts)
    p = Path(path)
    f = format_of(p, fmt)
    if f.write is None:
        raise XformtreeError(
            f"writing {f.name} files is not supported: choose another format", file=str(p)
        )
    if not asset.meshes:
        raise XformtreeError("nothing to write: no mesh", file=str(p))
    with _quiet():
        f.write(asset, p, opts)


# --------------------------------------------------------------------------------------------
# trimesh formats


def _read_error(path: Path, fmt: str, e: BaseException) -> XformtreeError:
    text = str(e).strip().splitlines()
    detail = f"{type(e).__name__}: {text[-1]}" if text else type(e).__name__
    return XformtreeError(f"cannot read this {fmt} file ({detail})", file=str(path))


def _cached_normals(geom: Any) -> Array | None:
    """Vertex normals trimesh loaded from the file (not ones it would compute)."""
    cache = getattr(getattr(geom, "_cache", None), "cache", None)
    if isinstance(cache, dict) and "vertex_normals" in cache:
        n = np.asarray(cache["vertex_normals"], dtype=np.float64)
        if n.shape == (len(geom.vertices), 3):
            return n
    return None


def _mesh_from_trimesh(geom: Any, name: str) -> Mesh:
    from trimesh.visual import ColorVisuals, TextureVisuals

    vertices = np.array(geom.vertices, dtype=np.float64)
    faces = np.asarray(geom.faces, dtype=np.int64).reshape(-1, 3)
    mesh = Mesh(
        name=name,
        vertices=vertices,
        face_counts=np.full(faces.shape[0], 3, dtype=np.int64),
        face_indices=faces.reshape(-1).copy(),
        normals=_cached_normals(geom),
    )
    visual = geom.visual
    if isinstance(visual, TextureVisuals):
        if visual.uv is not None and len(visual.uv) == len(vertices):
            mesh.uvs = _float(visual.uv, 2)
        mesh.material = visual.material
    elif isinstance(visual, ColorVisuals):
        kind = visual.kind
        if kind == "vertex":
            mesh.colors = np.asarray(visual.vertex_colors, dtype=np.float64) / 255.0
        elif kind == "face":
            mesh.colors = np.asarray(visual.face_colors, dtype=np.float64) / 255.0
            mesh.colors_interp = "uniform"
    return mesh


def _read_trimesh(path: Path, fmt: str) -> Asset:
    import trimesh

    kwargs: dict[str, Any] = {}
    if fmt == "gltf":  # trimesh reports bad JSON as a missing file; say what it is
        try:
            json.loads(path.read_bytes())
        except ValueError as e:
            raise XformtreeError(
                f"cannot read this gltf file (not JSON: {e})", file=str(path)
            ) from None
    if fmt == "obj":
        # OBJ objects (o) and groups (g) become separate meshes. (trimesh's maintain_order
        # loses the second object's normals and UVs, so vertices are in trimesh's order.)
        kwargs = {"split_objects": True, "split_groups": True}
    try:
        scene = trimesh.load(str(path), file_type=fmt, force="scene", process=False, **kwargs)
    except Exception as e:  # a third-party parser: any failure means an unreadable file
        raise _read_error(path, fmt, e) from None
    meshes: list[Mesh] = []
    graph = scene.graph
    node_names = graph.geometry_nodes
    for geom_name, geom in scene.geometry.items():
        if not isinstance(geom, trimesh.Trimesh):
            continue  # point clouds and paths are not meshes
        for node in sorted(node_names.get(geom_name, [])):
            transform, _ = graph[node]
            mesh = _mesh_from_trimesh(geom, str(node))
            transform = np.asarray(transform, dtype=np.float64)
            if not _is_identity(transform):
                from .bake import bake

                mesh = bake(mesh, transform)
            meshes.append(mesh.check(str(path)))
    up, mpu = ("Y", 1.0) if fmt in ("glb", "gltf") else (None, None)
    return Asset(meshes, up_axis=up, meters_per_unit=mpu)


def _unique_names(names: Iterable[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        base = n or "mesh"
        name = base
        while name in seen:
            seen[base] += 1
            name = f"{base}_{seen[base]}"
        seen.setdefault(name, 0)
        out.append(name)
    return out


def _to_trimesh(mesh: Mesh) -> Any:
    import trimesh
    from trimesh.visual import ColorVisuals, TextureVisuals

    m = _weld_corners(mesh)
    if m.is_triangles:
        faces = m.face_indices.reshape(-1, 3)
        face_of = np.arange(m.n_faces)
    else:
        corners, face_of = fan_triangulate(m.face_counts)
        faces = m.face_indices[corners] if corners.size else np.zeros((0, 3), np.int64)
    visual: Any = None
    if m.uvs is not None or m.material is not None:
        material = m.material
        if material is None:  # trimesh's default SimpleMaterial needs Pillow to be hashed
            from trimesh.visual.material import PBRMaterial

            material = PBRMaterial(name="default")
        visual = TextureVisuals(uv=m.uvs, material=material)
    elif m.colors is not None:
        rgba = np.clip(np.round(m.colors * 255.0), 0, 255).astype(np.uint8)
        if m.colors_interp == "uniform":
            visual = ColorVisuals(face_colors=rgba[face_of])
        elif m.colors_interp == "constant":
            visual = ColorVisuals(vertex_colors=np.repeat(rgba, m.n_vertices, axis=0))
        else:
            visual = ColorVisuals(vertex_colors=rgba)
    return trimesh.Trimesh(
        vertices=m.vertices,
        faces=faces,
        vertex_normals=m.normals,
        visual=visual,
        process=False,
        validate=False,
    )


def _trimesh_scene(asset: Asset) -> tuple[Any, bool]:
    import trimesh

    scene = trimesh.Scene()
    names = _unique_names(m.name.strip("/") for m in asset.meshes)
    for mesh, name in zip(asset.meshes, names, strict=True):
        scene.add_geometry(_to_trimesh(mesh), node_name=name, geom_name=name)
    return scene, any(m.normals is not None for m in asset.meshes)


def _write_glb(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    from trimesh.exchange.gltf import export_glb

    scene, normals = _trimesh_scene(asset)
    data = export_glb(scene, include_normals=normals)
    atomic.write_bytes(path, data, opts)


def _write_gltf(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    """A .gltf and one ``<stem>.<content hash>.bin`` beside it (trimesh's generic buffer and
    image names would collide between outputs sharing a folder; a content name lets the pair
    be replaced as a unit, see :func:`xformtree.io.atomic.write_files`)."""
    from trimesh.exchange.gltf import export_gltf

    scene, normals = _trimesh_scene(asset)
    files = export_gltf(scene, include_normals=normals, merge_buffers=True)
    doc = json.loads(files.pop("model.gltf"))
    renames: dict[str, str] = {}
    for old in sorted(files):
        if old == "gltf_buffer.bin":
            new = atomic.content_name(path.stem, bytes(files[old]), ".bin")
        else:
            new = f"{path.stem}_{old}"
        renames[old] = new
    for key in ("buffers", "images"):
        for item in doc.get(key, []):
            if item.get("uri") in renames:
                item["uri"] = renames[item["uri"]]
    out = {renames[k]: bytes(v) for k, v in files.items()}
    out[path.name] = json.dumps(doc, separators=(",", ":")).encode()
    atomic.write_files(path, out, opts, stale=atomic.content_pattern(path.stem, ".bin"))


def _write_obj(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    import trimesh
    from trimesh.exchange.obj import export_obj

    names = _unique_names(m.name.strip("/") for m in asset.meshes)
    parts = []
    for mesh, name in zip(asset.meshes, names, strict=True):
        tm = _to_trimesh(mesh)
        tm.metadata["name"] = name  # written as `o name`
        parts.append(tm)

    class _Parts(trimesh.Scene):
        """trimesh's OBJ writer dumps a scene through copies that drop the normals; this
        scene hands it the meshes themselves (all at identity)."""

        def dump(self, *args: Any, **kwargs: Any) -> list[Any]:
            return parts

    with _quiet():
        text, extra = export_obj(
            _Parts(),
            include_normals=any(m.normals is not None for m in asset.meshes),
            include_color=True,
            include_texture=True,
            return_texture=True,
            mtl_name=f"{path.stem}.mtl",
            header=None,
        )
    files = {k: bytes(v) if not isinstance(v, str) else v.encode() for k, v in extra.items()}
    files[path.name] = text.encode()
    atomic.write_files(path, files, opts)


def _single(asset: Asset, path: Path) -> Any:
    return _to_trimesh(merge_meshes(asset.meshes, path.stem))


def _write_ply(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    from trimesh.exchange.ply import export_ply

    mesh = _single(asset, path)
    normals = all(m.normals is not None for m in asset.meshes)
    data = export_ply(mesh, encoding="binary", vertex_normal=normals)
    atomic.write_bytes(path, data, opts)


def _write_stl(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    from trimesh.exchange.stl import export_stl

    atomic.write_bytes(path, export_stl(_single(asset, path)), opts)


def _write_off(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    from trimesh.exchange.off import export_off

    data = export_off(_single(asset, path), digits=17).encode()
    atomic.write_bytes(path, data, opts)


# --------------------------------------------------------------------------------------------
# USD


_PRIM_NAME_BAD = re.compile(r"[^A-Za-z0-9_]")


def _prim_name(name: str) -> str:
    out = _PRIM_NAME_BAD.sub("_", name) or "mesh"
    return f"_{out}" if out[0].isdigit() else out


def _usd_error(path: Path, e: BaseException, what: str = "read") -> XformtreeError:
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    # Tf errors read "Error in 'F' at line N in file X : 'the message'": keep the message,
    # without pxr's internal namespace.
    msgs = [
        m.group(1).rstrip("'")
        for m in (re.search(r" in file \S+ : '(.*)", ln) for ln in lines)
        if m
    ]
    msgs = [re.sub(r"pxrInternal_\w+?__pxrReserved__::", "", m) for m in msgs]
    detail = "; ".join(msgs or lines[-1:]) or type(e).__name__
    return XformtreeError(f"cannot {what} this USD file ({detail})", file=str(path))


def _primvar(api: Any, name: str) -> tuple[Array | None, str]:
    pv = api.GetPrimvar(name)
    if not pv or not pv.HasAuthoredValue():
        return None, "vertex"
    value = pv.ComputeFlattened()
    if value is None:
        return None, "vertex"
    interp = str(pv.GetInterpolation())
    return np.asarray(value, dtype=np.float64), ("vertex" if interp == "varying" else interp)


def _read_usd(path: Path) -> Asset:
    from pxr import Tf, Usd, UsdGeom

    try:
        stage = Usd.Stage.Open(str(path), Usd.Stage.LoadAll)
    except Tf.ErrorException as e:
        raise _usd_error(path, e) from None
    if stage is None:
        raise XformtreeError("cannot read this USD file", file=str(path))
    time = Usd.TimeCode.Default()
    cache = UsdGeom.XformCache(time)
    meshes: list[Mesh] = []
    for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        if not prim.IsA(UsdGeom.Mesh):
            continue
        mesh = usd_mesh_from_prim(UsdGeom.Mesh(prim), path)
        if mesh is None:
            continue
        world = np.array(cache.GetLocalToWorldTransform(prim), dtype=np.float64).T
        if not _is_identity(world):
            from .bake import bake

            try:
                mesh = bake(mesh, world)
            except XformtreeError as e:
                raise XformtreeError(e.message, file=str(path), prim=mesh.name) from None
        meshes.append(mesh)
    up = str(UsdGeom.GetStageUpAxis(stage)) if stage.HasAuthoredMetadata("upAxis") else None
    mpu = (
        float(UsdGeom.GetStageMetersPerUnit(stage))
        if stage.HasAuthoredMetadata("metersPerUnit")
        else None
    )
    return Asset(meshes, up_axis=up, meters_per_unit=mpu)


def _attr_value(attr: Any) -> Any:
    """The default-time value; for an attribute with only time samples, its first one."""
    from pxr import Usd

    value = attr.Get(Usd.TimeCode.Default())
    if value is None and attr.GetNumTimeSamples():
        value = attr.Get(Usd.TimeCode.EarliestTime())
    return value


def usd_mesh_from_prim(geom: Any, path: Path) -> Mesh | None:
    """One UsdGeom.Mesh prim as a Mesh in the prim's own space (``path``: its file, for
    messages); None for a mesh without points."""
    from pxr import UsdGeom

    prim_path = str(geom.GetPath())
    points = _attr_value(geom.GetPointsAttr())
    if points is None or len(points) == 0:
        return None
    counts = _attr_value(geom.GetFaceVertexCountsAttr())
    indices = _attr_value(geom.GetFaceVertexIndicesAttr())
    mesh = Mesh(
        name=prim_path,
        vertices=_float(points, 3),
        face_counts=_ints(counts if counts is not None else []),
        face_indices=_ints(indices if indices is not None else []),
    )
    api = UsdGeom.PrimvarsAPI(geom.GetPrim())
    normals, interp = _primvar(api, "normals")
    if normals is None:
        attr = geom.GetNormalsAttr()
        value = _attr_value(attr) if attr.HasAuthoredValue() else None
        if value is not None and len(value):
            normals = _float(value, 3)
            interp = str(geom.GetNormalsInterpolation())
            interp = "vertex" if interp == "varying" else interp
    if normals is not None:
        mesh.normals, mesh.normals_interp = normals.reshape(-1, 3), interp
    uvs, interp = _primvar(api, "st")
    if uvs is not None:
        mesh.uvs, mesh.uvs_interp = uvs.reshape(-1, 2), interp
    colors, interp = _primvar(api, "displayColor")
    if colors is not None:
        rgb = colors.reshape(-1, 3)
        opacity, o_interp = _primvar(api, "displayOpacity")
        alpha = np.ones((rgb.shape[0], 1))
        if opacity is not None and o_interp == interp and opacity.size == rgb.shape[0]:
            alpha = opacity.reshape(-1, 1)
        mesh.colors, mesh.colors_interp = np.concatenate([rgb, alpha], axis=1), interp
    scheme = geom.GetSubdivisionSchemeAttr().Get()
    mesh.extras["subdivisionScheme"] = str(scheme) if scheme else "catmullClark"
    families: dict[str, str] = {}
    for subset in UsdGeom.Subset.GetAllGeomSubsets(geom):
        if str(subset.GetElementTypeAttr().Get()) != "face":
            continue
        name = subset.GetPrim().GetName()
        mesh.groups[name] = _ints(subset.GetIndicesAttr().Get() or [])
        families[name] = str(subset.GetFamilyNameAttr().Get() or "")
    if families:
        mesh.extras["group_families"] = families
    _drop_bad_primvars(mesh, path)
    mesh.check(str(path), prim_path)
    if str(geom.GetOrientationAttr().Get()) == "leftHanded":
        from .bake import reverse_winding

        mesh = reverse_winding(mesh)
    return mesh


def _drop_bad_primvars(mesh: Mesh, path: Path) -> None:
    """USD ignores a primvar whose size does not fit its interpolation; so do we, with a
    warning."""
    for attr, width in (("normals", 3), ("uvs", 2), ("colors", 4)):
        data = getattr(mesh, attr)
        if data is None:
            continue
        interp = getattr(mesh, f"{attr}_interp")
        if interp not in INTERPOLATIONS or data.shape != (mesh.element_count(interp), width):
            warnings.warn(
                f"{path}: {mesh.name}: {attr} has {data.shape[0]} values, which does not fit "
                f"{interp} interpolation: ignored",
                XformtreeWarning,
                stacklevel=2,
            )
            setattr(mesh, attr, None)


def _usd_paths(meshes: Sequence[Mesh]) -> list[str]:
    """Prim paths for the meshes: their own paths when they are USD paths, else
    ``/root/<name>``; every element a valid prim name, all distinct."""
    out: list[str] = []
    taken: set[str] = set()
    for m in meshes:
        parts = [p for p in m.name.split("/") if p] if m.name.startswith("/") else []
        parts = [_prim_name(p) for p in parts] or ["root", _prim_name(m.name.strip("/"))]
        candidate = "/" + "/".join(parts)
        i = 0
        while candidate in taken:
            i += 1
            candidate = "/" + "/".join(parts[:-1] + [f"{parts[-1]}_{i}"])
        taken.add(candidate)
        out.append(candidate)
    return out


def _write_usd(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    from pxr import Sdf, Tf, Usd, UsdGeom, Vt

    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, asset.up_axis or "Y")
    if asset.meters_per_unit is not None:
        UsdGeom.SetStageMetersPerUnit(stage, float(asset.meters_per_unit))
    paths = _usd_paths(asset.meshes)
    for mesh, prim_path in zip(asset.meshes, paths, strict=True):
        sdf_path = Sdf.Path(prim_path)
        for anc in reversed(sdf_path.GetParentPath().GetPrefixes()):
            if not stage.GetPrimAtPath(anc):
                UsdGeom.Xform.Define(stage, anc)
        geom = UsdGeom.Mesh.Define(stage, sdf_path)
        geom.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(mesh.vertices.astype(np.float32)))
        geom.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(mesh.face_counts.astype(np.int32)))
        geom.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(mesh.face_indices.astype(np.int32)))
        geom.CreateSubdivisionSchemeAttr(mesh.extras.get("subdivisionScheme", "none"))
        bounds = mesh.bounds
        if bounds is not None:
            geom.CreateExtentAttr(Vt.Vec3fArray.FromNumpy(bounds.astype(np.float32)))
        api = UsdGeom.PrimvarsAPI(geom.GetPrim())
        if mesh.normals is not None:
            geom.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(mesh.normals.astype(np.float32)))
            geom.SetNormalsInterpolation(mesh.normals_interp)
        if mesh.uvs is not None:
            pv = api.CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, mesh.uvs_interp)
            pv.Set(Vt.Vec2fArray.FromNumpy(mesh.uvs.astype(np.float32)))
        if mesh.colors is not None:
            pv = api.CreatePrimvar(
                "displayColor", Sdf.ValueTypeNames.Color3fArray, mesh.colors_interp
            )
            pv.Set(Vt.Vec3fArray.FromNumpy(mesh.colors[:, :3].astype(np.float32)))
            if not np.all(mesh.colors[:, 3] == 1.0):
                pv = api.CreatePrimvar(
                    "displayOpacity", Sdf.ValueTypeNames.FloatArray, mesh.colors_interp
                )
                pv.Set(Vt.FloatArray.FromNumpy(mesh.colors[:, 3].astype(np.float32)))
        families = mesh.extras.get("group_families", {})
        for gname, idx in mesh.groups.items():
            UsdGeom.Subset.CreateGeomSubset(
                geom,
                _prim_name(gname),
                "face",
                Vt.IntArray.FromNumpy(idx.astype(np.int32)),
                families.get(gname, "faceGroup"),
            )
    roots = stage.GetPseudoRoot().GetChildren()
    if roots:
        stage.SetDefaultPrim(roots[0])
    try:
        with atomic.atomic_path(path, opts) as tmp:
            if not stage.GetRootLayer().Export(str(tmp)):
                raise XformtreeError("USD could not write this file", file=str(path))
    except Tf.ErrorException as e:
        raise _usd_error(path, e, "write") from None


# --------------------------------------------------------------------------------------------
# the registry


def _trimesh_reader(fmt: str) -> Callable[[Path], Asset]:
    def read(path: Path) -> Asset:
        return _read_trimesh(path, fmt)

    read.__name__ = f"read_{fmt}"
    return read


#: format name -> Format; the key is also the file extension.
FORMATS: dict[str, Format] = {
    "glb": Format("glb", (".glb",), _trimesh_reader("glb"), _write_glb, True, False, "binary glTF"),
    "gltf": Format(
        "gltf", (".gltf",), _trimesh_reader("gltf"), _write_gltf, True, False, "glTF + .bin"
    ),
    "obj": Format("obj", (".obj",), _trimesh_reader("obj"), _write_obj, True, False, "Wavefront"),
    "ply": Format("ply", (".ply",), _trimesh_reader("ply"), _write_ply, False, False, "PLY"),
    "stl": Format("stl", (".stl",), _trimesh_reader("stl"), _write_stl, False, False, "STL"),
    "off": Format("off", (".off",), _trimesh_reader("off"), _write_off, False, False, "OFF"),
    "usda": Format("usda", (".usda",), _read_usd, _write_usd, True, True, "USD text"),
    "usdc": Format("usdc", (".usdc",), _read_usd, _write_usd, True, True, "USD crate"),
    "usd": Format("usd", (".usd",), _read_usd, _write_usd, True, True, "USD"),
    "usdz": Format("usdz", (".usdz",), _read_usd, None, True, True, "USD package"),
}
