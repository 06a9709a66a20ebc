"""What a USD stage holds that a conversion to another format can lose (pxr, imported
only here): composition arcs, variants, custom data, materials, animation, instancing,
cameras and lights, and the mesh data the USD mesh reader carries (normals, UVs, colours,
face groups, polygons, subdivision)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .conversion import _count

__all__ = ["usd_features"]

_PRIMVARS_READ = {"st", "normals", "displayColor", "displayOpacity"}


def usd_features(path: Path) -> dict[str, str]:
    """Feature code -> detail for the stage at ``path`` (see :mod:`.conversion`)."""
    from pxr import Usd, UsdGeom, UsdShade

    from .usd_root import open_stage

    stage = open_stage(path)
    tally: dict[str, list[str]] = {}

    def add(code: str, prim: Usd.Prim) -> None:
        tally.setdefault(code, []).append(str(prim.GetPath()))

    root = stage.GetRootLayer()
    out: dict[str, str] = {}
    if root.subLayerPaths:
        out["sublayers"] = _count(len(root.subLayerPaths), "sublayer", "sublayers")
    if root.customLayerData:
        tally.setdefault("custom-data", []).append("the root layer")
    for key in ("upAxis", "metersPerUnit"):
        if stage.HasAuthoredMetadata(key):
            tally.setdefault("stage-metrics", []).append(key)
    for prim in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)):
        if prim.GetPath().pathElementCount > 1 and prim.IsA(UsdGeom.Imageable):
            if prim.IsA(UsdGeom.Mesh) or prim.IsA(UsdGeom.Gprim):
                tally.setdefault("hierarchy", []).append(str(prim.GetPath()))
        if prim.HasVariantSets() and prim.GetVariantSets().GetNames():
            add("variants", prim)
        if prim.HasAuthoredPayloads():
            add("payloads", prim)
        if prim.HasAuthoredReferences():
            add("references", prim)
        if prim.HasAuthoredMetadata("customData"):
            add("custom-data", prim)
        if prim.IsInstance() or prim.IsA(UsdGeom.PointInstancer):
            add("instancing", prim)
        if prim.IsA(UsdShade.Material):
            add("materials", prim)
        if prim.IsA(UsdGeom.Camera):
            add("cameras", prim)
        if "Light" in str(prim.GetTypeName()):
            add("lights", prim)
        if prim.IsA(UsdGeom.Mesh):
            _mesh(prim, add)
        if any(a.GetNumTimeSamples() > 1 for a in prim.GetAuthoredAttributes()):
            add("animations", prim)
    for code, where in tally.items():
        if code == "hierarchy":
            out[code] = _count(len(where), "nested mesh", "nested meshes")
        elif code == "objects":
            continue
        else:
            shown = ", ".join(where[:3]) + (" …" if len(where) > 3 else "")
            out[code] = shown
    meshes = tally.get("objects", [])
    if len(meshes) > 1:
        out["objects"] = _count(len(meshes), "mesh", "meshes")
    return out


def _mesh(prim, add) -> None:  # noqa: ANN001
    from pxr import UsdGeom

    mesh = UsdGeom.Mesh(prim)
    add("objects", prim)
    pv = UsdGeom.PrimvarsAPI(prim)
    names = {p.GetPrimvarName(): p for p in pv.GetPrimvarsWithAuthoredValues()}
    if mesh.GetNormalsAttr().HasAuthoredValue() or "normals" in names:
        add("normals", prim)
    uv_sets = [n for n, p in names.items() if p.GetTypeName().role == "TextureCoordinate"]
    if "st" in names or uv_sets:
        add("uvs", prim)
    if len(set(uv_sets) | ({"st"} & names.keys())) > 1:
        add("uv-sets", prim)
    colour = names.get("displayColor")
    if colour is not None:
        add("face-colors" if colour.GetInterpolation() == "uniform" else "vertex-colors", prim)
    if set(names) - _PRIMVARS_READ - set(uv_sets):
        add("primvars", prim)
    counts = mesh.GetFaceVertexCountsAttr().Get()
    if counts is not None and bool((np.asarray(counts) != 3).any()):
        add("polygons", prim)
    scheme = mesh.GetSubdivisionSchemeAttr()
    if scheme.HasAuthoredValue() and scheme.Get() != "none":
        add("subdivision", prim)
    if UsdGeom.Subset.GetAllGeomSubsets(UsdGeom.Imageable(prim)):
        add("groups", prim)
