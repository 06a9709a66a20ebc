"""Bake mode for glTF: world-space geometry inside the original document.

Every mesh node's vertices are mapped by B = NW⁻¹·M·W (W: the node's world matrix, M:
the edit, NW: the node's new world matrix, the identity unless a camera or an extension
sits above it): positions by B, normals by B's inverse transpose (renormalized), tangents
by B's linear part with w kept (negated when det B < 0), morph-target deltas like the
attribute they displace (not renormalized). When det B < 0 the triangle winding is
reversed (strips and fans become triangle lists). Node transforms become the identity
with the hierarchy kept (``flatten``: every node a root); nodes that carry a camera or a
node extension (KHR_lights_punctual, …) keep their place with a matrix M·W. A mesh used
under several different matrices is duplicated only then.

New attribute data are float32 accessors appended to buffer 0; attributes that were not
edited (texture coordinates, colors, joints, weights, extension data) keep their
accessors. Animated nodes and skinned meshes are refused unless a time is given: then the
animation is sampled there, skinned vertices are posed by their joints, and the frozen
channels and skin bindings are removed (each a named loss).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from .gltf_doc import ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, FLOAT, UINT16, UINT32, GltfDocument
from .gltf_nodes import (
    TRS_PATHS,
    animated_nodes,
    node_parents,
    scene_roots,
    trs_local_matrices,
    world_matrices,
)
from .gltf_root import is_trs_matrix, matrix_list
from .losses import LossLog

__all__ = ["bake_edit"]

Array = NDArray[np.float64]
_TRIANGLES, _STRIP, _FAN = 4, 5, 6


def bake_edit(
    doc: GltfDocument,
    matrix: Array,
    log: LossLog,
    *,
    time: float | None = None,
    flatten: bool = False,
    animation: int | str = 0,
) -> None:
    """Bake ``matrix`` and every node transform into the geometry of ``doc`` (in place)."""
    gltf = doc.gltf
    nodes: list[dict[str, Any]] = gltf.get("nodes", [])
    file = str(doc.path)
    animated = animated_nodes(gltf)
    skinned = [i for i, n in enumerate(nodes) if "skin" in n and "mesh" in n]
    if time is None and (animated or skinned):
        what = []
        if animated:
            what.append(f"node(s) {_names(nodes, animated)} are animated")
        if skinned:
            what.append(f"node(s) {_names(nodes, skinned)} have skinned meshes")
        raise XformtreeError(
            f"cannot bake: {' and '.join(what)}; give a time to freeze them at", file=file
        )
    _refuse_compressed(gltf, file)
    for i, n in enumerate(nodes):
        if "EXT_mesh_gpu_instancing" in n.get("extensions", {}):
            raise XformtreeError(
                "cannot bake EXT_mesh_gpu_instancing instances (use root mode)",
                file=f"{file}: /nodes/{i}",
            )
    worlds = world_matrices(gltf, trs_local_matrices(doc, time, animation))
    order = _reachable(gltf)
    new_world = _place_nodes(gltf, order, worlds, matrix, flatten, log)

    jobs: dict[int, list[tuple[int, Any]]] = {}
    for i in order:
        node = nodes[i]
        if "mesh" not in node:
            continue
        if "skin" in node:
            outer = np.linalg.inv(new_world[i]) @ matrix
            xf: Any = _SkinRef(_joint_matrices(doc, node, worlds), outer, doc)
            key: Any = ("skin", i)
        else:
            xf = np.linalg.inv(new_world[i]) @ matrix @ worlds[i]
            key = xf.round(12).tobytes()
        jobs.setdefault(node["mesh"], []).append((i, (key, xf)))

    baker = _Baker(doc, log)
    meshes = gltf.get("meshes", [])
    originals = {m: copy.deepcopy(meshes[m]) for m, uses in jobs.items() if len(uses) > 1}
    for mesh_index, uses in jobs.items():
        distinct: dict[Any, tuple[int, Array]] = {}
        for i, (key, xf) in uses:
            if key not in distinct:
                if distinct:
                    meshes.append(copy.deepcopy(originals[mesh_index]))
                    target = len(meshes) - 1
                else:
                    target = mesh_index
                distinct[key] = (target, xf)
                baker.bake_mesh(target, xf, skinned=isinstance(key, tuple))
            nodes[i]["mesh"] = distinct[key][0]
        if len(distinct) > 1:
            log.note(
                f"mesh {mesh_index} duplicated: used under {len(distinct)} different world matrices"
            )
    for i in skinned:
        skin = nodes[i].pop("skin")
        log.loss(
            "skin-posed",
            f"skin {skin} posed at t={time:g} s and baked; the node is no longer skinned "
            "(its mesh's JOINTS_n / WEIGHTS_n removed)",
            f"/nodes/{i}",
        )
    if time is not None:
        _drop_frozen_channels(gltf, animated, time, log)
    if baker.replaced:
        from .gltf_compact import compact

        freed = compact(doc, baker.replaced)
        if freed:
            log.note(f"{freed} bytes of replaced vertex data removed from the buffers")
        else:
            log.note("replaced vertex data left in the buffers (an extension may refer to it)")
    if not jobs:
        log.note("the file has no mesh: only node transforms changed")


#: Extensions that hold geometry in a compressed form this bake cannot decode.
_COMPRESSED = ("KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_meshopt_compression")


def _refuse_compressed(gltf: dict[str, Any], file: str) -> None:
    used = [e for e in gltf.get("extensionsUsed", []) if e in _COMPRESSED]
    if used:
        raise XformtreeError(
            f"cannot bake geometry compressed with {', '.join(used)} (root mode keeps it)",
            file=file,
        )


def _names(nodes: list[dict[str, Any]], indices: Any) -> str:
    shown = [nodes[i].get("name") or f"/nodes/{i}" for i in sorted(indices)]
    return ", ".join(shown[:5]) + (f" and {len(shown) - 5} more" if len(shown) > 5 else "")


def _reachable(gltf: dict[str, Any]) -> list[int]:
    """Nodes below the scenes' roots, parents before children (every node if no scene)."""
    nodes = gltf.get("nodes", [])
    roots = [r for scene in scene_roots(gltf) for r in scene]
    if not gltf.get("scenes"):
        parents = node_parents(gltf)
        roots = [i for i, p in enumerate(parents) if p == -1]
    seen: set[int] = set()
    order: list[int] = []
    stack = list(reversed(roots))
    while stack:
        i = stack.pop()
        if i in seen:
            continue
        seen.add(i)
        order.append(i)
        stack.extend(reversed(nodes[i].get("children", [])))
    return order


