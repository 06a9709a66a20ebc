"""One block of a chain's poses, entry by entry: the 9 rotation and 3 translation entries of
the pose are each an (n,) array over the configurations, or a Python float while they are
still the same for every configuration.

A URDF chain is mostly constants: origins that are pure translations, rotations by
multiples of 90° (entries 0, ±1 and cos(π/2)), joint axes along a coordinate axis. Kept
entry by entry, a product with an exact 0 is skipped, one with an exact 1 is the other
factor, and a product of constants is a constant, so the arithmetic left is what the
chain really needs: each remaining operation is one numpy call on contiguous (n,) arrays
(no strided (n, 3, 3) views, no (n, 3, 3) products). Skipping ``x·0`` changes no value
other than the sign of a zero result (the outputs write ``-0.0`` as ``0.0``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Union

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .kinematics import _Step

Array = NDArray[np.float64]
Entry = Union[float, Array]  # noqa: UP007 (a runtime alias on Python 3.10)


def _scaled(x: Entry, c: float) -> tuple[Entry, bool]:
    """(x·c, whether the result is a new array): 1 and -1 need no product."""
    if isinstance(x, float):
        return x * c, False
    if c == 1.0:
        return x, False
    if c == -1.0:
        return np.negative(x), True
    return x * c, True


def _sum(terms: list[tuple[Entry, bool]]) -> tuple[Entry, bool]:
    """(Σ terms, whether it is a new array) for terms (entry, owned): constants folded;
    only owned arrays (temporaries) are added into, never an entry still in use."""
    const = 0.0
    acc: Array | None = None
    owned = False
    for x, fresh in terms:
        if isinstance(x, float):
            const += x
        elif acc is None:
            acc, owned = x, fresh
        elif owned:
            np.add(acc, x, out=acc)
        elif fresh:
            acc, owned = np.add(x, acc, out=x), True
        else:
            acc, owned = acc + x, True
    if acc is None:
        return const, False
    if const == 0.0:
        return acc, owned
    return (np.add(acc, const, out=acc) if owned else acc + const), True


def _dot(pairs: list[tuple[Entry, float]]) -> tuple[Entry, bool]:
    """Σ entry·constant, exact zeros skipped."""
    return _sum([_scaled(x, c) for x, c in pairs if c != 0.0])


def _mix(pairs: list[tuple[Entry, Array]]) -> tuple[Entry, bool]:
    """Σ entry·array for (n,) arrays (per configuration), zero entries skipped."""
    terms: list[tuple[Entry, bool]] = []
    for x, c in pairs:
        if isinstance(x, float):
            if x != 0.0:
                terms.append(_scaled(c, x))
        else:
            terms.append((x * c, True))
    return _sum(terms)


def block_entries(steps: list[_Step], qv: Array) -> tuple[list[list[Entry]], list[Entry]]:
    """(R as 3 rows of 3 entries, t as 3 entries) of the chain ``steps`` for the block
    ``qv`` (n, J) of radians / meters (the update rules are ``link_poses``')."""
    rot: list[list[Entry]] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    t: list[Entry] = [0.0, 0.0, 0.0]
    columns = np.ascontiguousarray(qv.T)  # a joint's values contiguous
    for step in steps:
        if step.kind == 0:  # t += R·C_t, R = R·C_R
            assert step.const is not None
            c = step.const.tolist()
            t = [
                _dot([(t[i], 1.0), *((rot[i][j], c[j][3]) for j in range(3))])[0] for i in range(3)
            ]
            rot = [
                [_dot([(row[j], c[j][k]) for j in range(3)])[0] for k in range(3)] for row in rot
            ]
            continue
        value = columns[step.col]
        if step.mult != 1.0 or step.offset != 0.0:
            value = step.mult * value + step.offset
        if step.kind == 2:  # t += q·(R·axis)
            assert step.axis is not None
            ax = step.axis.tolist()
            along = [_dot([(row[j], ax[j]) for j in range(3)])[0] for row in rot]
            t = [_sum([(t[i], False), _mix([(along[i], value)])])[0] for i in range(3)]
            continue
        s, co = np.sin(value), np.cos(value)
        if step.pair is not None:  # about ±e_k: R_a' = c·R_a + s·R_b, R_b' = c·R_b − s·R_a
            a, b = step.pair
            if step.sign < 0:
                s = np.negative(s)
            neg_s = np.negative(s)
            for row in rot:
                ra, rb = row[a], row[b]
                row[a] = _mix([(ra, co), (rb, s)])[0]
                row[b] = _mix([(rb, co), (ra, neg_s)])[0]
            continue
        assert step.k is not None and step.k2 is not None  # R' = R + s·(R·K) + (1 − c)·(R·K²)
        k, k2 = step.k.tolist(), step.k2.tolist()
        vers = 1.0 - co
        new = []
        for row in rot:
            out = []
            for col in range(3):
                rk = _dot([(row[j], k[j][col]) for j in range(3)])[0]
                rk2 = _dot([(row[j], k2[j][col]) for j in range(3)])[0]
                out.append(_sum([(row[col], False), _mix([(rk, s), (rk2, vers)])])[0])
            new.append(out)
        rot = new
    return rot, t


def block_poses(steps: list[_Step], qv: Array) -> Array:
    """(n, 4, 4) poses of one block of configurations along ``steps``."""
    rot, t = block_entries(steps, qv)
    out = np.zeros((len(qv), 4, 4))
    for i in range(3):
        for j in range(3):
            out[:, i, j] = rot[i][j]
        out[:, i, 3] = t[i]
    out[:, 3, 3] = 1.0
    return out
