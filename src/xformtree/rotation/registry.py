"""The rotation representations and the conversion engine behind ``xft rot``.

Five representations, each a fixed number of values per rotation (one row):

=========== ===== ==========================================================
euler       3     angles in sequence order (``Conventions.seq`` / ``to_seq``)
quat        4     w x y z, or x y z w with ``xyzw``
matrix      9     the 3x3 rotation matrix row by row (active, or passive)
axis-angle  4     ax ay az angle
rotvec      3     axis·angle
=========== ===== ==========================================================

Every conversion goes through a unit quaternion; angles are radians unless
``Conventions.degrees``. Input is validated row by row and the first bad row is reported
through ``XformtreeError.index``; a result that is not finite (an input too large to
convert) is an error too, never printed. Matrix orthonormality and quaternion unit length
are judged against a tolerance per row (``input_tolerance``: looser for values given with
few decimals).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from .axis_angle import (
    axis_angle_from_quat,
    quat_from_axis_angle,
    quat_from_rotvec,
    rotvec_from_quat,
)
from .euler import EulerSeq, euler_from_quat, parse_seq, quat_from_euler
from .matrix import (
    ORTHONORMAL_TOL,
    NotOrthonormalError,
    _quat_from_matrix,
    check_rotation_matrix,
    input_tolerance,
    matrix_from_quat,
    nearest_rotation,
    orthonormal_error,
)
from .quaternion import (
    _first_bad,
    check_quat,
    check_shape,
    quat_canonical,
    quat_normalize,
    quat_wxyz_from_xyzw,
    quat_xyzw_from_wxyz,
)

__all__ = [
    "Conventions",
    "Converted",
    "GimbalLockError",
    "NotNormalizedError",
    "NotOrthonormalError",
    "Representation",
    "REPRESENTATIONS",
    "convert_rotations",
    "input_deviation",
    "input_tolerance",
]

Array = NDArray[np.float64]


class GimbalLockError(XformtreeError):
    """An Euler output at gimbal lock, refused because ``Conventions.strict``."""


class NotNormalizedError(XformtreeError):
    """A quaternion input not of unit length, refused because ``Conventions.strict``."""


@dataclass(frozen=True)
class Conventions:
    """How rotation values are read and written.

    seq / to_seq: Euler sequence of euler input / output (any spelling; ``to_seq=None``
    means the same as ``seq``); extrinsic overrides the case of both. passive: matrices
    given and printed are passive (a change of basis, the transpose of the active matrix);
    quaternions, axes and angles describe the same rotation either way. degrees: angles
    (Euler, axis-angle angle, rotvec length). xyzw: quaternions scalar-last. canonical:
    printed quaternions have w >= 0. strict: gimbal lock in an Euler output and a
    quaternion input that is not of unit length are errors (else flagged, and normalized).
    orthonormalize: a non-orthonormal matrix input is replaced by its nearest rotation.
    """

    seq: str = "xyz"
    to_seq: str | None = None
    extrinsic: bool | None = None
    passive: bool = False
    degrees: bool = False
    xyzw: bool = False
    canonical: bool = True
    strict: bool = False
    orthonormalize: bool = False

    @property
    def source_seq(self) -> EulerSeq:
        return parse_seq(self.seq, self.extrinsic)

    @property
    def target_seq(self) -> EulerSeq:
        return parse_seq(self.seq if self.to_seq is None else self.to_seq, self.extrinsic)

    def describe(self, src: str, dst: str) -> dict[str, Any]:
        """The conventions used by a src -> dst conversion, for JSON output."""
        out: dict[str, Any] = {
            "vectors": "column",
            "rotation": "passive" if self.passive else "active",
            "angles": "degrees" if self.degrees else "radians",
        }
        if "quat" in (src, dst):
            out["quaternion"] = "xyzw" if self.xyzw else "wxyz"
            out["canonical"] = self.canonical
        for role, name, seq in (("from", src, self.source_seq), ("to", dst, None)):
            if name == "euler":
                s = seq if seq is not None else self.target_seq
                out[f"euler_{role}"] = {
                    "seq": s.scipy,
                    "extrinsic": s.extrinsic,
                    "angles": "in sequence order",
                }
        if "matrix" in (src, dst):
            out["matrix"] = "rows, " + (
                "passive (change of basis, transpose of active)" if self.passive else "active"
            )
        return out


@dataclass(frozen=True)
class Representation:
    """One way of writing a rotation as ``width`` numbers."""

    name: str
    width: int
    _columns: Callable[[Conventions], list[str]]
    _json_key: Callable[[Conventions], str]
    to_quat: Callable[[Array, Conventions, Any], tuple[Array, NDArray[np.bool_] | None]]
    from_quat: Callable[[Array, Conventions], tuple[Array, NDArray[np.bool_] | None]]

    def columns(self, conv: Conventions) -> list[str]:
        """CSV header names."""
        return self._columns(conv)

    def json_key(self, conv: Conventions) -> str:
        """Key of the values in JSON output."""
        return self._json_key(conv)


@dataclass(frozen=True)
class Converted:
    """Converted rows plus per-row flags: gimbal lock in the Euler output, matrix inputs
    replaced by their nearest rotation, quaternion inputs normalized (|q| off by more than
    the tolerance) with their norms."""

    values: Array
    gimbal: NDArray[np.bool_]
    orthonormalized: NDArray[np.bool_]
    normalized: NDArray[np.bool_]
    norms: Array


def _row_text(row: Array) -> str:
    return " ".join(f"{v:.10g}" for v in row)


# --- per representation: values (N, width) <-> unit quaternions (N, 4) -----------------


def _euler_in(v: Array, c: Conventions, tol: Any) -> tuple[Array, None]:
    return quat_from_euler(v, c.source_seq, degrees=c.degrees, canonical=False), None


def _euler_out(q: Array, c: Conventions) -> tuple[Array, NDArray[np.bool_]]:
    return euler_from_quat(q, c.target_seq, degrees=c.degrees, return_gimbal=True)


def _quat_in(v: Array, c: Conventions, tol: Any) -> tuple[Array, NDArray[np.bool_]]:
    q = quat_wxyz_from_xyzw(v) if c.xyzw else v
    try:
        unit = quat_normalize(check_quat(q))
    except XformtreeError as e:
        raise XformtreeError(f"{e.message}: {_row_text(v[e.index or 0])}", index=e.index) from None
    off = input_deviation(v, "quat", c) > tol
    if c.strict and off.any():
        i = _first_bad(off) or 0
        norm = float(np.linalg.norm(v[i]))
        raise NotNormalizedError(
            f"quaternion is not of unit length: |q| = {norm:.10g}: {_row_text(v[i])}", index=i
        )
    return unit, off


def _quat_out(q: Array, c: Conventions) -> tuple[Array, None]:
    if c.canonical:
        q = quat_canonical(q)
    return (quat_xyzw_from_wxyz(q) if c.xyzw else q), None


def _matrix_in(v: Array, c: Conventions, tol: Any) -> tuple[Array, NDArray[np.bool_] | None]:
    m = v.reshape(-1, 3, 3)
    if c.passive:
        m = m.swapaxes(-1, -2)
    fixed = None
    if c.orthonormalize:
        det = np.linalg.det(m)
        fixed = (orthonormal_error(m) > tol) & (det > 0)
        if fixed.any():
            m = m.copy()
            m[fixed] = nearest_rotation(m[fixed])
    try:
        check_rotation_matrix(m, tol=tol)
    except XformtreeError as e:
        raise type(e)(
            f"{e.message}; matrix rows: {_row_text(v[e.index or 0])}", index=e.index
        ) from None
    return _quat_from_matrix(m), fixed


def _matrix_out(q: Array, c: Conventions) -> tuple[Array, None]:
    m = matrix_from_quat(q)
    if c.passive:
        m = m.swapaxes(-1, -2)
    return m.reshape(-1, 9), None


def _axis_angle_in(v: Array, c: Conventions, tol: Any) -> tuple[Array, None]:
    try:
        return quat_from_axis_angle(v[:, :3], v[:, 3], degrees=c.degrees), None
    except XformtreeError as e:
        raise XformtreeError(f"{e.message}: {_row_text(v[e.index or 0])}", index=e.index) from None


def _axis_angle_out(q: Array, c: Conventions) -> tuple[Array, None]:
    axis, angle = axis_angle_from_quat(q, degrees=c.degrees)
    return np.concatenate([axis, angle[:, None]], axis=1), None


def _rotvec_in(v: Array, c: Conventions, tol: Any) -> tuple[Array, None]:
    try:
        return quat_from_rotvec(v, degrees=c.degrees), None
    except XformtreeError as e:
        raise XformtreeError(f"{e.message}: {_row_text(v[e.index or 0])}", index=e.index) from None


def _rotvec_out(q: Array, c: Conventions) -> tuple[Array, None]:
    return rotvec_from_quat(q, degrees=c.degrees), None


def _const(names: list[str]) -> Callable[[Conventions], list[str]]:
    return lambda c: names


REPRESENTATIONS: dict[str, Representation] = {
    "euler": Representation(
        "euler", 3, _const(["a1", "a2", "a3"]), lambda c: "euler", _euler_in, _euler_out
    ),
    "quat": Representation(
        "quat",
        4,
        lambda c: ["x", "y", "z", "w"] if c.xyzw else ["w", "x", "y", "z"],
        lambda c: "quat_xyzw" if c.xyzw else "quat_wxyz",
        _quat_in,
        _quat_out,
    ),
    "matrix": Representation(
        "matrix",
        9,
        _const([f"m{i}{j}" for i in range(3) for j in range(3)]),
        lambda c: "matrix",
        _matrix_in,
        _matrix_out,
    ),
    "axis-angle": Representation(
        "axis-angle",
        4,
        _const(["ax", "ay", "az", "angle"]),
        lambda c: "axis_angle",
        _axis_angle_in,
        _axis_angle_out,
    ),
    "rotvec": Representation(
        "rotvec", 3, _const(["x", "y", "z"]), lambda c: "rotvec", _rotvec_in, _rotvec_out
    ),
}


def input_deviation(values: ArrayLike, src: str, conv: Conventions) -> Array:
    """How far each input row is from an exact rotation: | |q| − 1 | for quaternions,
    max |MᵀM − I| for matrices, 0 for the other representations (N,)."""
    if src not in REPRESENTATIONS:
        raise XformtreeError(
            f"unknown rotation representation {src!r}: expected one of "
            + ", ".join(REPRESENTATIONS)
        )
    v = check_shape(values, (REPRESENTATIONS[src].width,), "values")
    if v.ndim != 2:
        raise XformtreeError(f"expected `values` to be rows (n, width), got {v.shape}")
    with np.errstate(all="ignore"):
        if src == "quat":
            s = np.abs(v).max(axis=1, keepdims=True)
            s = np.where(s > 0, s, 1.0)
            return np.abs(np.linalg.norm(v / s, axis=1) * s[:, 0] - 1.0)
        if src == "matrix":
            return orthonormal_error(v.reshape(-1, 3, 3))
    return np.zeros(len(v))


def convert_rotations(
    values: ArrayLike,
    src: str,
    dst: str,
    conv: Conventions,
    *,
    tol: ArrayLike = ORTHONORMAL_TOL,
) -> Converted:
    """Convert rows of ``src`` values (N, width) to ``dst`` values.

    ``tol``: orthonormality of matrix inputs and unit length of quaternion inputs, one
    value or one per row (``input_tolerance`` of the decimals each row was given with).
    Raises XformtreeError with ``index`` at the first bad row: a non-finite value, a zero
    quaternion or axis, a matrix that is not a rotation (det <= 0, or
    NotOrthonormalError unless ``conv.orthonormalize``), a result that is not finite;
    with ``conv.strict`` also GimbalLockError and NotNormalizedError.
    """
    try:
        r_in, r_out = REPRESENTATIONS[src], REPRESENTATIONS[dst]
    except KeyError as e:
        raise XformtreeError(
            f"unknown rotation representation {e.args[0]!r}: expected one of "
            + ", ".join(REPRESENTATIONS)
        ) from None
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != r_in.width:
        raise XformtreeError(f"expected {src} rows of {r_in.width} values, got shape {v.shape}")
    n = len(v)
    tols = np.broadcast_to(np.asarray(tol, dtype=np.float64), (n,))
    finite = np.isfinite(v).all(axis=1)
    if not finite.all():
        i = _first_bad(~finite)
        assert i is not None
        bad = v[i][~np.isfinite(v[i])][0]
        raise XformtreeError(f"{bad} is not a finite number: {_row_text(v[i])}", index=i)
    with np.errstate(all="ignore"):
        q, flags = r_in.to_quat(v, conv, tols)
        out, gimbal = r_out.from_quat(q, conv)
    ok = np.isfinite(out).all(axis=1)
    if not ok.all():
        i = _first_bad(~ok) or 0
        raise XformtreeError(
            f"the {dst} result is not finite (the input is too large to convert): "
            f"{_row_text(v[i])}",
            index=i,
        )
    gimbal = np.zeros(n, bool) if gimbal is None else gimbal
    if conv.strict and gimbal.any():
        i = _first_bad(gimbal)
        raise GimbalLockError(
            f"gimbal lock converting {_row_text(v[i or 0])} to Euler "
            f"{conv.target_seq.scipy}: only the sum or difference of the outer angles is "
            "defined",
            index=i,
        )
    none = np.zeros(n, bool)
    fixed = flags if src == "matrix" and flags is not None else none
    normalized = flags if src == "quat" and flags is not None else none
    norms = np.linalg.norm(v, axis=1) if src == "quat" else np.ones(n)
    return Converted(out, gimbal, fixed, normalized, norms)