def _carries_placement(node: dict[str, Any]) -> bool:
    """A node whose own place matters beyond its mesh: a camera or a node extension."""
    return "camera" in node or bool(node.get("extensions"))


def _place_nodes(
    gltf: dict[str, Any],
    order: list[int],
    worlds: list[Array],
    matrix: Array,
    flatten: bool,
    log: LossLog,
) -> dict[int, Array]:
    """Set the new local transforms (identity, or M·W for placement nodes) and return
    every reachable node's new world matrix."""
    nodes = gltf["nodes"]
    parents = node_parents(gltf)
    new_world: dict[int, Array] = {}
    for i in order:
        node = nodes[i]
        parent = parents[i]
        parent_world = np.eye(4) if (flatten or parent == -1) else new_world[parent]
        for key in ("matrix", *TRS_PATHS):
            node.pop(key, None)
        if _carries_placement(node):
            target = matrix @ worlds[i]
            local = np.linalg.inv(parent_world) @ target
            if not np.allclose(local, np.eye(4), atol=1e-12, rtol=0):
                node["matrix"] = matrix_list(local)
                if not is_trs_matrix(local, 1e-6):
                    log.loss(
                        "node-matrix-not-trs",
                        "camera or extension node placed by a matrix that is not T·R·S",
                        f"/nodes/{i}",
                    )
            new_world[i] = target
        else:
            new_world[i] = parent_world
    if flatten:
        for scene in gltf.get("scenes", []):
            scene_order = _reachable({"nodes": nodes, "scenes": [scene]})
            scene["nodes"] = scene_order
        for i in order:
            nodes[i].pop("children", None)
        log.note("hierarchy flattened: every node is a root of its scene")
    return new_world


