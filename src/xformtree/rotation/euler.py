"""Euler angles: all 12 axis sequences, intrinsic or extrinsic.

Conventions: active rotations, column vectors, angles in radians unless ``degrees=True``,
given in sequence order (scipy's rule: for ``ZYX`` the first angle is about Z).

- extrinsic ``xyz`` (fixed axes): R = Rz(a3)·Ry(a2)·Rx(a1), the first rotation acts first.
- intrinsic ``XYZ`` (moving axes): R = Rx(a1)·Ry(a2)·Rz(a3).
  Extrinsic ``xyz`` with angles (a, b, c) equals intrinsic ``ZYX`` with (c, b, a).

Spellings (``parse_seq``): ``xyz`` lowercase = extrinsic, ``XYZ`` uppercase = intrinsic (scipy);
``sxyz`` static = extrinsic, ``rzyx`` rotating = intrinsic (transformations.py, ROS tf), the
angles staying in the order of the letters as written.

Ranges returned: first and third angle in [-π, π), middle angle in [-π/2, π/2] for
Tait-Bryan sequences (xyz…) and [0, π] for proper Euler sequences (xyx…). At a gimbal lock
(middle angle within 1e-7 rad of ±π/2, resp. 0 or π) the triple is still valid, with the
third angle set to 0, as scipy does; ``return_gimbal=True`` also returns the flags.
"""

from __future__ import annotations

from typing import Literal, NamedTuple, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from ._blocks import rowwise
from .matrix import matrix_from_quat, quat_from_matrix
from .quaternion import _canonical_inplace, _first_bad, check_quat, check_shape

__all__ = [
    "SEQUENCES",
    "GIMBAL_EPS",
    "EulerSeq",
    "parse_seq",
    "quat_from_euler",
    "matrix_from_euler",
    "euler_from_quat",
    "euler_from_matrix",
]

Array = NDArray[np.float64]

SEQUENCES: tuple[str, ...] = (
    "xyz", "xzy", "yxz", "yzx", "zxy", "zyx",
    "xyx", "xzx", "yxy", "yzy", "zxz", "zyz",
)  # fmt: skip
GIMBAL_EPS = 1e-7  # radians from the singular middle angle, as scipy


class EulerSeq(NamedTuple):
    """An axis sequence: ``axes`` in lowercase sequence order, and whether axes are fixed."""

    axes: str
    extrinsic: bool

    @property
    def scipy(self) -> str:
        """scipy's spelling: ``xyz`` extrinsic, ``XYZ`` intrinsic."""
        return self.axes if self.extrinsic else self.axes.upper()

    @property
    def tf(self) -> str:
        """transformations.py / ROS tf spelling: ``sxyz`` static, ``rxyz`` rotating."""
        return ("s" if self.extrinsic else "r") + self.axes

    @property
    def proper(self) -> bool:
        """True for proper Euler sequences (first axis = third axis, e.g. zxz)."""
        return self.axes[0] == self.axes[2]

    def __str__(self) -> str:
        return self.scipy


def parse_seq(spec: str, extrinsic: bool | None = None) -> EulerSeq:
    """Parse any accepted spelling (``xyz``, ``XYZ``, ``sxyz``, ``rzyx``).

    ``extrinsic`` overrides what the spelling says (the --intrinsic/--extrinsic flags).
    """
    if not isinstance(spec, str):
        raise XformtreeError(f"expected an Euler sequence string, got {spec!r}")
    s = spec.strip()
    if len(s) == 4 and s[0] in "sr" and s[1:].islower():
        axes, ext = s[1:], s[0] == "s"
    elif len(s) == 3 and s.islower():
        axes, ext = s, True
    elif len(s) == 3 and s.isupper():
        axes, ext = s.lower(), False
    else:
        axes, ext = "", True
    if axes not in SEQUENCES:
        raise XformtreeError(
            f"unknown Euler sequence {spec!r}: expected one of the 12 sequences "
            "(xyz … zyz, xyx … zxz) spelled xyz (extrinsic), XYZ (intrinsic), "
            "sxyz or rxyz"
        )
    return EulerSeq(axes, ext if extrinsic is None else bool(extrinsic))


def _as_seq(seq: str | EulerSeq, extrinsic: bool | None) -> EulerSeq:
    if isinstance(seq, EulerSeq):
        return seq if extrinsic is None else EulerSeq(seq.axes, bool(extrinsic))
    return parse_seq(seq, extrinsic)


