"""Scene -> YAML scene text in the ``ops`` form (SPEC.md, "YAML scenes").

Every frame is written with ``ops`` (``M = ops[0]·ops[1]·…·ops[n-1]``, column vectors,
angles in degrees, quaternions w x y z, ``matrix`` ops as rows with the translation in the
last column), one op per op of the scene model; keyed frames as ``keyframes`` with
``translate``/``orient``/``scale``/``pivot`` keys (the unit quaternions the scene model
SLERPs), or as static ops at one ``time`` when it is given. Numbers are written in their
shortest round-trip form (``repr``), so reading the file back gives the same doubles.
Frames are nested as ``children`` (depth-first, in scene order); prototypes are written
back when the instancing is known. The text is built with explicit stacks: no recursion
limit on depth. Mesh paths are relative to the output file's folder.

A USD scene (``form == "usd"`` frames, :mod:`xformtree.io.usd.read`) is written as USD
composes it:

- one op per xformOp that contributes (its name as a comment; ``!invert!`` as
  ``invert: true``; ``transform`` as ``matrix`` rows); an orient whose quaternion is not
  unit as the unit quaternion of the rotation USD makes of it (GfRotation: 2·acos(w) about
  the imaginary part);
- an animated prim as keyframes when its ops are the TRS layout ``[translate?,
  translate:P?, orient | rotateX/Y/Z?, scale?, !invert!translate:P?]``, keyed at every
  sample time of any of them (rotateX/Y/Z keys densified so no step reaches 120 degrees:
  SLERP then follows USD's linear angle). Other animation (matrix ops, several rotation
  axes, scale before rotate, blocked values, held interpolation) cannot be held exactly
  and is an error that suggests ``time``;
- ``!resetXformStack!`` as a ``matrix`` op undoing the parent's world matrix (exact while
  no ancestor moves; otherwise an error that suggests ``time``);
- prims between frames (Scope and other non-xformable prims) as identity frames, so every
  path is kept; instances (their prototype's subtree) as YAML prototypes;
- each Mesh prim exported in its own space to ``<OUT stem>_meshes/<prim path>.<format>``.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from ...scene.model import Scene
from ...transform.keyframes import Track, TrackSet
from ...transform.ops import Op
from .. import atomic, outputs
from ..usd.read import usd_orient_quat
from ..usd.write import PrototypeInfo

__all__ = ["YAML_EXTENSIONS", "YamlWriteSummary", "scene_yaml", "write_yaml"]

Array = NDArray[np.float64]

YAML_EXTENSIONS = (".yaml", ".yml")

_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_RESERVED = frozenset(
    "true True TRUE false False FALSE null Null NULL y Y n N yes Yes YES no No NO on On ON "
    "off Off OFF".split()
)


@dataclass
class YamlWriteSummary:
    """What was written: counts, the mesh files exported, warnings to pass on."""

    path: str
    frames: int = 0
    entries: int = 0
    meshes: int = 0
    prototypes: int = 0
    keyed_frames: int = 0
    mesh_files: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _num(x: Any) -> str:
    """Shortest round-trip text of a finite number (integral values without ``.0``)."""
    f = float(x)
    if not np.isfinite(f):
        raise XformtreeError(f"cannot write the non-finite number {f!r} in a YAML scene")
    if f.is_integer() and abs(f) < 1e16:
        return str(int(f))
    return repr(f)


def _vec(v: Any) -> str:
    return "[" + ", ".join(_num(x) for x in np.asarray(v, dtype=np.float64).ravel()) + "]"


def _name(name: str, path: str) -> str:
    if not _NAME_RE.match(name):
        raise XformtreeError(
            f"prim {path}: the name {name!r} is not a YAML frame name ([A-Za-z_][A-Za-z0-9_]*)",
            prim=path,
        )
    return json.dumps(name) if name in _RESERVED else name


def _op_value(op: Op) -> str:
    """The op's value as YAML flow text (degrees, w x y z, rows)."""
    k, v = op.kind, op.value
    if k in ("translate", "about") or (k.startswith("rotate_") and len(k) == 10):
        return _vec(v)
    if k == "scale":
        return _num(v) if np.ndim(v) == 0 else _vec(v)
    if k in ("rotate_x", "rotate_y", "rotate_z"):
        return _num(v)
    if k == "orient":
        q = np.asarray(v, dtype=np.float64)
        return _vec(q / np.linalg.norm(q))
    if k == "euler":
        return f"{{angles: {_vec(v['angles'])}, seq: {json.dumps(str(v['seq']))}}}"
    if k == "axis_angle":
        return f"{{axis: {_vec(v['axis'])}, angle: {_num(v['angle'])}}}"
    if k == "shear":
        return "{" + ", ".join(f"{key}: {_num(val)}" for key, val in v.items()) + "}"
    if k == "matrix":
        rows = np.asarray(v, dtype=np.float64).reshape(4, 4)
        return "[" + ", ".join(_vec(r) for r in rows) + "]"
    raise XformtreeError(f"op kind {k!r} has no YAML form")