def _joint_matrices(doc: GltfDocument, node: dict[str, Any], worlds: list[Array]) -> Array:
    """(joints, 4, 4) skinning matrices of the node's skin: joint world · inverse bind."""
    skin = doc.gltf["skins"][node["skin"]]
    joints = skin["joints"]
    if "inverseBindMatrices" in skin:
        ibm = doc.accessor(skin["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)
    else:
        ibm = np.broadcast_to(np.eye(4), (len(joints), 4, 4))
    return np.stack([worlds[j] for j in joints]) @ ibm


class _SkinRef:
    """``outer`` · (a skin's vertex-blended joint matrices), resolved per primitive (each
    has its own JOINTS_n / WEIGHTS_n)."""

    def __init__(self, joint_mats: Array, outer: Array, doc: GltfDocument) -> None:
        self.doc = doc
        self.joint_mats = joint_mats
        self.outer = outer

    def per_vertex(self, attributes: dict[str, int]) -> Array:
        n = 0
        blended: Array | None = None
        while f"JOINTS_{n}" in attributes:
            j = self.doc.accessor(attributes[f"JOINTS_{n}"]).astype(np.int64)
            w = self.doc.accessor(attributes[f"WEIGHTS_{n}"])
            part = np.einsum("vc,vcij->vij", w, self.joint_mats[j])
            blended = part if blended is None else blended + part
            n += 1
        if blended is None:
            raise XformtreeError("a skinned mesh primitive has no JOINTS_0 / WEIGHTS_0")
        return self.outer @ blended


class _Baker:
    """Writes transformed accessors, one per (accessor, transform, kind) combination."""

    def __init__(self, doc: GltfDocument, log: LossLog) -> None:
        self.doc = doc
        self.log = log
        self.cache: dict[tuple[int, bytes, str], int] = {}
        self.replaced: set[int] = set()

    def bake_mesh(self, mesh_index: int, xf: Any, *, skinned: bool) -> None:
        mesh = self.doc.gltf["meshes"][mesh_index]
        for p, prim in enumerate(mesh.get("primitives", [])):
            where = f"/meshes/{mesh_index}/primitives/{p}"
            attrs = prim.get("attributes", {})
            mats = xf.per_vertex(attrs) if isinstance(xf, _SkinRef) else xf
            det = np.linalg.det(mats[..., :3, :3])
            flip = bool(np.median(det) < 0) if np.ndim(det) else bool(det < 0)
            for name in ("POSITION", "NORMAL", "TANGENT"):
                if name in attrs:
                    attrs[name] = self._attribute(attrs[name], name, mats, where, vector=False)
            for t, target in enumerate(prim.get("targets", [])):
                for name in ("POSITION", "NORMAL", "TANGENT"):
                    if name in target:
                        target[name] = self._attribute(
                            target[name], name, mats, f"{where}/targets/{t}", vector=True
                        )
            if flip:
                self._flip_winding(prim, where)
            if skinned:  # joints and weights mean nothing once the skin is baked
                for name in [a for a in attrs if a.startswith(("JOINTS_", "WEIGHTS_"))]:
                    self.replaced.add(attrs.pop(name))

    def _attribute(self, index: int, name: str, mats: Array, where: str, vector: bool) -> int:
        key = (index, mats.round(12).tobytes(), f"{name}:{vector}")
        if key in self.cache:
            return self.cache[key]
        acc = self.doc.gltf["accessors"][index]
        self.replaced.add(index)
        values = self.doc.accessor(index).astype(np.float64)
        if acc["componentType"] != FLOAT:
            self.log.loss(
                "quantization-dropped",
                f"quantization of {name} dropped: written as float32",
                where,
            )
        if acc.get("sparse"):
            self.log.note(f"{where}: sparse {name} accessor {index} written dense")
        lin = mats[..., :3, :3]
        if name == "POSITION":
            out = np.einsum("...ij,...j->...i", lin, values[:, :3])
            if not vector:
                out = out + mats[..., :3, 3]
        elif name == "NORMAL":
            nrm = np.swapaxes(np.linalg.inv(lin), -1, -2)
            out = np.einsum("...ij,...j->...i", nrm, values[:, :3])
            if not vector:
                out = _unit(out)
        else:  # TANGENT: xyz by the linear part, w (handedness) flips on mirrors
            out = np.einsum("...ij,...j->...i", lin, values[:, :3])
            if not vector:
                out = _unit(out)
                sign = np.sign(np.linalg.det(lin))
                w = values[:, 3] * np.where(sign < 0, -1.0, 1.0)
                out = np.column_stack([out, w])
        acc_type = "VEC4" if out.shape[1] == 4 else "VEC3"
        new = self.doc.add_accessor(
            out,
            acc_type,
            FLOAT,
            target=ARRAY_BUFFER,
            bounds=name == "POSITION" or "min" in acc,
            like=acc,
        )
        self.cache[key] = new
        return new

    def _flip_winding(self, prim: dict[str, Any], where: str) -> None:
        mode = prim.get("mode", _TRIANGLES)
        if mode not in (_TRIANGLES, _STRIP, _FAN):
            return
        doc = self.doc
        if "indices" in prim:
            self.replaced.add(prim["indices"])
            idx = doc.accessor(prim["indices"])[:, 0].astype(np.int64)
            ctype = doc.gltf["accessors"][prim["indices"]]["componentType"]
        else:
            count = doc.gltf["accessors"][prim["attributes"]["POSITION"]]["count"]
            idx = np.arange(count, dtype=np.int64)
            ctype = UINT16
        tris = _triangle_list(idx, mode)
        flipped = tris[:, [0, 2, 1]].reshape(-1)
        ctype = UINT32 if flipped.size and flipped.max() > 65534 else max(ctype, UINT16)
        if ctype == 5124:  # no int32 index type
            ctype = UINT32
        prim["indices"] = doc.add_accessor(
            flipped[:, None], "SCALAR", ctype, target=ELEMENT_ARRAY_BUFFER
        )
        if mode != _TRIANGLES:
            prim["mode"] = _TRIANGLES
            self.log.note(f"{where}: triangle strip/fan written as a triangle list (mirrored)")


def _triangle_list(idx: NDArray[np.int64], mode: int) -> NDArray[np.int64]:
    """(n, 3) triangles of a TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN index list, each in
    the winding glTF defines for it."""
    if mode == _TRIANGLES:
        return idx[: len(idx) // 3 * 3].reshape(-1, 3)
    k = np.arange(max(len(idx) - 2, 0))
    if mode == _STRIP:
        a = idx[k]
        b = np.where(k % 2 == 0, idx[k + 1], idx[k + 2])
        c = np.where(k % 2 == 0, idx[k + 2], idx[k + 1])
        return np.column_stack([a, b, c])
    return np.column_stack([np.full(len(k), idx[0]), idx[k + 1], idx[k + 2]])


def _unit(v: Array) -> Array:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def _drop_frozen_channels(
    gltf: dict[str, Any], animated: dict[int, list[tuple[int, int, str]]], time: float, log: LossLog
) -> None:
    """Remove the node-transform channels a bake froze (and animations left empty)."""
    drop: dict[int, set[int]] = {}
    for channels in animated.values():
        for a, c, _path in channels:
            drop.setdefault(a, set()).add(c)
    if not drop:
        return
    kept_anims = []
    for a, anim in enumerate(gltf.get("animations", [])):
        gone = drop.get(a, set())
        label = f"animation {a}" + (f" '{anim['name']}'" if anim.get("name") else "")
        if gone:
            log.loss(
                "animation-frozen",
                f"{label}: {len(gone)} node-transform channel(s) frozen at t={time:g} s "
                "and removed",
                f"/animations/{a}",
            )
        channels = [ch for c, ch in enumerate(anim.get("channels", [])) if c not in gone]
        if not channels:
            continue
        used = sorted({ch["sampler"] for ch in channels})
        remap = {old: new for new, old in enumerate(used)}
        anim["samplers"] = [anim["samplers"][s] for s in used]
        for ch in channels:
            ch["sampler"] = remap[ch["sampler"]]
        anim["channels"] = channels
        kept_anims.append(anim)
    if kept_anims:
        gltf["animations"] = kept_anims
    else:
        gltf.pop("animations", None)
