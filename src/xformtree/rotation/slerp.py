"""Spherical linear interpolation of quaternions (w x y z).

slerp(q1, q2, t) = q1·(q1⁻¹·q2)^t along the shortest arc: q2 is negated where q1·q2 < 0
(q and −q are the same rotation), so the rotation turns by at most 180°, at constant
angular speed in t.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from .quaternion import _broadcast, _finite_result, check_finite, check_shape, quat_normalize

__all__ = ["slerp", "slerp_path"]

Array = NDArray[np.float64]


def slerp(q1: ArrayLike, q2: ArrayLike, t: ArrayLike) -> Array:
    """Interpolate unit quaternions; t = 0 gives q1, t = 1 gives ±q2 (the shortest arc).

    Shapes broadcast: ``q1``/``q2`` (..., 4), ``t`` (...), result (..., 4). Inputs are
    normalized. t outside [0, 1] extrapolates along the same great circle. Zero or
    non-finite quaternions, non-finite t and shapes that do not broadcast are errors.
    """
    a = quat_normalize(q1)
    b = quat_normalize(q2)
    _broadcast("q1", a, "q2", b, 1, 1)
    tt = check_finite(check_shape(t, (), "t"), "t", tail=0)[..., None]
    try:
        np.broadcast_shapes(a.shape, b.shape, tt.shape)
    except ValueError:
        raise XformtreeError(
            f"`t` {tt.shape[:-1]} does not broadcast with `q1` {a.shape} and `q2` {b.shape}"
        ) from None
    dot = np.einsum("...i,...i->...", a, b)[..., None]
    b = np.where(dot < 0, -b, b)
    # Half the rotation angle between them, stable near 0 (arccos(dot) is not).
    theta = 2.0 * np.arctan2(np.linalg.norm(b - a, axis=-1), np.linalg.norm(b + a, axis=-1))
    theta = theta[..., None]
    small = theta < 1e-6
    sin_theta = np.where(small, 1.0, np.sin(theta))
    w1 = np.where(small, 1.0 - tt, np.sin((1.0 - tt) * theta) / sin_theta)
    w2 = np.where(small, tt, np.sin(tt * theta) / sin_theta)
    out = w1 * a + w2 * b
    with np.errstate(over="ignore", invalid="ignore"):
        out = out / np.linalg.norm(out, axis=-1, keepdims=True)
    return _finite_result(out, "slerp")


def slerp_path(
    q1: ArrayLike, q2: ArrayLike, t: ArrayLike, *, xyzw: bool = False, canonical: bool = True
) -> Array:
    """``slerp`` from one quaternion to another at every ``t`` (n,): (n, 4) rows in the
    input order (x y z w with ``xyzw``), with w >= 0 when ``canonical``."""
    from .quaternion import quat_canonical, quat_wxyz_from_xyzw, quat_xyzw_from_wxyz

    a = check_shape(q1, (4,), "q1")
    b = check_shape(q2, (4,), "q2")
    if xyzw:
        a, b = quat_wxyz_from_xyzw(a), quat_wxyz_from_xyzw(b)
    path = slerp(a[None, :], b[None, :], np.asarray(t, dtype=np.float64))
    if canonical:
        path = quat_canonical(path)
    return quat_xyzw_from_wxyz(path) if xyzw else path
