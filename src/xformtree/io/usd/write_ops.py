"""Our ops as USD xformOps to author (:class:`UsdOp`, :func:`usd_ops`, :func:`frame_usd_ops`).

Every op is double precision; ``matrix`` and ``shear`` are ``transform`` ops (through
:func:`xformtree.io.usd.layout.to_gf`); TRS frames use XformCommonAPI order with
``translate:pivot`` pairs; keyed frames become time samples. See
:mod:`xformtree.io.usd.write` for the full mapping.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from ...scene.model import Frame
from ...transform.keyframes import Track, TrackSet
from ...transform.ops import Op
from .layout import to_gf

__all__ = ["VALUE_TYPE", "UsdOp", "frame_usd_ops", "gf_value", "op_names", "usd_ops"]

Array = NDArray[np.float64]

VALUE_TYPE = {  # op type -> Sdf value type name (double precision everywhere)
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
    if any(op.resets for op in ops):
        raise XformtreeError("!resetXformStack! is not written back to USD by convert")
    ops = [op for op in ops if op.contributes]  # entries that add nothing are left out
    return usd_ops(ops, "pivot" if frame.form == "trs" else "about")


def op_names(ops: Sequence[UsdOp]) -> tuple[list[str], list[str]]:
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
# pxr values


def gf_value(op_type: str, value: Any) -> Any:
    from pxr import Gf

    if op_type == "transform":
        return to_gf(value)
    if op_type == "orient":
        w, x, y, z = (float(c) for c in value)
        return Gf.Quatd(w, x, y, z)
    if VALUE_TYPE[op_type] == "Double":
        return float(value)
    return Gf.Vec3d(*(float(c) for c in value))
