"""USD xformOps as ops of ours: :class:`UsdOp`, one per ``xformOpOrder`` entry.

Conventions: column vectors, angles in degrees, quaternions (w, x, y, z); ``transform``
values through :mod:`xformtree.io.usd.layout` (the one transpose). Per-op Python: used by
explain, check and writers, never for world matrices.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...transform.ops import Op, _num
from .layout import from_gf

__all__ = ["INVERT", "RESET", "UsdOp", "read_ops", "usd_orient_quat", "value_text"]

Array = NDArray[np.float64]

RESET = "!resetXformStack!"
INVERT = "!invert!"

#: USD op type -> our op kind (ops.KINDS); the value is converted to our convention.
KIND = {
    "translate": "translate",
    "scale": "scale",
    "rotateX": "rotate_x",
    "rotateY": "rotate_y",
    "rotateZ": "rotate_z",
    **{f"rotate{o.upper()}": f"rotate_{o}" for o in ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx")},
    "orient": "orient",
    "transform": "matrix",
}

_IDENTITY = tuple(tuple(float(i == j) for j in range(4)) for i in range(4))


@dataclass(frozen=True)
class UsdOp(Op):
    """One ``xformOpOrder`` entry of a USD prim, as an :class:`~xformtree.transform.ops.Op`.

    ``authored`` is the op's value at ``time`` as USD gives it, in our convention (angles in
    degrees; ``orient`` (w, x, y, z) from GfQuat (real, i, j, k); ``transform`` as rows for
    column vectors, the transpose of USD's value), None when there is none. ``kind`` and
    ``value`` are what USD applies, as an op of ours, so ``ops_matrix(ops)`` is the prim's
    local matrix: the authored value, except that ``orient`` holds the unit quaternion USD
    reads from it (:func:`usd_orient_quat`) and an entry that contributes nothing is an
    identity ``matrix`` op.

    ``name`` is the attribute name (``xformOp:translate:pivot``), ``op_type`` USD's op type
    (``translate``, ``rotateXYZ``, ``orient``, ``transform``, … or ``resetXformStack``),
    ``precision`` half / float / double, ``type_name`` the attribute's value type
    (``half3``, ``quatf``, ``matrix4d``). ``status``: "ok"; "no-value" (no value at this
    time: at the default time an op with only time samples contributes nothing, as USD);
    "missing" (no such attribute: USD skips it, with a warning); "ignored" (before a later
    ``!resetXformStack!``: USD ignores it); "reset" (the ``!resetXformStack!`` entry
    itself). ``time`` is None for the default time.
    """

    authored: Any = None
    name: str = ""
    op_type: str = ""
    precision: str = ""
    type_name: str = ""
    time_samples: int = 0
    has_default: bool = False
    status: str = "ok"
    time: float | None = None

    @property
    def op_name(self) -> str:
        """The entry as written in ``xformOpOrder`` (``!invert!`` prefix included)."""
        if self.status == "reset":
            return RESET
        return (INVERT if self.invert else "") + self.name

    @property
    def contributes(self) -> bool:
        """False when USD leaves this entry out of the local matrix."""
        return self.status == "ok"

    @property
    def resets(self) -> bool:
        """True for the ``!resetXformStack!`` entry."""
        return self.status == "reset"

    def label(self) -> str:
        """``xformOp:translate:pivot (double3) = (1, 2, 3)``; ``!invert!`` ops as written in
        xformOpOrder; why an op contributes nothing when it does not."""
        if self.status == "reset":
            return f"{RESET} (the parent's transform is not inherited)"
        head = self.op_name + (f" ({self.type_name})" if self.type_name else "")
        when = "the default time" if self.time is None else f"time {_num(self.time)}"
        if self.status == "missing":
            return f"{head}: no such attribute (USD skips this entry)"
        if self.status == "ignored":
            return f"{head}: before a later {RESET} (USD ignores it)"
        if self.status == "no-value":
            return f"{head}: no value at {when} (only time samples): contributes nothing"
        text = f"{head} = {value_text(KIND.get(self.op_type, 'matrix'), self.authored)}"
        if self.kind == "orient" and not np.allclose(self.value, self.authored, atol=1e-12):
            text += f", applied as the unit quaternion {value_text('orient', self.value)}"
        return text


def _usd_op(kind: str, authored: Any, invert: bool, status: str, **fields: Any) -> UsdOp:
    """A UsdOp whose (kind, value) is what USD applies for ``authored``."""
    if status != "ok" or authored is None:
        return UsdOp("matrix", _IDENTITY, invert, authored=authored, status=status, **fields)
    value = tuple(usd_orient_quat(authored).tolist()) if kind == "orient" else authored
    return UsdOp(kind, value, invert, authored=authored, status=status, **fields)


def usd_orient_quat(q: Any) -> Array:
    """The unit quaternions (w, x, y, z) USD's ``orient`` op applies for authored ``q``
    (shape (4,) or (..., 4)).

    USD (GfRotation(GfQuat)) takes the angle from the real part alone, 2·acos(clamp(w)),
    and the axis from the imaginary part, normalized; an imaginary part shorter than 1e-10
    is no rotation. For a unit quaternion that is the rotation of q; for a non-unit one it
    differs from the rotation of q/|q|.
    """
    a = np.asarray(q, dtype=np.float64)
    w = np.clip(a[..., 0], -1.0, 1.0)
    imag = a[..., 1:]
    n = np.linalg.norm(imag, axis=-1)
    ok = n > 1e-10
    out = np.zeros(a.shape)
    out[..., 0] = np.where(ok, w, 1.0)
    scale = np.sqrt(1.0 - w * w) / np.where(ok, n, 1.0)
    out[..., 1:] = np.where(ok[..., None], imag * scale[..., None], 0.0)
    return out


def value_text(kind: str, v: Any) -> str:
    """A value of an op of our ``kind``, for people."""
    if kind == "matrix":
        rows = np.asarray(v, dtype=float).reshape(4, 4)
        return "[" + "; ".join(" ".join(_num(x) for x in r) for r in rows) + "] (column vectors)"
    if kind == "orient":
        return "(w x y z) (" + ", ".join(_num(x) for x in v) + ")"
    unit = "°" if kind.startswith("rotate_") else ""
    if np.ndim(v) == 0:
        return _num(v) + unit
    return "(" + ", ".join(_num(x) + unit for x in v) + ")"


def _op_value(kind: str, value: Any) -> Any:
    """A pxr value (Gf vector, quaternion, matrix or float) in our convention."""
    if kind == "matrix":
        return tuple(map(tuple, from_gf([value])[0].tolist()))
    if kind == "orient":
        imag = value.GetImaginary()
        return (float(value.GetReal()), float(imag[0]), float(imag[1]), float(imag[2]))
    if kind in ("rotate_x", "rotate_y", "rotate_z"):
        return float(value)
    return tuple(float(x) for x in value)


def read_ops(prim: Any, time: float | None) -> tuple[list[UsdOp], list[str]]:
    """The prim's ``xformOpOrder`` entries as UsdOps at ``time`` (None: default), and the
    raw entries. Per-op Python: only for explain and check, never for world matrices."""
    from pxr import Usd, UsdGeom

    if not prim.IsA(UsdGeom.Xformable):
        return [], []  # a Scope or other pass-through prim: no ops
    tc = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    xf = UsdGeom.Xformable(prim)
    order = [str(t) for t in (xf.GetXformOpOrderAttr().Get() or [])]
    last_reset = max((i for i, t in enumerate(order) if t == RESET), default=-1)
    ops: list[UsdOp] = []
    for i, token in enumerate(order):
        if token == RESET:
            ops.append(_usd_op("matrix", None, False, "reset", name=RESET, op_type=RESET[1:-1]))
            continue
        inverted = token.startswith(INVERT)
        name = token[len(INVERT) :] if inverted else token
        attr = prim.GetAttribute(name)
        parts = name.split(":")
        op_type = parts[1] if len(parts) > 1 else ""
        kind = KIND.get(op_type, "matrix")
        if not attr:
            ops.append(
                _usd_op(kind, None, inverted, "missing", name=name, op_type=op_type, time=time)
            )
            continue
        op = UsdGeom.XformOp(attr, inverted)
        precision = str(op.GetPrecision()).rsplit("Precision", 1)[-1].lower()
        n_samples = attr.GetNumTimeSamples()
        has_default = (
            attr.GetResolveInfo(Usd.TimeCode.Default()).GetSource() == Usd.ResolveInfoSourceDefault
        )
        raw = op.Get(tc)
        status = "ignored" if i < last_reset else "ok"
        value = None if raw is None else _op_value(kind, raw)
        if status == "ok" and raw is None:
            status = "no-value"
        ops.append(
            _usd_op(
                kind,
                value,
                inverted,
                status,
                name=name,
                op_type=op_type,
                precision=precision,
                type_name=str(attr.GetTypeName()),
                time_samples=n_samples,
                has_default=has_default,
                time=time,
            )
        )
    return ops, order
