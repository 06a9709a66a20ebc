"""Scene -> OpenUSD stage: Xform prims whose xformOps reproduce the scene's ops op for op.

Conventions: our matrices are column-vector (translation in ``M[:3, 3]``); USD's GfMatrix4d
is the transpose. That transpose happens here, once, in :func:`gf_matrix`. Every authored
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
  also the attribute's default value, so USD's default time agrees with ours (SPEC.md).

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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from ...scene.model import Frame, Scene
from ...transform.keyframes import Track, TrackSet
from ...transform.ops import Op
from .. import atomic

__all__ = [
    "USD_EXTENSIONS",
    "PrototypeInfo",
    "UsdOp",
    "UsdWriteSummary",
    "gf_matrix",
    "usd_ops",
    "write_usd",
]

Array = NDArray[np.float64]

#: Extensions :func:`write_usd` writes (``.usd`` is binary crate, as pxr writes it).
USD_EXTENSIONS = (".usda", ".usdc", ".usd")

_VALUE_TYPE = {  # op type -> Sdf value type name (double precision everywhere)
    "translate": "Double3",
    "scale": "Double3",
    "rotateX": "Double",
    "rotateY": "Double",
    "rotateZ": "Double",
    **{f"rotate{o.upper()}": "Double3" for o in ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx")},
    "orient": "Quatd",
    "transform": "Matrix4d",
}
_AXIS = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class PrototypeInfo:
    """What the scene model does not keep about a YAML prototype: how many of an
    instance's children come from it (they come first) and whether it has a mesh."""

    children: int
    has_mesh: bool


@dataclass
class UsdOp:
    """One xformOp to author: ``type`` (USD's op type name: translate, rotateXYZ, orient,
    transform…), ``suffix`` wanted ("" or e.g. "pivot"), ``invert`` (the ``!invert!``
    prefix), ``value`` in our conventions (float, (3,), quaternion (4,) w x y z, or a
    (4, 4) column-vector matrix), optional time ``samples`` ((K,) times, (K, …) values),
    and ``pair``: ops with the same non-negative pair number share one attribute (a
    pivot and its ``!invert!``)."""

    type: str
    value: Any
    invert: bool = False
    suffix: str = ""
    samples: tuple[Array, Array] | None = None
    pair: int = -1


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
# ops -> USD ops


def _leaf(op: Op) -> tuple[str, Any]:
    """(USD op type, value in our conventions) of one leaf op, not inverted."""
    k, v = op.kind, op.value
    if k == "translate":
        return "translate", np.asarray(v, dtype=np.float64).reshape(3)
    if k == "scale":
        return "scale", np.broadcast_to(np.asarray(v, dtype=np.float64), (3,)).copy()
    if k in ("rotate_x", "rotate_y", "rotate_z"):
        return "rotate" + k[-1].upper(), float(v)
    if k.startswith("rotate_"):
        return "rotate" + k[7:].upper(), np.asarray(v, dtype=np.float64).reshape(3)
    if k == "euler":
        from ...rotation.euler import parse_seq, quat_from_euler

        seq = parse_seq(v["seq"])
        angles = np.asarray(v["angles"], dtype=np.float64).reshape(3)
        if seq.proper:
            return "orient", quat_from_euler(angles, seq, degrees=True)
        about_xyz = np.zeros(3)
        about_xyz[[_AXIS[c] for c in seq.axes]] = angles
        # Extrinsic abc applies a first (rotateABC); intrinsic ABC = extrinsic cba.
        order = seq.axes if seq.extrinsic else seq.axes[::-1]
        return "rotate" + order.upper(), about_xyz
    if k == "orient":
        return "orient", np.asarray(v, dtype=np.float64).reshape(4)
    if k == "axis_angle":
        from ...rotation.axis_angle import quat_from_axis_angle

        q = quat_from_axis_angle(np.asarray(v["axis"], dtype=np.float64), v["angle"], degrees=True)
        return "orient", q
    if k == "matrix":  # validated affine rows already
        return "transform", np.asarray(v, dtype=np.float64).reshape(4, 4)
    if k == "shear":
        return "transform", Op(k, v).matrix()
    raise XformtreeError(f"op kind {k!r} has no USD xformOp")


def usd_ops(ops: Sequence[Op], about_suffix: str = "about") -> list[UsdOp]:
    """The USD ops reproducing ``ops[0]·…·ops[n-1]`` (explicit stack, no recursion).

    ``about p: X`` becomes ``translate:<about_suffix>``, X's ops, and the inverted
    translate (one shared attribute, ``pair``); an inverted ``about`` becomes
    ``T(p)·X⁻¹·T(-p)``: X's ops reversed, each inverted.
    """
    out: list[UsdOp] = []
    pairs = 0
    # Items: (op, flipped) or ("close", pair number, point).
    stack: list[tuple[Any, ...]] = [(op, False) for op in reversed(ops)]
    while stack:
        item = stack.pop()
        if item[0] == "close":
            out.append(UsdOp("translate", item[2], True, about_suffix, pair=item[1]))
            continue
        op, flipped = item
        if op.kind != "about":
            kind, value = _leaf(op)
            out.append(UsdOp(kind, value, op.invert != flipped))
            continue
        flip = flipped != op.invert
        p = np.asarray(op.value, dtype=np.float64).reshape(3)
        out.append(UsdOp("translate", p, False, about_suffix, pair=pairs))
        stack.append(("close", pairs, p))
        pairs += 1
        inner = op.ops[::-1] if flip else op.ops
        stack.extend((o, flip) for o in reversed(inner))
    return out


