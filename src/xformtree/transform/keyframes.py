"""Keyframed TRS frames, sampled at a time.

A :class:`Track` is one animated frame: K keys at strictly increasing times, each channel
(translate, rotation, scale, pivot) given at every key or not at all. At time t between two
keys translate, scale and pivot interpolate linearly and the rotation by SLERP along the
shortest arc (constant angular speed), or by squad through all keys for a track whose
``interpolation`` is "squad" (continuous angular velocity); outside the keys the values
clamp to the first or last key. The local matrix is the TRS form ``T(t)·T(p)·R·S·T(-p)`` (see
:func:`xformtree.transform.ops.trs_matrices`). Rotations are unit quaternions w x y z. Times are in
whatever unit the scene uses (frames, seconds); nothing here assumes one.

Sampling is vectorized over tracks: the keys of all tracks are concatenated once
(:class:`TrackSet`), and a sample is one pass over that array.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from ..rotation.quaternion import quat_normalize
from ..rotation.slerp import slerp
from ..rotation.squad import squad, squad_controls
from .ops import trs_matrices

__all__ = ["INTERPOLATIONS", "Track", "TrackSet", "sample_tracks"]

Array = NDArray[np.float64]


@dataclass
class Track:
    """One keyed frame: K keys at strictly increasing ``times`` (K,).

    Channels are (K, 3) (rotation: (K, 4) quaternions w x y z) or None when not animated
    (identity: translate 0, rotation 1, scale 1, pivot 0). ``interpolation`` of the
    rotation: "slerp" (per segment, shortest arc) or "squad" (smooth through all keys, see
    :mod:`xformtree.rotation.squad`).
    """

    times: np.ndarray
    translate: np.ndarray | None = None
    rotation: np.ndarray | None = None
    scale: np.ndarray | None = None
    pivot: np.ndarray | None = None
    interpolation: str = "slerp"


INTERPOLATIONS = ("slerp", "squad")

_CHANNELS = (("translate", 3, 0.0), ("rotation", 4, None), ("scale", 3, 1.0), ("pivot", 3, 0.0))


class TrackSet:
    """The keys of many tracks in one set of arrays, validated once; ``sample(time)``."""

    def __init__(self, tracks: Sequence[Track]) -> None:
        self.n = n = len(tracks)
        # One list comprehension per field, then numpy over all keys at once.
        times_list = [np.asarray(tr.times, dtype=np.float64) for tr in tracks]
        ndim = np.fromiter((t.ndim for t in times_list), dtype=np.int64, count=n)
        counts = np.fromiter((t.size for t in times_list), dtype=np.int64, count=n)
        bad = (ndim != 1) | (counts == 0)
        if bad.any():
            i = int(np.argmax(bad))
            raise XformtreeError(
                f"track {i}: expected times of shape (K,) with K >= 1, got {times_list[i].shape}",
                index=i,
            )
        self.counts = counts
        starts = np.zeros(n, dtype=np.int64)
        if n:
            np.cumsum(counts[:-1], out=starts[1:])
        self.starts = starts
        total = int(counts.sum())
        owner = np.repeat(np.arange(n), counts)  # track of each key
        self.times = np.concatenate(times_list) if n else np.empty(0)
        bad_t = ~np.isfinite(self.times)
        if bad_t.any():
            i = int(owner[np.argmax(bad_t)])
            raise XformtreeError(f"track {i}: key times are not finite", index=i)
        same = owner[1:] == owner[:-1]
        not_increasing = same & (np.diff(self.times) <= 0)
        if not_increasing.any():
            i = int(owner[1:][np.argmax(not_increasing)])
            raise XformtreeError(f"track {i}: key times are not strictly increasing", index=i)
        self.values: dict[str, Array] = {}
        for name, width, default in _CHANNELS:
            vals = np.full((total, width), 0.0 if default is None else default)
            if default is None:
                vals[:, 0] = 1.0  # identity quaternion
            chans = [getattr(tr, name) for tr in tracks]
            present = np.fromiter((c is not None for c in chans), dtype=bool, count=n)
            if present.any():
                which = np.flatnonzero(present)
                arrs = [np.asarray(chans[i], dtype=np.float64) for i in which.tolist()]
                rows = np.fromiter(
                    (a.shape[0] if a.shape[1:] == (width,) else -1 for a in arrs),
                    dtype=np.int64,
                    count=len(arrs),
                )
                wrong = rows != counts[which]
                if wrong.any():
                    k = int(np.argmax(wrong))
                    i = int(which[k])
                    raise XformtreeError(
                        f"track {i}: expected {name} of shape ({counts[i]}, {width}), "
                        f"got {arrs[k].shape}",
                        index=i,
                    )
                vals[present[owner]] = np.concatenate(arrs)
            finite = np.isfinite(vals).all(axis=1)
            if not finite.all():
                i = int(owner[np.argmax(~finite)])
                raise XformtreeError(f"track {i}: {name} keys are not finite", index=i)
            if name == "rotation":
                try:
                    vals = quat_normalize(vals)
                except XformtreeError as e:
                    i = int(owner[e.index or 0])
                    raise XformtreeError(f"track {i}: {e.message}", index=i) from e
            self.values[name] = vals
        self._squad = _squad_keys(tracks, self.times, self.values["rotation"], starts)

    @property
    def time_range(self) -> tuple[float, float] | None:
        """(earliest key time, latest key time) over all tracks; None without tracks."""
        if self.n == 0:
            return None
        first = self.times[self.starts]
        last = self.times[self.starts + self.counts - 1]
        return float(first.min()), float(last.max())

    def _segments(self, time: float | None) -> tuple[np.ndarray, np.ndarray, Array]:
        """Per track: global index of the key at or before ``time``, of the next key, and
        the fraction u in [0, 1] between them (clamped outside the keys)."""
        starts, counts = self.starts, self.counts
        if time is None:
            return starts, starts, np.zeros(self.n)
        t = float(time)
        if not np.isfinite(t):
            raise XformtreeError(f"time {time!r} is not finite: expected a number")
        # Keys at or before t, per track: one pass over all keys.
        before = np.add.reduceat((self.times <= t).astype(np.int64), starts)
        j = starts + np.clip(before - 1, 0, counts - 1)
        j1 = np.minimum(j + 1, starts + counts - 1)
        t0 = self.times[j]
        dt = self.times[j1] - t0
        moving = dt > 0
        u = np.zeros(self.n)
        u[moving] = np.clip((t - t0[moving]) / dt[moving], 0.0, 1.0)
        return j, j1, u

    def channels(self, time: float | None) -> dict[str, Array]:
        """Each channel at ``time``: translate/scale/pivot (n, 3), rotation (n, 4)."""
        j, j1, u = self._segments(time)
        out: dict[str, Array] = {}
        for name, _, _ in _CHANNELS:
            v = self.values[name]
            a, b = v[j], v[j1]
            if name == "rotation":
                out[name] = slerp(a, b, u)
                if self._squad is not None:
                    out[name] = self._squad.sample(out[name], j, j1, u)
            else:
                w = u[:, None]  # (1 - u)·a + u·b: no b - a to overflow, exact at both keys
                out[name] = (1.0 - w) * a + w * b
        return out

    def sample(self, time: float | None) -> Array:
        """(n, 4, 4) local TRS matrices at ``time``; None = each track's first key."""
        if self.n == 0:
            return np.empty((0, 4, 4))
        c = self.channels(time)
        return trs_matrices(c["translate"], c["rotation"], c["scale"], c["pivot"])