def _op_comment(op: Op) -> str:
    name = getattr(op, "usd_name", None) or getattr(op, "name", None)
    if not isinstance(name, str) or not name:
        return ""
    return f"  # {'!invert!' if op.invert else ''}{name}"


def _op_lines(ops: Sequence[Op], indent: str, out: list[str]) -> None:
    """``- kind: value`` lines (``about`` nested, ``invert: true`` kept); explicit stack."""
    stack: list[tuple[Sequence[Op], int, str]] = [(ops, 0, indent)]
    while stack:
        seq, i, ind = stack.pop()
        if i == len(seq):
            continue
        stack.append((seq, i + 1, ind))
        op = seq[i]
        out.append(f"{ind}- {op.kind}: {_op_value(op)}{_op_comment(op)}")
        if op.invert:
            out.append(f"{ind}  invert: true")
        if op.kind == "about":
            if op.ops:
                out.append(f"{ind}  ops:")
                stack.append((op.ops, 0, ind + "    "))
            else:
                out.append(f"{ind}  ops: []")


def _keyframe_lines(tr: Track, indent: str, out: list[str]) -> None:
    times = np.asarray(tr.times, dtype=np.float64)
    chans = [(k, getattr(tr, k)) for k in ("translate", "rotation", "scale", "pivot")]
    chans = [(k, np.asarray(v, dtype=np.float64)) for k, v in chans if v is not None]
    if tr.interpolation != "slerp":
        out.append(f"{indent}interpolation: {tr.interpolation}")
    out.append(f"{indent}keyframes:")
    for j, t in enumerate(times.tolist()):
        parts = [f"time: {_num(t)}"]
        for k, v in chans:
            row = v[j] / np.linalg.norm(v[j]) if k == "rotation" else v[j]
            parts.append(f"{'orient' if k == 'rotation' else k}: {_vec(row)}")
        out.append(f"{indent}  - {{{', '.join(parts)}}}")


def _static_keyed_ops(tr: Track, time: float) -> list[Op]:
    """A keyed frame's transform at ``time`` as ops: translate, about pivot [orient, scale]."""
    from ...transform.ops import trs_ops

    c = TrackSet([tr]).channels(time)
    rot = Op("orient", tuple(c["rotation"][0].tolist())) if tr.rotation is not None else None
    return trs_ops(
        None if tr.translate is None else c["translate"][0],
        rot,
        None if tr.scale is None else c["scale"][0],
        None if tr.pivot is None else c["pivot"][0],
    )


@dataclass
class _Out:
    """A frame as it is written: ``ops`` (static) or ``track`` (keyframes), ``mesh`` (a file,
    or ``usd:<prim path>`` to export), ``instance`` (a prototype name), ``note`` (a comment)."""

    name: str
    path: str
    parent: int
    ops: list[Op]
    track: Track | None = None
    mesh: str | None = None
    instance: str | None = None
    note: str | None = None


def _scene_frames(scene: Scene, time: float | None) -> list[_Out]:
    """The frames of a YAML (or array-built) scene, as they are written."""
    out: list[_Out] = []
    for f in scene.frames:
        track = f.track if time is None else None
        ops = (
            f.ops if f.track is None else ([] if time is None else _static_keyed_ops(f.track, time))
        )
        out.append(_Out(f.name, f.path, f.parent, list(ops), track, f.mesh, f.instance_of))
    return out


