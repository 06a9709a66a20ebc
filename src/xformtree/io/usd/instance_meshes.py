"""The geometry of UsdGeom.PointInstancer instances.

An instance frame ``<instancer>/instance_<i>`` is in its prototype root's own space (its
local matrix ends with the prototype root's local, as USD computes instance transforms),
so its mesh source holds every Mesh and primitive shape at or below the prototype root,
each expressed in that space: ``inverse(W_root) · W_prim`` (column vectors), from
UsdGeom.XformCache at the time. Prototypes are often hidden from ordinary traversals
(below an ``over`` or a ``class``): the prototype's prims are walked with only the active
and loaded predicates, instance proxies included. A PointInstancer inside a prototype
contributes its own instances' prototypes, to a bounded depth.

As in USD's imaging, a prototype that lies below its PointInstancer is drawn only through
the instances: its own frames keep their matrices but carry no mesh
(:func:`drawn_by_instancers`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import XformtreeError
from ...transform.affine import singular
from .frames import prim_meshes
from .instancers import instance_locals
from .layout import from_gf

if TYPE_CHECKING:
    from ...mesh.model import Mesh
    from .read import UsdScene

__all__ = ["PrototypeMeshSource", "drawn_by_instancers"]

#: PointInstancers nested inside prototypes followed this deep (a prototype that holds
#: its own instancer would never end).
MAX_NESTING = 8


class PrototypeMeshSource:
    """The meshes of one PointInstancer prototype in its root's space (see the module
    docstring). ``file`` is None: it lives in the stage. Loaded meshes are kept per time,
    so the instances of one prototype read it once."""

    __slots__ = ("_cache", "_scene", "file", "label", "prototype")

    def __init__(self, scene: UsdScene, prototype: str) -> None:
        self._scene = scene
        self._cache: dict[float | None, list[Mesh]] = {}
        self.prototype = prototype
        self.label = f"prototype {prototype}"
        self.file: str | None = None

    def __repr__(self) -> str:
        return f"PrototypeMeshSource({self.prototype!r})"

    def exists(self) -> bool:
        return True

    def load(self, time: float | None = None) -> list[Mesh]:
        if time not in self._cache:
            stage = self._scene.stage
            self._cache[time] = _prototype_meshes(
                stage, self.prototype, self._scene.source or "", time, 0
            )
        return self._cache[time]


def _prototype_meshes(
    stage: Any, prototype: str, source: str, time: float | None, depth: int
) -> list[Mesh]:
    from pxr import Usd, UsdGeom

    from ...mesh.bake import bake
    from ...mesh.primitives import GPRIM_TYPES

    if depth > MAX_NESTING:
        raise XformtreeError(
            f"PointInstancers nested more than {MAX_NESTING} deep in prototypes",
            file=source,
            prim=prototype,
        )
    root = stage.GetPrimAtPath(prototype)
    if not root:
        raise XformtreeError(
            "the PointInstancer prototype does not exist", file=source, prim=prototype
        )
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(float(time))
    cache = UsdGeom.XformCache(code)
    root_world = from_gf([cache.GetLocalToWorldTransform(root)])[0]
    if singular(root_world[:3, :3]):
        raise XformtreeError(
            "the PointInstancer prototype's world matrix is singular: its meshes have no "
            "place in its instances",
            file=source,
            prim=prototype,
        )
    to_root = np.linalg.inv(root_world)
    out: list[Mesh] = []
    walk = iter(
        Usd.PrimRange(root, Usd.TraverseInstanceProxies(Usd.PrimIsActive & Usd.PrimIsLoaded))
    )
    for prim in walk:
        is_instancer = prim.IsA(UsdGeom.PointInstancer)
        geometry = prim.IsA(UsdGeom.Mesh) or (
            str(prim.GetTypeName()) in GPRIM_TYPES and prim.IsA(UsdGeom.Gprim)
        )
        if not (is_instancer or geometry):
            continue
        rel = to_root @ from_gf([cache.GetLocalToWorldTransform(prim)])[0]
        if is_instancer:
            walk.PruneChildren()  # its prototypes below it are drawn through it
            mats, protos = instance_locals(prim, time, source)
            walked: dict[str, list[Mesh]] = {}  # each prototype walked once
            for m, proto in zip(mats, protos, strict=True):
                if proto not in walked:
                    walked[proto] = _prototype_meshes(stage, proto, source, time, depth + 1)
                out += [bake(mesh, rel @ m) for mesh in walked[proto]]
            continue
        meshes = prim_meshes(prim, source, time)
        identity = np.array_equal(rel, np.eye(4))
        out += meshes if identity else [bake(mesh, rel) for mesh in meshes]
    return out


def drawn_by_instancers(paths: Sequence[str], instancers: Sequence[tuple[int, Any]]) -> set[int]:
    """Indices of the frames at or below a prototype root that lies below the
    PointInstancer naming it (``instancers``: (frame index, prim) pairs); ``paths`` in
    depth-first order, so a subtree is the run of paths after its root."""
    from pxr import UsdGeom

    where = {p: i for i, p in enumerate(paths)}
    out: set[int] = set()
    for frame, prim in instancers:
        below = paths[frame] + "/"
        for target in UsdGeom.PointInstancer(prim).GetPrototypesRel().GetTargets():
            root = str(target)
            start = where.get(root)
            if start is None or not root.startswith(below):
                continue
            prefix = root + "/"
            j = start + 1
            while j < len(paths) and paths[j].startswith(prefix):
                j += 1
            out.update(range(start, j))
    return out
