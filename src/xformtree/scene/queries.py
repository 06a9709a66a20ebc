"""Inspection of a scene: frame changes, decompositions, and the chain that explains a world
matrix. Data only; the CLI formats it.

Conventions (docs/reference.md): column vectors (p' = M·p), matrices (..., 4, 4) as rows with the
translation in ``M[..., :3, 3]``; in a product the right-most factor acts first. Paths are
USD-like (``/base/shoulder``); ``/`` alone is the world frame (identity), so it can be used
wherever a frame is (``relative``, ``points``, ``world --relative-to``). Euler angles in
decompositions are degrees, in sequence order (scipy's rule); quaternions w x y z, canonical
(w >= 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from ..rotation.euler import EulerSeq, euler_from_quat, parse_seq
from ..rotation.matrix import _quat_from_matrix
from ..transform.affine import decompose, invert, singular, translate

if TYPE_CHECKING:  # the scene model imports nothing heavy either; only needed for hints
    from ..transform.ops import Op
    from .model import Scene

__all__ = [
    "WORLD",
    "ChainExplanation",
    "ChainNode",
    "Decomposed",
    "OpStep",
    "decompose_matrices",
    "explain_chain",
    "frame_to_world",
    "relative_matrix",
    "select_world",
    "singular_mask",
]

Array = NDArray[np.float64]

#: The world frame's path: identity world matrix.
WORLD = "/"


# --------------------------------------------------------------------------------------------
# frames and frame changes


def frame_to_world(scene: Scene, path: str, time: float | None = None) -> Array:
    """The (4, 4) matrix mapping coordinates in frame ``path`` to world (``/``: identity)."""
    if path == WORLD:
        return np.eye(4)
    return np.array(scene.world_of(path, time))


def singular_mask(mats: Array) -> NDArray[np.bool_]:
    """(N,) True where a (N, 4, 4) stack has a singular or non-finite linear part
    (:func:`xformtree.transform.affine.singular`)."""
    return singular(np.asarray(mats, dtype=np.float64)[..., :3, :3])


def _world_to(scene: Scene, path: str, time: float | None) -> Array:
    """(4, 4) mapping world coordinates into frame ``path``: W_path⁻¹ (an error naming the
    frame when its world matrix is singular)."""
    w = frame_to_world(scene, path, time)
    if singular_mask(w[None])[0]:
        raise XformtreeError(
            f"frame {path} has a singular world matrix (a zero scale on it or above it): "
            "coordinates cannot be expressed in it"
        )
    if (w[3] != (0.0, 0.0, 0.0, 1.0)).any():  # projective (USD allows it): the full inverse
        return np.linalg.inv(w)
    return invert(w)


def relative_matrix(scene: Scene, from_path: str, to_path: str, time: float | None = None) -> Array:
    """The (4, 4) matrix mapping coordinates in FROM to coordinates in TO: W_TO⁻¹·W_FROM.

    ``p_to = M·p_from``; the world frame cancels out (from→world, then world→to).
    """
    return _world_to(scene, to_path, time) @ frame_to_world(scene, from_path, time)


def select_world(
    scene: Scene,
    patterns: Sequence[str] = (),
    *,
    time: float | None = None,
    relative_to: str | None = None,
) -> tuple[list[str], Array]:
    """Paths and (N, 4, 4) matrices of the frames matching ``patterns`` (all when empty),
    in depth-first order. With ``relative_to=F`` each matrix is W_F⁻¹·W (coordinates in
    the frame, expressed in F). A pattern that matches nothing is an error."""
    if not patterns:
        mats = np.asarray(scene.world(time))
        if relative_to is not None:
            mats = _world_to(scene, relative_to, time) @ mats
        return scene.paths(), np.array(mats)
    # Only the selected frames: their paths (each O(depth), not every path of a deep
    # chain) and the worlds of their chains (not every frame's, when they are few).
    idx = np.unique(np.asarray(scene.select(list(patterns)), dtype=np.int64))
    mats = scene.worlds_at(idx, time)
    if relative_to is not None:
        mats = _world_to(scene, relative_to, time) @ mats
    return [scene.path(i) for i in idx.tolist()], np.array(mats)


# --------------------------------------------------------------------------------------------
# decomposition


@dataclass
class Decomposed:
    """Decompositions of N matrices: M = T(translate)·R(quat)·diag(scale)·H(shear).

    ``euler`` are R's angles in degrees for ``seq``, in sequence order; ``shear`` is
    (xy, xz, yz) of the unit upper-triangular H; a mirror is a negative x scale (see
    ``affine.decompose``). ``valid`` is False for singular or non-finite matrices,
    whose rows are NaN; ``gimbal`` flags Euler triples at a gimbal lock (third angle 0).
    """

    translate: Array
    quat_wxyz: Array
    euler: Array
    scale: Array
    shear: Array
    seq: EulerSeq
    valid: NDArray[np.bool_]
    gimbal: NDArray[np.bool_]

    def row(self, i: int) -> dict[str, Any] | None:
        """The i-th decomposition as JSON-ready keys (None when it is not defined)."""
        if not self.valid[i]:
            return None
        return {
            "translate": self.translate[i],
            "quat_wxyz": self.quat_wxyz[i],
            "euler": {"order": self.seq.scipy, "angles": self.euler[i]},
            "scale": self.scale[i],
            "shear": self.shear[i],
        }


def decompose_matrices(
    mats: Array, seq: str | EulerSeq = "xyz", *, extrinsic: bool | None = None
) -> Decomposed:
    """Decompose a (N, 4, 4) stack of affine matrices (see :class:`Decomposed`); singular,
    non-finite and projective ones (last row not 0 0 0 1) are not valid."""
    m = np.asarray(mats, dtype=np.float64).reshape(-1, 4, 4)
    sq = seq if isinstance(seq, EulerSeq) else parse_seq(seq, extrinsic)
    n = m.shape[0]
    valid = ~singular_mask(m) & np.isfinite(m).all(axis=(-2, -1))
    valid &= (m[:, 3, :] == (0.0, 0.0, 0.0, 1.0)).all(axis=1)
    out = {k: np.full((n, w), np.nan) for k, w in (("t", 3), ("q", 4), ("e", 3), ("s", 3))}
    shear = np.full((n, 3), np.nan)
    gimbal = np.zeros(n, dtype=bool)
    if valid.any():
        d = decompose(m[valid])
        q = _quat_from_matrix(d.rotation)  # proper and orthonormal by construction
        e, g = euler_from_quat(q, sq, degrees=True, return_gimbal=True)
        out["t"][valid], out["q"][valid], out["e"][valid] = d.translate, q, e
        out["s"][valid], shear[valid], gimbal[valid] = d.scale, d.shear, g
    return Decomposed(out["t"], out["q"], out["e"], out["s"], shear, sq, valid, gimbal)


# --------------------------------------------------------------------------------------------
# explain: the chain root -> node


@dataclass
class OpStep:
    """One line of an explanation: an op (``depth`` 0), or a factor of an expanded ``about``
    (depth 1, 2, …: ``T(p)``, the nested ops, ``T(-p)``). ``matrix`` is the step's own
    (4, 4) matrix; for an ``about`` it is the whole conjugated product."""

    depth: int
    label: str
    kind: str
    matrix: Array
    invert: bool = False
    source: tuple[str, int, int] | None = None
    role: str = "op"  # "op", "pivot" (T(p)), "unpivot" (T(-p))


@dataclass
class ChainNode:
    """One frame of the chain: its ops (flattened, ``about`` expanded), its local matrix
    (the product of the depth-0 ops), and the running product world(parent)·local."""

    path: str
    name: str
    form: str
    source: tuple[str, int, int] | None
    steps: list[OpStep]
    local: Array
    running: Array
    scene_world: Array
    mesh: str | None = None
    instance_of: str | None = None
    notes: list[str] = field(default_factory=list)


@dataclass
class ChainExplanation:
    """Why ``path``'s world matrix is what it is: the nodes from the root down to it.

    ``nodes[-1].running`` is the product of every local matrix along the chain, which is
    the world matrix (``world``, as the scene composes it)."""

    path: str
    time: float | None
    nodes: list[ChainNode]

    @property
    def world(self) -> Array:
        return self.nodes[-1].scene_world


def _vec(v: Array) -> str:
    return "(" + ", ".join(f"{float(x) + 0.0:g}" for x in v) + ")"


def _steps(ops: Sequence[Op]) -> list[OpStep]:
    """Flatten ops into steps, expanding each ``about`` as T(p)·(nested ops)·T(-p).

    Iterative (an explicit stack), so nesting depth is no concern.
    """
    steps: list[OpStep] = []
    stack: list[tuple[Any, int]] = [(op, 0) for op in reversed(ops)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, OpStep):
            steps.append(item)
            continue
        op = item
        steps.append(
            OpStep(depth, op.label(), op.kind, np.array(op.matrix()), op.invert, op.source)
        )
        if op.kind != "about":
            continue
        p = np.asarray(op.value, dtype=np.float64)
        inverted = " (then the whole product is inverted)" if op.invert else ""
        head = OpStep(
            depth + 1,
            f"T(p), p = {_vec(p)}",
            "translate",
            translate(p),
            source=op.source,
            role="pivot",
        )
        tail = OpStep(
            depth + 1,
            f"T(-p){inverted}",
            "translate",
            translate(-p),
            source=op.source,
            role="unpivot",
        )
        # Pushed in reverse: head, nested ops (each possibly expanded), tail.
        stack.append((tail, depth + 1))
        stack.extend((o, depth + 1) for o in reversed(op.ops))
        stack.append((head, depth + 1))
    return steps


def _track_ops(frame: Any, time: float | None) -> tuple[list[Op], str]:
    """TRS ops of a keyed frame at ``time`` (channels interpolated as docs/reference.md says:
    translate, scale, pivot linearly, rotation by SLERP or squad, times clamped), and a
    note."""
    from ..rotation.slerp import slerp
    from ..transform.ops import Op, trs_ops

    track = frame.track
    times = np.asarray(track.times, dtype=np.float64)
    t = float(times[0]) if time is None else min(max(float(time), times[0]), times[-1])
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
    k1 = min(k + 1, len(times) - 1)
    u = 0.0 if k1 == k else (t - times[k]) / (times[k1] - times[k])

    def lerp(channel: Any) -> Array | None:
        if channel is None:
            return None  # not animated: left out of the ops
        c = np.asarray(channel, dtype=np.float64)
        return (1.0 - u) * c[k] + u * c[k1]

    rotation_op = None
    if track.rotation is not None:
        if track.interpolation == "squad":
            from ..rotation.squad import SquadKeys

            q = SquadKeys(times, track.rotation).sample([t])[0]
        else:
            q = slerp(track.rotation[k], track.rotation[k1], u)
        rotation_op = Op("orient", tuple(np.asarray(q).tolist()))
    ops = trs_ops(lerp(track.translate), rotation_op, lerp(track.scale), lerp(track.pivot))
    note = f"keyframed ({track.interpolation}): sampled at t = {t:g}"
    if time is None:
        note += " (its first key; --time picks another)"
    elif t != float(time):
        note += f" (--time {time:g} clamped to the keys' range)"
    return list(ops), note


def explain_chain(scene: Scene, path: str, time: float | None = None) -> ChainExplanation:
    """The chain from the root to ``path``: each node's ops (``about`` expanded as
    T(p)·ops·T(-p)), its local matrix and the running product. Local and world matrices
    are the scene's own (``scene.local``/``scene.world`` at ``time``); the steps show how
    the local matrix is built, and ``running`` multiplies the locals down the chain."""
    i = scene.index(path)
    chain: list[int] = []
    while i >= 0:  # iterative walk to the root
        chain.append(i)
        i = int(scene.parents[i])
    chain.reverse()
    local = np.asarray(scene.local(time))
    world = np.asarray(scene.world(time))
    nodes: list[ChainNode] = []
    running = np.eye(4)
    for j in chain:
        frame = scene.frames[j]
        notes: list[str] = []
        if frame.track is not None:
            ops, note = _track_ops(frame, time)
            notes.append(note)
        else:
            ops = list(frame.ops_at(time))
            notes += frame.notes(time)
        steps = _steps(ops)
        product = np.eye(4)
        for s in steps:
            if s.depth == 0:
                product = product @ s.matrix
        if not np.allclose(product, local[j], rtol=1e-9, atol=1e-9):
            notes.append("the product of the ops above differs from the local matrix")
        running = running @ local[j]
        if not np.allclose(running, world[j], rtol=1e-9, atol=1e-9):
            notes.append(
                "the scene's world matrix differs from parent·local here "
                "(its transform does not inherit the parent's)"
            )
            running = np.array(world[j])
        nodes.append(
            ChainNode(
                path=frame.path,
                name=frame.name,
                form=frame.form,
                source=frame.source,
                steps=steps,
                local=np.array(local[j]),
                running=running.copy(),
                scene_world=np.array(world[j]),
                mesh=None if frame.mesh is None else frame.mesh.label,
                instance_of=frame.instance_of,
                notes=notes,
            )
        )
    return ChainExplanation(path=scene.frames[chain[-1]].path, time=time, nodes=nodes)
