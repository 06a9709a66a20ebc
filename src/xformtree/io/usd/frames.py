"""USD prims as frames: :class:`UsdFrame` (ops read on demand, explain notes, check
warnings, keyframes) and :class:`UsdPrimMeshSource` (a UsdGeom.Mesh prim's geometry)."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import XformtreeError, XformtreeWarning
from ...scene.model import Frame
from ...transform.keyframes import Track

if TYPE_CHECKING:
    from ...mesh.model import Mesh
    from ...transform.ops import Op
    from .read import UsdScene

__all__ = ["UNIT_TOL", "UsdFrame", "UsdPrimMeshSource", "op_order_warnings", "prim_meshes"]

_PASS = "not xformable in USD, passes its parent's transform through"


class UsdPrimMeshSource:
    """The geometry of a UsdGeom.Mesh prim, in the prim's own space (its points; at a
    numeric time its time-sampled points), or of a primitive shape (Cube, Sphere,
    Cylinder, Cone, Capsule, Plane: tessellated from its attributes at the time). ``file``
    is None: it lives in the stage."""

    __slots__ = ("_index", "_scene", "file", "label", "prim_path")

    def __init__(self, scene: UsdScene, index: int, prim_path: str) -> None:
        self._scene = scene
        self._index = index
        self.prim_path = prim_path
        self.label = f"prim {prim_path}"
        self.file: str | None = None

    def __repr__(self) -> str:
        return f"UsdPrimMeshSource({self.prim_path!r})"

    def exists(self) -> bool:
        return True

    def load(self, time: float | None = None) -> list[Mesh]:
        """The prim's mesh ([] with a warning when it has no points). Time-sampled points
        at a numeric ``time``; a changing point count is an XformtreeError."""
        prim = self._scene._prims[self._index]
        return prim_meshes(prim, self._scene.source or "", time)


def prim_meshes(prim: Any, source: str, time: float | None) -> list[Mesh]:
    """A UsdGeom.Mesh prim's mesh or a primitive shape's tessellation, in the prim's own
    space, at ``time`` (None: the default time; time-sampled points at a numeric time).
    [] with a warning for a mesh without points; XformtreeError naming the prim when the
    point count changes with time or a shape's attributes are bad."""
    from pxr import UsdGeom

    from ...mesh.usd_mesh import usd_mesh_from_prim

    prim_path = str(prim.GetPath())
    if not prim.IsA(UsdGeom.Mesh):
        return [_shape(prim, time, source)]
    geom = UsdGeom.Mesh(prim)
    mesh = usd_mesh_from_prim(geom, Path(source))
    if mesh is None:
        warnings.warn(
            f"{source}: {prim_path}: the mesh has no points: nothing to write",
            XformtreeWarning,
            stacklevel=3,
        )
        return []
    if time is not None:
        attr = geom.GetPointsAttr()
        if attr.GetNumTimeSamples() > 0:
            points = np.asarray(attr.Get(float(time)), dtype=np.float64).reshape(-1, 3)
            if points.shape[0] != mesh.n_vertices:
                raise XformtreeError(
                    f"the mesh has {points.shape[0]} points at time {time:g} but "
                    f"{mesh.n_vertices} in its topology (changing topology is not "
                    "supported)",
                    file=source,
                    prim=prim_path,
                )
            mesh = mesh.replace(vertices=points)
    return [mesh]


def _shape(prim: Any, time: float | None, source: str) -> Mesh:
    """A primitive shape's mesh from its attributes (USD's fallbacks where unset)."""
    from pxr import Usd

    from ...mesh.primitives import GPRIM_TYPES, gprim_mesh

    kind = str(prim.GetTypeName())
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(float(time))
    attrs = {}
    for name in GPRIM_TYPES[kind]:
        attr = prim.GetAttribute(name)
        attrs[name] = attr.Get(code) if attr else None
    try:
        return gprim_mesh(kind, attrs, name=prim.GetName())
    except XformtreeError as e:
        raise XformtreeError(e.message, file=source, prim=str(prim.GetPath())) from None