class _Emitter:
    def __init__(
        self,
        frames: list[_Out],
        out_dir: Path,
        prototypes: Mapping[str, PrototypeInfo],
        mesh_file: Callable[[_Out], str | None],
        summary: YamlWriteSummary,
    ) -> None:
        self.frames = frames
        self.out_dir = out_dir
        self.protos = prototypes
        self.mesh_file = mesh_file
        self.summary = summary
        self.kids: list[list[int]] = [[] for _ in frames]
        self.roots: list[int] = []
        for i, f in enumerate(frames):
            (self.kids[f.parent] if f.parent >= 0 else self.roots).append(i)
        self.proto_first: dict[str, int] = {}

    def rel(self, mesh: str) -> str:
        p = Path(mesh)
        try:
            return Path(os.path.relpath(p, self.out_dir)).as_posix()
        except ValueError:  # another drive (Windows)
            return p.as_posix()

    def split(self, i: int) -> tuple[list[int], list[int], PrototypeInfo | None]:
        """(children from the frame's prototype, its own children, the prototype)."""
        f = self.frames[i]
        info = self.protos.get(f.instance) if f.instance is not None else None
        kids = self.kids[i]
        if info is None:
            return [], kids, None
        self.proto_first.setdefault(f.instance, i)  # type: ignore[arg-type]
        return kids[: info.children], kids[info.children :], info

    def mesh_line(self, f: _Out, indent: str, out: list[str]) -> None:
        mesh = self.mesh_file(f)
        if mesh is not None:
            self.summary.meshes += 1
            out.append(f"{indent}mesh: {json.dumps(self.rel(mesh))}")

    def entries(self, items: list[int], indent: str, out: list[str]) -> None:
        """Frame entries, nested (explicit stack of (frame, indent): no recursion)."""
        stack: list[tuple[int, str]] = [(i, indent) for i in reversed(items)]
        while stack:
            i, ind = stack.pop()
            f = self.frames[i]
            self.summary.entries += 1
            _, own, info = self.split(i)
            if f.note:
                out.append(f"{ind}# {f.note}")
            out.append(f"{ind}- name: {_name(f.name, f.path)}")
            body = ind + "  "
            if info is not None:
                out.append(f"{body}instance: {f.instance}")
            if f.track is not None:
                self.summary.keyed_frames += 1
                _keyframe_lines(f.track, body, out)
            elif f.ops:
                out.append(f"{body}ops:")
                _op_lines(f.ops, body + "  ", out)
            else:
                out.append(f"{body}ops: []")
            if not (info is not None and info.has_mesh):
                self.mesh_line(f, body, out)
            if own:
                out.append(f"{body}children:")
                stack.extend((k, body + "  ") for k in reversed(own))

    def document(self, up_axis: str, meters_per_unit: float, comment: str | None) -> str:
        out: list[str] = []
        if comment:
            out.extend(f"# {ln}".rstrip() for ln in comment.splitlines())
        out.append("xformtree: 1")
        out.append(f"up_axis: {up_axis}")
        out.append(f"meters_per_unit: {_num(meters_per_unit)}")
        body: list[str] = []
        self.entries(self.roots, "  ", body)
        protos: list[str] = []
        done = 0
        # Prototypes in order of first use; writing one can find more (nested instancing).
        while done < len(self.proto_first):
            name = list(self.proto_first)[done]
            done += 1
            first = self.proto_first[name]
            proto_kids, _, info = self.split(first)
            protos.append(f"  {name}:")
            n_meshes = self.summary.meshes
            if info is not None and info.has_mesh:
                self.mesh_line(self.frames[first], "    ", protos)
            if proto_kids:
                protos.append("    children:")
                self.entries(proto_kids, "      ", protos)
            elif self.summary.meshes == n_meshes:
                protos.append("    children: []")
        self.summary.prototypes = done
        if protos:
            out.append("prototypes:")
            out.extend(protos)
        if body:
            out.append("frames:")
            out.extend(body)
        else:
            out.append("frames: []")
        return "\n".join(out) + "\n"


def _file_mesh(f: _Out) -> str | None:
    if f.mesh is not None and f.mesh.startswith(_USD_MESH):
        raise XformtreeError(f"frame {f.path}: its mesh is a USD prim: write_yaml exports it")
    return f.mesh


