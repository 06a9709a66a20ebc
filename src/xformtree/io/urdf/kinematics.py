"""Forward kinematics of a URDF robot for one or many joint configurations.

Conventions: column vectors, (4, 4) matrices with the translation in ``M[:3, 3]``; joint
values in radians (revolute, continuous) and meters (prismatic) unless ``degrees=True``
(then revolute and continuous values are degrees). A link's local matrix is

    local = T(origin xyz) · Rz(yaw)·Ry(pitch)·Rx(roll) · motion(q)

with ``motion`` the rotation by q about the unit axis (Rodrigues: I + sin q·K +
(1 − cos q)·K², K the axis' cross-product matrix) for revolute and continuous joints, the
translation q·axis for prismatic joints and the identity for fixed, floating and planar
joints. A mimic joint's value is ``multiplier·q_other + offset`` (chains of mimics are
folded into one affine map of an actuated joint at build time).

``link_poses(model, link, q)`` takes q of shape (N, J) in the order of
``model.joint_names`` (the actuated joints: moving, not mimic, depth-first) and returns
(N, 4, 4) world matrices of the link: numpy over the N configurations, one step per joint
of the chain (no Python loop per configuration). Constant factors between joints (the
origins, fixed joints) are multiplied once, when the model is built.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import XformtreeError
from .parse import MOVING_TYPES, Joint, Robot

__all__ = [
    "KinematicModel",
    "joint_motion",
    "link_poses",
    "origin_matrix",
    "rpy_matrix",
]

Array = NDArray[np.float64]

#: Most configurations per block in :func:`link_poses` (the temporaries of a block stay in
#: cache: one call on 10^6 rows at once runs several times slower than in blocks); N rows
#: are cut into blocks of one size, as a short last block costs a whole block's calls.
BLOCK = 4096


def rpy_matrix(rpy: ArrayLike) -> Array:
    """(…, 3) roll, pitch, yaw (radians) -> (…, 3, 3) ``Rz(yaw)·Ry(pitch)·Rx(roll)``."""
    a = np.asarray(rpy, dtype=np.float64)
    cr, cp, cy = np.cos(a[..., 0]), np.cos(a[..., 1]), np.cos(a[..., 2])
    sr, sp, sy = np.sin(a[..., 0]), np.sin(a[..., 1]), np.sin(a[..., 2])
    out = np.empty(a.shape[:-1] + (3, 3))
    out[..., 0, 0] = cy * cp
    out[..., 0, 1] = cy * sp * sr - sy * cr
    out[..., 0, 2] = cy * sp * cr + sy * sr
    out[..., 1, 0] = sy * cp
    out[..., 1, 1] = sy * sp * sr + cy * cr
    out[..., 1, 2] = sy * sp * cr - cy * sr
    out[..., 2, 0] = -sp
    out[..., 2, 1] = cp * sr
    out[..., 2, 2] = cp * cr
    return out


def origin_matrix(xyz: ArrayLike, rpy: ArrayLike) -> Array:
    """(4, 4) ``T(xyz)·R(rpy)``."""
    m = np.eye(4)
    m[:3, :3] = rpy_matrix(rpy)
    m[:3, 3] = xyz
    return m


def _cross(axis: Array) -> Array:
    x, y, z = axis
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _coordinate_axis(axis: Array) -> tuple[tuple[int, int] | None, float]:
    """For an axis ±e_k: the columns (a, b) that R·R_k(q) mixes, and the sign; else None."""
    nz = np.flatnonzero(axis)
    if len(nz) != 1 or abs(abs(axis[nz[0]]) - 1.0) > 0.0:
        return None, 1.0
    k = int(nz[0])
    return ((k + 1) % 3, (k + 2) % 3), float(np.sign(axis[k]))


def joint_motion(jtype: str, axis: ArrayLike, q: ArrayLike) -> Array:
    """(N,) values (radians / meters) -> (N, 4, 4) motion matrices of one joint."""
    qv = np.asarray(q, dtype=np.float64).reshape(-1)
    out = np.broadcast_to(np.eye(4), (len(qv), 4, 4)).copy()
    a = np.asarray(axis, dtype=np.float64)
    if jtype in ("revolute", "continuous"):
        k = _cross(a)
        s, c = np.sin(qv)[:, None, None], np.cos(qv)[:, None, None]
        out[:, :3, :3] += s * k + (1.0 - c) * (k @ k)
    elif jtype == "prismatic":
        out[:, :3, 3] = qv[:, None] * a
    return out


@dataclass(frozen=True)
class _Step:
    """One factor of a chain: a constant (4, 4), or a joint motion (kind 1 rotation,
    2 translation) of value ``mult·q[:, col] + offset`` about / along ``axis``."""

    kind: int
    const: Array | None = None
    col: int = 0
    mult: float = 1.0
    offset: float = 0.0
    axis: Array | None = None
    k: Array | None = None
    k2: Array | None = None
    pair: tuple[int, int] | None = None  # axis ±e_k: the columns (a, b) a rotation mixes
    sign: float = 1.0


class KinematicModel:
    """The arrays of a robot's tree, for forward kinematics.

    ``links`` (L,) names depth-first (root first), ``parents`` (L,) indices (-1 for the
    root), ``origins`` (L, 4, 4) ``T(xyz)·R(rpy)`` of each link's parent joint (identity
    for the root), ``types`` the parent joint types ("" for the root), ``axes`` (L, 3).
    ``joint_names`` are the actuated joints (the columns of q); each moving link follows
    column ``source[i]`` as ``mult[i]·q + offset[i]`` (source -1: no value).
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.links = [link.name for link in robot.links]
        index = {name: i for i, name in enumerate(self.links)}
        n = len(self.links)
        self.parents = np.full(n, -1, dtype=np.int64)
        self.origins = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
        self.axes = np.zeros((n, 3))
        self.types: list[str] = [""] * n
        self.joints: list[Joint | None] = [None] * n
        for i, name in enumerate(self.links):
            j = robot.parent_joint.get(name)
            if j is None:
                continue
            self.parents[i] = index[j.parent]
            self.origins[i] = origin_matrix(j.xyz, j.rpy)
            self.axes[i] = j.axis
            self.types[i] = j.type
            self.joints[i] = j
        actuated = [j for j in self.joints if j and j.type in MOVING_TYPES and j.mimic is None]
        self.joint_names: list[str] = [j.name for j in actuated]
        self.column = {name: c for c, name in enumerate(self.joint_names)}
        self.revolute = np.array([j.type != "prismatic" for j in actuated], dtype=bool)
        self.source = np.full(n, -1, dtype=np.int64)
        self.mult = np.ones(n)
        self.offset = np.zeros(n)
        by_name = robot.joints
        for i, j in enumerate(self.joints):
            if j is None or j.type not in MOVING_TYPES:
                continue
            m, o, cur = 1.0, 0.0, j
            while cur.mimic is not None:  # q_j = m·q_cur + o, cur followed to its source
                other, mm, oo = cur.mimic
                m, o = m * mm, m * oo + o
                cur = by_name[other]
            self.source[i], self.mult[i], self.offset[i] = self.column[cur.name], m, o
        self.lower = np.array([-np.inf if j.lower is None else j.lower for j in actuated])
        self.upper = np.array([np.inf if j.upper is None else j.upper for j in actuated])
        self._chains: dict[int, list[_Step]] = {}

    def index(self, link: str) -> int:
        """The index of ``link`` (a name or a path ``/root/…/link``)."""
        name = link.rstrip("/").rsplit("/", 1)[-1]
        try:
            return self.links.index(name)
        except ValueError:
            raise XformtreeError(
                f"no link {link!r}: the robot's links are {', '.join(self.links)}",
                file=self.robot.file,
            ) from None

    # ---- configurations ----------------------------------------------------------------

    def configuration(self, values: Mapping[str, float] | None, *, degrees: bool = False) -> Array:
        """(J,) actuated values from ``{joint name: value}`` (unset joints 0). A name that is
        not a joint, or names a joint without a value of its own (fixed, mimic), is an
        XformtreeError."""
        q = np.zeros(len(self.joint_names))
        for name, value in (values or {}).items():
            q[self.column_of(name)] = float(value)
        return self.to_radians(q[None, :], degrees)[0]

    def column_of(self, name: str) -> int:
        """The column of the actuated joint ``name`` (errors explain fixed / mimic ones)."""
        col = self.column.get(name)
        if col is not None:
            return col
        j = self.robot.joints.get(name)
        if j is None:
            known = ", ".join(self.joint_names) or "none"
            raise XformtreeError(
                f"unknown joint {name!r}: the robot's actuated joints are {known}",
                file=self.robot.file,
            )
        why = f"it mimics {j.mimic[0]}" if j.mimic else f"it is a {j.type} joint"
        raise XformtreeError(
            f"joint {name} takes no value: {why}",
            file=self.robot.file,
            line=j.source[1],
            col=j.source[2],
        )

    def to_radians(
        self, q: ArrayLike, degrees: bool, columns: Sequence[int] | None = None
    ) -> Array:
        """(N, k) values of the actuated ``columns`` (default all) in radians / meters (a
        new array; revolute degrees times pi/180, exactly as ``np.deg2rad``)."""
        if not degrees:
            return np.array(q, dtype=np.float64)
        factor = np.where(self.revolute, np.pi / 180.0, 1.0)
        if columns is not None:
            factor = factor[np.asarray(columns, dtype=np.int64)]
        return np.asarray(q, dtype=np.float64) * factor

    def outside_limits(self, q: ArrayLike) -> list[tuple[str, int]]:
        """(joint name, first row) for each actuated joint with a value outside its limits
        in the (N, J) radians / meters ``q`` (continuous joints have none)."""
        v = np.atleast_2d(np.asarray(q, dtype=np.float64))
        if not len(v):
            return []
        lo, hi = self.lower - 1e-12, self.upper + 1e-12
        cols = np.flatnonzero((v.min(axis=0) < lo) | (v.max(axis=0) > hi))  # cheap when none
        bad = (v[:, cols] < lo[cols]) | (v[:, cols] > hi[cols])
        return [(self.joint_names[c], int(np.argmax(bad[:, j]))) for j, c in enumerate(cols)]

    def link_values(self, q: ArrayLike) -> Array:
        """(N, L) each link's parent joint value (mimics applied; 0 without a value)."""
        v = np.atleast_2d(np.asarray(q, dtype=np.float64))
        out = np.zeros((len(v), len(self.links)))
        moving = np.flatnonzero(self.source >= 0)
        out[:, moving] = v[:, self.source[moving]] * self.mult[moving] + self.offset[moving]
        return out

    # ---- matrices ----------------------------------------------------------------------

    def local_matrices(self, q: ArrayLike) -> Array:
        """(L, 4, 4) local matrices at one configuration (J,) of actuated values."""
        values = self.link_values(np.asarray(q, dtype=np.float64)[None, :])[0]
        out = self.origins.copy()
        for i in np.flatnonzero(self.source >= 0).tolist():
            out[i] = out[i] @ joint_motion(self.types[i], self.axes[i], values[i : i + 1])[0]
        return out

    def _chain(self, i: int) -> list[_Step]:
        """The factors root -> link ``i``: constants folded together between motions."""
        got = self._chains.get(i)
        if got is not None:
            return got
        path = []
        while i >= 0:
            path.append(i)
            i = int(self.parents[i])
        steps: list[_Step] = []
        const = np.eye(4)
        for j in reversed(path):
            const = const @ self.origins[j]
            if self.source[j] < 0:
                continue
            steps.append(_Step(0, const=const))
            const = np.eye(4)
            axis = self.axes[j]
            col, m, o = int(self.source[j]), float(self.mult[j]), float(self.offset[j])
            if self.types[j] == "prismatic":
                steps.append(_Step(2, col=col, mult=m, offset=o, axis=axis))
            else:
                k = _cross(axis)
                pair, sign = _coordinate_axis(axis)
                steps.append(
                    _Step(
                        1, col=col, mult=m, offset=o, axis=axis, k=k, k2=k @ k, pair=pair, sign=sign
                    )  # fmt: skip
                )
        steps.append(_Step(0, const=const))
        self._chains[int(path[0])] = steps
        return steps


