"""One rotation in every dialect users come from (the data behind ``xft rot explain``).

Conventions of the report: column vectors (p' = M·p); matrices are lists of rows; the
``active`` matrix moves points, the ``passive`` one (a change of basis) is its transpose;
quaternions are Hamilton, unit and canonical (w >= 0, or w = 0 and the first non-zero of
x, y, z positive); every angle is given in degrees and in radians.

Euler angles, per dialect (see docs/dialects.md for the sources each was checked in):

- scipy: ``xyz`` lowercase = extrinsic (fixed axes), ``XYZ`` uppercase = intrinsic
  (moving axes); angles in sequence order (for ``ZYX`` the first angle is about z).
- transformations.py / transforms3d / ROS tf: ``sxyz`` static = extrinsic, ``rzyx``
  rotating = intrinsic; the letters are the axes in the order the rotations are performed
  and the angles follow the letters, so ``sxyz`` = scipy ``xyz`` and ``rzyx`` = scipy ``ZYX``
  (same three numbers).
- USD ``rotateXYZ`` … ``rotateZYX``, Maya ``rotateOrder`` xyz … zyx, Blender
  ``rotation_mode`` 'XYZ' … 'ZYX': the value is always the angles about X, Y and Z (in that
  order); the name says which rotation applies first (``rotateXYZ`` = X first = extrinsic
  ``xyz`` = Rz·Ry·Rx). Only the six Tait-Bryan orders exist there.

Each dialect gets the triple its own library returns: scipy's ranges and gimbal-lock rule
(a valid triple, third angle in sequence order 0) everywhere except the transformations.py
names, which follow ``mat2euler`` (middle angle of xzx, yxy, zyz in [-π, 0]; first angle 0
at a lock of an r… name): the same rotation, other numbers. The report is plain data
(dicts, lists, floats, strings, bools): JSON-ready.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from .axis_angle import axis_angle_from_quat, quat_from_axis_angle, quat_from_rotvec
from .euler import SEQUENCES, EulerSeq, euler_from_quat, quat_from_euler
from .matrix import matrix_from_quat, nearest_rotation, orthonormal_error, quat_from_matrix
from .quaternion import check_quat, quat_canonical, quat_normalize, quat_xyzw_from_wxyz

if TYPE_CHECKING:
    from .registry import Conventions

__all__ = [
    "explain_rotation",
    "DIALECTS",
    "EULER_NAMES",
    "NEAR_LOCK_DEG",
    "NEAR_HALF_TURN_DEG",
    "UNIT_TOL",
    "ORTHONORMAL_TOL",
]

Array = NDArray[np.float64]

NEAR_LOCK_DEG = 0.1  # middle Euler angle within this of its singular value: "near gimbal lock"
NEAR_HALF_TURN_DEG = 0.1  # rotation angle within this of 180°: the axis sign is ambiguous
UNIT_TOL = 1e-6  # | |q| - 1 | above this: the input quaternion is "not normalized"
ORTHONORMAL_TOL = 1e-6  # max |MᵀM − I| above this: the input matrix is "not orthonormal"

_WIDTH = {"euler": 3, "quat": 4, "matrix": 9, "axis-angle": 4, "rotvec": 3}
_TAIT_BRYAN = tuple(s for s in SEQUENCES if s[0] != s[2])  # xyz xzy yxz yzx zxy zyx
_AXIS = {"x": 0, "y": 1, "z": 2}
_MAYA_ROTATE_ORDER = {"xyz": 0, "yzx": 1, "zxy": 2, "xzy": 3, "yxz": 4, "zyx": 5}

# What each dialect's names mean and where that was checked (docs/dialects.md has more).
DIALECTS: dict[str, dict[str, str]] = {
    "scipy": {
        "title": "scipy.spatial.transform.Rotation",
        "names": "'xyz' lowercase = extrinsic (fixed axes), 'XYZ' uppercase = intrinsic "
        "(moving axes); angles in sequence order",
        "source": "https://docs.scipy.org/doc/scipy/reference/generated/"
        "scipy.spatial.transform.Rotation.as_euler.html",
    },
    "transformations": {
        "title": "transformations.py / transforms3d / ROS tf",
        "names": "'s' = static (extrinsic), 'r' = rotating (intrinsic); the letters are the "
        "axes in the order the rotations are performed, the angles follow the letters "
        "(sxyz = scipy xyz, rzyx = scipy ZYX). The triple is the one mat2euler returns: "
        "for xzx, yxy, zyz its middle angle is in [-180°, 0°] (scipy: [0°, 180°]), and at a "
        "gimbal lock of an r… name its first angle is 0 (scipy: the third)",
        "source": "transforms3d.euler (_AXES2TUPLE, euler2mat); "
        "https://github.com/cgohlke/transformations",
    },
    "usd": {
        "title": "USD xformOp rotateXYZ … rotateZYX",
        "names": "value = angles about X, Y, Z; the first axis named is applied first "
        "(rotateXYZ = ops rotateZ·rotateY·rotateX = extrinsic xyz)",
        "source": "https://openusd.org/release/api/xform_op_8h.html (UsdGeomXformOpTypes)",
    },
    "maya": {
        "title": "Maya transform.rotateOrder",
        "names": "rotate = angles about X, Y, Z; rotateOrder xyz (0) … zyx (5) is the order "
        "of application (row vectors: R = RX*RY*RZ for xyz), the same as USD's",
        "source": "https://help.autodesk.com/cloudhelp/2019/ENU/Maya-Tech-Docs/Nodes/"
        "transform.html",
    },
    "blender": {
        "title": "Blender Object.rotation_mode",
        "names": "rotation_euler = angles about X, Y, Z (radians in Python, degrees in the "
        "UI); 'XYZ' … 'ZYX' name the axes from the bottom of the gimbal (applied first) to "
        "the top, the same as USD's",
        "source": "https://docs.blender.org/manual/en/latest/advanced/appendices/"
        "rotations.html; https://docs.blender.org/api/current/bpy_types_enum_items/"
        "object_rotation_mode_items.html",
    },
    "gltf": {
        "title": "glTF 2.0 node.rotation",
        "names": "unit quaternion [x, y, z, w], w the scalar; glTF has no Euler angles",
        "source": "https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html#transformations",
    },
}


def _euler_names() -> dict[str, list[tuple[str, EulerSeq]]]:
    """For each dialect with Euler names: (name, sequence) in display order."""
    scipy = [(EulerSeq(a, e).scipy, EulerSeq(a, e)) for e in (True, False) for a in SEQUENCES]
    tf = [(EulerSeq(a, e).tf, EulerSeq(a, e)) for e in (True, False) for a in SEQUENCES]
    usd = [("rotate" + a.upper(), EulerSeq(a, True)) for a in _TAIT_BRYAN]
    maya = [(a, EulerSeq(a, True)) for a in _TAIT_BRYAN]
    blender = [(a.upper(), EulerSeq(a, True)) for a in _TAIT_BRYAN]
    return {"scipy": scipy, "transformations": tf, "usd": usd, "maya": maya, "blender": blender}


EULER_NAMES = _euler_names()
_SHORT = {
    "scipy": "scipy",
    "transformations": "transformations.py/ROS",
    "usd": "USD",
    "maya": "Maya",
    "blender": "Blender",
}
_XYZ_ORDERED = ("usd", "maya", "blender")  # dialects whose values are angles about X, Y, Z


def _floats(a: ArrayLike) -> Any:
    """Plain Python floats (nested lists) for JSON; -0.0 becomes 0.0."""
    return (np.asarray(a, dtype=np.float64) + 0.0).tolist()


def _g(x: float) -> str:
    return f"{x:.10g}"


def _vec(v: ArrayLike) -> str:
    return "(" + ", ".join(_g(x) for x in np.asarray(v, dtype=np.float64).ravel()) + ")"


def _read_input(
    v: Array, src: str, conv: Conventions, tol: float
) -> tuple[Array, dict[str, Any], list[str], Array | None]:
    """Unit canonical quaternion (w x y z) of the input, its description, warnings, and the
    normalized input quaternion when it was not canonical."""
    unit = "°" if conv.degrees else " rad"
    info: dict[str, Any] = {}
    warnings: list[str] = []
    non_canonical = None
    if src == "euler":
        seq = conv.source_seq
        q = quat_from_euler(v, seq, degrees=conv.degrees)
        a = [_g(x) + unit for x in v]
        ax = seq.axes
        if seq.extrinsic:
            text = (
                f"Euler {seq.scipy} (extrinsic, fixed axes): {a[0]} about {ax[0]}, then "
                f"{a[1]} about the fixed {ax[1]}, then {a[2]} about the fixed {ax[2]}: "
                f"R = R{ax[2]}({a[2]})·R{ax[1]}({a[1]})·R{ax[0]}({a[0]})"
            )
        else:
            text = (
                f"Euler {seq.scipy} (intrinsic, moving axes): {a[0]} about {ax[0]}, then "
                f"{a[1]} about the new {ax[1]}, then {a[2]} about the newest {ax[2]}: "
                f"R = R{ax[0]}({a[0]})·R{ax[1]}({a[1]})·R{ax[2]}({a[2]})"
            )
        info["euler"] = {"seq": seq.scipy, "extrinsic": seq.extrinsic, "tf": seq.tf}
    elif src == "quat":
        order = "xyzw" if conv.xyzw else "wxyz"
        qin = check_quat(np.roll(v, 1) if conv.xyzw else v, name="quaternion")
        big = float(np.abs(qin).max())
        norm = float(np.linalg.norm(qin / big)) * big  # inf only if |q| itself overflows
        qn = quat_normalize(qin)
        q = quat_canonical(qn)
        text = f"quaternion {' '.join(order)} = {_vec(v)}"
        if abs(norm - 1.0) > tol:
            text += f", normalized (|q| = {_g(norm)})"
            warnings.append(
                f"input quaternion is not normalized: |q| = {_g(norm)}; explaining q/|q| = "
                f"(w, x, y, z) {_vec(qn)}"
            )
        if not np.array_equal(q, qn):
            non_canonical = qn
            text += "; w < 0, so the canonical quaternion is its negative (the same rotation)"
        info["norm"] = norm
    elif src == "matrix":
        given = v.reshape(3, 3)
        m = given.T if conv.passive else given
        kind = (
            "passive (a change of basis; its transpose is the active rotation)"
            if conv.passive
            else "active (p' = M·p)"
        )
        text = f"3x3 matrix, rows, {kind}"
        s = np.linalg.svd(m, compute_uv=False)
        if not s[0] > 0 or s[2] <= 1e-12 * s[0]:
            raise XformtreeError(
                f"matrix is singular (singular values {_vec(s)}): it is not a rotation and "
                "no rotation can be explained"
            )
        det = float(np.linalg.det(m))
        err = float(orthonormal_error(m))
        info["det"] = det
        info["orthonormal_error"] = err
        if det < 0:
            r = nearest_rotation(-m)
            text += "; det < 0: a reflection, explained as R = −M" + (
                " (M the active matrix, the transpose of the input)" if conv.passive else ""
            )
            warnings.append(
                f"input matrix has det = {_g(det)} < 0: it is a reflection (an improper "
                "rotation), not a rotation. It equals −R: a rotation R followed by the "
                "point inversion p -> −p. Explaining R = −M instead"
                + (" (its nearest rotation, as −M is not orthonormal)" if err > tol else "")
            )
        elif err > tol:
            r = nearest_rotation(m)
            text += "; not orthonormal, explained as its nearest rotation"
            warnings.append(
                f"input matrix is not orthonormal (max |MᵀM − I| = {err:.3g} > "
                f"{tol:g}): explaining the nearest rotation (SVD) instead"
            )
        else:
            r = m
        if not np.array_equal(r, m):
            info["explained_active_matrix"] = _floats(r)
        q = quat_from_matrix(r)
    elif src == "axis-angle":
        axis, angle = v[:3], v[3]
        q = quat_canonical(quat_from_axis_angle(axis, angle, degrees=conv.degrees))
        n = float(np.linalg.norm(axis))
        text = f"{_g(angle)}{unit} about the axis {_vec(axis)} (right-hand rule)"
        if abs(n - 1.0) > tol:
            text += f", normalized to {_vec(axis / n)}"
    elif src == "rotvec":
        q = quat_canonical(quat_from_rotvec(v, degrees=conv.degrees))
        n = float(np.linalg.norm(v))
        text = f"rotation vector {_vec(v)}: {_g(n)}{unit} (its length)"
        text += f" about {_vec(v / n)}" if n > 0 else " (the identity)"
    else:  # pragma: no cover - caller validates src
        raise AssertionError(src)
    info["interpretation"] = text
    return q, info, warnings, non_canonical


def _euler_table(q: Array) -> dict[EulerSeq, tuple[Array, bool, bool]]:
    """(angles in radians, at gimbal lock, near gimbal lock) for all 24 sequences."""
    seqs = [EulerSeq(a, e) for e in (True, False) for a in SEQUENCES]
    angles = np.empty((len(seqs), 3))
    locked = np.empty(len(seqs), dtype=bool)
    for n, s in enumerate(seqs):
        angles[n], locked[n] = euler_from_quat(q, s, return_gimbal=True)
    mid = angles[:, 1]
    proper = np.array([s.proper for s in seqs])
    near_rad = np.deg2rad(NEAR_LOCK_DEG)
    near = np.where(
        proper,
        (mid <= near_rad) | (np.pi - mid <= near_rad),
        np.pi / 2 - np.abs(mid) <= near_rad,
    )
    return {s: (angles[n], bool(locked[n]), bool(near[n])) for n, s in enumerate(seqs)}


def _euler_entry(rad: Array, locked: bool, near: bool) -> dict[str, Any]:
    return {
        "degrees": _floats(np.rad2deg(rad)),
        "radians": _floats(rad),
        "gimbal_lock": locked,
        "near_gimbal_lock": near or locked,
    }


def _about_xyz(rad: Array, seq: EulerSeq) -> Array:
    """Angles in sequence order -> angles about x, y, z."""
    out = np.empty(3)
    out[[_AXIS[a] for a in seq.axes]] = rad
    return out


_ODD_PROPER = ("xzx", "yxy", "zyz")  # proper sequences of odd parity in transformations.py


def _wrap(a: ArrayLike) -> Array:
    """Angles into [-π, π)."""
    return (np.asarray(a, dtype=np.float64) + np.pi) % (2 * np.pi) - np.pi


def _tf_angles(rad: Array, seq: EulerSeq, locked: bool) -> Array:
    """scipy's triple -> the one transformations.py's / transforms3d's ``mat2euler`` returns
    for the same rotation. Two differences: for the odd proper sequences (xzx, yxy, zyz) its
    middle angle lies in [-π, 0], not [0, π]: (a1 + π, −a2, a3 + π), the same rotation as
    R_i(π)·R_j(b)·R_i(−π) = R_j(−b); and at a gimbal lock of a rotating ('r') name it sets
    the first angle to 0 instead of the third: Ra(L)·Rb(m) = Rb(m)·Rc(±L)."""
    a1, a2, a3 = rad
    if locked:
        if seq.extrinsic:
            return rad
        a, b, c = (np.eye(3)[_AXIS[x]] for x in seq.axes)
        t = -a2  # e_c · Rb(−m)·e_a (Rodrigues) is ±1 at a lock
        rb_a = a * np.cos(t) + np.cross(b, a) * np.sin(t) + b * (b @ a) * (1 - np.cos(t))
        sign = 1.0 if c @ rb_a > 0 else -1.0
        return np.array([0.0, a2, float(_wrap(sign * a1))])
    if seq.axes in _ODD_PROPER:
        return np.array([float(_wrap(a1 + np.pi)), -a2, float(_wrap(a3 + np.pi))])
    return rad


def _lock_warning(table: dict[EulerSeq, tuple[Array, bool, bool]]) -> str | None:
    near = [s for s, (_, lk, nr) in table.items() if lk or nr]
    if not near:
        return None
    parts = []
    for dialect, names in EULER_NAMES.items():
        hit = [name for name, s in names if s in near]
        if hit:
            parts.append(f"{_SHORT[dialect]} {', '.join(hit)}")
    exact = [s.scipy for s in near if table[s][1]]
    msg = (
        f"near gimbal lock (middle Euler angle within {NEAR_LOCK_DEG:g}° of ±90° for "
        "Tait-Bryan sequences, of 0° or 180° for proper Euler ones) in: "
        + "; ".join(parts)
        + ". Only the sum or difference of the first and third angles is well determined"
    )
    if exact:
        msg += (
            f"; at the lock itself ({', '.join(exact)}) the third angle in sequence order is "
            "reported as 0, as scipy does (for r… names the first angle, as "
            "transformations.py's mat2euler does)"
        )
    return msg


def explain_rotation(
    values: ArrayLike, src: str, conv: Conventions, *, tol: float = ORTHONORMAL_TOL
) -> dict[str, Any]:
    """One rotation in every dialect: a JSON-ready report (see the module docstring).

    ``tol``: when a quaternion is "not normalized" and a matrix "not orthonormal"
    (``input_tolerance`` of the decimals the values were given with).

    ``values`` (width,) are read as ``src`` (euler, quat, matrix, axis-angle, rotvec) under
    ``conv`` (``seq``/``extrinsic`` for Euler input, ``degrees`` for every input angle,
    ``xyzw`` for quaternion input order, ``passive`` for matrix input). Never raises for a
    suspicious input (non-unit quaternion, non-orthonormal or reflecting matrix): it
    explains the nearest rotation and says so in ``warnings``. Raises XformtreeError for
    a wrong number of values, a non-finite value, a zero quaternion or axis, or a
    singular matrix.

    Keys: convention, input, matrix {active, passive}, quaternion {wxyz, xyzw[,
    input_non_canonical]}, axis_angle, rotvec, dialects {scipy, transformations, usd, maya,
    blender, gltf}, warnings.
    """
    if src not in _WIDTH:
        raise XformtreeError(
            f"unknown rotation representation {src!r}: expected one of " + ", ".join(_WIDTH)
        )
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.shape != (_WIDTH[src],):
        raise XformtreeError(f"expected {_WIDTH[src]} values for {src}, got {v.size}")
    if not np.isfinite(v).all():
        bad = v[~np.isfinite(v)][0]
        raise XformtreeError(f"{bad} is not a finite number: {' '.join(_g(x) for x in v)}")

    with np.errstate(all="ignore"):  # huge inputs: det or |MᵀM − I| may be inf, said below
        q, info, warnings, non_canonical = _read_input(v, src, conv, tol)
    m = matrix_from_quat(q)
    axis, angle = axis_angle_from_quat(q)
    angle = float(angle)
    table = _euler_table(q)
    xyzw = quat_xyzw_from_wxyz(q)

    quaternion: dict[str, Any] = {"wxyz": _floats(q), "xyzw": _floats(xyzw)}
    if non_canonical is not None:
        quaternion["input_non_canonical"] = {
            "wxyz": _floats(non_canonical),
            "xyzw": _floats(quat_xyzw_from_wxyz(non_canonical)),
        }

    dialects: dict[str, Any] = {}
    for name, names in EULER_NAMES.items():
        entries = {}
        for label, s in names:
            rad, locked, near = table[s]
            if name in _XYZ_ORDERED:
                rad = _about_xyz(rad, s)
            elif name == "transformations":
                rad = _tf_angles(rad, s, locked)
            entry = _euler_entry(rad, locked, near)
            entry["scipy"] = s.scipy
            if name == "maya":
                entry["rotateOrder"] = _MAYA_ROTATE_ORDER[label]
            entries[label] = entry
        dialects[name] = {
            **DIALECTS[name],
            "angle_order": "about x, y, z" if name in _XYZ_ORDERED else "sequence order",
            "euler": entries,
        }
    dialects["scipy"]["as_quat_xyzw"] = _floats(xyzw)
    dialects["transformations"]["quaternion_wxyz"] = _floats(q)
    dialects["transformations"]["ros_quaternion_xyzw"] = _floats(xyzw)
    dialects["usd"]["orient_wxyz"] = _floats(q)
    dialects["blender"]["rotation_quaternion"] = _floats(q)
    dialects["blender"]["rotation_axis_angle"] = _floats([angle, *axis])
    dialects["blender"]["rotation_axis_angle_degrees"] = _floats([np.rad2deg(angle), *axis])
    dialects["gltf"] = {**DIALECTS["gltf"], "rotation": _floats(xyzw)}

    lock = _lock_warning(table)
    if lock:
        warnings.append(lock)
    if np.rad2deg(angle) >= 180.0 - NEAR_HALF_TURN_DEG:
        warnings.append(
            f"near 180° (angle = {np.rad2deg(angle):.10g}°): the axis sign is ambiguous. "
            "(axis, 180°) and (−axis, 180°) are the same rotation, and this close to 180° a "
            "tiny change of the input flips the reported axis and the quaternion's sign "
            "(w ≈ 0)"
        )

    return {
        "convention": {
            "vectors": "column",
            "layout": "rows",
            "matrix": "active (p' = M·p); passive = transpose (change of basis)",
            "quaternion": "Hamilton, unit, canonical (w >= 0)",
            "angles": "degrees and radians",
            "euler": "scipy and transformations.py: angles in sequence order; USD, Maya, "
            "Blender: angles about x, y, z, the name giving the order of application",
        },
        "input": {
            "representation": src,
            "values": _floats(v),
            "convention": conv.describe(src, "explain"),
            **info,
        },
        "matrix": {"active": _floats(m), "passive": _floats(m.T)},
        "quaternion": quaternion,
        "axis_angle": {
            "axis": _floats(axis),
            "angle_degrees": float(np.rad2deg(angle)),
            "angle_radians": angle,
        },
        "rotvec": {
            "degrees": _floats(axis * np.rad2deg(angle)),
            "radians": _floats(axis * angle),
        },
        "dialects": dialects,
        "warnings": warnings,
    }
