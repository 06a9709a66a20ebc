"""Axis-angle and rotation vectors.

Conventions: active rotations by the right-hand rule about the axis; angles in radians
unless ``degrees=True``; quaternions w x y z. A rotation vector is axis·angle (its length
is the angle). Returned angles lie in [0, π]; the identity has axis (1, 0, 0) and angle 0
(as USD's GfRotation).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from .matrix import matrix_from_quat, quat_from_matrix
from .quaternion import _first_bad, quat_canonical, quat_normalize

__all__ = [
    "quat_from_axis_angle",
    "axis_angle_from_quat",
    "quat_from_rotvec",
    "rotvec_from_quat",
    "matrix_from_axis_angle",
    "axis_angle_from_matrix",
    "matrix_from_rotvec",
    "rotvec_from_matrix",
]

Array = NDArray[np.float64]


def _check_vec3(v: ArrayLike, name: str) -> Array:
    arr = np.asarray(v, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise XformtreeError(f"expected `{name}` to have shape (..., 3), got {arr.shape}")
    finite = np.isfinite(arr).all(axis=-1)
    if not finite.all():
        raise XformtreeError(f"{name} is not finite", index=_first_bad(~finite))
    return arr


def quat_from_axis_angle(axis: ArrayLike, angle: ArrayLike, *, degrees: bool = False) -> Array:
    """Quaternions of rotations by ``angle`` (...) about ``axis`` (..., 3; normalized here)."""
    ax = _check_vec3(axis, "axis")
    ang = np.asarray(angle, dtype=np.float64)
    if not np.isfinite(ang).all():
        raise XformtreeError("angle is not finite", index=_first_bad(~np.isfinite(ang)))
    # Scaled by the largest component first: |axis| of huge or tiny axes neither
    # overflows nor underflows (the direction is all that counts).
    big = np.abs(ax).max(axis=-1, keepdims=True)
    if not (big > 0).all():
        raise XformtreeError(
            "axis has zero length: a rotation axis needs a direction",
            index=_first_bad(big[..., 0] == 0),
        )
    ax = ax / big
    norm = np.linalg.norm(ax, axis=-1)
    half = ang * (np.pi / 360.0 if degrees else 0.5)
    try:
        shape = np.broadcast_shapes(norm.shape, half.shape)
    except ValueError:
        raise XformtreeError(
            f"`axis` {ax.shape} and `angle` {ang.shape} do not broadcast together"
        ) from None
    out = np.empty(shape + (4,))
    out[..., 0] = np.cos(half)
    out[..., 1:] = ax / norm[..., None] * np.sin(half)[..., None]
    return out


def axis_angle_from_quat(q: ArrayLike, *, degrees: bool = False) -> tuple[Array, Array]:
    """(axis (..., 3) unit, angle (...) in [0, π]) of quaternions ``q`` (normalized here)."""
    qc = quat_canonical(quat_normalize(q))
    v = qc[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, qc[..., 0])
    safe = np.where(s > 0, s, 1.0)
    axis = np.where((s > 0)[..., None], v / safe[..., None], np.array([1.0, 0.0, 0.0]))
    return axis, (np.rad2deg(angle) if degrees else angle)


def quat_from_rotvec(rotvec: ArrayLike, *, degrees: bool = False) -> Array:
    """Quaternions of rotation vectors (..., 3) whose length is the angle."""
    rv = _check_vec3(rotvec, "rotvec")
    if degrees:
        rv = np.deg2rad(rv)
    with np.errstate(over="ignore"):
        angle = np.linalg.norm(rv, axis=-1)
    if not np.isfinite(angle).all():
        raise XformtreeError(
            "rotvec is too long: its length (the angle) overflows",
            index=_first_bad(~np.isfinite(angle)),
        )
    small = angle < 1e-3
    a2 = angle * angle
    # sin(θ/2)/θ, with its Taylor series where θ is small (no 0/0 at the identity).
    safe = np.where(small, 1.0, angle)
    scale = np.where(small, 0.5 - a2 / 48.0 + a2 * a2 / 3840.0, np.sin(0.5 * safe) / safe)
    out = np.empty(angle.shape + (4,))
    out[..., 0] = np.cos(0.5 * angle)
    out[..., 1:] = rv * scale[..., None]
    return out


def rotvec_from_quat(q: ArrayLike, *, degrees: bool = False) -> Array:
    """Rotation vectors (..., 3), length in [0, π] (or degrees), of quaternions ``q``."""
    axis, angle = axis_angle_from_quat(q, degrees=degrees)
    return axis * angle[..., None]


def matrix_from_axis_angle(axis: ArrayLike, angle: ArrayLike, *, degrees: bool = False) -> Array:
    """Rotation matrices (..., 3, 3) by ``angle`` about ``axis``."""
    return matrix_from_quat(quat_from_axis_angle(axis, angle, degrees=degrees))


def axis_angle_from_matrix(m: ArrayLike, *, degrees: bool = False) -> tuple[Array, Array]:
    """(axis, angle in [0, π]) of rotation matrices (checked: proper, orthonormal to 1e-6)."""
    return axis_angle_from_quat(quat_from_matrix(m), degrees=degrees)


def matrix_from_rotvec(rotvec: ArrayLike, *, degrees: bool = False) -> Array:
    """Rotation matrices (..., 3, 3) of rotation vectors."""
    return matrix_from_quat(quat_from_rotvec(rotvec, degrees=degrees))


def rotvec_from_matrix(m: ArrayLike, *, degrees: bool = False) -> Array:
    """Rotation vectors of rotation matrices (checked: proper, orthonormal to 1e-6)."""
    return rotvec_from_quat(quat_from_matrix(m), degrees=degrees)
