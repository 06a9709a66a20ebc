"""Bake mode for USD: world-space geometry authored into the root layer.

The output is the input's root layer plus, in it, for every composed prim:

- every Xformable gets an empty ``xformOpOrder`` (its local transform is the identity;
  the hierarchy is kept), except prims whose own place matters beyond points: cameras,
  lights and implicit gprims USD has no tessellation of here get one op
  ``xformOp:transform:xformtree`` = NW_parent⁻¹·M·W, so they stay where M puts them;
- the primitive shapes (Cube, Sphere, Cylinder, Cone, Capsule, Plane) become Mesh prims
  tessellated by :mod:`xformtree.mesh.primitives` at the time, in world space (a named
  loss: their size and radius no longer drive them);
- every PointBased prim (Mesh, BasisCurves, Points, …) gets its points mapped by
  B = NW⁻¹·M·W and every primvar or attribute by its role: points by B, normals by B's
  inverse transpose (renormalized), vectors by B's linear part; ``extent`` recomputed;
  ``orientation`` swapped (rightHanded <-> leftHanded) when det B < 0, which keeps the
  faces outward without reordering any index.

Materials, bindings, UV sets, subsets, variants, custom data stay as they are.
Instanceable prims are made non-instanceable first (a named loss), since instance
proxies cannot be edited. Time-sampled transforms or points are refused unless a time
(USD time code) freezes them (a named loss); UsdSkel skinning and PointInstancers are
refused (root mode keeps them).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from .losses import LossLog
from .usd_root import gf_from_matrix, matrix_from_gf

__all__ = ["check_bakeable", "usd_bake_edit"]

Array = NDArray[np.float64]


def _world(cache: Any, prim: Any) -> Array:
    return matrix_from_gf(cache.GetLocalToWorldTransform(prim))


def _keeps_place(prim: Any) -> bool:
    from pxr import UsdGeom, UsdLux

    if prim.IsA(UsdGeom.Camera) or prim.HasAPI(UsdLux.LightAPI):
        return True
    return prim.IsA(UsdGeom.Gprim) and not prim.IsA(UsdGeom.PointBased) and not _is_shape(prim)


def _is_shape(prim: Any) -> bool:
    from ..mesh.primitives import GPRIM_TYPES

    return str(prim.GetTypeName()) in GPRIM_TYPES


def _tessellate(prim: Any, b: Array, code: Any, log: LossLog) -> None:
    """Turn the primitive shape ``prim`` into a Mesh prim whose points are its
    tessellation taken through ``b`` (outward faces kept: orientation flips when det < 0)."""
    from pxr import Gf, Sdf, UsdGeom, Vt

    from ..mesh.primitives import GPRIM_TYPES, gprim_mesh

    kind = str(prim.GetTypeName())
    attrs = {}
    for name in GPRIM_TYPES[kind]:
        attr = prim.GetAttribute(name)
        attrs[name] = attr.Get(code) if attr else None
    try:
        mesh = gprim_mesh(kind, attrs, name=prim.GetName())
    except XformtreeError as e:
        raise XformtreeError(e.message, prim=str(prim.GetPath())) from None
    points = mesh.vertices @ b[:3, :3].T + b[:3, 3]
    prim.SetTypeName("Mesh")
    geom = UsdGeom.Mesh(prim)
    geom.CreatePointsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(*p) for p in points.tolist()]))
    geom.CreateFaceVertexCountsAttr().Set(Vt.IntArray(mesh.face_counts.tolist()))
    geom.CreateFaceVertexIndicesAttr().Set(Vt.IntArray(mesh.face_indices.tolist()))
    flip = np.linalg.det(b[:3, :3]) < 0
    orient = UsdGeom.Tokens.leftHanded if flip else UsdGeom.Tokens.rightHanded
    prim.CreateAttribute("orientation", Sdf.ValueTypeNames.Token, False).Set(orient)
    geom.CreateSubdivisionSchemeAttr().Set(UsdGeom.Tokens.none)
    log.loss(
        "primitive-tessellated",
        f"{kind} tessellated into a Mesh in world space (its {', '.join(GPRIM_TYPES[kind])} "
        "no longer drive it)",
        str(prim.GetPath()),
    )


def check_bakeable(stage: Any, time: float | None, file: str) -> None:
    """XformtreeError when the stage holds something bake mode cannot write."""
    from pxr import Usd, UsdGeom

    moving = []
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        if prim.IsA(UsdGeom.PointInstancer):
            raise XformtreeError(
                "cannot bake a PointInstancer's instances (use root mode)",
                file=file,
                prim=str(prim.GetPath()),
            )
        if prim.HasAPI(_skel_binding()) or prim.GetTypeName() == "SkelRoot":
            raise XformtreeError(
                "cannot bake UsdSkel skinning (use root mode)", file=file, prim=str(prim.GetPath())
            )
        if time is None:
            xf = UsdGeom.Xformable(prim)
            if xf and xf.TransformMightBeTimeVarying():
                moving.append(str(prim.GetPath()))
            elif prim.IsA(UsdGeom.PointBased) and (
                UsdGeom.PointBased(prim).GetPointsAttr().GetNumTimeSamples() > 1
            ):
                moving.append(str(prim.GetPath()))
    if moving:
        shown = ", ".join(moving[:5]) + (f" and {len(moving) - 5} more" if len(moving) > 5 else "")
        raise XformtreeError(
            f"cannot bake: {shown} are animated; give a time to freeze them at", file=file
        )


def _skel_binding() -> Any:
    from pxr import UsdSkel

    return UsdSkel.BindingAPI


def _deinstance(stage: Any, log: LossLog) -> None:
    """Make every instanceable prim unique, outermost first, until no instance is left."""
    while True:
        instances = [p for p in stage.Traverse() if p.IsInstanceable() and p.IsInstance()]
        if not instances:
            return
        for prim in instances:
            prim.SetInstanceable(False)
            log.loss(
                "instancing-dropped",
                "instanceable prim made unique so its geometry could be baked",
                str(prim.GetPath()),
            )


def _transform_values(values: Array, role: str, b: Array) -> Array | None:
    lin = b[:3, :3]
    if role == "Point":
        return values @ lin.T + b[:3, 3]
    if role == "Normal":
        out = values @ np.linalg.inv(lin)
        norm = np.linalg.norm(out, axis=1, keepdims=True)
        return np.divide(out, norm, out=np.zeros_like(out), where=norm > 0)
    if role == "Vector":
        return values @ lin.T
    return None


def _baked_values(prim: Any, b: Array, code: Any) -> list[tuple[Any, Any, bool]]:
    """(attribute, new value, had time samples) for ``prim``'s point, normal and vector
    arrays mapped by ``b``, and its flipped ``orientation`` when det b < 0. Read before
    anything is authored: an internal reference or inherit would otherwise pass an
    already baked value on to another prim."""
    from pxr import UsdGeom

    out: list[tuple[Any, Any, bool]] = []
    for attr in prim.GetAttributes():
        type_name = attr.GetTypeName()
        if not type_name.isArray or type_name.role not in ("Point", "Normal", "Vector"):
            continue
        value = attr.Get(code)
        if value is None or len(value) == 0:
            continue
        arr = np.array(value, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 3:
            continue
        new = _vt(type_name, _transform_values(arr, type_name.role, b))
        out.append((attr, new, attr.GetNumTimeSamples() > 0))
    if np.linalg.det(b[:3, :3]) < 0:
        attr = UsdGeom.Gprim(prim).GetOrientationAttr()
        right = (attr.Get(code) or UsdGeom.Tokens.rightHanded) == UsdGeom.Tokens.rightHanded
        flipped = UsdGeom.Tokens.leftHanded if right else UsdGeom.Tokens.rightHanded
        out.append((attr, flipped, attr.GetNumTimeSamples() > 0))
    return out


def _vt(type_name: Any, values: Array) -> Any:
    """A Vt array of ``type_name``'s own class (Vec3f, Vec3d or Vec3h) from (n, 3)."""
    cls = type(type_name.defaultValue)
    name = cls.__name__
    dtype = np.float64 if "3d" in name else np.float16 if "3h" in name else np.float32
    return cls.FromNumpy(np.ascontiguousarray(values, dtype=dtype))