def scene_yaml(
    scene: Scene,
    out_dir: str | os.PathLike[str],
    *,
    time: float | None = None,
    prototypes: Mapping[str, PrototypeInfo] | None = None,
    comment: str | None = None,
) -> tuple[str, YamlWriteSummary]:
    """The YAML text of a YAML (or array-built) scene, mesh paths relative to ``out_dir``.

    ``time``: keyed frames as static ops at that time instead of keyframes. ``prototypes``:
    the instancing to write back (else instanced subtrees are written out in full). USD
    scenes need their meshes exported: :func:`write_yaml` does that.
    """
    summary = YamlWriteSummary("", frames=len(scene))
    em = _Emitter(
        _scene_frames(scene, time), Path(out_dir), dict(prototypes or {}), _file_mesh, summary
    )
    return em.document(scene.up_axis, scene.meters_per_unit, comment), summary


# --------------------------------------------------------------------------------------------
# USD scenes


_USD_MESH = "usd:"
_PASS = "not xformable in USD, passes its parent's transform through"
_TRS_ROTATIONS = ("orient", "rotateX", "rotateY", "rotateZ")


def _suffix(name: str) -> str:
    parts = name.split(":", 2)
    return parts[2] if len(parts) == 3 else ""


def _trs_pattern(ops: Sequence[Any]) -> dict[str, int] | None:
    """Positions of the TRS channels when the ops are ``[translate?, (translate:P,)?
    rotation?, scale?, (!invert!translate:P)?]`` (rotation: orient or one rotateX/Y/Z), the
    only layout YAML keyframes can hold; else None."""
    if any(op.status != "ok" and op.status != "no-value" for op in ops):
        return None
    types = [op.op_type for op in ops]
    inv = [op.invert for op in ops]
    found: dict[str, int] = {}
    lo, hi = 0, len(ops)
    if hi >= 2 and types[-1] == "translate" and inv[-1]:
        name = ops[-1].name
        pivot = next((k for k in range(hi - 1) if ops[k].name == name and not inv[k]), None)
        if pivot is None:
            return None
        found["pivot"] = pivot
        pre = ops[:pivot]
        if len(pre) > 1 or (pre and (types[0] != "translate" or inv[0])):
            return None
        if pre:
            found["translate"] = 0
        lo, hi = pivot + 1, hi - 1
    elif hi and types[0] == "translate" and not inv[0]:
        found["translate"] = 0
        lo = 1
    k = lo
    if k < hi and types[k] in _TRS_ROTATIONS and not inv[k]:
        found["rotation"] = k
        k += 1
    if k < hi and types[k] == "scale" and not inv[k]:
        found["scale"] = k
        k += 1
    return found if k == hi else None


def _axis_quat(axis: str, degrees: Array) -> Array:
    from ...rotation.axis_angle import quat_from_axis_angle

    vec = np.zeros(3)
    vec["XYZ".index(axis)] = 1.0
    return quat_from_axis_angle(np.broadcast_to(vec, (len(degrees), 3)), degrees, degrees=True)


