"""The depth-first walk of one glTF scene: frames' paths, parents, locals, instance
frames (EXT_mesh_gpu_instancing) and mesh sources, each node's values read once."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...transform.ops import trs_matrices
from .document import GltfDocument
from .mesh import GltfMeshSource
from .nodes import NodeGraph, segment_names

__all__ = ["Walk"]

Array = NDArray[np.float64]


def preorder(graph: NodeGraph, roots: list[int]) -> NDArray[np.int64]:
    """The nodes below ``roots`` in depth-first order (children in ``children`` order),
    computed with arrays: each node's successor in that order is its first child, else
    the next sibling of its nearest ancestor-or-self that has one (found by pointer
    jumping); the position of each node is its distance along the successors (list
    ranking by pointer doubling). O(N log N) work in O(log N) numpy passes, however
    deep the tree."""
    n = len(graph.parent)
    if not roots:
        return np.zeros(0, dtype=np.int64)
    top_, end = n, n + 1  # a virtual parent of the roots, and the end of the order
    kids, owners = graph.kids, graph.owners
    first = np.full(n + 2, end, dtype=np.int64)
    nxt = np.full(n + 2, end, dtype=np.int64)
    r = np.asarray(roots, dtype=np.int64)
    first[top_] = r[0]
    nxt[r[:-1]] = r[1:]
    if len(kids):
        new = np.ones(len(kids), dtype=bool)
        new[1:] = owners[1:] != owners[:-1]
        first[owners[new]] = kids[new]
        same = ~new[1:]
        nxt[kids[:-1][same]] = kids[1:][same]
    up = np.append(np.where(graph.parent < 0, top_, graph.parent), [top_, end])
    anc = np.where(nxt != end, np.arange(n + 2), up)  # fixed: has a next sibling, or top
    while True:
        step = anc[anc]
        if np.array_equal(step, anc):
            break
        anc = step
    succ = np.where(first != end, first, nxt[anc])
    succ[end] = end
    rank = np.ones(n + 2, dtype=np.int64)  # steps to the end along succ
    rank[end] = 0
    while True:
        rank = rank + rank[succ]
        succ = succ[succ]
        if (succ == end).all():
            break
    reach = np.zeros(n + 1, dtype=bool)
    reach[r] = True
    nodes = np.flatnonzero(reach[graph.top])
    order = np.empty(len(nodes), dtype=np.int64)
    order[rank[top_] - 1 - rank[nodes]] = nodes
    return order


def _unique_siblings(seg: list[str], roots: list[int], graph: NodeGraph) -> None:
    """Make sibling segments (and the roots') unique in place: only groups holding a
    segment that occurs more than once in the whole file can need it."""
    if len(set(seg)) == len(seg):
        return
    counts: dict[str, int] = {}
    for s in seg:
        counts[s] = counts.get(s, 0) + 1
    dup = [i for i, s in enumerate(seg) if counts[s] > 1]
    groups = {int(p) for p in graph.parent[dup].tolist()}
    for group in [roots, *(graph.children[p] for p in sorted(groups - {-1}))]:
        if len(group) > 1:
            names = list(map(seg.__getitem__, group))
            if len(set(names)) != len(names):
                for c, name in zip(group, _unique(names, group), strict=True):
                    seg[c] = name


def _unique(segs: list[str], nodes: list[int]) -> list[str]:
    """Siblings' segments made unique: each repeat gets ``_<node index>`` appended."""
    seen: set[str] = set()
    out = []
    for s, i in zip(segs, nodes, strict=True):
        while s in seen:
            s = f"{s}_{i}"
        seen.add(s)
        out.append(s)
    return out


class Walk:
    """Depth-first walk of the chosen scene: paths, parents, locals, instance frames."""

    def __init__(self, doc: GltfDocument, graph: NodeGraph) -> None:
        self.doc, self.graph = doc, graph
        self.names: list[str] = []
        self.parents: list[int] = []
        self.nodes: list[int] = []
        self.order: list[int] = []  # the scene's nodes depth-first (nodes less instances)
        self.instance_of: list[int] = []
        self._arrays: tuple[NDArray[np.int64], NDArray[np.int64]] | None = None
        self.locals: Any = []
        self.instance_trs: dict[int, tuple[Array, Array, Array]] = {}
        self.mesh_sources: dict[int, GltfMeshSource] = {}

    def walk(self, roots: list[int]) -> None:
        """Depth-first order of the frames below ``roots``: node, parent frame and path
        segment of each (segments of every node in one pass, made unique per sibling
        group), then the instance frames."""
        g = self.graph
        seg = segment_names(g.names, range(len(g.names)))
        _unique_siblings(seg, roots, g)
        order_arr = preorder(g, roots)
        order = order_arr.tolist()
        frame = np.full(len(g.parent) + 1, -1, dtype=np.int64)  # frame of node; [-1]: none
        frame[order_arr] = np.arange(len(order_arr))
        parents_arr = frame[g.parent[order_arr]]
        self._arrays = (order_arr, parents_arr)  # until instance frames are inserted
        self.nodes, self.parents, self.order = order, parents_arr.tolist(), order
        self.names = list(map(seg.__getitem__, order))
        self.instance_of = [-1] * len(order)
        self.locals = g.local[order_arr]
        inst = set(g.instanced)
        instanced = (
            [
                (f, self.doc.json["nodes"][node]["extensions"]["EXT_mesh_gpu_instancing"])
                for f, node in enumerate(order)
                if node in inst
            ]
            if inst
            else []
        )
        inst_frames = {f for f, _ in instanced}
        mesh_of = g.mesh_index[order_arr]
        for f in np.flatnonzero(mesh_of >= 0).tolist():
            if f not in inst_frames:
                self.mesh_sources[f] = GltfMeshSource(self.doc, int(mesh_of[f]), order[f])
        if instanced:
            self._instances(instanced)

    def _instances(self, instanced: list[tuple[int, Any]]) -> None:
        """Frames for EXT_mesh_gpu_instancing instances, inserted after each node's
        subtree (depth-first order kept)."""
        from ...rotation.quaternion import quat_wxyz_from_xyzw

        extra_locals = []
        # Insert from the last instanced frame backwards so earlier indices stay valid.
        inserts: list[tuple[int, list[str], tuple[Array, Array, Array]]] = []
        for f, ext in instanced:
            node = self.nodes[f]
            where = f"nodes[{node}].extensions.EXT_mesh_gpu_instancing"
            attrs = ext.get("attributes") if isinstance(ext, dict) else None
            if not isinstance(attrs, dict):
                raise self.doc.error(where, "expected an `attributes` object")
            got = {
                k: self.doc.accessor(v, f"{where}.attributes.{k}")
                for k, v in attrs.items()
                if k in ("TRANSLATION", "ROTATION", "SCALE")
            }
            counts = {len(v) for v in got.values()}
            if len(counts) != 1:
                raise self.doc.error(where, "TRANSLATION, ROTATION and SCALE need one count")
            n = counts.pop()
            t = got.get("TRANSLATION", np.zeros((n, 3)))
            q = (
                quat_wxyz_from_xyzw(got["ROTATION"])
                if "ROTATION" in got
                else np.tile([1.0, 0, 0, 0], (n, 1))
            )
            s = got.get("SCALE", np.ones((n, 3)))
            norm = np.linalg.norm(q, axis=1)
            if (norm == 0).any():
                raise self.doc.error(f"{where}.attributes.ROTATION", "a zero quaternion")
            q = q / norm[:, None]
            inserts.append((f, [f"instance_{i}" for i in range(n)], (t, q, s)))
            extra_locals.append(trs_matrices(t, q, s, None))
        # Rebuild the frame lists with instance frames after each subtree.
        by_frame = {
            f: (names, trs, loc) for (f, names, trs), loc in zip(inserts, extra_locals, strict=True)
        }
        old_n = len(self.nodes)
        end = self._subtree_ends()
        after: dict[int, list[int]] = {}
        for f in by_frame:
            after.setdefault(end[f], []).append(f)
        new_index = [0] * old_n
        names_out, parents, nodes, inst_of, locs = [], [], [], [], []
        mesh_sources: dict[int, GltfMeshSource] = {}
        old_sources = self.mesh_sources
        for f in range(old_n):
            new_index[f] = len(names_out)
            p = self.parents[f]
            names_out.append(self.names[f])
            parents.append(-1 if p < 0 else new_index[p])
            nodes.append(self.nodes[f])
            inst_of.append(-1)
            locs.append(self.locals[f])
            if f in old_sources:
                mesh_sources[new_index[f]] = old_sources[f]
            for owner in sorted(after.get(f, ()), reverse=True):
                names, trs, loc = by_frame[owner]
                taken = {
                    names_out[j]
                    for j in range(new_index[owner], len(names_out))
                    if parents[j] == new_index[owner]
                }
                mesh = self.graph.meshes[self.nodes[owner]]
                for i, name in enumerate(names):
                    seg = name
                    while seg in taken:
                        seg += "_instance"
                    j = len(names_out)
                    names_out.append(seg)
                    parents.append(new_index[owner])
                    nodes.append(-1)
                    inst_of.append(i)
                    locs.append(loc[i])
                    self.instance_trs[j] = (trs[0][i], trs[1][i], trs[2][i])
                    if mesh is not None:
                        mesh_sources[j] = GltfMeshSource(
                            self.doc, mesh, self.nodes[owner], instance=i
                        )
        self.names, self.parents, self.nodes = names_out, parents, nodes
        self._arrays = None
        self.instance_of = inst_of
        self.locals = np.asarray(locs)
        self.mesh_sources = mesh_sources

    def arrays(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """(nodes, parents, instance_of) of the frames as int64 arrays."""
        if self._arrays is not None:
            nodes, parents = self._arrays
            return nodes, parents, np.full(len(nodes), -1, dtype=np.int64)
        return (
            np.asarray(self.nodes, dtype=np.int64),
            np.asarray(self.parents, dtype=np.int64),
            np.asarray(self.instance_of, dtype=np.int64),
        )

    def _subtree_ends(self) -> list[int]:
        """For each frame, the last frame of its subtree (depth-first order)."""
        n = len(self.parents)
        end = list(range(n))
        for f in range(n - 1, -1, -1):
            p = self.parents[f]
            if p >= 0 and end[f] > end[p]:
                end[p] = end[f]
        return end
