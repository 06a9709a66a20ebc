"""glb, gltf, obj, ply, stl and off meshes through trimesh (imported only when used).

Kept: vertex normals, UVs and materials (trimesh's ``TextureVisuals``), vertex or face
colours (``ColorVisuals``), several meshes per file (glTF nodes, OBJ objects and groups).
glb, gltf and obj write several meshes; ply, stl and off hold one, so the meshes are
merged. Polygons are fan-triangulated (trimesh's mesh is made of triangles).
"""

from __future__ import annotations

import contextlib
import json
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from ..io import atomic
from .model import Asset, Mesh, _float, _is_identity, _weld_corners, fan_triangulate, merge_meshes

__all__ = [
    "read_trimesh",
    "write_glb",
    "write_gltf",
    "write_obj",
    "write_off",
    "write_ply",
    "write_stl",
]

Array = NDArray[np.float64]


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Silence numpy's RuntimeWarnings raised inside trimesh (colour averaging over empty
    slices and the like): they are not the user's business."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with np.errstate(all="ignore"):
            yield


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


def read_trimesh(path: Path, fmt: str) -> Asset:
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


def write_glb(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    from trimesh.exchange.gltf import export_glb

    scene, normals = _trimesh_scene(asset)
    data = export_glb(scene, include_normals=normals)
    atomic.write_bytes(path, data, opts)


def write_gltf(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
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


def write_obj(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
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

    with quiet():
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


def write_ply(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    from trimesh.exchange.ply import export_ply

    mesh = _single(asset, path)
    normals = all(m.normals is not None for m in asset.meshes)
    data = export_ply(mesh, encoding="binary", vertex_normal=normals)
    atomic.write_bytes(path, data, opts)


def write_stl(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    from trimesh.exchange.stl import export_stl

    atomic.write_bytes(path, export_stl(_single(asset, path)), opts)


def write_off(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
    from trimesh.exchange.off import export_off

    data = export_off(_single(asset, path), digits=17).encode()
    atomic.write_bytes(path, data, opts)
