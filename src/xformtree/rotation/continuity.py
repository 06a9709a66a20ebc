"""Continuity of rotation sequences: quaternion signs and Euler-angle unwrapping.

A rotation has two unit quaternions (q and −q) and, for every Euler sequence, two families
of angle triples (Tait-Bryan: (a, b, c) and (a + π, π − b, c + π); proper Euler:
(a, b, c) and (a + π, −b, c + π)), each angle defined modulo 2π. Converters return one
canonical choice per row, so a smooth motion can jump by 2π, by π or flip sign between
consecutive rows. These functions pick, row after row, the representative nearest the
previous row's: the same rotations, without the jumps.

Conventions: quaternions (..., 4) w x y z; Euler angles (n, 3) in sequence order, radians
unless ``degrees=True``. ``previous`` continues a stream across chunks (the last row that
was output); without it the first row is kept as given.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .euler import EulerSeq, parse_seq

__all__ = ["Continuity", "euler_continuous", "quat_continuous"]

Array = NDArray[np.float64]


def quat_continuous(q: ArrayLike, previous: ArrayLike | None = None) -> Array:
    """Flip signs along axis 0 so that consecutive quaternions have q[i−1]·q[i] >= 0.

    ``q`` is (n, 4); the result represents the same rotations. With ``previous`` (4,) the
    first row is made continuous with it too.
    """
    arr = np.array(q, dtype=np.float64, copy=True)
    if arr.shape[0] == 0:
        return arr
    if previous is not None:
        arr = np.vstack([np.asarray(previous, dtype=np.float64)[None, :], arr])
    dots = np.einsum("ij,ij->i", arr[1:], arr[:-1])
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0, -1.0, 1.0))])
    arr *= flips[:, None]
    return arr[1:] if previous is not None else arr


def _wrap(x: Array, period: float) -> Array:
    """x reduced to [−period/2, period/2)."""
    return (x + period / 2) % period - period / 2


def euler_continuous(
    angles: ArrayLike,
    seq: str | EulerSeq,
    *,
    degrees: bool = False,
    previous: ArrayLike | None = None,
) -> Array:
    """Euler triples (n, 3) of ``seq``, each replaced by the equivalent triple nearest the
    previous row's (Euclidean distance of the three angles), so no angle jumps by more than
    half a turn between consecutive rows. The rotations are unchanged.

    Row by row the choice is: the same family as the previous output or the other one,
    whichever is nearer modulo 2π, then each angle shifted by the multiple of 2π nearest the
    previous angle. Both steps are cumulative sums, so the whole array is done at once.
    """
    s = seq if isinstance(seq, EulerSeq) else parse_seq(seq)
    a = np.array(angles, dtype=np.float64, copy=True)
    if a.shape[0] == 0:
        return a
    full = 360.0 if degrees else 2 * np.pi
    half = full / 2
    head = previous is not None
    if head:
        a = np.vstack([np.asarray(previous, dtype=np.float64)[None, :], a])

    def other(x: Array) -> Array:
        y = x.copy()
        y[..., 0] += half
        y[..., 2] += half
        y[..., 1] = -x[..., 1] if s.proper else half - x[..., 1]
        return y

    alt = other(a)
    # Family switch of row i relative to row i-1 (both taken as given): a switch at one row
    # switches every later row too, since the distance only depends on "same or other".
    d_same = (_wrap(a[1:] - a[:-1], full) ** 2).sum(axis=1)
    d_other = (_wrap(alt[1:] - a[:-1], full) ** 2).sum(axis=1)
    switch = np.concatenate([[0], (d_other < d_same).astype(np.int64)])
    use_other = (np.cumsum(switch) % 2).astype(bool)
    chosen = np.where(use_other[:, None], alt, a)
    # Unwrap each angle: consecutive differences reduced to a half turn, accumulated.
    steps = _wrap(np.diff(chosen, axis=0), full)
    out = np.vstack([chosen[:1], chosen[:1] + np.cumsum(steps, axis=0)])
    return out[1:] if head else out


class Continuity:
    """Continuity across the chunks of a stream: ``Continuity("quat")`` or
    ``Continuity("euler", seq, degrees=True)``; each call takes the next rows (n, 4) or
    (n, 3) and returns them made continuous with everything before."""

    def __init__(self, kind: str, seq: str | EulerSeq | None = None, *, degrees: bool = False):
        if kind not in ("quat", "euler"):
            raise ValueError(f"continuity applies to quat or euler rows, not {kind!r}")
        if kind == "euler" and seq is None:
            raise ValueError("euler continuity needs the Euler sequence")
        self.kind, self.seq, self.degrees = kind, seq, degrees
        self.last: Array | None = None

    def __call__(self, rows: ArrayLike) -> Array:
        arr = np.asarray(rows, dtype=np.float64)
        if arr.shape[0] == 0:
            return arr
        if self.kind == "quat":
            out = quat_continuous(arr, self.last)
        else:
            assert self.seq is not None
            out = euler_continuous(arr, self.seq, degrees=self.degrees, previous=self.last)
        self.last = out[-1].copy()
        return out