def usd_bake_edit(stage: Any, matrix: Array, time: float | None, log: LossLog) -> None:
    """Bake ``matrix`` and every transform of ``stage`` (opened on the output layer, edit
    target its root layer) into world-space geometry, in place."""
    from pxr import Usd, UsdGeom

    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    _deinstance(stage, log)
    cache = UsdGeom.XformCache(code)
    prims = [p for p in stage.Traverse() if p.IsA(UsdGeom.Xformable)]
    worlds = {p.GetPath(): _world(cache, p) for p in prims}
    plan: list[tuple[Any, Array, Array | None]] = []  # prim, bake matrix, new local
    new_world: dict[Any, Array] = {}
    for prim in prims:  # parents come before children in a traversal
        parent = prim.GetParent()
        while parent and parent.GetPath() not in new_world and not parent.IsPseudoRoot():
            parent = parent.GetParent()
        pw = new_world.get(parent.GetPath(), np.eye(4)) if parent else np.eye(4)
        target = matrix @ worlds[prim.GetPath()]
        if _keeps_place(prim):
            local: Array | None = np.linalg.inv(pw) @ target
            new_world[prim.GetPath()] = target
        else:
            local = None
            new_world[prim.GetPath()] = pw
        plan.append((prim, np.linalg.inv(new_world[prim.GetPath()]) @ target, local))
    frozen = time is not None
    if frozen:
        log.loss("animation-frozen", f"transforms and points frozen at time code {time:g}")
    shapes = [_is_shape(prim) for prim, _, _ in plan]
    values = [
        _baked_values(prim, b, code) if prim.IsA(UsdGeom.PointBased) and not shape else []
        for (prim, b, _), shape in zip(plan, shapes, strict=True)
    ]
    for (prim, b, _), shape in zip(plan, shapes, strict=True):
        if shape:  # after the values above: a tessellated shape is a Mesh from here on
            _tessellate(prim, b, code, log)
    for (prim, _b, local), new_values in zip(plan, values, strict=True):
        xf = UsdGeom.Xformable(prim)
        xf.ClearXformOpOrder()
        if local is not None:
            op = xf.AddTransformOp(opSuffix="xformtree")  # xformOp:transform:xformtree
            op.GetAttr().Clear()
            op.Set(gf_from_matrix(local))
            if prim.IsA(UsdGeom.Gprim) and not prim.IsA(UsdGeom.PointBased):
                log.note(f"{prim.GetPath()}: implicit {prim.GetTypeName()} keeps a transform")
        for attr, value, sampled in new_values:
            if sampled and frozen:
                log.loss(
                    "samples-frozen",
                    f"{attr.GetName()} time samples frozen at the given time",
                    str(prim.GetPath()),
                )
            attr.Clear()
            attr.Set(value)
    baked = 0
    for prim, _b, _local in plan:
        if prim.IsA(UsdGeom.PointBased):
            baked += 1
            boundable = UsdGeom.Boundable(prim)
            extent = UsdGeom.Boundable.ComputeExtentFromPlugins(boundable, code)
            if extent is not None:
                boundable.GetExtentAttr().Clear()
                boundable.GetExtentAttr().Set(extent)
    log.note(f"{baked} point-based prim(s) baked to world space")
