"""Scene -> YAML scene text in the ``ops`` form (docs/reference.md, "YAML scenes").

Every frame is written with ``ops`` (``M = ops[0]·ops[1]·…·ops[n-1]``, column vectors,
angles in degrees, quaternions w x y z, ``matrix`` ops as rows with the translation in the
last column), one op per op of the scene model; keyed frames as ``keyframes`` with
``translate``/``orient``/``scale``/``pivot`` keys (the unit quaternions the scene model
SLERPs), or as static ops at one ``time`` when it is given. Numbers are written in their
shortest round-trip form (``repr``), so reading the file back gives the same doubles.
Frames are nested as ``children`` (depth-first, in scene order); prototypes are written
back when the instancing is known. The text is built with explicit stacks: no recursion
limit on depth. Mesh paths are relative to the output file's folder.

Any scene is written the same way, from the scene contract alone
(:mod:`xformtree.io.yaml.write_frames`): one op per op that contributes (a reader's op name
as a comment), animated frames of other readers as keyframes via ``Frame.keyframes()``
(USD's TRS-layout time samples; otherwise an error that suggests ``time``), an op that
resets the parent's transform as a ``matrix`` op undoing it, instancing from the caller or
``Scene.prototypes``, and mesh sources that live in the scene file (USD Mesh prims)
exported in their frame's space to ``<OUT stem>_meshes/<frame path>.<format>``.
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
from ...scene.model import PrototypeInfo, Scene
from ...transform.keyframes import Track
from ...transform.ops import Op
from .. import atomic, outputs
from .write_frames import Out, frames_out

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


class _Emitter:
    def __init__(
        self,
        frames: list[Out],
        out_dir: Path,
        prototypes: Mapping[str, PrototypeInfo],
        mesh_file: Callable[[Out], str | None],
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

    def mesh_line(self, f: Out, indent: str, out: list[str]) -> None:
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


def scene_yaml(
    scene: Scene,
    out_dir: str | os.PathLike[str],
    *,
    time: float | None = None,
    prototypes: Mapping[str, PrototypeInfo] | None = None,
    comment: str | None = None,
) -> tuple[str, YamlWriteSummary]:
    """The YAML text of a scene whose meshes are all files, mesh paths relative to
    ``out_dir``.

    ``time``: animated frames as static ops at that time instead of keyframes.
    ``prototypes``: the instancing to write back (else ``scene.prototypes``, else instanced
    subtrees are written out in full). Meshes that live in the scene file (no ``file``)
    need exporting: :func:`write_yaml` does that.
    """
    summary = YamlWriteSummary("", frames=len(scene))
    frames, protos, warns = frames_out(scene, time, prototypes)
    summary.warnings.extend(warns)

    def mesh_file(f: Out) -> str | None:
        if f.mesh is not None and f.mesh.file is None:
            raise XformtreeError(
                f"its mesh {f.mesh.label} lives in the scene file: write_yaml exports it",
                file=scene.source,
                prim=f.path,
            )
        return None if f.mesh is None else f.mesh.file

    em = _Emitter(frames, Path(out_dir), protos, mesh_file, summary)
    return em.document(scene.up_axis, scene.meters_per_unit, comment), summary


# --------------------------------------------------------------------------------------------
# writing


def _mesh_files(out: Path, fmt: str) -> tuple[Path, Callable[[str], Path]]:
    folder = out.parent / f"{out.stem}_meshes"

    def file_of(prim_path: str) -> Path:
        return folder.joinpath(*prim_path.strip("/").split("/")).with_suffix(f".{fmt}")

    return folder, file_of


def _export_meshes(
    plan: dict[str, tuple[Path, Out]],
    opts: atomic.WriteOptions,
    written: list[Path],
    source: str | None,
) -> None:
    """Write each planned mesh source (frame path -> (file, frame)) in its frame's space."""
    from ...mesh.formats import Asset, write_mesh_file

    for file, f in plan.values():
        assert f.mesh is not None
        meshes = f.mesh.load()
        if not meshes:
            raise XformtreeError(f"mesh {f.mesh.label} has no points", file=source, prim=f.path)
        if len(meshes) == 1:
            meshes = [meshes[0].replace(name=f.name)]
        file.parent.mkdir(parents=True, exist_ok=True)
        write_mesh_file(Asset(meshes), file, opts=opts)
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
    """Write ``scene`` (any reader's) as a YAML scene at ``path`` atomically.

    Frames as :func:`~xformtree.io.yaml.write_frames.frames_out` gives them (one op per
    contributing op, its name as a comment; animated frames as keyframes when they can be
    exact, else an error that suggests ``time``; resets as a matrix op undoing the parent;
    prototypes kept). Mesh sources with a file are referenced relative to the output; those
    that live in the scene file (USD Mesh prims) are exported, in their frame's space, to
    ``<OUT stem>_meshes/<frame path>.<mesh_format>`` (usdc by default: polygons, normals,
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
    frames, protos, warns = frames_out(scene, time, prototypes)
    summary.warnings.extend(warns)
    plan: dict[str, tuple[Path, Out]] = {}
    file_of: Callable[[str], Path] | None = None

    def mesh_file(f: Out) -> str | None:
        nonlocal file_of
        if f.mesh is None:
            return None
        if f.mesh.file is not None:
            return f.mesh.file
        if file_of is None:
            from ...mesh.formats import format_of

            fmt = format_of(f"x.{mesh_format}")
            if fmt.write is None:
                raise XformtreeError(f"cannot write {mesh_format} meshes: choose another format")
            _, file_of = _mesh_files(out, fmt.name)
        got = plan.setdefault(f.path, (file_of(f.path), f))
        return str(got[0].resolve())

    em = _Emitter(frames, out_dir, protos, mesh_file, summary)
    text = em.document(scene.up_axis, scene.meters_per_unit, comment)
    written: list[Path] = []
    try:
        if plan:
            meshes = [file for file, _ in plan.values()]
            outputs.refuse_reads(meshes, outputs.ReadFiles(outputs.scene_files(scene)))
            outputs.existing_outputs(meshes, overwrite=opts.overwrite, what="mesh output")
            _export_meshes(plan, opts, written, scene.source)
        atomic.write_bytes(out, text.encode("utf-8"), opts)
    except BaseException:
        for file in written:
            with contextlib.suppress(OSError):
                file.unlink()
        raise
    summary.mesh_files = [str(p) for p in written]
    return summary
