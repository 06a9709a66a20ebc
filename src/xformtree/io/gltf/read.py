"""glTF 2.0 scenes (.gltf, .glb) as scenes: the nodes of one glTF scene are the frames.

Conventions: column vectors (p' = M·p), (4, 4) matrices with the translation in
``M[:3, 3]``; glTF is Y-up, metres, time in seconds.

What a file becomes
- Frames: the nodes reachable from the roots of the file's ``scene`` (scene 0 when absent;
  ``scene=N`` or a scene name picks another; a file without scenes uses every node
  without a parent), depth-first, children in ``children`` order.
- Paths: ``/`` + the ancestors' segments; a segment is the node's name with every
  character outside ``[A-Za-z0-9_.-]`` replaced by ``_``, ``node_<index>`` without a name;
  siblings (or roots) that would share a segment get ``_<index>`` appended, each after the
  first. :attr:`GltfScene.nodes` maps frames to node indices (-1 for an instance frame).
- Locals: ``matrix`` or T·R·S (:mod:`.nodes`). Without a time the authored values; with
  one, animation 0 (``animation=N`` or a name picks another) sampled as
  :mod:`.animation` says, clamped to its keys; ``time_range`` is its key range.
- EXT_mesh_gpu_instancing: each instance is a frame ``<node path>/instance_<i>`` (its
  T·R·S from the extension's accessors) holding the node's mesh.
- Meshes: a frame's ``mesh`` (and ``mesh_source``) is a :class:`~.mesh.GltfMeshSource`.

Errors: :mod:`.document` (JSON syntax, GLB structure, buffers, accessors) and
:mod:`.nodes` (bad values, cycles, two parents), each at its JSON path. Findings: what
:mod:`.nodes` reports, nodes that no scene uses, animation channels whose target node is
missing, required extensions this reader does not know.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from ...scene.model import Finding, Frame, Scene
from ...scene.op_table import OpTable
from ...transform.ops import Op, trs_matrices
from ..gcpause import gc_paused
from .animation import AnimationSet, Channel, read_channels
from .document import GltfDocument, read_document
from .mesh import GltfMeshSource
from .nodes import NodeGraph, node_graph
from .walk import Walk

__all__ = ["GltfFrame", "GltfScene", "load_gltf_scene"]

Array = NDArray[np.float64]

#: Extensions whose presence changes nothing this reader computes, or that it handles.
KNOWN_EXTENSIONS = frozenset(
    {
        "EXT_mesh_gpu_instancing",
        "KHR_mesh_quantization",
        "KHR_materials_unlit",
        "KHR_texture_transform",
        "KHR_lights_punctual",
        "KHR_materials_emissive_strength",
    }
)


class GltfFrame(Frame):
    """A frame read from a glTF node (``form="gltf"``) or one EXT_mesh_gpu_instancing
    instance (``node`` = -1, ``instance`` its index). ``ops`` are the authored values
    (``matrix``, or translate / orient (w x y z) / scale); :meth:`ops_at` gives the values
    an animation sets at a time; ``mesh_source`` the node's mesh (None without one);
    ``track`` the node's animation as keyframes when all its channels are LINEAR (for the
    YAML and USD writers; the scene samples the animation itself)."""

    def __init__(self, scene: GltfScene, index: int, **kw: Any) -> None:
        self._scene = scene
        self._index = index
        self.node = int(scene.nodes[index])
        self.instance = int(scene._instance_of[index])
        self.mesh_source: GltfMeshSource | None = scene._mesh_sources.get(index)
        super().__init__(ops=scene._authored_ops(index), form="gltf", mesh=self.mesh_source, **kw)

    @property
    def animated(self) -> bool:
        anim = self._scene._dynamic_part
        return anim is not None and self.node >= 0 and self.node in anim.channels_of

    def keyframes(self) -> Any:
        """The animation as keyframes (exact for LINEAR channels); an XformtreeError for
        STEP and CUBICSPLINE, which keyframes cannot hold."""
        if not self.animated:
            return None
        from .export import track_of

        track = track_of(self._scene, self._index)
        if track is None:
            anim = self._scene._dynamic_part
            kinds = sorted(
                {anim.sets.channels[c].interpolation for c in anim.channels_of[self.node]}
                - {"LINEAR"}
            )
            raise XformtreeError(
                f"frame {self.path}: {anim.title} animates it with {'/'.join(kinds)} keys, "
                "which keyframes (linear, slerp) cannot hold; write one time with --time T "
                "(or write glTF)",
                file=self._scene.source,
            )
        scale = self._scene.keyframe_time_scale
        if scale != 1.0:
            track.times = np.asarray(track.times) * scale
        return track

    def notes(self, time: float | None) -> list[str]:
        return self.explain_ops(time)[1]

    def ops_at(self, time: float | None) -> list[Op]:
        """The ops with the values of the animation at ``time`` (None: as authored)."""
        return self.explain_ops(time)[0]

    def explain_ops(self, time: float | None) -> tuple[list[Op], list[str]]:
        """Ops at ``time`` and notes saying where each value comes from (for explain)."""
        return self._scene._ops_and_notes(self._index, time)


class GltfScene(Scene):
    """A Scene read from a glTF file (see the module docstring). ``document`` is the
    :class:`~.document.GltfDocument`; ``nodes`` (N,) the node index of each frame;
    ``scene_index``, ``animation_index`` / ``animation_name`` what was chosen;
    ``time_unit`` is "seconds"."""

    document: GltfDocument
    nodes: NDArray[np.int64]
    scene_index: int | None
    animation_index: int | None
    animation_name: str | None
    time_unit = "seconds"
    #: key times of :meth:`GltfFrame.keyframes` are seconds times this (a USD writer's 24)
    keyframe_time_scale = 1.0
    _graph: NodeGraph
    _instance_of: NDArray[np.int64]
    _instance_trs: dict[int, tuple[Array, Array, Array]]
    _mesh_sources: dict[int, GltfMeshSource]
    _dynamic_part: _Animated | None

    def frame_ids(self) -> dict[str, NDArray[np.int64]]:
        return {"node": self.nodes}

    @property
    def frames(self) -> list[Frame]:
        if self._frames is None:
            parents = self.parents.tolist()
            self._frames = [
                GltfFrame(self, i, path=p, name=p.rsplit("/", 1)[-1], parent=parents[i])
                for i, p in enumerate(self._paths)
            ]
        return self._frames

    def frame(self, i: int) -> Frame:
        if self._frames is not None:
            return self._frames[i]
        p = self.path(i)
        return GltfFrame(self, i, path=p, name=p.rsplit("/", 1)[-1], parent=int(self.parents[i]))

    def op_table(self, time: float | None = None) -> OpTable:
        """The nodes' scales and matrices (instances' scales), for ``check``; frames of
        animated nodes at a time are checked op by op."""
        n = len(self)
        g = self._graph
        node = self.nodes
        table = OpTable(n, mesh_frames=np.asarray(sorted(self._mesh_sources), dtype=np.int64))
        is_node = node >= 0
        has_m = np.zeros(n, dtype=bool)
        has_m[is_node] = g.has_matrix[node[is_node]]
        table.add("matrix", np.flatnonzero(has_m), g.local[node[has_m]])
        trs = np.flatnonzero(is_node & ~has_m)
        table.add("scale", trs, g.scale[node[trs]])
        inst = sorted(self._instance_trs)
        table.add("scale", inst, [self._instance_trs[i][2] for i in inst])
        anim = self._dynamic_part
        if time is not None and anim is not None:
            table.mark("opaque", anim.frames)
        return table

    def _authored_ops(self, i: int) -> list[Op]:
        node = int(self.nodes[i])
        g = self._graph
        if node < 0:
            t, q, s = self._instance_trs[i]
            return [Op("translate", tuple(t)), Op("orient", tuple(q)), Op("scale", tuple(s))]
        if g.has_matrix[node]:
            return [Op("matrix", tuple(map(tuple, g.local[node].tolist())))]
        keys = g.keys_of(node)
        ops = []
        if "translation" in keys:
            ops.append(Op("translate", tuple(g.translation[node].tolist())))
        if "rotation" in keys:
            ops.append(Op("orient", tuple(g.rotation[node].tolist())))
        if "scale" in keys:
            ops.append(Op("scale", tuple(g.scale[node].tolist())))
        return ops

    def _ops_and_notes(self, i: int, time: float | None) -> tuple[list[Op], list[str]]:
        node = int(self.nodes[i])
        if node < 0:
            parent_node = int(self.nodes[self.parents[i]])
            note = (
                f"EXT_mesh_gpu_instancing instance {self._instance_of[i]} of node "
                f"{parent_node}: T·R·S from the extension's accessors"
            )
            return self._authored_ops(i), [note]
        g = self._graph
        label = f"glTF node {node}" + (f" ({g.names[node]!r})" if g.names[node] else "")
        form = "matrix" if g.has_matrix[node] else "T·R·S"
        notes = [f"{label}: {form}, as authored"]
        anim = self._dynamic_part
        if time is None or anim is None or node not in anim.channels_of:
            if anim is not None and node in anim.channels_of and time is None:
                notes.append(f"{anim.title}: not sampled without --time (authored values)")
            return self._authored_ops(i), notes
        values, where = anim.node_values(node, time)
        t, q, s = anim.base(node)
        t = values.get("translation", t)
        q = values.get("rotation", q)
        s = values.get("scale", s)
        ops = [Op("translate", tuple(t)), Op("orient", tuple(q)), Op("scale", tuple(s))]
        notes = [f"{label}: T·R·S"]
        lo, hi = anim.sets.time_range or (time, time)
        clamp = "" if lo <= time <= hi else f" (--time {time:g} clamped to {lo:g}..{hi:g} s)"
        for path in ("translation", "rotation", "scale"):
            if path in where:
                notes.append(f"{path}: {anim.title}, {where[path]}, at t = {time:g} s{clamp}")
            elif g.has_matrix[node]:
                notes.append(f"{path}: from the node's matrix (not animated)")
            else:
                notes.append(f"{path}: as authored (not animated)")
        return ops, notes


class _Animated:
    """The dynamic-local provider of a glTF scene: the frames of the animated nodes and
    their T·R·S at a time (one sampling pass over all channels, one TRS pass)."""

    def __init__(
        self,
        title: str,
        channels: list[Channel],
        frame_of_node: dict[int, int],
        graph: NodeGraph,
    ) -> None:
        self.title = title
        self.sets = AnimationSet(channels)
        self.channels_of: dict[int, list[int]] = {}
        for c, ch in enumerate(channels):
            self.channels_of.setdefault(ch.node, []).append(c)
        nodes = sorted(self.channels_of)
        self.nodes = np.asarray(nodes, dtype=np.int64)
        self.frames = np.asarray([frame_of_node[n] for n in nodes], dtype=np.int64)
        self.row = {n: r for r, n in enumerate(nodes)}
        t, q, s = graph.translation[self.nodes], graph.rotation[self.nodes], graph.scale[self.nodes]
        has_m = graph.has_matrix[self.nodes]
        if has_m.any():  # an animated node with a matrix: its TRS from the matrix
            from ...rotation.matrix import quat_from_matrix
            from ...transform.affine import decompose

            m = graph.local[self.nodes[has_m]]
            d = decompose(m)
            t[has_m], s[has_m] = d.translate, d.scale
            q[has_m] = quat_from_matrix(d.rotation)
        self._base = (t, q, s)
        self._cache: tuple[float, list[Array]] | None = None

    def base(self, node: int) -> tuple[Array, Array, Array]:
        r = self.row[node]
        return self._base[0][r], self._base[1][r], self._base[2][r]

    def _sample(self, time: float) -> list[Array]:
        if self._cache is None or self._cache[0] != time:
            self._cache = (time, self.sets.sample(time))
        return self._cache[1]

    def node_values(self, node: int, time: float) -> tuple[dict[str, Array], dict[str, str]]:
        vals = self._sample(time)
        out: dict[str, Array] = {}
        where: dict[str, str] = {}
        for c in self.channels_of[node]:
            ch = self.sets.channels[c]
            out[ch.path] = vals[c]
            where[ch.path] = f"{ch.where} ({ch.interpolation})"
        return out, where

    def __call__(self, time: float) -> tuple[NDArray[np.int64], Array]:
        vals = self._sample(time)
        t, q, s = (a.copy() for a in self._base)
        for c, ch in enumerate(self.sets.channels):
            {"translation": t, "rotation": q, "scale": s}[ch.path][self.row[ch.node]] = vals[c]
        return self.frames, trs_matrices(t, q, s, None)


# --------------------------------------------------------------------------------------------
# choosing the scene and walking it


def _pick(doc: GltfDocument, key: str, want: Any, default: Any) -> int | None:
    """Index into ``doc[key]`` for ``want`` (an index, a numeric string or a name)."""
    items = doc.items(key)
    if want is None:
        if default is None:
            return 0 if items else None
        if isinstance(default, bool) or not isinstance(default, int):
            raise doc.error(key[:-1], f"expected an index, got {default!r}")
        doc.item(key, default, key[:-1])
        return default
    what = key[:-1]
    if isinstance(want, str) and not want.strip().lstrip("-").isdigit():
        hits = [i for i, it in enumerate(items) if isinstance(it, dict) and it.get("name") == want]
        if not hits:
            names = [it.get("name") for it in items if isinstance(it, dict) and it.get("name")]
            known = f" (names: {', '.join(map(repr, names))})" if names else ""
            raise XformtreeError(f"no {what} named {want!r}{known}", file=doc.file)
        return hits[0]
    index = int(want)
    if not 0 <= index < len(items):
        raise XformtreeError(f"no {what} {index}: the file has {len(items)} {key}", file=doc.file)
    return index


def _roots(doc: GltfDocument, graph: NodeGraph, scene: int | None) -> list[int]:
    if scene is None:
        return np.flatnonzero(graph.parent < 0).tolist()  # type: ignore[no-any-return]
    sc = doc.item("scenes", scene, "scene")
    roots = sc.get("nodes", [])
    where = f"scenes[{scene}].nodes"
    if not isinstance(roots, list):
        raise doc.error(where, f"expected an array of node indices, got {roots!r}")
    n = len(graph.parent)
    out: list[int] = []
    seen: set[int] = set()
    for k, r in enumerate(roots):
        if isinstance(r, bool) or not isinstance(r, int) or not 0 <= r < n:
            raise doc.error(f"{where}[{k}]", f"expected a node index below {n}, got {r!r}")
        if graph.parent[r] >= 0:
            raise doc.error(
                f"{where}[{k}]", f"node {r} is a child of node {graph.parent[r]}, not a root"
            )
        if r in seen:
            graph.findings.append(
                Finding(
                    "node-used-twice",
                    f"{where}[{k}]: node {r} is listed twice; the second entry is ignored",
                    file=doc.file,
                )
            )
            continue
        seen.add(r)
        out.append(r)
    return out


def load_gltf_scene(
    path: str | os.PathLike[str], *, scene: Any = None, animation: Any = None
) -> GltfScene:
    """Read a glTF 2.0 file (.gltf or .glb) as a :class:`GltfScene` (see the module
    docstring). ``scene`` and ``animation`` pick a scene / animation by index or name."""
    with gc_paused(promote=True):  # the JSON and the frame lists: many containers, no cycles
        return _load(path, scene, animation)


def _load(path: str | os.PathLike[str], scene: Any, animation: Any) -> GltfScene:
    doc = read_document(path)
    graph = node_graph(doc)
    scene_index = _pick(doc, "scenes", scene, doc.json.get("scene"))
    roots = _roots(doc, graph, scene_index)  # may add findings to graph.findings
    findings = list(graph.findings)
    for ext in doc.json.get("extensionsRequired", []) or []:
        if ext not in KNOWN_EXTENSIONS:
            findings.append(
                Finding(
                    "unsupported-extension",
                    f"extensionsRequired lists {ext!r}, which this reader does not know: "
                    "its effect (if any) is not applied",
                    file=doc.file,
                )
            )
    if scene_index is None and len(graph.parent):
        findings.append(
            Finding("no-scene", "the file has no scenes: every root node is used", file=doc.file)
        )
    b = Walk(doc, graph)
    b.walk(roots)
    _unused(doc, graph, findings)
    anim_index = _pick(doc, "animations", animation, None) if doc.items("animations") else None
    if animation is not None and anim_index is None:
        raise XformtreeError("the file has no animations", file=doc.file)
    if len(b.nodes) == len(b.order):  # no instance frames
        frame_of_node = dict(zip(b.order, range(len(b.order)), strict=True))
    else:
        frame_of_node = {n: f for f, n in enumerate(b.nodes) if n >= 0}
    dynamic = None
    title = None
    if anim_index is not None:
        channels, more = read_channels(doc, anim_index, frame_of_node, len(graph.parent))
        findings += more
        anim_json = doc.items("animations")[anim_index]
        name = anim_json.get("name") if isinstance(anim_json, dict) else None
        title = f"animation {anim_index}" + (f" ({name!r})" if name else "")
        if channels:
            dynamic = _Animated(title, channels, frame_of_node, graph)
    local = np.asarray(b.locals)
    frame_nodes, frame_parents, instance_of = b.arrays()
    out = GltfScene.__new__(GltfScene)
    out._init(  # paths joined from the names on demand, as for a YAML scene
        None,
        frame_parents,
        local,
        [],
        [],
        names=b.names,
        format="gltf",
        time_unit="seconds",
        time_note="glTF time in seconds",
        default_time="default (authored values, no animation)",
        up_axis="Y",
        meters_per_unit=1.0,
        source=doc.file,
        findings=findings,
        dynamic=dynamic,
        time_range=None if dynamic is None else dynamic.sets.time_range,
    )
    out.document = doc
    out.nodes = frame_nodes
    out.scene_index = scene_index
    out.animation_index = anim_index
    out.animation_name = title
    out._graph = graph
    out._instance_of = instance_of
    out._instance_trs = b.instance_trs
    out._mesh_sources = b.mesh_sources
    out._dynamic_part = dynamic
    return out


def _unused(doc: GltfDocument, graph: NodeGraph, findings: list[Finding]) -> None:
    """Nodes that no scene reaches (a warning listing them)."""
    n = len(graph.parent)
    scenes = doc.items("scenes")
    if not n or not scenes:
        return
    used_root = np.zeros(n, dtype=bool)
    for sc in scenes:
        roots = sc.get("nodes") if isinstance(sc, dict) else None
        for r in roots if isinstance(roots, list) else []:
            if isinstance(r, int) and 0 <= r < n:
                used_root[r] = True
    top = np.where(graph.parent >= 0, graph.parent, np.arange(n))  # parent, or itself
    for _ in range(int(np.ceil(np.log2(n + 1))) + 1):  # pointer doubling: each root
        top = top[top]
    unused = np.flatnonzero(~used_root[top]).tolist()
    if unused:
        shown = ", ".join(map(str, unused[:10])) + (" …" if len(unused) > 10 else "")
        findings.append(
            Finding(
                "unused-node",
                f"{len(unused)} node(s) are in no scene: {shown}",
                file=doc.file,
            )
        )
