"""Scene -> glTF 2.0 (.gltf with the buffer as a data URI, or .glb), through pygltflib.

Conventions: our matrices are column-vector rows; glTF's ``matrix`` is column-major, so a
local M is written as ``M.T.ravel()``; rotations are written x y z w.

How frames become nodes (one node per frame, same names, children in frame order)
- A local that is T·R·S (no shear: the decomposition recomposes it to 1e-12) is written as
  ``translation``/``rotation``/``scale`` (negative scale for a mirror); any other affine
  local (shear, non-TRS matrices) as ``matrix``. Numbers are written as doubles (JSON), so
  static world matrices survive a round trip to ~1e-15.
- Keyframes (YAML ``keyframes``, times taken as seconds) become one animation with LINEAR
  channels (glTF's LINEAR is lerp + shortest-arc slerp, as our keyframes). A pivot under
  keyed rotation or scale is no glTF channel: the frame becomes three nodes,
  ``<name>_pivot`` (T(translate)·T(pivot), translation keyed), its child ``<name>_rs``
  (R·S keyed) and its child ``<name>`` (T(-pivot)), which holds the frame's mesh and
  children, so the frame's world matrix is that node's. A pivot keyed to more than one
  value is refused with the reason.
- A glTF scene's own animation is written back as it was read (times, values and
  interpolation of each channel); a USD stage's time samples are sampled at every time
  code (divided by timeCodesPerSecond: seconds) into LINEAR channels, with a warning that
  USD interpolates per op between samples.
- Meshes: a frame's mesh (a mesh file, a USD Mesh prim, or a glTF mesh source) is written
  as one glTF mesh of triangle primitives (POSITION, and NORMAL / TEXCOORD_0 when per
  vertex), shared between the frames that use the same source.

``time`` writes the scene as it is at that time, without animation.
"""

from __future__ import annotations

import base64
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from ...scene.model import Scene
from .. import atomic

__all__ = ["GLTF_EXTENSIONS", "GltfWriteSummary", "write_gltf"]

GLTF_EXTENSIONS = (".gltf", ".glb")
Array = NDArray[np.float64]


@dataclass
class GltfWriteSummary:
    """What was written: counts for the command's report."""

    path: str
    frames: int = 0
    nodes: int = 0
    meshes: int = 0
    prototypes: int = 0
    animated_frames: int = 0
    warnings: list[str] = field(default_factory=list)


def _trs_of(local: Array) -> tuple[Array, Array, Array] | None:
    """(translation, rotation x y z w, scale) when ``local`` is T·R·S, else None."""
    from ...rotation.matrix import quat_from_matrix
    from ...transform.affine import decompose, recompose

    try:
        d = decompose(local)
    except XformtreeError:
        return None  # singular: only a matrix holds it
    if np.abs(d.shear).max() > 1e-12:
        return None
    back = recompose(d.translate, d.rotation, d.scale, np.zeros(3))
    if not np.allclose(back, local, rtol=0, atol=1e-12 * max(1.0, np.abs(local).max())):
        return None
    q = quat_from_matrix(d.rotation)
    return d.translate, q[[1, 2, 3, 0]], d.scale


class _Buffer:
    """One binary buffer, its bufferViews and accessors (pygltflib objects)."""

    def __init__(self) -> None:
        import pygltflib

        self.g = pygltflib
        self.data = bytearray()
        self.views: list[Any] = []
        self.accessors: list[Any] = []

    def add(self, arr: NDArray[Any], kind: str, ctype: int, target: int | None = None) -> int:
        g = self.g
        while len(self.data) % 4:
            self.data.append(0)
        dt = {5126: "<f4", 5125: "<u4"}[ctype]
        a = np.ascontiguousarray(arr, dtype=dt)
        self.views.append(
            g.BufferView(buffer=0, byteOffset=len(self.data), byteLength=a.nbytes, target=target)
        )
        self.data += a.tobytes()
        flat = a.reshape(len(a), -1)
        acc = g.Accessor(
            bufferView=len(self.views) - 1,
            componentType=ctype,
            count=len(a),
            type=kind,
        )
        if kind in ("SCALAR", "VEC3") and len(a) and ctype == 5126:
            acc.min = flat.min(axis=0).astype(float).tolist()
            acc.max = flat.max(axis=0).astype(float).tolist()
        self.accessors.append(acc)
        return len(self.accessors) - 1


