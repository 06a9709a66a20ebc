"""A USD scene's ops as arrays, for ``check`` (:class:`~xformtree.scene.op_table.OpTable`).

One pass over the frames' prims: each prim's ``xformOpOrder`` (its tokens analysed once
per distinct order: which entries contribute, which ones ``check`` looks at, whether
the order itself has something to say) and the values of the ops that ``check`` screens
(scale, three-axis rotate, transform) at the time, plus the authored ``orient`` values at
the default time (non-unit quaternions). No UsdOp objects, no per-op Python beyond one
attribute read; prims whose order or values may have a finding are marked for the
op-by-op check. PointInstancer instances are their ``matrix`` op.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import XformtreeError
from ...scene.op_table import OpTable
from .layout import from_gf
from .ops import INVERT, KIND, RESET

if TYPE_CHECKING:
    from .read import UsdScene

__all__ = ["usd_op_table"]

#: |‖q‖ − 1| above which an authored ``orient`` is non-unit (frames.py's, by value type;
#: a little tighter, so the screen flags a superset).
_UNIT_TOL = {"Quath": 2e-3 * 0.999, "Quatf": 1e-6 * 0.999, "Quatd": 1e-9 * 0.999}


class _Order:
    """One distinct ``xformOpOrder``: the entries ``check`` reads and whether the order
    alone warrants the op-by-op check (``!resetXformStack!`` not first, an unmatched
    ``!invert!`` or pivot)."""

    __slots__ = ("orients", "screened", "warned")

    def __init__(self, order: tuple[str, ...]) -> None:
        last_reset = max((i for i, t in enumerate(order) if t == RESET), default=-1)
        self.warned = RESET in order[1:]
        names = [(t[len(INVERT) :], True) if t.startswith(INVERT) else (t, False) for t in order]
        forward = {n for n, inv in names if not inv}
        inverted = {n for n, inv in names if inv}
        self.screened: list[tuple[str, str]] = []  # (attribute, kind) of contributing ops
        self.orients: list[str] = []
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
            if i > last_reset and (kind in ("scale", "matrix") or len(kind) == len("rotate_xyz")):
                self.screened.append((name, kind))


def usd_op_table(scene: UsdScene, time: float | None) -> OpTable:
    """The table of ``scene``'s frames (rows are frames) at ``time`` (None: default)."""
    from pxr import Usd

    n = len(scene)
    table = OpTable(n, meshes_checked=True)  # prim meshes live in the stage
    prims = scene._prims
    code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    default = Usd.TimeCode.Default()
    orders: dict[Any, _Order] = {}
    rows: dict[str, list[int]] = {}
    values: dict[str, list[Any]] = {}
    orient_rows: list[int] = []
    orient_values: list[Any] = []
    for i in np.flatnonzero(scene._xformable).tolist():
        prim = prims[i]
        tokens = prim.GetAttribute("xformOpOrder").Get()
        if not tokens:
            continue
        key = tuple(tokens)
        order = orders.get(key)
        if order is None:
            order = orders[key] = _Order(tuple(str(t) for t in key))
        if order.warned:
            table.mark("warned", [i])
        for name, kind in order.screened:
            v = prim.GetAttribute(name).Get(code)
            if v is not None:  # None: no such attribute or no value (contributes nothing)
                rows.setdefault(kind, []).append(i)
                values.setdefault(kind, []).append(v)
        for name in order.orients:
            v = prim.GetAttribute(name).Get(default)
            if v is not None:
                orient_rows.append(i)
                orient_values.append(v)
    for kind, vs in values.items():
        try:
            arr = from_gf(vs) if kind == "matrix" else np.array(vs, dtype=np.float64)
            if arr.shape[1:] != ((4, 4) if kind == "matrix" else (3,)):
                raise ValueError(arr.shape)
        except (ValueError, TypeError, XformtreeError):  # not the op's value type
            table.mark("opaque", rows[kind])
            continue
        table.add(kind, rows[kind], arr)
    _screen_orients(table, orient_rows, orient_values)
    instances = [i for i, p in enumerate(prims) if p is None]
    if instances:
        table.add("matrix", instances, scene._static[instances])
    if any(layer.ListAllTimeSamples() for layer in scene.stage.GetUsedLayers()):
        sampled = [i for i in np.flatnonzero(scene._xformable).tolist() if scene._animated(i)]
        table.mark("warned", sampled)  # time-sampled transforms, ops without a default
    return table


def _screen_orients(table: OpTable, rows: list[int], quats: list[Any]) -> None:
    """Mark the rows with an authored quaternion whose length is not 1."""
    if not rows:
        return
    q = np.array([(v.GetReal(), *v.GetImaginary()) for v in quats], dtype=np.float64)
    tol = np.array([_UNIT_TOL.get(type(v).__name__, 0.0) for v in quats])
    with np.errstate(all="ignore"):
        off = ~(np.abs(np.linalg.norm(q, axis=1) - 1.0) <= tol)
    table.mark("warned", np.asarray(rows, dtype=np.int64)[off])