class _SquadRotations:
    """The squad tracks of a TrackSet: their indices and every key's control points."""

    def __init__(self, which: np.ndarray, keys: Array, a: Array, b: Array) -> None:
        self.which, self.keys, self.a, self.b = which, keys, a, b

    def sample(self, rot: Array, j: np.ndarray, j1: np.ndarray, u: Array) -> Array:
        """``rot`` (slerped, one row per track) with the squad tracks' rows replaced."""
        w = self.which
        out = rot.copy()
        out[w] = squad(self.keys[j[w]], self.keys[j1[w]], self.a[j[w]], self.b[j1[w]], u[w])
        return out


def _squad_keys(
    tracks: Sequence[Track], times: Array, rotation: Array, starts: np.ndarray
) -> _SquadRotations | None:
    kinds = [tr.interpolation for tr in tracks]
    unknown = [i for i, k in enumerate(kinds) if k not in INTERPOLATIONS]
    if unknown:
        i = unknown[0]
        raise XformtreeError(
            f"track {i}: interpolation {kinds[i]!r}: expected one of {', '.join(INTERPOLATIONS)}",
            index=i,
        )
    which = np.flatnonzero(np.array([k == "squad" for k in kinds], dtype=bool))
    if which.size == 0:
        return None
    return _SquadRotations(which, *squad_controls(times, rotation, starts))


def sample_tracks(tracks: Sequence[Track], time: float | None) -> np.ndarray:
    """(len(tracks), 4, 4) local TRS matrices at ``time``.

    None = each track's first key; times outside the keys clamp; translate/scale/pivot
    interpolate linearly, rotation by SLERP along the shortest arc. To sample the same
    tracks at many times, build a :class:`TrackSet` once and call its ``sample``.
    """
    return TrackSet(tracks).sample(time)