_AXIS = {"x": 0, "y": 1, "z": 2}


def _levi(i: int, j: int, k: int) -> int:
    """Levi-Civita symbol of axis indices."""
    return (i - j) * (j - k) * (k - i) // 2


def _wrap(a: Array) -> Array:
    """Angles to [-π, π); the modulo alone can round up to π for inputs just below -π."""
    out = (a + np.pi) % (2 * np.pi) - np.pi
    return np.where(out >= np.pi, out - 2 * np.pi, out)


def _check_angles(angles: ArrayLike) -> Array:
    arr = check_shape(angles, (3,), "angles")
    finite = np.isfinite(arr).all(axis=-1)
    if not finite.all():
        raise XformtreeError("Euler angles are not finite", index=_first_bad(~finite))
    return arr


def quat_from_euler(
    angles: ArrayLike,
    seq: str | EulerSeq,
    *,
    extrinsic: bool | None = None,
    degrees: bool = False,
    canonical: bool = True,
) -> Array:
    """Unit quaternions (w x y z) of Euler angles (..., 3) in sequence order.

    With ``canonical=False`` the sign is that of the product of the three elemental
    quaternions (scipy's ``as_quat()``); by default w >= 0.
    """
    sq = _as_seq(seq, extrinsic)
    arr = _check_angles(angles)
    axes = [_AXIS[a] for a in sq.axes]
    scale = np.pi / 360.0 if degrees else 0.5  # to half angles
    reverse = sq.extrinsic  # R3·R2·R1 is the intrinsic product of the reversed sequence
    if reverse:
        axes = axes[::-1]
    i, j, k = axes
    m = 3 - i - j
    e_ijm, coef = _levi(i, j, m), {ax: _levi(ax, 3 - ax - k, k) for ax in range(3) if ax != k}

    def block(a: Array) -> Array:
        h = np.ascontiguousarray(a.T[::-1] if reverse else a.T) * scale
        c = np.cos(h)
        s = np.sin(h)
        # e_i(a1) ⊗ e_j(a2), i != j: w = c1c2, v_i = s1c2, v_j = c1s2, v_m = ε(i,j,m)·s1s2.
        v: list[Array] = [c[0]] * 3
        w = c[0] * c[1]
        v[i] = s[0] * c[1]
        v[j] = c[0] * s[1]
        v[m] = s[0] * s[1]
        if e_ijm < 0:
            np.negative(v[m], out=v[m])
        # … ⊗ e_k(a3): w' = w·c3 − s3·v_k, v'_k = c3·v_k + s3·w, v'_l = c3·v_l + s3·(v × e_k)_l.
        c3, s3 = c[2], s[2]
        o = np.empty((4, len(w)))
        np.subtract(w * c3, s3 * v[k], out=o[0])
        np.add(c3 * v[k], s3 * w, out=o[1 + k])
        for ax, sign in coef.items():
            n = 3 - ax - k
            t = s3 * v[n]
            if sign > 0:
                np.add(c3 * v[ax], t, out=o[1 + ax])
            else:
                np.subtract(c3 * v[ax], t, out=o[1 + ax])
        if canonical:
            _canonical_inplace(o)
        return o.T

    return rowwise(block, arr, (3,), (4,))


def matrix_from_euler(
    angles: ArrayLike,
    seq: str | EulerSeq,
    *,
    extrinsic: bool | None = None,
    degrees: bool = False,
    passive: bool = False,
) -> Array:
    """Rotation matrices (..., 3, 3) of Euler angles (..., 3) in sequence order.

    ``passive=True`` gives the change-of-basis matrix (rotating the frame instead of the
    point): the transpose of the active one.
    """
    m = matrix_from_quat(quat_from_euler(angles, seq, extrinsic=extrinsic, degrees=degrees))
    return m.swapaxes(-1, -2) if passive else m


