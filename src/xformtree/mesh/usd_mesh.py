"""USD meshes through pxr: UsdGeom.Mesh prims to and from :class:`~xformtree.mesh.model.Mesh`.

Read: points, polygons, ``normals`` / ``primvars:normals``, ``primvars:st`` UVs,
``primvars:displayColor`` (+ ``displayOpacity``), face GeomSubsets (the face groups),
``subdivisionScheme``; ``leftHanded`` meshes are flipped to right-handed (a stage read as
a mesh file: :mod:`xformtree.io.usd.mesh_file`). Written meshes keep their prim paths (Xform
prims above them).
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError, XformtreeWarning
from ..io import atomic
from .model import INTERPOLATIONS, Asset, Mesh, _float, _ints

__all__ = ["usd_mesh_from_prim", "write_usd"]

Array = NDArray[np.float64]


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


def write_usd(asset: Asset, path: Path, opts: atomic.WriteOptions) -> None:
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