def write_gltf(
    scene: Scene,
    path: str | os.PathLike[str],
    *,
    time: float | None = None,
    opts: atomic.WriteOptions | None = None,
) -> GltfWriteSummary:
    """Write ``scene`` as glTF at ``path`` (.gltf or .glb), atomically (see the module
    docstring). Raises XformtreeError for what glTF cannot hold (with the reason) or a mesh
    that cannot be read; nothing is left at ``path`` then."""
    import pygltflib as g

    out = Path(path)
    ext = out.suffix.lower()
    if ext not in GLTF_EXTENSIONS:
        raise XformtreeError(f"cannot write {ext or 'this'} as glTF: expected .gltf or .glb")
    opts = opts or atomic.WriteOptions()
    summary = GltfWriteSummary(str(out), frames=len(scene))
    buf = _Buffer()
    from .animate import animation_of
    from .meshes import MeshWriter

    local = np.asarray(scene.local(time))
    anim = None if time is not None else animation_of(scene, summary)
    split = anim.pivot_frames if anim is not None else {}
    frames = scene.frames
    nodes: list[Any] = []
    node_of: list[int] = []  # the node of each frame
    carrier: list[int] = []  # the node that holds each frame's children
    meshes = MeshWriter(buf, summary)
    for i, f in enumerate(frames):
        node = g.Node(name=f"{f.name}_pivot" if i in split else f.name)
        nodes.append(node)
        node_of.append(len(nodes) - 1)
        carrier.append(len(nodes) - 1)
        if f.parent >= 0:
            nodes[carrier[f.parent]].children.append(len(nodes) - 1)
        if i in split:  # T(t)·T(p) / R·S / T(-p): the frame's name on the last node
            pivot = split[i]
            node.translation = (anim.base_translation(i) + pivot).tolist()
            inner = g.Node(name=f"{f.name}_rs")
            unpivot = g.Node(name=f.name, translation=(-pivot).tolist())
            nodes += [inner, unpivot]
            node.children.append(len(nodes) - 2)
            inner.children.append(len(nodes) - 1)
            anim.retarget(i, len(nodes) - 2)
            carrier[i] = len(nodes) - 1
            _set_local(inner, anim.base_rs(i))
        else:
            _set_local(node, anim.base_local(i, local[i]) if anim is not None else local[i])
        m = meshes.mesh_of(scene, f)
        if m is not None:
            nodes[carrier[i]].mesh = m
    roots = [node_of[i] for i, f in enumerate(frames) if f.parent < 0]
    doc = g.GLTF2(
        asset=g.Asset(version="2.0", generator="xformtree"),
        scene=0,
        scenes=[g.Scene(nodes=roots)],
        nodes=nodes,
        meshes=meshes.meshes,
    )
    if anim is not None:
        doc.animations = [anim.build(buf, node_of)]
        summary.animated_frames = anim.animated_frames
    doc.accessors, doc.bufferViews = buf.accessors, buf.views
    data = bytes(buf.data)
    if data:
        doc.buffers = [g.Buffer(byteLength=len(data))]
    summary.nodes, summary.meshes = len(nodes), len(meshes.meshes)
    if ext == ".glb":
        if data:
            doc.set_binary_blob(data)
        payload = b"".join(doc.save_to_bytes())
    else:
        if data:
            doc.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(
                data
            ).decode("ascii")
        payload = (doc.to_json(indent=1) + "\n").encode("utf-8")
    atomic.write_bytes(out, payload, opts)
    return summary


def _set_local(node: Any, local: Array) -> None:
    trs = _trs_of(local)
    if trs is None:
        node.matrix = np.asarray(local).T.reshape(-1).tolist()
        return
    t, q, s = trs
    if np.any(t != 0):
        node.translation = t.tolist()
    if np.any(q[:3] != 0) or q[3] != 1:
        node.rotation = q.tolist()
    if np.any(s != 1):
        node.scale = s.tolist()
