"""A USD stage read as a mesh file: every UsdGeom.Mesh in world space at the default
time, through the scene reader (one composition for every command: no XformCache here)."""

from __future__ import annotations

from pathlib import Path

from ...errors import XformtreeError
from ...mesh.bake import bake
from ...mesh.model import Asset, Mesh, _is_identity
from .read import load_usd_scene

__all__ = ["read_usd_meshes"]


def read_usd_meshes(path: Path) -> Asset:
    """Every UsdGeom.Mesh of a stage, in world space at the default time: each prim's
    mesh baked with its frame's world matrix, composed as for every scene
    (:func:`xformtree.io.usd.read.load_usd_scene`)."""

    scene = load_usd_scene(path)
    world = scene.world()
    meshes: list[Mesh] = []
    for i, frame in enumerate(scene.frames):
        if frame.mesh is None:
            continue
        for mesh in frame.mesh.load():
            if not _is_identity(world[i]):
                try:
                    mesh = bake(mesh, world[i])
                except XformtreeError as e:
                    raise XformtreeError(e.message, file=str(path), prim=mesh.name) from None
            meshes.append(mesh)
    stage = scene.stage
    up = scene.up_axis if stage.HasAuthoredMetadata("upAxis") else None
    mpu = scene.meters_per_unit if stage.HasAuthoredMetadata("metersPerUnit") else None
    return Asset(meshes, up_axis=up, meters_per_unit=mpu)
