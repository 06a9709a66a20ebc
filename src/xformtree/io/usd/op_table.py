"""A USD scene's ops as arrays, for ``check`` (:class:`~xformtree.scene.op_table.OpTable`).

One pass over the frames' prims: each prim's ``xformOpOrder`` (its tokens analysed once
per distinct order: which entries contribute, which ones ``check`` looks at, whether
the order itself has something to say), the values of the ops that ``check`` screens
(scale, three-axis rotate, transform) at the time where the local matrix does not tell
enough (see :class:`_Order`), and the authored ``orient`` values at the default time
(non-unit quaternions). No UsdOp objects, no per-op Python beyond one attribute read;
prims whose order or values may have a finding are marked for the op-by-op check.
PointInstancer instances are their ``matrix`` op.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import XformtreeError
from ...scene.check import GIMBAL_DEG
from ...scene.op_table import OpTable
from .frames import UNIT_TOL
from .layout import from_gf
from .ops import INVERT, KIND, RESET

if TYPE_CHECKING:
    from .read import UsdScene

__all__ = ["usd_op_table"]

#: |‖q‖ − 1| above which an authored ``orient`` is non-unit (frames.py's, by value type;
#: a little tighter, so the screen flags a superset).
_UNIT_TOL = {f"Quat{p[0]}": tol * 0.999 for p, tol in UNIT_TOL.items()}


class _Order:
    """One distinct ``xformOpOrder``: whether the order alone warrants the op-by-op check
    (``!resetXformStack!`` not first, an unmatched ``!invert!`` or pivot), the ops whose
    values are read, and what the local matrix tells of the others.

    The linear part of the local is the product of the contributing ops but translates
    (pivots too). When it is a lone ``scale``, its values are the local's diagonal; a lone
    three-axis rotate R, or R then a scale (R·S) or a scale then R (S·R), is near a gimbal
    lock exactly when |sin| of its middle angle, entry [last axis, first axis] of the local
    with its columns (R·S) or rows (S·R) normalized, is near 1: no rotate value is read.
    A scale's sign cannot be told from R·S, so that scale is read.
    """

    __slots__ = ("infer", "orient_at", "orients", "read_at", "reads", "rows", "warned")

    def __init__(self, order: tuple[str, ...]) -> None:
        last_reset = max((i for i, t in enumerate(order) if t == RESET), default=-1)
        self.warned = RESET in order[1:]
        names = [(t[len(INVERT) :], True) if t.startswith(INVERT) else (t, False) for t in order]
        forward = {n for n, inv in names if not inv}
        inverted = {n for n, inv in names if inv}
        self.reads: list[tuple[str, str]] = []  # (attribute, kind) of the values read
        self.orients: list[str] = []
        linear: list[tuple[str, str, bool]] = []  # (attribute, kind, inverted)
        for i, (name, inv) in enumerate(names):
            if order[i] == RESET:
                continue
            parts = name.split(":")
            op_type = parts[1] if len(parts) > 1 else ""
            if inv and name not in forward:
                self.warned = True
            if not inv and op_type == "translate" and len(parts) >= 3:
                if name.split(":", 2)[-1].lower().endswith("pivot") and name not in inverted:
                    self.warned = True
            if op_type == "orient":
                self.orients.append(name)
            kind = KIND.get(op_type, "matrix")
            if i > last_reset and kind != "translate":
                linear.append((name, kind, inv))
        kinds = [k for _, k, inv in linear if not inv]
        self.infer: tuple[str, int, int, int] | None = None  # (kind, axis, row, col)
        if len(kinds) < len(linear):
            kinds = []  # an inverted linear op: read everything
        rot = [k for k in kinds if len(k) == len("rotate_xyz")]
        if kinds == ["scale"]:
            self.infer = ("scale", -1, 0, 0)
            linear = []
        elif len(rot) == 1 and kinds in (rot, [rot[0], "scale"], ["scale", rot[0]]):
            order_xyz = rot[0][-3:]
            axis = 0 if kinds[0] == rot[0] else 1  # normalize columns (R·S) or rows (S·R)
            first, last = "xyz".index(order_xyz[0]), "xyz".index(order_xyz[2])
            self.infer = (rot[0], axis, last, first)
            linear = [op for op in linear if op[1] == "scale"]
        for name, kind, _ in linear:
            if kind in ("scale", "matrix") or len(kind) == len("rotate_xyz"):
                self.reads.append((name, kind))
        # per prim with this order: its row, and the values read (None: no value)
        self.rows: list[int] = []
        self.read_at: list[tuple[str, list[Any]]] = [(name, []) for name, _ in self.reads]
        self.orient_at: list[tuple[str, list[Any]]] = [(name, []) for name in self.orients]


def usd_op_table(scene: UsdScene, time: float | None) -> OpTable:
    """The table of ``scene``'s frames (rows are frames) at ``time`` (None: default)."""
    from pxr import Usd

    table = OpTable(len(scene), meshes_checked=True)  # prim meshes live in the stage
    prims = scene._prims
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    default = Usd.TimeCode.Default()
    get = Usd.Prim.GetAttribute
    orders: dict[str, _Order] = {}
    last_tokens, order = None, None
    for i in np.flatnonzero(scene._xformable).tolist():
        prim = prims[i]
        tokens = get(prim, "xformOpOrder").Get()
        if not tokens:
            continue
        if order is None or tokens != last_tokens:  # neighbours mostly share their order
            key = str(tokens)  # a str of a VtTokenArray costs far less than a tuple of it
            order = orders.get(key)
            if order is None:
                order = orders[key] = _Order(tuple(str(t) for t in tokens))
            last_tokens = tokens
        order.rows.append(i)
        for name, got in order.read_at:
            got.append(get(prim, name).Get(code))
        for name, got in order.orient_at:
            got.append(get(prim, name).Get(default))
    _fill(table, list(orders.values()), scene, time)
    instances = [i for i, p in enumerate(prims) if p is None]
    if instances:
        table.add("matrix", instances, scene._static[instances])
    sampled = scene._usd_dynamic.varying()
    if len(sampled):  # time-sampled transforms (value clips too), ops without a default
        table.mark("warned", sampled.tolist())
    return table


