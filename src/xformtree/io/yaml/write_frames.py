"""Any scene's frames as the YAML writer writes them (:func:`frames_out`).

Whatever the reader, each frame becomes: static ops (``frame.ops_at(time)``: ops that do
not contribute left out; an op that resets the parent's transform as a ``matrix`` op
undoing the parent's world matrix, exact while no ancestor moves; an op with a ``name``
keeps it as a comment), or keyframes (the frame's own track, or ``frame.keyframes()`` for
an animated frame of another reader, an XformtreeError when they cannot be exact). Paths
that skip a level (a prim between frames) get identity frames, so every path is kept;
prototypes come from the caller, else from ``scene.prototypes`` (names that are not YAML
names become ``prototype_N``).
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ...errors import XformtreeError, XformtreeWarning
from ...scene.model import Frame, PrototypeInfo, Scene
from ...scene.sources import MeshSource
from ...transform.keyframes import Track, TrackSet
from ...transform.ops import Op

__all__ = ["Out", "frames_out"]

_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_IDENTITY = tuple(tuple(float(i == j) for j in range(4)) for i in range(4))
_BETWEEN = "a prim between frames: passes its parent's transform through"


@dataclass
class Out:
    """A frame as it is written: ``ops`` (static) or ``track`` (keyframes), ``mesh`` (its
    source), ``instance`` (a prototype name), ``note`` (a comment)."""

    name: str
    path: str
    parent: int
    ops: list[Op]
    track: Track | None = None
    mesh: MeshSource | None = None
    instance: str | None = None
    note: str | None = None


@dataclass(frozen=True)
class NamedOp(Op):
    """An op written with a comment naming where it comes from."""

    name: str = ""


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


class _Builder:
    def __init__(self, scene: Scene, time: float | None) -> None:
        self.scene = scene
        self.time = time
        self.file = scene.source or ""
        self.warnings: list[str] = []
        self._moving: np.ndarray | None = None

    def moving(self) -> np.ndarray:
        """Per frame: it or an ancestor is animated (frames are depth-first)."""
        if self._moving is None:
            frames = self.scene.frames
            moving = np.array([f.animated for f in frames], dtype=bool)
            parents = self.scene.parents
            for i in range(len(frames)):
                p = int(parents[i])
                if p >= 0 and moving[p]:
                    moving[i] = True
            self._moving = moving
        return self._moving

    def fail(self, path: str, message: str) -> XformtreeError:
        return XformtreeError(message, file=self.file, prim=path)

    def static_ops(self, i: int, f: Frame) -> list[Op]:
        ops = f.ops if self.time is None else f.ops_at(self.time)
        out: list[Op] = []
        for op in ops:
            if op.resets:
                out.append(self.reset_op(i, f))
            elif op.contributes:
                out.append(self.applied_orient(op) if op.kind == "orient" else op)
        return out

    @staticmethod
    def applied_orient(op: Op) -> Op:
        """An orient op whose authored quaternion differs from the one it applies (USD's
        non-unit orient: the rotation by 2·acos(w) about the imaginary part): the applied
        unit quaternion is written, with a comment saying so."""
        authored = getattr(op, "authored", None)
        if authored is None:
            return op
        q = np.asarray(authored, dtype=np.float64)
        if abs(float(np.dot(q, q)) - 1.0) <= 4e-16:
            return op
        name = getattr(op, "name", "") or "orient"
        return NamedOp("orient", op.value, op.invert, name=f"{name} (as USD reads |q| != 1)")

    def reset_op(self, i: int, f: Frame) -> Op:
        """An op dropping the parent's transform: YAML has none, so the parent's world
        matrix is undone by a ``matrix`` op (world = local) — exact while the parents do
        not move."""
        from ...transform import affine

        p = int(self.scene.parents[i])
        if p < 0:
            return NamedOp("matrix", _IDENTITY, name="!resetXformStack! (a root)")
        if self.time is None and self.moving()[p]:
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
        return NamedOp("matrix", rows, name="!resetXformStack! (the parent's world undone)")

    def item(self, i: int, f: Frame, parent: int) -> Out:
        item = Out(f.name, f.path, parent, [], mesh=f.mesh, note=f.note)
        if f.track is not None:
            if self.time is None:
                item.track = f.track
            else:
                item.ops = _static_keyed_ops(f.track, self.time)
        elif self.time is None and f.animated:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", XformtreeWarning)
                item.track = f.keyframes()
            self.warnings += [
                str(w.message) for w in caught if issubclass(w.category, XformtreeWarning)
            ]
        if item.track is None and not item.ops:
            item.ops = self.static_ops(i, f)
        return item


def frames_out(
    scene: Scene, time: float | None, prototypes: Mapping[str, PrototypeInfo] | None
) -> tuple[list[Out], dict[str, PrototypeInfo], list[str]]:
    """(frames as written, prototypes by written name, warnings): see the module docstring."""
    b = _Builder(scene, time)
    frames = scene.frames
    given = prototypes if prototypes else (scene.prototypes or {})
    out: list[Out] = []
    index: dict[str, int] = {}  # path -> position in out
    names: dict[str, str] = {}  # prototype key -> written name
    protos: dict[str, PrototypeInfo] = {}
    for i, f in enumerate(frames):
        parent_path = frames[f.parent].path if f.parent >= 0 else ""
        parent = index.get(parent_path, -1)
        prefix = parent_path
        for name in f.path[len(parent_path) + 1 :].split("/")[:-1]:
            prefix = f"{prefix}/{name}"
            got = index.get(prefix)
            if got is None:
                got = index[prefix] = len(out)
                out.append(Out(name, prefix, parent, [], note=_BETWEEN))
            parent = got
        index[f.path] = len(out)
        item = b.item(i, f, parent)
        key = f.instance_of
        if key is not None and key in given:
            name = names.get(key)
            if name is None:
                name = key if _NAME_RE.match(key) else f"prototype_{len(names) + 1}"
                names[key] = name
                protos[name] = given[key]
            item.instance = name
        out.append(item)
    return out, protos, b.warnings
