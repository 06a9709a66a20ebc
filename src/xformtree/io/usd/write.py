"""Scene -> OpenUSD stage: Xform prims whose xformOps reproduce the scene's ops op for op.

Conventions: our matrices are column-vector (translation in ``M[:3, 3]``); USD's GfMatrix4d
is the transpose, taken in :mod:`xformtree.io.usd.layout` (:func:`to_gf`). Every authored
op is double precision (``double``, ``double3``, ``quatd``, ``matrix4d``) so a round trip
keeps world matrices to ~1e-15.

How a frame becomes xformOps (``xformOpOrder`` is a matrix product, as our ``ops``):

- TRS frames: XformCommonAPI order ``[translate, translate:pivot, rotate…, scale,
  !invert!translate:pivot]``, the rotate op named by ``rotate_order`` (rotateXYZ…), or
  ``orient`` for the quaternion forms (orient, axis_angle, proper-Euler sequences).
- ``ops`` frames, one USD op per op: translate, scale, rotateX/Y/Z, rotateXYZ…, orient
  (quatd), transform (matrix4d) for ``matrix`` and ``shear``; an ``euler`` op becomes the
  rotate op it equals (Tait-Bryan: extrinsic ``xyz`` is rotateXYZ, intrinsic ``XYZ`` is
  rotateZYX) or an orient (proper Euler: xyx, zxz, …); ``axis_angle`` an orient.
  ``about p: [ops]`` is ``translate:about`` + the nested ops + ``!invert!translate:about``;
  ``invert: true`` is the ``!invert!`` prefix (an inverted ``about`` is ``T(p)·X⁻¹·T(-p)``:
  the nested ops reversed, each inverted). Ops of one type get distinct suffixes
  (``translate``, ``translate:op2``…).
- Keyed frames: time samples on ``translate``, ``translate:pivot``, ``orient`` (USD slerps
  quatd samples along the shortest arc, as our keyframes do) and ``scale``; the first key is
  also the attribute's default value, so USD's default time agrees with ours (docs/reference.md).

Meshes become ``UsdGeom.Mesh`` prims (points, face counts and indices, normals, UVs as
``primvars:st``, display colours, face GeomSubsets). Gprims are kept leaves, as USD
recommends: a frame with a mesh and no children *is* a Mesh prim (its ops on it); a frame
with a mesh and children is an Xform with a child Mesh prim named ``mesh`` (``mesh_1``… if
a child has that name). Prototypes become prims under an abstract ``class "prototypes"``
root (not traversed by USD's default predicate); each instance is an Xform with an
internal reference to its prototype, ``instanceable = true`` unless it has children or a
mesh of its own (those would be ignored under an instance), so its prototype's subtree
appears below it in USD's traversal (instance proxies).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from ...scene.model import Frame, PrototypeInfo, Scene
from ...scene.sources import MeshSource
from .. import atomic
from .write_ops import VALUE_TYPE, UsdOp, frame_usd_ops, gf_value, op_names, usd_ops

__all__ = [
    "USD_EXTENSIONS",
    "PrototypeInfo",
    "UsdOp",
    "UsdWriteSummary",
    "usd_ops",
    "write_usd",
]

Array = NDArray[np.float64]

#: Extensions :func:`write_usd` writes (``.usd`` is binary crate, as pxr writes it).
USD_EXTENSIONS = (".usda", ".usdc", ".usd")


@dataclass
class UsdWriteSummary:
    """What was written: counts for the command's report."""

    path: str
    frames: int = 0
    prims: int = 0
    meshes: int = 0
    instances: int = 0
    prototypes: int = 0
    animated_frames: int = 0
    warnings: list[str] = field(default_factory=list)


# --------------------------------------------------------------------------------------------
# the writer


