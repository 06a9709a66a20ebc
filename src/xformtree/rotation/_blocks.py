"""Row-block evaluation of element-wise array code.

Formulas with dozens of temporaries run 2-3× faster on blocks that stay in cache than on
one million-row pass (each fresh multi-MB temporary costs page faults). The Python loop
is per block of BLOCK rows, never per element.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

BLOCK = 8192


def rowwise(
    func: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    x: NDArray[np.float64],
    tail_in: tuple[int, ...],
    tail_out: tuple[int, ...],
) -> NDArray[np.float64]:
    """Apply ``func`` (n, *tail_in) -> (n, *tail_out) to ``x`` (..., *tail_in) by blocks."""
    lead = x.shape[: x.ndim - len(tail_in)]
    flat = x.reshape((-1,) + tail_in)
    n = flat.shape[0]
    if n <= BLOCK:
        return func(flat).reshape(lead + tail_out)
    out = np.empty((n,) + tail_out)
    for start in range(0, n, BLOCK):
        out[start : start + BLOCK] = func(flat[start : start + BLOCK])
    return out.reshape(lead + tail_out)