def _keyed_ops(track: Track, time: float | None) -> list[UsdOp]:
    """A keyed frame: ``T(t)·T(p)·R·S·T(-p)`` with time samples (or sampled at ``time``)."""
    times = np.asarray(track.times, dtype=np.float64)
    if time is not None:
        c = TrackSet([track]).channels(time)
        chans = {
            k: (None if getattr(track, k) is None else c[k][0])
            for k in ("translate", "rotation", "scale", "pivot")
        }

        def op(kind: str, name: str) -> UsdOp:
            return UsdOp(kind, chans[name])

    else:
        if track.interpolation != "slerp" and track.rotation is not None:
            raise XformtreeError(
                f"{track.interpolation} rotation keys have no USD form (USD slerps orient "
                "samples): expected the scene written at one time"
            )
        chans = {k: getattr(track, k) for k in ("translate", "rotation", "scale", "pivot")}

        def op(kind: str, name: str) -> UsdOp:
            values = np.asarray(chans[name], dtype=np.float64)
            if name == "rotation":
                values = values / np.linalg.norm(values, axis=1, keepdims=True)
            return UsdOp(kind, values[0], samples=(times, values))

    out: list[UsdOp] = []
    if chans["translate"] is not None:
        out.append(op("translate", "translate"))
    pivot = None
    if chans["pivot"] is not None:
        pivot = op("translate", "pivot")
        pivot.suffix, pivot.pair = "pivot", 0
        out.append(pivot)
    if chans["rotation"] is not None:
        out.append(op("orient", "rotation"))
    if chans["scale"] is not None:
        out.append(op("scale", "scale"))
    if pivot is not None:
        out.append(UsdOp("translate", pivot.value, True, "pivot", pivot.samples, pair=0))
    return out


def frame_usd_ops(frame: Frame, time: float | None = None) -> list[UsdOp]:
    """The USD ops of one frame (TRS pivots as ``translate:pivot``; keyframes as samples,
    or as static values at ``time`` when it is given)."""
    if frame.track is not None:
        return _keyed_ops(frame.track, time)
    ops = frame.ops
    if frame.form == "usd":  # a USD prim's ops: those USD applies (no reset: not a YAML op)
        if any(getattr(op, "status", "") == "reset" for op in ops):
            raise XformtreeError("!resetXformStack! is not written back to USD by convert")
        ops = [op for op in ops if getattr(op, "contributes", True)]
    return usd_ops(ops, "pivot" if frame.form == "trs" else "about")


def _op_names(ops: Sequence[UsdOp]) -> tuple[list[str], list[str]]:
    """(attribute name of each op, xformOpOrder tokens): distinct names, pairs shared."""
    used: set[str] = set()
    pair_name: dict[int, str] = {}
    names: list[str] = []
    order: list[str] = []
    for op in ops:
        name = pair_name.get(op.pair) if op.pair >= 0 else None
        if name is None:
            base = f"xformOp:{op.type}"
            name = f"{base}:{op.suffix}" if op.suffix else base
            k = 1
            while name in used:
                k += 1
                name = f"{base}:{op.suffix or 'op'}{k}"
            used.add(name)
            if op.pair >= 0:
                pair_name[op.pair] = name
        names.append(name)
        order.append(f"!invert!{name}" if op.invert else name)
    return names, order


# --------------------------------------------------------------------------------------------
# pxr values (the one transpose)


def gf_matrix(m: Array) -> Any:
    """GfMatrix4d of our column-vector matrix: USD's row-vector layout is the transpose."""
    from pxr import Gf

    return Gf.Matrix4d(np.asarray(m, dtype=np.float64).T.tolist())


def _gf_value(op_type: str, value: Any) -> Any:
    from pxr import Gf

    if op_type == "transform":
        return gf_matrix(value)
    if op_type == "orient":
        w, x, y, z = (float(c) for c in value)
        return Gf.Quatd(w, x, y, z)
    if _VALUE_TYPE[op_type] == "Double":
        return float(value)
    return Gf.Vec3d(*(float(c) for c in value))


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
        self.mesh_cache: dict[str, Any] = {}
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
        names, order = _op_names(ops)
        written: set[str] = set()
        animated = False
        for op, name in zip(ops, names, strict=True):
            if name in written:
                continue
            written.add(name)
            a = self.attr(spec, name, _VALUE_TYPE[op.type], _gf_value(op.type, op.value))
            if op.samples is not None:
                animated = True
                times, values = op.samples
                for t, v in zip(times.tolist(), values, strict=True):
                    self.layer.SetTimeSample(a.path, t, _gf_value(op.type, v))
                self.times.extend((float(times[0]), float(times[-1])))
        self.summary.animated_frames += animated
        self.attr(spec, "xformOpOrder", "TokenArray", Vt.TokenArray(order), uniform=True)

    def load_mesh(self, path: str, f: Frame) -> Any:
        mesh = self.mesh_cache.get(path)
        if mesh is None:
            from ...mesh.formats import merge_meshes, read_mesh_file

            if not os.path.exists(path):
                src = f.source
                raise XformtreeError(
                    f"frame {f.path}: mesh file {path} does not exist (convert needs every mesh)",
                    file=src[0] if src else None,
                    line=src[1] if src else None,
                    col=src[2] if src else None,
                )
            asset = read_mesh_file(path)
            mesh = self.mesh_cache[path] = merge_meshes(asset.meshes, Path(path).stem)
        return mesh

    def author_mesh(self, spec: Any, path: str, f: Frame) -> None:
        from pxr import Vt

        m = self.load_mesh(path, f)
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
