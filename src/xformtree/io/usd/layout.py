"""USD's matrix layout, in one place.

Ours: column vectors (``p' = M·p``), the translation in ``M[:3, 3]``. USD's GfMatrix4d is
the transpose: row vectors (``p' = p·M``), the translation in the last row. Every module
that hands a matrix to pxr or takes one from it goes through :func:`from_gf` /
:func:`to_gf`; nothing else transposes for USD.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["from_gf", "to_gf"]

Array = NDArray[np.float64]


def from_gf(mats: Iterable[Any]) -> Array:
    """(n, 4, 4) float64 in our layout from GfMatrix4d values (or (4, 4) rows as USD
    stores them)."""
    from pxr import Vt

    arr = np.asarray(Vt.Matrix4dArray(list(mats)), dtype=np.float64)
    if arr.size == 0:
        return np.empty((0, 4, 4))
    return np.ascontiguousarray(arr.reshape(-1, 4, 4).transpose(0, 2, 1))


def to_gf(m: ArrayLike) -> Any:
    """The GfMatrix4d of one of our (4, 4) matrices."""
    from pxr import Gf

    return Gf.Matrix4d(np.asarray(m, dtype=np.float64).T.tolist())