@overload
def euler_from_quat(
    quat: ArrayLike,
    seq: str | EulerSeq,
    *,
    extrinsic: bool | None = ...,
    degrees: bool = ...,
    return_gimbal: Literal[False] = ...,
) -> Array: ...
@overload
def euler_from_quat(
    quat: ArrayLike,
    seq: str | EulerSeq,
    *,
    extrinsic: bool | None = ...,
    degrees: bool = ...,
    return_gimbal: Literal[True],
) -> tuple[Array, NDArray[np.bool_]]: ...
def euler_from_quat(
    quat: ArrayLike,
    seq: str | EulerSeq,
    *,
    extrinsic: bool | None = None,
    degrees: bool = False,
    return_gimbal: bool = False,
) -> Array | tuple[Array, NDArray[np.bool_]]:
    """Euler angles (..., 3), in sequence order, of quaternions (w x y z).

    Direct method of Bernardes & Viollet (2022, "Quaternion to Euler angles conversion:
    a direct, general and computationally efficient method"), the one scipy uses; the
    result does not depend on the sign of ``quat``.
    """
    sq = _as_seq(seq, extrinsic)
    q = check_quat(quat)  # the formulas below are scale-invariant: no need to normalize
    axes = [_AXIS[a] for a in sq.axes]
    if not sq.extrinsic:  # intrinsic = extrinsic of the reversed sequence, angles reversed
        axes = axes[::-1]
    i, j, k = axes
    proper = i == k
    if proper:
        k = 3 - i - j
    sign = _levi(i, j, k)

    def block(qb: Array) -> Array:
        qw, qi, qj, qk = np.ascontiguousarray(qb.T[[0, 1 + i, 1 + j, 1 + k]])
        if proper:
            a, b, c, d = qw, qi, qj, qk * sign
        else:
            a, b, c, d = qw - qj, qi + qk * sign, qj + qw, qk * sign - qi
        middle = 2.0 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
        half_sum = np.arctan2(b, a)
        half_diff = np.arctan2(d, c)
        first = half_sum - half_diff
        third = half_sum + half_diff
        at_zero = np.abs(middle) <= GIMBAL_EPS
        at_pi = np.abs(middle - np.pi) <= GIMBAL_EPS
        gimbal = at_zero | at_pi
        if gimbal.any():
            # Only the sum (at 0) or difference (at π) of the outer angles is defined: put
            # it all in the angle that comes first in sequence order, the other one is 0.
            locked = np.where(at_zero, 2.0 * half_sum, 2.0 * half_diff)
            if sq.extrinsic:
                first = np.where(gimbal, np.where(at_zero, locked, -locked), first)
                third = np.where(gimbal, 0.0, third)
            else:
                first = np.where(gimbal, 0.0, first)
                third = np.where(gimbal, locked, third)
        if not proper:
            third = third * sign
            middle = middle - np.pi / 2
        first = _wrap(first)
        third = _wrap(third)
        ordered = (first, middle, third) if sq.extrinsic else (third, middle, first)
        return np.stack(ordered + (gimbal.astype(np.float64),), axis=-1)

    res = rowwise(block, q, (4,), (4,))
    out = res[..., :3]
    gimbal = res[..., 3] != 0
    if degrees:
        out = np.rad2deg(out)
    return (out, gimbal) if return_gimbal else out


@overload
def euler_from_matrix(
    matrix: ArrayLike,
    seq: str | EulerSeq,
    *,
    extrinsic: bool | None = ...,
    degrees: bool = ...,
    passive: bool = ...,
    return_gimbal: Literal[False] = ...,
) -> Array: ...
@overload
def euler_from_matrix(
    matrix: ArrayLike,
    seq: str | EulerSeq,
    *,
    extrinsic: bool | None = ...,
    degrees: bool = ...,
    passive: bool = ...,
    return_gimbal: Literal[True],
) -> tuple[Array, NDArray[np.bool_]]: ...
def euler_from_matrix(
    matrix: ArrayLike,
    seq: str | EulerSeq,
    *,
    extrinsic: bool | None = None,
    degrees: bool = False,
    passive: bool = False,
    return_gimbal: bool = False,
) -> Array | tuple[Array, NDArray[np.bool_]]:
    """Euler angles (..., 3) of rotation matrices (checked: proper and orthonormal to 1e-6);
    ``passive=True`` reads them as change-of-basis matrices (transposes of the active)."""
    m = np.asarray(matrix, dtype=np.float64)
    q = quat_from_matrix(m.swapaxes(-1, -2) if passive else m)
    return euler_from_quat(  # type: ignore[call-overload, no-any-return]
        q, seq, extrinsic=extrinsic, degrees=degrees, return_gimbal=return_gimbal
    )