def link_poses(model: KinematicModel, link: str, q: ArrayLike, *, degrees: bool = False) -> Array:
    """(N, 4, 4) world matrices of ``link`` for the (N, J) configurations ``q`` (columns
    in ``model.joint_names`` order; radians and meters, or degrees for revolute and
    continuous joints with ``degrees=True``).

    The pose is carried as a rotation R and a translation t, entry by entry (each an (N,)
    array, or a constant while it is the same for every configuration, see
    :mod:`~xformtree.io.urdf.entries`): a constant factor C updates ``t += R·C_t,
    R = R·C_R``; a rotation by q about k is ``R = R + sin q·(R·K) + (1 − cos q)·(R·K²)``,
    or, about a coordinate axis ±e_k, a mix of the two other columns of R
    (``R_a' = cos q·R_a + sin q·R_b``, ``R_b' = cos q·R_b − sin q·R_a``); a translation by
    q·a is ``t += q·(R·a)``.
    """
    qv = np.asarray(q, dtype=np.float64)
    if qv.ndim == 1:
        qv = qv[None, :]
    if qv.ndim != 2 or qv.shape[1] != len(model.joint_names):
        raise XformtreeError(
            f"expected joint values of shape (N, {len(model.joint_names)}), got {qv.shape}"
        )
    if degrees:
        qv = model.to_radians(qv, True)
    from .entries import block_poses

    steps = model._chain(model.index(link))
    n = len(qv)
    if n <= BLOCK:
        return block_poses(steps, qv)
    out = np.empty((n, 4, 4))
    size = -(-n // -(-n // BLOCK))  # blocks of (nearly) one size: no short last block
    for start in range(0, n, size):  # blocks keep the temporaries in cache
        out[start : start + size] = block_poses(steps, qv[start : start + size])
    return out