class _UsdFrames:
    """The frames of a USD scene as they are written (see :func:`write_yaml`)."""

    def __init__(self, scene: Any, time: float | None) -> None:
        from pxr import Usd, UsdGeom

        self.Usd, self.UsdGeom = Usd, UsdGeom
        self.scene = scene
        self.time = time
        self.file = scene.source or ""
        self.warnings: list[str] = []
        stage = scene.stage
        self.held = stage.GetInterpolationType() == Usd.InterpolationTypeHeld
        any_samples = time is None and any(
            layer.ListAllTimeSamples() for layer in stage.GetUsedLayers()
        )
        frames = scene.frames
        self.animated = np.zeros(len(frames), dtype=bool)
        if any_samples:
            for i, f in enumerate(frames):
                if getattr(f, "xformable", True):
                    prim = stage.GetPrimAtPath(f.path)
                    self.animated[i] = bool(UsdGeom.Xformable(prim).GetTimeSamples())
        # An ancestor is animated: compose down the parents (frames are depth-first).
        self.moving = self.animated.copy()
        parents = scene.parents
        for i in range(len(frames)):
            p = int(parents[i])
            if p >= 0 and self.moving[p]:
                self.moving[i] = True

    def fail(self, path: str, message: str) -> XformtreeError:
        return XformtreeError(message, file=self.file, prim=path)

    def build(self) -> tuple[list[_Out], dict[str, PrototypeInfo]]:
        scene = self.scene
        frames = scene.frames
        out: list[_Out] = []
        index: dict[str, int] = {}  # path -> position in out
        proto_names: dict[str, str] = {}
        for i, f in enumerate(frames):
            parent_path = frames[f.parent].path if f.parent >= 0 else ""
            parent = index.get(parent_path, -1)
            # Prims between the frame and its xformable parent (Scope…): identity frames.
            between = f.path[len(parent_path) + 1 :].split("/")[:-1]
            prefix = parent_path
            for name in between:
                prefix = f"{prefix}/{name}"
                got = index.get(prefix)
                if got is None:
                    got = index[prefix] = len(out)
                    out.append(_Out(name, prefix, parent, [], note="prim: " + _PASS))
                parent = got
            index[f.path] = len(out)
            item = _Out(f.name, f.path, parent, [], mesh=f.mesh)
            if not getattr(f, "xformable", True):
                item.note = f"{getattr(f, 'prim_type', '') or 'typeless'} prim: " + _PASS
            if f.instance_of is not None:
                name = proto_names.get(f.instance_of)
                if name is None:
                    name = proto_names[f.instance_of] = f"prototype_{len(proto_names) + 1}"
                item.instance = name
            if self.animated[i]:
                item.track = self.track(i, f)
            else:
                item.ops = self.static_ops(i, f)
            out.append(item)
        # Every descendant of a USD instance comes from its prototype.
        counts = [0] * len(out)
        for o in out:
            if o.parent >= 0:
                counts[o.parent] += 1
        protos: dict[str, PrototypeInfo] = {}
        for j, o in enumerate(out):
            if o.instance is not None:
                protos.setdefault(o.instance, PrototypeInfo(counts[j], False))
        return out, protos

    def static_ops(self, i: int, f: Any) -> list[Op]:
        ops = f.ops if self.time is None else f.ops_at(self.time)
        out: list[Op] = []
        for op in ops:
            if op.status == "reset":
                out.append(self.reset_op(i, f))
            elif op.contributes:
                out.append(self.non_unit_orient(op) if op.kind == "orient" else op)
        return out

    def non_unit_orient(self, op: Any) -> Op:
        """An orient op whose authored quaternion is not unit: USD turns it into the
        rotation by 2·acos(w) about the imaginary part (GfRotation), not into the normalized
        quaternion's, so that rotation's unit quaternion is written."""
        q = np.asarray(_authored(op), dtype=np.float64)
        if abs(float(np.dot(q, q)) - 1.0) <= 4e-16:
            return op
        value = tuple(usd_orient_quat(q).tolist())
        return _NamedOp("orient", value, op.invert, name=f"{op.name} (as USD reads |q| != 1)")

    def reset_op(self, i: int, f: Any) -> Op:
        """``!resetXformStack!``: YAML has none, so the parent's world matrix is undone by a
        ``matrix`` op (world = local, as USD) — exact while the parents do not move."""
        from ...transform import affine

        p = int(self.scene.parents[i])
        if p < 0:
            return _NamedOp("matrix", _IDENTITY, name="!resetXformStack! (a root)")
        if self.moving[p]:
            raise self.fail(
                f.path,
                "!resetXformStack! under animated parents: YAML has no reset, and undoing the "
                "parents' transform with one matrix holds at one time only (use --time T)",
            )
        try:
            inv = affine.invert(self.scene.world(self.time)[p])
        except XformtreeError:
            raise self.fail(
                f.path, "!resetXformStack! under a singular parent transform: cannot undo it"
            ) from None
        self.warnings.append(
            f"{self.file}: {f.path}: !resetXformStack! written as a matrix op that undoes the "
            "parent's world matrix (YAML has no reset)"
        )
        rows = tuple(map(tuple, inv.tolist()))
        return _NamedOp("matrix", rows, name="!resetXformStack! (the parent's world undone)")

    def track(self, i: int, f: Any) -> Track:
        """An animated prim as keyframes: exact when its ops are the TRS layout (translate,
        pivot, orient or one rotateX/Y/Z, scale), each sampled where any has a sample."""
        ops = f.ops
        names = [op.op_name for op in ops]
        pattern = _trs_pattern(ops)
        if pattern is None or self.held:
            why = "held interpolation" if self.held else "ops " + ", ".join(names)
            raise self.fail(
                f.path,
                f"time-sampled xformOps ({why}) that YAML keyframes cannot hold exactly: "
                "keyframes are translate, pivot, a rotation (orient or one rotateX/Y/Z) and "
                "scale in that order, interpolated linearly (rotation by SLERP); use --time T "
                "to write the scene as it is at one time",
            )
        Usd, UsdGeom = self.Usd, self.UsdGeom
        prim = self.scene.stage.GetPrimAtPath(f.path)
        usd_ops = UsdGeom.Xformable(prim).GetOrderedXformOps()
        times = sorted({t for op in usd_ops for t in op.GetTimeSamples()})
        for op, xop in zip(ops, usd_ops, strict=False):
            if xop.GetNumTimeSamples() and op.has_default:
                first = xop.Get(Usd.TimeCode(times[0]))
                if xop.Get(Usd.TimeCode.Default()) != first:
                    self.warnings.append(
                        f"{self.file}: {f.path}: {op.op_name} has a default value unlike its "
                        "first time sample: YAML keyframes keep the samples"
                    )
            elif xop.GetNumTimeSamples():
                self.warnings.append(
                    f"{self.file}: {f.path}: {op.op_name} has only time samples (at USD's "
                    "default time it contributes nothing): YAML keyframes start at its first "
                    "sample"
                )
        rot = pattern.get("rotation")
        rot_type = ops[rot].op_type if rot is not None else None
        if rot_type is not None and rot_type != "orient":
            times = self.densify(f, rot, times)
        values = [f.ops_at(t) for t in times]
        for t, vals in zip(times, values, strict=True):
            for k in pattern.values():
                if vals[k].status != "ok":
                    raise self.fail(
                        f.path,
                        f"{vals[k].op_name} has no value at time {_num(t)} (blocked): YAML "
                        "keyframes cannot hold that; use --time T",
                    )

        def chan(name: str) -> Array | None:
            k = pattern.get(name)
            if k is None:
                return None
            return np.array([_authored(vals[k]) for vals in values], dtype=np.float64)

        rotation = chan("rotation")
        if rotation is not None and rot_type != "orient":
            rotation = _axis_quat(rot_type[-1], rotation)  # type: ignore[index]
        elif rotation is not None:
            off = float(np.abs(np.einsum("ij,ij->i", rotation, rotation) - 1.0).max())
            if off > _UNIT_TOL.get(ops[rot].precision, 1e-12):  # type: ignore[index]
                self.warnings.append(
                    f"{self.file}: {f.path}: {ops[rot].op_name} samples are not unit "  # type: ignore[index]
                    f"quaternions (|q|² off by up to {off:.2g}): the keys are USD's rotations "
                    "of them, but between keys USD slerps the raw values"
                )
            rotation = usd_orient_quat(rotation)
        return Track(
            times=np.asarray(times, dtype=np.float64),
            translate=chan("translate"),
            rotation=rotation,
            scale=chan("scale"),
            pivot=chan("pivot"),
        )

    def densify(self, f: Any, k: int, times: list[float]) -> list[float]:
        """Times with extra keys where a rotateX/Y/Z angle moves by 120 degrees or more
        between two keys, so SLERP (the shortest arc) follows USD's linear angle."""
        angles = [_value_if_ok(f.ops_at(t)[k]) for t in times]
        out = [times[0]]
        for j in range(1, len(times)):
            a0, a1 = angles[j - 1], angles[j]
            if a0 is not None and a1 is not None:
                n = int(abs(a1 - a0) // 120.0) + 1
                out.extend(times[j - 1] + (times[j] - times[j - 1]) * m / n for m in range(1, n))
            out.append(times[j])
        return out


_IDENTITY = tuple(tuple(float(i == j) for j in range(4)) for i in range(4))
#: |q|² - 1 beyond which an authored orient is not a unit quaternion, per precision.
_UNIT_TOL = {"double": 1e-12, "float": 1e-6, "half": 2e-3}


def _authored(op: Any) -> Any:
    """A USD op's value as authored (the reader's ``authored``, else its ``value``)."""
    authored = getattr(op, "authored", None)
    return op.value if authored is None else authored


def _value_if_ok(op: Any) -> Any:
    return op.value if op.status == "ok" else None


@dataclass(frozen=True)
class _NamedOp(Op):
    """An op written with a comment naming where it comes from."""

    name: str = ""


# --------------------------------------------------------------------------------------------
# writing


def _mesh_files(out: Path, fmt: str) -> tuple[Path, Callable[[str], Path]]:
    folder = out.parent / f"{out.stem}_meshes"

    def file_of(prim_path: str) -> Path:
        return folder.joinpath(*prim_path.strip("/").split("/")).with_suffix(f".{fmt}")

    return folder, file_of


def _export_meshes(
    stage: Any, source: str, plan: dict[str, Path], opts: atomic.WriteOptions, written: list[Path]
) -> None:
    """Write each USD Mesh prim of ``plan`` (prim path -> file) in its own local space."""
    from pxr import UsdGeom

    from ...mesh.formats import Asset, usd_mesh_from_prim, write_mesh_file

    for prim_path, file in plan.items():
        prim = stage.GetPrimAtPath(prim_path)
        mesh = usd_mesh_from_prim(UsdGeom.Mesh(prim), Path(source))
        if mesh is None:
            raise XformtreeError("a Mesh prim without points", file=source, prim=prim_path)
        file.parent.mkdir(parents=True, exist_ok=True)
        write_mesh_file(Asset([mesh.replace(name=prim.GetName())]), file, opts=opts)
        written.append(file)


def write_yaml(
    scene: Scene,
    path: str | os.PathLike[str],
    *,
    time: float | None = None,
    prototypes: Mapping[str, PrototypeInfo] | None = None,
    mesh_format: str = "usdc",
    opts: atomic.WriteOptions | None = None,
    comment: str | None = None,
) -> YamlWriteSummary:
    """Write ``scene`` as a YAML scene at ``path`` atomically (see :func:`scene_yaml`).

    USD scenes (``form == "usd"``): one op per contributing xformOp (its name as a comment),
    an animated prim as keyframes when its ops have the TRS layout (else an error that
    suggests ``time``), ``!resetXformStack!`` as a matrix op undoing the parent (static
    parents only), prims between frames (Scope…) as identity frames so paths are kept, USD
    instances as prototypes, and each Mesh prim exported, in its own space, to
    ``<OUT stem>_meshes/<prim path>.<mesh_format>`` (usdc by default: polygons, normals,
    UVs and face sets kept). Files written before a failure are removed again.
    """
    opts = opts or atomic.WriteOptions()
    out = Path(path)
    if out.suffix.lower() not in YAML_EXTENSIONS:
        raise XformtreeError(
            f"cannot write {out.suffix or 'a file without extension'} as YAML: expected "
            f"{', '.join(YAML_EXTENSIONS)}",
            file=str(out),
        )
    summary = YamlWriteSummary(str(out), frames=len(scene))
    out_dir = out.parent.resolve()
    is_usd = any(f.form == "usd" for f in scene.frames[:1])
    plan: dict[str, Path] = {}
    if is_usd:
        from ...mesh.formats import format_of

        fmt = format_of(f"x.{mesh_format}")
        if fmt.write is None:
            raise XformtreeError(f"cannot write {mesh_format} meshes: choose another format")
        usd = _UsdFrames(scene, time)
        frames, protos = usd.build()
        summary.warnings.extend(usd.warnings)
        _, file_of = _mesh_files(out, fmt.name)

        def mesh_file(f: _Out) -> str | None:
            if f.mesh is None:
                return None
            if not f.mesh.startswith(_USD_MESH):
                return f.mesh
            prim_path = f.mesh[len(_USD_MESH) :]
            file = plan.setdefault(prim_path, file_of(prim_path))
            return str(file.resolve())

    else:
        frames, protos, mesh_file = _scene_frames(scene, time), dict(prototypes or {}), _file_mesh
    em = _Emitter(frames, out_dir, protos, mesh_file, summary)
    text = em.document(scene.up_axis, scene.meters_per_unit, comment)
    written: list[Path] = []
    try:
        if plan:
            meshes = list(plan.values())
            outputs.refuse_reads(meshes, outputs.ReadFiles(outputs.scene_files(scene)))
            outputs.existing_outputs(meshes, overwrite=opts.overwrite, what="mesh output")
            _export_meshes(scene.stage, scene.source or "", plan, opts, written)  # type: ignore[attr-defined]
        atomic.write_bytes(out, text.encode("utf-8"), opts)
    except BaseException:
        for file in written:
            with contextlib.suppress(OSError):
                file.unlink()
        raise
    summary.mesh_files = [str(p) for p in written]
    return summary