class _Writer:
    def __init__(
        self,
        scene: Scene,
        time: float | None,
        prototypes: Mapping[str, PrototypeInfo] | None,
        summary: UsdWriteSummary,
    ) -> None:
        from pxr import Sdf

        self.Sdf = Sdf
        self.scene = scene
        self.frames = scene.frames
        self.time = time
        self.protos = dict(prototypes or {})
        self.summary = summary
        self.kids: list[list[int]] = [[] for _ in self.frames]
        roots: list[int] = []
        for i, f in enumerate(self.frames):
            (self.kids[f.parent] if f.parent >= 0 else roots).append(i)
        self.roots = roots
        self.mesh_cache: dict[int, Any] = {}
        self.proto_paths: dict[str, str] = {}
        self.proto_queue: list[tuple[str, int]] = []
        self.times: list[float] = []

    # ---- structure ----

    def split_kids(self, i: int) -> tuple[list[int], list[int]]:
        """(children from the frame's prototype, its own children)."""
        f = self.frames[i]
        info = self.protos.get(f.instance_of) if f.instance_of is not None else None
        kids = self.kids[i]
        if info is None:
            return [], kids
        return kids[: info.children], kids[info.children :]

    def proto_path(self, name: str, first: int) -> str:
        path = self.proto_paths.get(name)
        if path is None:
            path = self.proto_paths[name] = f"{self.class_path}/{name}"
            self.proto_queue.append((name, first))
        return path

    # ---- authoring ----

    def write(self, layer: Any) -> None:
        Sdf = self.Sdf
        self.layer = layer
        root_names = {self.frames[r].name for r in self.roots}
        cls = "prototypes"
        k = 0
        while cls in root_names:
            k += 1
            cls = f"prototypes_{k}"
        self.class_path = "/" + cls
        pseudo = layer.pseudoRoot
        # Main tree: (frame, parent spec) in depth-first order, explicit stack.
        stack: list[tuple[int, Any]] = [(r, pseudo) for r in reversed(self.roots)]
        self.walk(stack)
        if self.proto_queue:
            cls_spec = Sdf.PrimSpec(pseudo, cls, Sdf.SpecifierClass)
            done = 0
            while done < len(self.proto_queue):
                name, first = self.proto_queue[done]
                done += 1
                self.write_prototype(cls_spec, name, first)
        if self.roots:
            layer.defaultPrim = self.frames[self.roots[0]].name

    def walk(self, stack: list[tuple[int, Any]]) -> None:
        while stack:
            i, parent_spec = stack.pop()
            spec, kids = self.write_frame(i, parent_spec)
            stack.extend((k, spec) for k in reversed(kids))

    def write_frame(self, i: int, parent_spec: Any) -> tuple[Any, list[int]]:
        """Author frame i under parent_spec; returns its spec and the children to write."""
        Sdf = self.Sdf
        f = self.frames[i]
        s = self.summary
        proto_kids, own = self.split_kids(i)
        info = self.protos.get(f.instance_of) if f.instance_of is not None else None
        own_mesh = f.mesh if f.mesh is not None and not (info and info.has_mesh) else None
        leaf_mesh = own_mesh is not None and not own and info is None
        spec = Sdf.PrimSpec(parent_spec, f.name, Sdf.SpecifierDef, "Mesh" if leaf_mesh else "Xform")
        s.prims += 1
        self.author_ops(spec, f)
        if info is not None:
            path = self.proto_path(f.instance_of, i)  # type: ignore[arg-type]
            spec.referenceList.Prepend(Sdf.Reference("", path))
            if own_mesh is None and not own:
                spec.instanceable = True
            s.instances += 1
        if own_mesh is not None:
            taken = {self.frames[k].name for k in self.kids[i]}
            if leaf_mesh:
                self.author_mesh(spec, own_mesh, f)
            else:
                child = self.mesh_child(spec, _free_name("mesh", taken))
                self.author_mesh(child, own_mesh, f)
        return spec, own

    def write_prototype(self, cls_spec: Any, name: str, first: int) -> None:
        """/prototypes/<name>: an Xform without ops, the prototype's mesh as a child Mesh
        prim, and the prototype's children as written below its first instance."""
        Sdf = self.Sdf
        spec = Sdf.PrimSpec(cls_spec, name, Sdf.SpecifierDef, "Xform")
        self.summary.prototypes += 1
        self.summary.prims += 1
        proto_kids, _ = self.split_kids(first)
        f = self.frames[first]
        if self.protos[name].has_mesh and f.mesh is not None:
            taken = {
                self.frames[k].name
                for j, g in enumerate(self.frames)
                if g.instance_of == name
                for k in self.kids[j]
            }
            self.author_mesh(self.mesh_child(spec, _free_name("mesh", taken)), f.mesh, f)
        self.walk([(k, spec) for k in reversed(proto_kids)])

    def mesh_child(self, parent: Any, name: str) -> Any:
        self.summary.prims += 1
        return self.Sdf.PrimSpec(parent, name, self.Sdf.SpecifierDef, "Mesh")

    def attr(self, spec: Any, name: str, type_name: str, value: Any, uniform: bool = False) -> Any:
        Sdf = self.Sdf
        var = Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying
        a = Sdf.AttributeSpec(spec, name, getattr(Sdf.ValueTypeNames, type_name), var)
        if value is not None:
            a.default = value
        return a

    def author_ops(self, spec: Any, f: Frame) -> None:
        from pxr import Vt

        try:
            ops = frame_usd_ops(f, self.time)
        except XformtreeError as e:
            raise XformtreeError(f"frame {f.path}: {e.message}", prim=f.path) from e
        if not ops:
            return
        names, order = op_names(ops)
        written: set[str] = set()
        animated = False
        for op, name in zip(ops, names, strict=True):
            if name in written:
                continue
            written.add(name)
            a = self.attr(spec, name, VALUE_TYPE[op.type], gf_value(op.type, op.value))
            if op.samples is not None:
                animated = True
                times, values = op.samples
                for t, v in zip(times.tolist(), values, strict=True):
                    self.layer.SetTimeSample(a.path, t, gf_value(op.type, v))
                self.times.extend((float(times[0]), float(times[-1])))
        self.summary.animated_frames += animated
        self.attr(spec, "xformOpOrder", "TokenArray", Vt.TokenArray(order), uniform=True)

    def load_mesh(self, src: MeshSource, f: Frame) -> Any:
        """The frame's meshes merged into one (each source read once)."""
        mesh = self.mesh_cache.get(id(src))
        if mesh is None:
            from ...mesh.formats import merge_meshes

            if not src.exists():
                file, line, col = f.source or (None, None, None)
                raise XformtreeError(
                    f"frame {f.path}: mesh {src.label} does not exist (convert needs every mesh)",
                    file=file,
                    line=line,
                    col=col,
                )
            meshes = src.load(self.time)
            if not meshes:
                file, line, col = f.source or (None, None, None)
                raise XformtreeError(
                    f"frame {f.path}: mesh {src.label} has no points", file=file, line=line, col=col
                )
            name = Path(src.file).stem if src.file else f.name
            mesh = self.mesh_cache[id(src)] = merge_meshes(meshes, name)
        return mesh

    def author_mesh(self, spec: Any, src: MeshSource, f: Frame) -> None:
        from pxr import Vt

        m = self.load_mesh(src, f)
        self.summary.meshes += 1
        f32 = np.float32
        self.attr(spec, "points", "Point3fArray", Vt.Vec3fArray.FromNumpy(m.vertices.astype(f32)))
        counts = Vt.IntArray.FromNumpy(m.face_counts.astype(np.int32))
        self.attr(spec, "faceVertexCounts", "IntArray", counts)
        indices = Vt.IntArray.FromNumpy(m.face_indices.astype(np.int32))
        self.attr(spec, "faceVertexIndices", "IntArray", indices)
        scheme = m.extras.get("subdivisionScheme", "none")
        self.attr(spec, "subdivisionScheme", "Token", scheme, uniform=True)
        bounds = m.bounds
        if bounds is not None:
            self.attr(spec, "extent", "Float3Array", Vt.Vec3fArray.FromNumpy(bounds.astype(f32)))
        if m.normals is not None:
            a = self.attr(
                spec, "normals", "Normal3fArray", Vt.Vec3fArray.FromNumpy(m.normals.astype(f32))
            )
            a.SetInfo("interpolation", m.normals_interp)
        if m.uvs is not None:
            a = self.attr(
                spec, "primvars:st", "TexCoord2fArray", Vt.Vec2fArray.FromNumpy(m.uvs.astype(f32))
            )
            a.SetInfo("interpolation", m.uvs_interp)
        if m.colors is not None:
            rgb = Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(m.colors[:, :3]).astype(f32))
            a = self.attr(spec, "primvars:displayColor", "Color3fArray", rgb)
            a.SetInfo("interpolation", m.colors_interp)
            if not np.all(m.colors[:, 3] == 1.0):
                alpha = Vt.FloatArray.FromNumpy(np.ascontiguousarray(m.colors[:, 3]).astype(f32))
                a = self.attr(spec, "primvars:displayOpacity", "FloatArray", alpha)
                a.SetInfo("interpolation", m.colors_interp)
        families = m.extras.get("group_families", {})
        taken: set[str] = set()
        for gname, idx in m.groups.items():
            sub_name = _free_name(_prim_name(gname), taken)
            taken.add(sub_name)
            sub = self.Sdf.PrimSpec(spec, sub_name, self.Sdf.SpecifierDef, "GeomSubset")
            self.attr(sub, "elementType", "Token", "face", uniform=True)
            self.attr(sub, "familyName", "Token", families.get(gname, "faceGroup"), uniform=True)
            self.attr(sub, "indices", "IntArray", Vt.IntArray.FromNumpy(idx.astype(np.int32)))


