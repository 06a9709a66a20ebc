"""glTF node transforms: local and world matrices, animated nodes, sampling at a time.

Conventions: 4x4 float64 matrices, column vectors (p' = M·p), translation in M[:3, 3].
A node's local matrix is its ``matrix`` (16 numbers, column-major as stored) or
T·R·S from ``translation``, ``rotation`` (x y z w in the file) and ``scale``. Time is in
seconds; samplers interpolate LINEAR (rotation: slerp along the shorter arc), STEP and
CUBICSPLINE (Hermite, tangents scaled by the key interval, rotation normalized), clamped
outside their keys.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from ..rotation.matrix import matrix_from_quat
from ..rotation.slerp import slerp

if TYPE_CHECKING:
    from .gltf_doc import GltfDocument

__all__ = [
    "TRS_PATHS",
    "animated_nodes",
    "animation_index",
    "local_matrix",
    "matrix_from_trs",
    "node_parents",
    "sample_channel",
    "scene_roots",
    "trs_local_matrices",
    "world_matrices",
]

Array = NDArray[np.float64]
TRS_PATHS = ("translation", "rotation", "scale")


def matrix_from_trs(t: Any, q_xyzw: Any, s: Any) -> Array:
    """T·R·S as a 4x4 (rotation given x y z w, as glTF stores it)."""
    q = np.asarray(q_xyzw, dtype=np.float64)
    m = np.eye(4)
    m[:3, :3] = matrix_from_quat(q[[3, 0, 1, 2]])[..., :, :] * np.asarray(s, dtype=np.float64)
    m[:3, 3] = np.asarray(t, dtype=np.float64)
    return m


def local_matrix(node: dict[str, Any]) -> Array:
    """The node's authored local matrix."""
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T.copy()
    return matrix_from_trs(
        node.get("translation", (0.0, 0.0, 0.0)),
        node.get("rotation", (0.0, 0.0, 0.0, 1.0)),
        node.get("scale", (1.0, 1.0, 1.0)),
    )


def node_parents(gltf: dict[str, Any]) -> list[int]:
    """Parent index of every node (-1 for roots)."""
    nodes = gltf.get("nodes", [])
    parents = [-1] * len(nodes)
    for i, node in enumerate(nodes):
        for c in node.get("children", []):
            if parents[c] != -1 or c == i:
                raise XformtreeError(f"node {c} has more than one parent (/nodes/{c})")
            parents[c] = i
    return parents


def scene_roots(gltf: dict[str, Any]) -> list[list[int]]:
    """The root node list of each scene."""
    return [list(s.get("nodes", [])) for s in gltf.get("scenes", [])]


def world_matrices(gltf: dict[str, Any], locals_: list[Array]) -> list[Array]:
    """World matrix of every node (parents first), from the given local matrices."""
    parents = node_parents(gltf)
    worlds: list[Array | None] = [None] * len(locals_)

    def world(i: int) -> Array:
        chain = []
        j = i
        while j != -1 and worlds[j] is None:
            chain.append(j)
            j = parents[j]
            if len(chain) > len(locals_):
                raise XformtreeError(f"the node hierarchy has a cycle through /nodes/{i}")
        acc = np.eye(4) if j == -1 else worlds[j]
        for k in reversed(chain):
            acc = acc @ locals_[k]
            worlds[k] = acc
        return worlds[i]  # type: ignore[return-value]

    return [world(i) for i in range(len(locals_))]


def _pointer_target(pointer: str) -> tuple[int, str] | None:
    parts = pointer.strip("/").split("/")
    if len(parts) == 3 and parts[0] == "nodes" and parts[2] in TRS_PATHS + ("matrix",):
        try:
            return int(parts[1]), parts[2]
        except ValueError:
            return None
    return None


def animated_nodes(gltf: dict[str, Any]) -> dict[int, list[tuple[int, int, str]]]:
    """Nodes whose transform an animation drives: node -> [(animation, channel, path)],
    from channel targets and KHR_animation_pointer pointers to a node's TRS."""
    out: dict[int, list[tuple[int, int, str]]] = {}
    for a, anim in enumerate(gltf.get("animations", [])):
        for c, ch in enumerate(anim.get("channels", [])):
            target = ch.get("target", {})
            path = target.get("path")
            if path in TRS_PATHS and "node" in target:
                out.setdefault(target["node"], []).append((a, c, path))
            elif path == "pointer":
                ptr = target.get("extensions", {}).get("KHR_animation_pointer", {}).get("pointer")
                hit = _pointer_target(ptr) if isinstance(ptr, str) else None
                if hit:
                    out.setdefault(hit[0], []).append((a, c, hit[1]))
    return out