class UsdFrame(Frame):
    """A frame read from a USD prim (``form="usd"``). ``ops`` (the prim's xformOpOrder as
    :class:`UsdOp`) are read from the stage on first access, at the default time;
    :meth:`ops_at` reads them at another time. ``prim_type`` is the prim's type name,
    ``xformable`` False for a pass-through prim (a Scope above an Xform: no ops, identity),
    ``resets_xform_stack`` whether it has ``!resetXformStack!``."""

    def __init__(
        self, scene: UsdScene, index: int, path: str, parent: int, prim_type: str, **kw: Any
    ) -> None:
        self._scene = scene
        self._index = index
        self._ops: list[Op] | None = None
        self._order: list[str] | None = None
        self.prim_type = prim_type
        self.resets_xform_stack = bool(scene._resets[index])
        self.xformable = bool(scene._xformable[index])
        super().__init__(path=path, name=path.rsplit("/", 1)[-1], parent=parent, ops=None, **kw)
        if not self.xformable:
            self.note = f"{prim_type or 'typeless'} prim: {_PASS}"

    @property  # type: ignore[override]
    def ops(self) -> list[Op]:
        if self._ops is None:
            ops, self._order = self._scene._read_ops(self._index, None)
            self._ops = list(ops)
        return self._ops

    @ops.setter
    def ops(self, value: list[Op] | None) -> None:
        self._ops = None if value is None else list(value)

    @property
    def op_order(self) -> list[str]:
        """The raw ``xformOpOrder`` entries (``!invert!``, ``!resetXformStack!`` included)."""
        if self._order is None:
            _ = self.ops
        return list(self._order or [])

    def ops_at(self, time: float | None) -> list[Op]:
        """The ops with their values at ``time`` (None: the default time)."""
        if time is None:
            return self.ops
        return list(self._scene._read_ops(self._index, time)[0])

    def notes(self, time: float | None) -> list[str]:
        """What USD does with this prim's ops (for ``explain``)."""
        kind = f"USD prim {self.prim_type or '(typeless)'}"
        if not self.xformable:
            return [f"{kind}: not xformable, it passes its parent's transform through"]
        notes = [
            f"{kind}: its ops are its xformOpOrder, "
            + ("at the default time code" if time is None else f"at time {time:g}")
        ]
        if self.resets_xform_stack:
            notes.append(
                "!resetXformStack!: the parent's transform is not inherited (world = local)"
            )
        if any(getattr(op, "status", "") == "no-value" for op in self.ops_at(time)):
            notes.append(
                "an op with only time samples contributes nothing at the default time (as USD "
                "computes it); --time T evaluates it"
            )
        return notes

    def warnings(self) -> list[tuple[str, str, str]]:
        """xformOpOrder oddities USD composes around (see :func:`op_order_warnings`)."""
        return op_order_warnings(self)

    @property
    def animated(self) -> bool:
        """Whether an op of the prim has time samples."""
        return self.xformable and bool(self._scene._animated(self._index))

    def keyframes(self) -> Track | None:
        """The prim's animation as keyframes (see :func:`xformtree.io.usd.keyframes.prim_track`);
        warnings about what they change are XformtreeWarnings."""
        if not self.animated:
            return None
        from .keyframes import prim_track

        return prim_track(self, self._scene._prims[self._index], self._scene.source or "")


#: |‖q‖ − 1| above which an authored ``orient`` counts as non-unit, by precision (half
#: has 11 significant bits).
UNIT_TOL = {"half": 2e-3, "float": 1e-6, "double": 1e-9}


def op_order_warnings(frame: Any) -> list[tuple[str, str, str]]:
    """USD-specific warnings about one prim's xformOpOrder (at the default time: what is
    authored, not what one time gives)."""
    reset, invert = "!resetXformStack!", "!invert!"
    out: list[tuple[str, str, str]] = []
    order = list(frame.op_order)
    if reset in order[1:]:
        k = max(i for i, t in enumerate(order) if t == reset)
        out.append(
            (
                "warning",
                "reset-not-first",
                f"{reset} is entry {k + 1} of xformOpOrder, not the first: USD ignores the "
                f"{k} entr{'y' if k == 1 else 'ies'} before it",
            )
        )
    ops = [op for op in frame.ops if op.status != "reset"]
    forward = {op.name for op in ops if not op.invert}
    inverted = {op.name for op in ops if op.invert}
    for op in ops:
        if op.invert and op.name not in forward:
            out.append(
                (
                    "warning",
                    "unmatched-invert",
                    f"{op.op_name} has no matching {op.name} in xformOpOrder: it applies the "
                    "inverse alone, not the closing half of a pivot pair",
                )
            )
        elif (
            not op.invert
            and op.op_type == "translate"
            and op.name.count(":") >= 2
            and op.name.split(":", 2)[-1].lower().endswith("pivot")
            and op.name not in inverted
        ):
            out.append(
                (
                    "warning",
                    "unmatched-pivot",
                    f"{op.name} has no {invert}{op.name} partner in xformOpOrder: it acts as a "
                    "plain translate, not as a pivot",
                )
            )
        if op.status == "missing":
            continue
        if op.op_type == "transform" and op.time_samples > 1:
            out.append(
                (
                    "warning",
                    "time-sampled-transform",
                    f"{op.op_name} is time-sampled ({op.time_samples} samples): USD "
                    "interpolates matrices entry by entry, which shears and scales between "
                    "samples that rotate (time-sample translate/rotate/scale ops instead)",
                )
            )
        if op.time_samples and not op.has_default:
            out.append(
                (
                    "warning",
                    "no-default-value",
                    f"{op.op_name} has only time samples ({op.time_samples}): at the default "
                    "time it contributes nothing (as USD computes it); --time T evaluates it",
                )
            )
        if op.op_type == "orient" and op.authored is not None:
            norm = float(np.linalg.norm(np.asarray(op.authored, dtype=np.float64)))
            if abs(norm - 1.0) > UNIT_TOL.get(op.precision, 1e-9):
                out.append(
                    (
                        "warning",
                        "non-unit-quaternion",
                        f"{op.op_name}: the authored quaternion has length {norm:.6g}: USD "
                        "takes the angle from w alone (2·acos w) and the axis from x y z, "
                        "which is not the rotation of the normalized quaternion",
                    )
                )
    return out
