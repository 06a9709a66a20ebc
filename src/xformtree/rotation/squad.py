"""Squad: smooth interpolation through many quaternion keys (Shoemake's spherical quadrangle).

Conventions: unit quaternions (..., 4) w x y z, Hamilton product; key times strictly
increasing, in any unit. Between keys i and i+1, with u = (t − t_i)/(t_{i+1} − t_i),

    squad(u) = slerp(slerp(q_i, q_{i+1}, u), slerp(a_i, b_{i+1}, u), 2u(1 − u))

Key signs are made continuous first (q_{i−1}·q_i >= 0), so each segment takes the short
way. The inner control points are a_i = q_i·exp(α_i) (leaving key
i) and b_i = q_i·exp(β_i) (arriving at key i). Differentiating squad at u = 0 and u = 1
gives the body-frame rates q⁻¹·dq/dt = (L_i + 2α_i)/Δ_i leaving and (L_{i−1} − 2β_i)/Δ_{i−1}
arriving, where L_i = log(q_i⁻¹·q_{i+1}) and Δ_i = t_{i+1} − t_i. Both are set to the
same tangent V_i = (L_{i−1} + L_i)/(Δ_{i−1} + Δ_i) (the chord over both neighbours), so
the angular velocity ω = 2·q⁻¹·dq/dt is continuous at every interior key, for uneven key
spacing too. With even spacing α_i = β_i = −(L_i − L_{i−1})/4: Shoemake's control point.
At the first and last key the control point is the key itself (α = β = 0).

Every key is hit exactly (u = 0 returns q_i bit for bit); times outside the keys clamp.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from .quaternion import check_quat, quat_conjugate, quat_multiply, quat_normalize

__all__ = ["SquadKeys", "quat_exp", "quat_log", "squad", "squad_controls"]

Array = NDArray[np.float64]


def quat_log(q: ArrayLike) -> Array:
    """log of unit quaternions (..., 4) -> (..., 3): the vector v with q = exp(v) =
    (cos|v|, sin|v|·v/|v|), |v| = half the rotation angle, in [0, π]."""
    qq = np.asarray(q, dtype=np.float64)
    vec = qq[..., 1:]
    s = np.linalg.norm(vec, axis=-1)
    half = np.arctan2(s, qq[..., 0])
    scale = np.where(s > 1e-300, half / np.where(s > 1e-300, s, 1.0), 1.0)
    return vec * scale[..., None]


def quat_exp(v: ArrayLike) -> Array:
    """exp of pure quaternions (..., 3) -> unit quaternions (..., 4): (cos|v|, sin|v|·v/|v|)."""
    vv = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(vv, axis=-1)
    sinc = np.where(n > 1e-8, np.sin(n) / np.where(n > 1e-8, n, 1.0), 1.0 - n * n / 6.0)
    return np.concatenate([np.cos(n)[..., None], vv * sinc[..., None]], axis=-1)


def _check_keys(times: ArrayLike, quats: ArrayLike) -> tuple[Array, Array]:
    t = np.asarray(times, dtype=np.float64)
    q = check_quat(quats, "keys")
    if t.ndim != 1 or t.size == 0:
        raise XformtreeError(f"expected key times of shape (K,) with K >= 1, got {t.shape}")
    if q.shape != (t.size, 4):
        raise XformtreeError(
            f"expected {t.size} quaternion keys (one per time) of shape ({t.size}, 4), "
            f"got {q.shape}"
        )
    if not np.isfinite(t).all():
        raise XformtreeError("key times are not finite", index=int(np.argmax(~np.isfinite(t))))
    bad = np.diff(t) <= 0
    if bad.any():
        i = int(np.argmax(bad)) + 1
        raise XformtreeError(
            f"key time {float(t[i])!r} after {float(t[i - 1])!r}: "
            "expected strictly increasing times",
            index=i,
        )
    return t, q


def squad_controls(
    times: ArrayLike, quats: ArrayLike, starts: ArrayLike | None = None
) -> tuple[Array, Array, Array]:
    """Sign-continuous keys and their control points, for one or many tracks at once.

    ``times`` (K,) and ``quats`` (K, 4) hold consecutive tracks whose first keys are at
    indices ``starts`` (default: one track). Returns ``(keys, a, b)``, each (K, 4): the
    continuous unit keys, the control point leaving each key and the one arriving at it.
    """
    t = np.asarray(times, dtype=np.float64)
    q = quat_normalize(quats)
    k = t.size
    first = np.zeros(k, dtype=bool)
    first[np.asarray([0] if starts is None else starts, dtype=np.int64)] = True
    last = np.roll(first, -1)
    last[-1] = True
    # Signs: continuous within each track (a track's first key is kept as given).
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    flip = np.where((dots < 0) & ~first[1:], -1.0, 1.0)
    # A cumulative product restarted at every track's first key: divide by its value there.
    cum = np.concatenate([[1.0], np.cumprod(flip)])
    track_of = np.cumsum(first) - 1
    firsts = np.flatnonzero(first)
    q = q * (cum / cum[firsts][track_of])[:, None]
    # L_i = log(q_i⁻¹ q_{i+1}) and Δ_i for every key with a next key in its track.
    lg = np.zeros((k, 3))
    dt = np.ones(k)
    has_next = ~last
    if has_next.any():
        nxt = np.flatnonzero(has_next)
        lg[nxt] = quat_log(quat_multiply(quat_conjugate(q[nxt]), q[nxt + 1]))
        dt[nxt] = t[nxt + 1] - t[nxt]
    inner = ~first & ~last
    alpha = np.zeros((k, 3))
    beta = np.zeros((k, 3))
    if inner.any():
        i = np.flatnonzero(inner)
        lp, ln = lg[i - 1], lg[i]
        dp, dn = dt[i - 1], dt[i]
        v = (lp + ln) / (dp + dn)[:, None]
        alpha[i] = (v * dn[:, None] - ln) / 2
        beta[i] = (lp - v * dp[:, None]) / 2
    a = quat_multiply(q, quat_exp(alpha))
    b = quat_multiply(q, quat_exp(beta))
    return q, a, b


def _slerp_log(p: Array, r: Array, u: Array) -> Array:
    """p·exp(u·log(p⁻¹·r)): slerp without shortest-arc flipping (u = 0 gives p exactly)."""
    d = quat_multiply(quat_conjugate(p), r)
    return quat_multiply(p, quat_exp(u[..., None] * quat_log(d)))


def squad(q0: ArrayLike, q1: ArrayLike, a0: ArrayLike, b1: ArrayLike, u: ArrayLike) -> Array:
    """One squad segment (shapes broadcast): from key q0 (leaving control a0) to key q1
    (arriving control b1) at fractions u in [0, 1]. q0 and q1 must be sign-continuous."""
    uu = np.asarray(u, dtype=np.float64)
    p0, p1, c0, c1 = (np.asarray(x, dtype=np.float64) for x in (q0, q1, a0, b1))
    outer = _slerp_log(p0, p1, uu)
    inner = _slerp_log(c0, c1, uu)
    out = _slerp_log(outer, inner, 2.0 * uu * (1.0 - uu))
    return np.where((uu == 1.0)[..., None], p1, out)


class SquadKeys:
    """Squad through one track of keys: ``SquadKeys(times, quats).sample(at)``.

    ``times`` (K,) strictly increasing, ``quats`` (K, 4) w x y z (normalized here, signs
    made continuous). ``sample`` takes times (N,) and returns (N, 4) unit quaternions,
    clamped to the first and last key outside the key times.
    """

    def __init__(self, times: ArrayLike, quats: ArrayLike) -> None:
        self.times, q = _check_keys(times, quats)
        self.keys, self.a, self.b = squad_controls(self.times, q)

    def sample(self, at: ArrayLike) -> Array:
        t = np.asarray(at, dtype=np.float64)
        if not np.isfinite(t).all():
            raise XformtreeError("sample times are not finite")
        k = self.times.size
        j = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, k - 1)
        j1 = np.minimum(j + 1, k - 1)
        span = self.times[j1] - self.times[j]
        u = np.where(span > 0, (t - self.times[j]) / np.where(span > 0, span, 1.0), 0.0)
        u = np.clip(u, 0.0, 1.0)
        return squad(self.keys[j], self.keys[j1], self.a[j], self.b[j1], u)