def _fill(table: OpTable, orders: list[_Order], scene: UsdScene, time: float | None) -> None:
    """The groups and marks of the prims read (values None: no attribute or no value at
    the time, the op contributes nothing)."""
    rows: dict[str, list[Any]] = {}
    values: dict[str, list[Any]] = {}
    orient_rows: list[Any] = []
    orient_values: list[Any] = []
    inferred: dict[tuple[str, int, int, int], list[Any]] = {}
    for order in orders:
        r = np.asarray(order.rows, dtype=np.int64)
        if order.warned:
            table.mark("warned", r)
        if order.infer is not None:
            inferred.setdefault(order.infer, []).append(r)
        for (_, got), (_, kind) in zip(order.read_at, order.reads, strict=True):
            has = [k for k, v in enumerate(got) if v is not None]
            rows.setdefault(kind, []).append(r[has])
            values.setdefault(kind, []).extend(got[k] for k in has)
        for _, got in order.orient_at:
            has = [k for k, v in enumerate(got) if v is not None]
            orient_rows.append(r[has])
            orient_values.extend(got[k] for k in has)
    for kind, vs in values.items():
        at = np.concatenate(rows[kind])
        try:
            arr = from_gf(vs) if kind == "matrix" else _vectors(vs)
            if arr.shape[1:] != ((4, 4) if kind == "matrix" else (3,)):
                raise ValueError(arr.shape)
        except (ValueError, TypeError, XformtreeError):  # not the op's value type
            table.mark("opaque", at)
            continue
        table.add(kind, at, arr)
    if inferred:
        local = np.asarray(scene.local(time))
        _screen_inferred(table, local, {k: np.concatenate(v) for k, v in inferred.items()})
    if orient_values:
        _screen_orients(table, np.concatenate(orient_rows), orient_values)


def _vectors(vs: list[Any]) -> np.ndarray:
    """(k, 3) float64 from Gf vectors: one Vt array conversion when they share a type
    (many times faster than numpy reading each vector)."""
    from pxr import Vt

    for make in (Vt.Vec3fArray, Vt.Vec3dArray, Vt.Vec3hArray):
        try:
            return np.asarray(make(vs), dtype=np.float64)
        except TypeError:  # not all of this type
            continue
    return np.array(vs, dtype=np.float64)


#: |sin| of a middle angle this close to 90° (a little wider than check's threshold).
_LOCK_SIN = float(np.cos(np.radians(GIMBAL_DEG * 1.05)))


def _screen_inferred(
    table: OpTable, local: np.ndarray, inferred: dict[tuple[str, int, int, int], np.ndarray]
) -> None:
    """What the locals tell (see :class:`_Order`): lone scales' values, rotates near a
    gimbal lock marked for the op-by-op check."""
    for (kind, axis, row, col), idx in inferred.items():
        r = np.asarray(idx, dtype=np.int64)
        lin = local[r, :3, :3]
        if kind == "scale":
            table.add("scale", r, np.diagonal(lin, axis1=1, axis2=2))
            continue
        with np.errstate(all="ignore"):
            unit = lin / np.linalg.norm(lin, axis=axis + 1, keepdims=True)
            near = ~(np.abs(unit[:, row, col]) < _LOCK_SIN)  # NaN (a zero scale) too
        table.mark("warned", r[near])


def _screen_orients(table: OpTable, rows: np.ndarray, quats: list[Any]) -> None:
    """Mark the rows with an authored quaternion whose length is not 1."""
    q = np.array([(v.GetReal(), *v.GetImaginary()) for v in quats], dtype=np.float64)
    tol = np.array([_UNIT_TOL.get(type(v).__name__, 0.0) for v in quats])
    with np.errstate(all="ignore"):
        off = ~(np.abs(np.linalg.norm(q, axis=1) - 1.0) <= tol)
    table.mark("warned", np.asarray(rows, dtype=np.int64)[off])
