"""Spherical linear interpolation of quaternions (w x y z).

slerp(q1, q2, t) = q1·(q1⁻¹·q2)^t along the shortest arc: q2 is negated where q1·q2 < 0
(q and −q are the same rotation), so the rotation turns by at most 180°, at constant
angular speed in t.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .quaternion import quat_normalize

__all__ = ["slerp"]

Array = NDArray[np.float64]


def slerp(q1: ArrayLike, q2: ArrayLike, t: ArrayLike) -> Array:
    """Interpolate unit quaternions; t = 0 gives q1, t = 1 gives ±q2 (the shortest arc).

    Shapes broadcast: ``q1``/``q2`` (..., 4), ``t`` (...), result (..., 4). Inputs are
    normalized. t outside [0, 1] extrapolates along the same great circle.
    """
    a = quat_normalize(q1)
    b = quat_normalize(q2)
    tt = np.asarray(t, dtype=np.float64)[..., None]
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
    return out / np.linalg.norm(out, axis=-1, keepdims=True)