def _free_name(base: str, taken: set[str]) -> str:
    name, k = base, 0
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    return name


def _prim_name(name: str) -> str:
    import re

    out = re.sub(r"[^A-Za-z0-9_]", "_", name) or "group"
    return f"_{out}" if out[0].isdigit() else out


def write_usd(
    scene: Scene,
    path: str | os.PathLike[str],
    *,
    time: float | None = None,
    prototypes: Mapping[str, PrototypeInfo] | None = None,
    opts: atomic.WriteOptions | None = None,
    comment: str | None = None,
) -> UsdWriteSummary:
    """Write ``scene`` as a USD layer at ``path`` (.usda text, .usdc/.usd crate), atomically.

    ``time``: write keyed frames as static values at that time instead of time samples.
    ``prototypes``: how each prototype's instances are made (YAML scenes; without it,
    instances are written as plain prims, expanded). ``opts.overwrite=False`` refuses an
    existing ``path``. Raises XformtreeError for a frame USD cannot express, a mesh that
    cannot be read, or a write failure; nothing is left at ``path`` then.
    """
    from pxr import Sdf, Tf

    out = Path(path)
    ext = out.suffix.lower()
    if ext not in USD_EXTENSIONS:
        raise XformtreeError(
            f"cannot write {ext or 'a file without extension'} as USD: expected "
            f"{', '.join(USD_EXTENSIONS)}",
            file=str(out),
        )
    opts = opts or atomic.WriteOptions()
    summary = UsdWriteSummary(str(out), frames=len(scene))
    writer = _Writer(scene, time, prototypes, summary)
    try:
        layer = Sdf.Layer.CreateAnonymous(".usda")
        with Sdf.ChangeBlock():
            writer.write(layer)
            pseudo = layer.pseudoRoot
            pseudo.SetInfo("upAxis", scene.up_axis)
            pseudo.SetInfo("metersPerUnit", float(scene.meters_per_unit))
            if comment:
                layer.documentation = comment
            if writer.times:
                layer.startTimeCode = min(writer.times)
                layer.endTimeCode = max(writer.times)
        with atomic.atomic_path(out, opts) as tmp:
            if not layer.Export(str(tmp)):
                raise XformtreeError("USD could not write this file", file=str(out))
    except Tf.ErrorException as e:
        detail = "; ".join(ln.strip() for ln in str(e).splitlines() if ln.strip())
        raise XformtreeError(f"USD refused to write this stage ({detail})", file=str(out)) from None
    return summary
