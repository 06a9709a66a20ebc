"""A USD prim's time-sampled xformOps as keyframes of ours (translate, pivot, rotation,
scale), where that is exact.

Exact when the ops are the TRS layout ``[translate?, translate:P?, orient | rotateX/Y/Z?,
scale?, !invert!translate:P?]``: keys at every sample time of any of them, rotateX/Y/Z
keys densified so no step reaches 120 degrees (SLERP, the shortest arc, then follows USD's
linear angle). Other animation (matrix ops, several rotation axes, scale before rotate,
blocked values, held interpolation) cannot be held exactly: an XformtreeError that
suggests writing the scene at one time.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError, XformtreeWarning
from ...transform.keyframes import Track
from ...transform.ops import _num
from .ops import usd_orient_quat

__all__ = ["prim_track", "trs_pattern"]

Array = NDArray[np.float64]

_TRS_ROTATIONS = ("orient", "rotateX", "rotateY", "rotateZ")
#: |q|² - 1 beyond which authored orient samples are not unit quaternions, per precision.
_UNIT_TOL = {"double": 1e-12, "float": 1e-6, "half": 2e-3}


def trs_pattern(ops: Sequence[Any]) -> dict[str, int] | None:
    """Positions of the TRS channels when the ops are ``[translate?, (translate:P,)?
    rotation?, scale?, (!invert!translate:P)?]`` (rotation: orient or one rotateX/Y/Z), the
    only layout keyframes can hold; else None."""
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


def _authored(op: Any) -> Any:
    authored = getattr(op, "authored", None)
    return op.value if authored is None else authored


def _warn(message: str) -> None:
    warnings.warn(message, XformtreeWarning, stacklevel=3)


def prim_track(frame: Any, prim: Any, file: str) -> Track:
    """The keyframes of an animated prim (``frame`` a UsdFrame: its ``ops`` and
    ``ops_at``). XformtreeError (naming ``file`` and the prim) when they cannot be exact."""
    from pxr import Usd, UsdGeom

    def fail(message: str) -> XformtreeError:
        return XformtreeError(message, file=file, prim=frame.path)

    ops = frame.ops
    names = [op.op_name for op in ops]
    pattern = trs_pattern(ops)
    held = prim.GetStage().GetInterpolationType() == Usd.InterpolationTypeHeld
    if pattern is None or held:
        why = "held interpolation" if held else "ops " + ", ".join(names)
        raise fail(
            f"time-sampled xformOps ({why}) that YAML keyframes cannot hold exactly: "
            "keyframes are translate, pivot, a rotation (orient or one rotateX/Y/Z) and "
            "scale in that order, interpolated linearly (rotation by SLERP); use --time T "
            "to write the scene as it is at one time",
        )
    usd_ops = UsdGeom.Xformable(prim).GetOrderedXformOps()
    times = sorted({t for op in usd_ops for t in op.GetTimeSamples()})
    for op, xop in zip(ops, usd_ops, strict=False):
        if xop.GetNumTimeSamples() and op.has_default:
            first = xop.Get(Usd.TimeCode(times[0]))
            if xop.Get(Usd.TimeCode.Default()) != first:
                _warn(
                    f"{file}: {frame.path}: {op.op_name} has a default value unlike its "
                    "first time sample: YAML keyframes keep the samples"
                )
        elif xop.GetNumTimeSamples():
            _warn(
                f"{file}: {frame.path}: {op.op_name} has only time samples (at USD's "
                "default time it contributes nothing): YAML keyframes start at its first "
                "sample"
            )
    rot = pattern.get("rotation")
    rot_type = ops[rot].op_type if rot is not None else None
    if rot_type is not None and rot_type != "orient":
        times = _densify(frame, rot, times)
    values = [frame.ops_at(t) for t in times]
    for t, vals in zip(times, values, strict=True):
        for k in pattern.values():
            if vals[k].status != "ok":
                raise fail(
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
            _warn(
                f"{file}: {frame.path}: {ops[rot].op_name} samples are not unit "  # type: ignore[index]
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


def _densify(frame: Any, k: int, times: list[float]) -> list[float]:
    """Times with extra keys where a rotateX/Y/Z angle moves by 120 degrees or more
    between two keys, so SLERP (the shortest arc) follows USD's linear angle."""
    angles = [_value_if_ok(frame.ops_at(t)[k]) for t in times]
    out = [times[0]]
    for j in range(1, len(times)):
        a0, a1 = angles[j - 1], angles[j]
        if a0 is not None and a1 is not None:
            n = int(abs(a1 - a0) // 120.0) + 1
            out.extend(times[j - 1] + (times[j] - times[j - 1]) * m / n for m in range(1, n))
        out.append(times[j])
    return out


def _value_if_ok(op: Any) -> Any:
    return op.value if op.status == "ok" else None
