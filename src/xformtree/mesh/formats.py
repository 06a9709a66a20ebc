"""Mesh files: the format registry (:data:`FORMATS`, one reader and one writer per format).

- ``glb gltf obj ply stl off`` through trimesh (:mod:`xformtree.mesh.trimesh_io`, imported
  only when used). Textures need Pillow, which trimesh uses to load images; without it the
  material's factors survive and the images do not.
- ``usda usdc usd`` (read and write) and ``usdz`` (read) through pxr
  (:mod:`xformtree.mesh.usd_mesh`): every UsdGeom.Mesh of the stage, in world space at the
  default time (the USD scene reader's world matrices).
- The model (:class:`Mesh`, :class:`Asset`) is :mod:`xformtree.mesh.model`, re-exported here.

Errors: an unknown format, a missing, unreadable or corrupt file, or a file with no mesh is
an :class:`~xformtree.errors.XformtreeError` naming the file (and the prim for USD).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import XformtreeError
from ..io import atomic
from .model import INTERPOLATIONS, Asset, Mesh, fan_triangulate, merge_meshes
from .trimesh_io import quiet as _quiet
from .trimesh_io import read_trimesh
from .trimesh_io import write_glb as _write_glb
from .trimesh_io import write_gltf as _write_gltf
from .trimesh_io import write_obj as _write_obj
from .trimesh_io import write_off as _write_off
from .trimesh_io import write_ply as _write_ply
from .trimesh_io import write_stl as _write_stl
from .usd_mesh import usd_mesh_from_prim
from .usd_mesh import write_usd as _write_usd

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


def _read_usd(path: Path) -> Asset:
    from ..io.usd.mesh_file import read_usd_meshes  # the stage through the scene reader

    return read_usd_meshes(path)


def _trimesh_reader(fmt: str) -> Callable[[Path], Asset]:
    def read(path: Path) -> Asset:
        return read_trimesh(path, fmt)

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
