"""One rotation given either as Euler angles or as a quaternion (a transform's rotation part).

Conventions are arguments: the Euler sequence (``seq``, lowercase extrinsic, uppercase
intrinsic; ``extrinsic`` overrides), angles in degrees unless ``degrees=False``, the
quaternion w x y z unless ``xyzw`` (normalized here). Column vectors, active rotations.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from .euler import matrix_from_euler
from .matrix import matrix_from_quat
from .quaternion import check_quat, quat_wxyz_from_xyzw

__all__ = ["matrix_from_euler_or_quat"]


def matrix_from_euler_or_quat(
    euler: ArrayLike | None = None,
    quat: ArrayLike | None = None,
    *,
    seq: str = "xyz",
    extrinsic: bool | None = None,
    degrees: bool = True,
    xyzw: bool = False,
) -> NDArray[np.float64]:
    """The (3, 3) rotation matrix of ``euler`` (3,) or ``quat`` (4,); the identity when
    neither is given. Giving both is an error (neither would silently win)."""
    if euler is not None and quat is not None:
        raise XformtreeError("give Euler angles or a quaternion for the rotation, not both")
    if euler is not None:
        angles = np.asarray(euler, dtype=np.float64)
        if not np.isfinite(angles).all():
            raise XformtreeError(f"Euler angles are not finite: {angles.tolist()}")
        return matrix_from_euler(angles, seq, extrinsic=extrinsic, degrees=degrees)
    if quat is not None:
        q = check_quat(quat, "quaternion")
        return matrix_from_quat(quat_wxyz_from_xyzw(q) if xyzw else q)
    return np.eye(3)
