"""A URDF link's geometry as a mesh source, and ``package://`` resolution.

A mesh source has ``label``, ``file`` (None for primitives or several files), ``exists()``
and ``load(time=None) -> list[Mesh]``: the link's visual (or collision) elements as meshes
in the link frame, each element's ``origin`` (``T(xyz)·Rz·Ry·Rx``) and a mesh's ``scale``
applied. Primitives are made with trimesh's creation functions, centred on their origin
as URDF defines them: ``box`` of ``size``, ``cylinder`` of ``radius`` and ``length`` along
z, ``sphere`` of ``radius``. trimesh is imported only when meshes are loaded.

Mesh file names: ``package://PKG/REST`` is looked up as ``DIR/PKG/REST`` and, when DIR is
itself named PKG, ``DIR/REST``, for each package folder given, then in the URDF's folder
and its ancestors the same way; ``file://PATH`` is PATH; other names are relative to the
URDF's folder.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .kinematics import origin_matrix
from .parse import Geometry, Visual

if TYPE_CHECKING:
    from ...mesh.formats import Mesh

__all__ = ["LinkGeometry", "resolve_mesh_path"]

_ANCESTORS = 4  # how many folders above the URDF a package:// name is looked for


def _candidates(pkg: str, rest: str, folders: Sequence[Path]) -> list[Path]:
    out = []
    for d in folders:
        out.append(d / pkg / rest)
        if d.name == pkg:
            out.append(d / rest)
    return out


def resolve_mesh_path(filename: str, urdf_file: str, package_dirs: Sequence[str] = ()) -> str:
    """The path a URDF mesh ``filename`` names (the first candidate that exists, else the
    most likely one, so a missing file is reported by a path)."""
    base = Path(urdf_file).resolve().parent
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://") :].partition("/")
        ups = [base, *list(base.parents)[:_ANCESTORS]]
        found = _candidates(pkg, rest, [Path(d) for d in package_dirs] + ups)
        for c in found:
            if c.is_file():
                return str(c)
        return str(found[0])
    if filename.startswith("file://"):
        return filename[len("file://") :]
    return str(base / filename)


def _shape_label(g: Geometry) -> str:
    if g.kind == "box":
        assert g.size is not None
        return "box " + " x ".join(f"{v:g}" for v in g.size)
    if g.kind == "cylinder":
        return f"cylinder r={g.radius:g} l={g.length:g}"
    if g.kind == "sphere":
        return f"sphere r={g.radius:g}"
    return f"mesh {g.filename}"


def _primitive(g: Geometry, name: str) -> Mesh:
    """URDF's shapes, centred on the element's origin: a box of ``size``, a cylinder of
    ``radius`` and ``length`` along z, a sphere of ``radius`` (the one tessellation)."""
    from ...mesh import primitives

    if g.kind == "box":
        return primitives.box(g.size, name=name)
    if g.kind == "cylinder":
        return primitives.cylinder(g.radius, g.radius, g.length, "Z", name=name)
    return primitives.sphere(g.radius, name=name)


class LinkGeometry:
    """The visual or collision elements of one link, as one mesh source.

    ``files[i]`` is the resolved path of element i's mesh file (None for a primitive).
    """

    def __init__(
        self, link: str, elements: Sequence[Visual], urdf_file: str, package_dirs: Sequence[str]
    ) -> None:
        self.link = link
        self.elements = list(elements)
        self.files: list[str | None] = [
            resolve_mesh_path(e.geometry.filename, urdf_file, package_dirs)
            if e.geometry.kind == "mesh" and e.geometry.filename
            else None
            for e in self.elements
        ]
        self.role = self.elements[0].role if self.elements else "visual"

    @property
    def label(self) -> str:
        """``visual box 0.1 x 0.2 x 0.3; mesh package://pkg/arm.stl`` (as written)."""
        return f"{self.role} " + "; ".join(_shape_label(e.geometry) for e in self.elements)

    @property
    def file(self) -> str | None:
        """The mesh file when the geometry is exactly one mesh file, else None."""
        return self.files[0] if len(self.files) == 1 else None

    def __str__(self) -> str:
        return self.label

    def missing(self) -> list[tuple[Visual, str]]:
        """(element, resolved path) of every mesh file that does not exist."""
        return [
            (e, f)
            for e, f in zip(self.elements, self.files, strict=True)
            if f is not None and not os.path.isfile(f)
        ]

    def exists(self) -> bool:
        """True when every mesh file exists (primitives always do)."""
        return not self.missing()

    def load(self, time: float | None = None) -> list[Mesh]:
        """The meshes in the link frame (``time`` is ignored: URDF geometry is static)."""
        from ...errors import XformtreeError
        from ...mesh.bake import bake
        from ...mesh.formats import read_mesh_file

        out: list[Mesh] = []
        for k, (e, f) in enumerate(zip(self.elements, self.files, strict=True)):
            g = e.geometry
            m = origin_matrix(e.xyz, e.rpy)
            name = e.name or f"{self.link}_{e.role}_{k}"
            if f is None:
                meshes = [_primitive(g, name)]
            else:
                if not os.path.isfile(f):
                    src = g.source or e.source
                    raise XformtreeError(
                        f"link {self.link}: mesh file not found: {f}",
                        file=src[0],
                        line=src[1],
                        col=src[2],
                    )
                meshes = read_mesh_file(f).meshes
                m = m @ np.diag([*g.scale, 1.0])
            out.extend(bake(mesh, m) for mesh in meshes)
        return out