def sample_channel(doc: GltfDocument, animation: int, channel: int, t: float) -> Array:
    """The value a channel's sampler gives at time ``t`` (seconds, clamped to its keys)."""
    anim = doc.gltf["animations"][animation]
    ch = anim["channels"][channel]
    sampler = anim["samplers"][ch["sampler"]]
    times = doc.accessor(sampler["input"])[:, 0].astype(np.float64)
    values = doc.accessor(sampler["output"]).astype(np.float64)
    path = ch["target"].get("path")
    mode = sampler.get("interpolation", "LINEAR")
    cubic = mode == "CUBICSPLINE"
    if cubic:
        values = values.reshape(len(times), 3, -1)
    n = len(times)
    if n == 0:
        raise XformtreeError(f"animation {animation} sampler has no keys")
    k = int(np.searchsorted(times, t, side="right")) - 1
    if k < 0 or n == 1:
        out = values[0, 1] if cubic else values[0]
    elif k >= n - 1:
        out = values[n - 1, 1] if cubic else values[n - 1]
    else:
        t0, t1 = times[k], times[k + 1]
        s = (t - t0) / (t1 - t0) if t1 > t0 else 0.0
        if mode == "STEP":
            out = values[k]
        elif cubic:
            d = t1 - t0
            s2, s3 = s * s, s * s * s
            out = (
                (2 * s3 - 3 * s2 + 1) * values[k, 1]
                + (s3 - 2 * s2 + s) * d * values[k, 2]
                + (-2 * s3 + 3 * s2) * values[k + 1, 1]
                + (s3 - s2) * d * values[k + 1, 0]
            )
        elif path == "rotation" or (path == "pointer" and values.shape[1] == 4):
            q = slerp(values[k][[3, 0, 1, 2]], values[k + 1][[3, 0, 1, 2]], s)
            out = q[[1, 2, 3, 0]]
        else:
            out = (1 - s) * values[k] + s * values[k + 1]
    out = np.asarray(out, dtype=np.float64).reshape(-1)
    if path == "rotation":
        out = out / np.linalg.norm(out)
    return out


def animation_index(gltf: dict[str, Any], animation: int | str) -> int:
    """The index of an animation given by index or by name."""
    anims = gltf.get("animations", [])
    if isinstance(animation, str):
        for i, anim in enumerate(anims):
            if anim.get("name") == animation:
                return i
        if not animation.isdigit():
            raise XformtreeError(f"no animation named {animation!r}")
        animation = int(animation)
    if not 0 <= animation < len(anims):
        raise XformtreeError(f"no animation {animation}: the file has {len(anims)}")
    return animation


def trs_local_matrices(doc: GltfDocument, t: float | None, animation: int | str = 0) -> list[Array]:
    """Local matrices of every node: as authored, or with ``animation``'s (index or name)
    channels sampled at ``t`` (seconds) when ``t`` is given."""
    nodes = doc.gltf.get("nodes", [])
    if t is None:
        return [local_matrix(n) for n in nodes]
    overrides: dict[int, dict[str, Array]] = {}
    anims = doc.gltf.get("animations", [])
    if anims:
        animation = animation_index(doc.gltf, animation)
        for node, channels in animated_nodes(doc.gltf).items():
            for a, c, path in channels:
                if a == animation and path in TRS_PATHS:
                    overrides.setdefault(node, {})[path] = sample_channel(doc, a, c, t)
    out = []
    for i, node in enumerate(nodes):
        if i in overrides and "matrix" not in node:
            o = overrides[i]
            out.append(
                matrix_from_trs(
                    o.get("translation", node.get("translation", (0.0, 0.0, 0.0))),
                    o.get("rotation", node.get("rotation", (0.0, 0.0, 0.0, 1.0))),
                    o.get("scale", node.get("scale", (1.0, 1.0, 1.0))),
                )
            )
        else:
            out.append(local_matrix(node))
    return out
