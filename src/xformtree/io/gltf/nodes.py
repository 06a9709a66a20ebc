"""The node graph of a glTF document: parents, the chosen scene's frames, names, locals.

Conventions: column vectors, (4, 4) matrices with the translation in ``M[:3, 3]``. A node's
``matrix`` is 16 numbers in column-major order (as stored: element ``4·c + r`` is row r of
column c); TRS is ``T(translation)·R(rotation)·S(scale)`` with the rotation stored as
x y z w and returned here as w x y z.

Errors name the JSON path (``nodes[4].children[1]``); what is legal but suspicious is a
:class:`~xformtree.scene.model.Finding` (non-unit quaternion, matrix and TRS on one node, a
singular matrix, a node listed twice, nodes used by no scene).
"""

from __future__ import annotations

import re
from array import array
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import chain
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...scene.model import Finding
from .document import GltfDocument

__all__ = ["NodeGraph", "segment_names", "node_graph"]

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

_BAD_CHARS = re.compile(r"[^A-Za-z0-9_.\-\n]")
_NUMBER = (int, float)
_NUMBER_TYPES = frozenset({int, float})
_KEYS = ("translation", "rotation", "scale", "matrix")


@dataclass
class NodeGraph:
    """Every node's parent (-1 for none), and per node its static TRS or matrix.

    ``translation`` (N, 3), ``rotation`` (N, 4) w x y z normalized, ``scale`` (N, 3);
    ``matrix`` (N, 4, 4) for the nodes in ``has_matrix`` (their TRS rows are the defaults);
    ``local`` (N, 4, 4) each node's local matrix; ``authored`` per TRS key the nodes that
    author it (:meth:`keys_of` gives one node's keys; for ``explain``); ``kids`` /
    ``owners`` every ``children`` entry and its parent in file order (repeats dropped);
    ``top`` each node's root."""

    parent: IntArray
    translation: Array
    rotation: Array
    scale: Array
    has_matrix: NDArray[np.bool_]
    local: Array
    names: list[str | None]
    children: dict[int, list[int]]  # the nodes that have children: their list
    meshes: list[int | None]
    mesh_index: IntArray  # each node's mesh, -1 for none
    findings: list[Finding] = field(default_factory=list)
    authored: dict[str, NDArray[np.bool_]] = field(default_factory=dict)
    instanced: list[int] = field(default_factory=list)  # nodes with EXT_mesh_gpu_instancing
    kids: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    owners: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    top: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def keys_of(self, node: int) -> tuple[str, ...]:
        """The TRS keys (translation, rotation, scale, matrix) node ``node`` authors."""
        return tuple(k for k in _KEYS if k in self.authored and self.authored[k][node])


def _numbers(doc: GltfDocument, where: str, value: Any, n: int) -> list[float]:
    """``value`` checked to be ``n`` finite numbers (the error names ``where``)."""
    if (
        not isinstance(value, list)
        or len(value) != n
        or not all(isinstance(x, _NUMBER) and not isinstance(x, bool) for x in value)
    ):
        raise doc.error(where, f"expected an array of {n} numbers, got {value!r}")
    if not np.isfinite(np.asarray(value, dtype=np.float64)).all():
        raise doc.error(where, f"expected finite numbers, got {value!r}")
    return value


def _stack(doc: GltfDocument, key: str, rows: list[int], vals: list[Any], n: int) -> Array:
    """(len(rows), n) float64 of the ``key`` values of nodes ``rows``: shapes checked at C
    speed (map/set), the values converted by one C-level pass into an ``array("d")``
    (which refuses strings, None, lists and objects); booleans, which it would take as
    numbers, are looked for only when the file has a ``true``/``false`` at all. A
    per-node check names the bad one otherwise."""
    if set(map(type, vals)) == {list} and set(map(len, vals)) == {n}:
        got = array("d")
        try:
            deque(map(got.extend, vals), 0)
        except (TypeError, OverflowError):
            got = None
        if got is not None and (
            not doc.has_bools or set(map(type, chain.from_iterable(vals))) <= _NUMBER_TYPES
        ):
            arr = np.frombuffer(got, dtype=np.float64)
            if np.isfinite(arr).all():
                return arr.reshape(len(rows), n)
    for i, v in zip(rows, vals, strict=True):
        _numbers(doc, f"nodes[{i}].{key}", v, n)
    return np.array(vals, dtype=np.float64).reshape(len(rows), n)


def _present(nodes: list[dict[str, Any]], key: str) -> tuple[list[int], list[Any]]:
    """(indices, values) of the nodes that have ``key`` (two comprehensions)."""
    rows = [i for i, node in enumerate(nodes) if key in node]
    if len(rows) == len(nodes):
        return rows, [node[key] for node in nodes]
    return rows, [nodes[i][key] for i in rows]


def node_graph(doc: GltfDocument) -> NodeGraph:
    """Parents and static locals of every node of ``doc`` (see :class:`NodeGraph`).

    Each property's values are collected by one comprehension over the nodes; everything
    else (type checks, children, TRS) runs over all nodes at once in numpy."""
    nodes = doc.items("nodes")
    n = len(nodes)
    findings: list[Finding] = []
    if set(map(type, nodes)) - {dict}:
        i = next(i for i, node in enumerate(nodes) if type(node) is not dict)
        raise doc.error(f"nodes[{i}]", f"expected an object, got {type(nodes[i]).__name__}")
    trs = {k: _present(nodes, k) for k in _KEYS}
    kid_rows, kid_lists = _present(nodes, "children")
    instanced = _present(nodes, "extensions")[0]
    names = [node.get("name") for node in nodes]
    if not set(map(type, names)) <= {str, type(None)}:
        i = next(i for i, v in enumerate(names) if v is not None and not isinstance(v, str))
        raise doc.error(f"nodes[{i}].name", f"expected a string, got {names[i]!r}")
    meshes = [node.get("mesh") for node in nodes]
    mesh_index = _check_meshes(doc, meshes, len(doc.items("meshes")))
    kids, owners = _parents(doc, n, kid_rows, kid_lists, findings)
    children = dict(zip(kid_rows, kid_lists, strict=True))
    parent = np.full(n, -1, dtype=np.int64)
    parent[kids] = owners
    authored = {}
    for k in _KEYS:
        authored[k] = np.zeros(n, dtype=bool)
        authored[k][trs[k][0]] = True
    graph_instanced = [
        i
        for i in instanced
        if isinstance(nodes[i]["extensions"], dict)
        and "EXT_mesh_gpu_instancing" in nodes[i]["extensions"]
    ]
    top = _roots_of(doc, parent, children)
    t = np.zeros((n, 3))
    q = np.zeros((n, 4))
    q[:, 0] = 1.0
    s = np.ones((n, 3))
    rows, vals = trs["translation"]
    if rows:
        t[_index(rows, n)] = _stack(doc, "translation", rows, vals, 3)
    rows, vals = trs["scale"]
    if rows:
        s[_index(rows, n)] = _stack(doc, "scale", rows, vals, 3)
    rows, vals = trs["rotation"]
    if rows:
        xyzw = _stack(doc, "rotation", rows, vals, 4)
        norm = np.sqrt(np.einsum("ij,ij->i", xyzw, xyzw))
        if (norm == 0).any():
            i = rows[int(np.argmax(norm == 0))]
            raise doc.error(f"nodes[{i}].rotation", "a zero quaternion is not a rotation")
        for j in np.flatnonzero(np.abs(norm - 1.0) > 1e-6).tolist():
            findings.append(
                Finding(
                    "non-unit-quaternion",
                    f"nodes[{rows[j]}].rotation has length {norm[j]:.6g}: it is normalized "
                    "(glTF requires unit quaternions)",
                    file=doc.file,
                )
            )
        q[_index(rows, n)] = (xyzw / norm[:, None])[:, [3, 0, 1, 2]]
    local = _trs(t, q, s)
    has_matrix = np.zeros(n, dtype=bool)
    rows, vals = trs["matrix"]
    if rows:
        _matrices(doc, rows, vals, local, authored, findings)
        has_matrix[rows] = True
    return NodeGraph(
        parent,
        t,
        q,
        s,
        has_matrix,
        local,
        names,
        children,
        meshes,
        mesh_index,
        findings,
        authored,
        graph_instanced,
        kids,
        owners,
        top,
    )


def _index(rows: list[int], n: int) -> slice | list[int]:
    """``rows`` as an index (a slice when it is every node)."""
    return slice(None) if len(rows) == n else rows


def _check_meshes(doc: GltfDocument, meshes: list[Any], n_meshes: int) -> IntArray:
    """Each node's ``mesh`` (-1 for none), checked to be an index below ``n_meshes`` (the
    error names the first bad)."""
    index = np.full(len(meshes), -1, dtype=np.int64)
    if meshes.count(None) == len(meshes):
        return index
    if set(map(type, meshes)) <= {int, type(None)}:
        rows = [i for i, v in enumerate(meshes) if v is not None]
        got = list(map(meshes.__getitem__, rows))
        if min(got) >= 0 and max(got) < n_meshes:
            index[rows] = got
            return index
    i = next(
        i
        for i, v in enumerate(meshes)
        if v is not None and (type(v) is not int or not 0 <= v < n_meshes)
    )
    raise doc.error(f"nodes[{i}].mesh", f"expected an index below {n_meshes}, got {meshes[i]!r}")


def _trs(t: Array, q: Array, s: Array) -> Array:
    """(N, 4, 4) T·R·S of translations, unit w x y z quaternions and scales."""
    from ...rotation.matrix import matrix_from_quat

    out = np.zeros((len(q), 4, 4))
    np.multiply(matrix_from_quat(q).reshape(-1, 3, 3), s[:, None, :], out=out[:, :3, :3])
    out[:, :3, 3] = t  # R·diag(s): column j of R scaled by s[j]
    out[:, 3, 3] = 1.0
    return out


def _matrices(
    doc: GltfDocument,
    rows: list[int],
    vals: list[Any],
    local: Array,
    authored: dict[str, NDArray[np.bool_]],
    findings: list[Finding],
) -> None:
    """The ``matrix`` values of nodes ``rows`` checked (affine; findings for singular ones
    and for nodes that also author TRS) and written into ``local``."""
    m = _stack(doc, "matrix", rows, vals, 16).reshape(-1, 4, 4).transpose(0, 2, 1)
    last = m[:, 3, :]
    bad = (np.abs(last - (0.0, 0.0, 0.0, 1.0)) > 1e-12).any(axis=1)
    if bad.any():
        i = rows[int(np.argmax(bad))]
        raise doc.error(
            f"nodes[{i}].matrix",
            "not an affine transform (its last row, elements 3, 7, 11, 15, must be 0 0 0 1)",
        )
    local[rows] = m
    det = np.linalg.det(m[:, :3, :3])
    for j in np.flatnonzero(np.abs(det) < 1e-12).tolist():
        findings.append(
            Finding(
                "singular",
                f"nodes[{rows[j]}].matrix is not invertible (det = {det[j]:.3g}): "
                "coordinates cannot be expressed in this node or below it",
                file=doc.file,
            )
        )
    idx = np.asarray(rows, dtype=np.int64)
    also = np.stack([authored[k][idx] for k in _KEYS[:3]], axis=1)
    for j in np.flatnonzero(also.any(axis=1)).tolist():
        extra = [k for k, on in zip(_KEYS[:3], also[j].tolist(), strict=True) if on]
        findings.append(
            Finding(
                "matrix-and-trs",
                f"nodes[{rows[j]}] has both `matrix` and {', '.join(extra)}: glTF allows "
                "one or the other; the matrix is used",
                file=doc.file,
            )
        )


def _parents(
    doc: GltfDocument,
    n: int,
    rows: list[int],
    lists: list[Any],
    findings: list[Finding],
) -> tuple[IntArray, IntArray]:
    """(kids, owners): every ``children`` entry and the node listing it, in file order,
    checked at once: indices in range, no node its own child, at most one parent (the
    error at the second parent's entry), a child listed twice by one parent a finding
    (the repeat ignored, and dropped here and from ``lists``)."""
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    flat: list[Any] | None = None
    if set(map(type, lists)) == {list}:
        flat = []
        deque(map(flat.extend, lists), 0)
    if flat is None or (flat and set(map(type, flat)) != {int}):
        for i, kids in zip(rows, lists, strict=True):
            if not isinstance(kids, list):
                raise doc.error(f"nodes[{i}].children", f"expected an array, got {kids!r}")
            for k, c in enumerate(kids):
                if type(c) is not int:
                    raise doc.error(
                        f"nodes[{i}].children[{k}]", f"expected a node index, got {c!r}"
                    )
    kid = np.asarray(flat, dtype=np.int64)
    owner = np.repeat(np.asarray(rows, dtype=np.int64), list(map(len, lists)))
    bad = (kid < 0) | (kid >= n) | (kid == owner)
    if bad.any():
        j = int(np.argmax(bad))
        i, k = _where(rows, lists, j)
        what = (
            f"node {i} is its own child (a cycle)"
            if kid[j] == i
            else (f"expected a node index below {n}, got {int(kid[j])}")
        )
        raise doc.error(f"nodes[{i}].children[{k}]", what)
    keep = np.ones(len(kid), dtype=bool)
    if len(kid) and (np.bincount(kid, minlength=n) > 1).any():  # a child listed again
        pairs = np.unique(np.stack([kid, owner]), axis=1, return_index=True)[1]
        keep[:] = False
        keep[pairs] = True
    for j in np.flatnonzero(~keep).tolist():  # the same parent lists a child again
        i, k = _where(rows, lists, j)
        findings.append(
            Finding(
                "node-used-twice",
                f"nodes[{i}].children[{k}]: node {int(kid[j])} is listed twice among the "
                f"children of node {i}; the second entry is ignored",
                file=doc.file,
            )
        )
    kid_k, owner_k = kid[keep], owner[keep]
    counts = np.bincount(kid_k, minlength=n)
    if (counts > 1).any():
        c = int(np.argmax(counts > 1))
        hits = np.flatnonzero(keep & (kid == c))
        first, second = int(owner[hits[0]]), hits[1]
        i, k = _where(rows, lists, int(second))
        raise doc.error(
            f"nodes[{i}].children[{k}]",
            f"node {c} already has parent node {first}: a node has at most one parent",
        )
    if len(kid_k) != len(kid):
        for r, kids in enumerate(lists):
            lists[r] = list(dict.fromkeys(kids))
    return kid_k, owner_k


def _where(rows: list[int], lists: list[Any], j: int) -> tuple[int, int]:
    """(node, position in its children) of entry ``j`` of the flattened children."""
    for i, kids in zip(rows, lists, strict=True):
        if j < len(kids):
            return i, j
        j -= len(kids)
    raise IndexError(j)


def _roots_of(doc: GltfDocument, parent: IntArray, children: dict[int, list[int]]) -> IntArray:
    """Each node's root (the end of its parent chain; pointer doubling, O(N log N) in
    numpy); an error at a ``children`` entry of a cycle when a chain never ends."""
    n = len(parent)
    top = np.where(parent < 0, np.arange(n), parent)
    for _ in range(int(np.ceil(np.log2(n + 1))) + 1):
        up = top[top]
        if np.array_equal(up, top):
            break
        top = up
    stuck = np.flatnonzero(parent[top] >= 0) if n else top
    if not len(stuck):
        return top
    i = int(stuck[0])
    seen: dict[int, int] = {}
    chain: list[int] = []
    while i not in seen:
        seen[i] = len(chain)
        chain.append(i)
        i = int(parent[i])
    cycle = chain[seen[i] :]
    members = " -> ".join(str(c) for c in [*cycle, cycle[0]][::-1])
    first = cycle[-1]
    k = children[first].index(cycle[-2] if len(cycle) > 1 else first)
    raise doc.error(f"nodes[{first}].children[{k}]", f"node cycle: {members}")


def segment_names(names: list[str | None], nodes: Sequence[int]) -> list[str]:
    """Path segments of the given nodes: the name with every character outside
    ``[A-Za-z0-9_.-]`` replaced by ``_``; ``node_<index>`` when there is no name or it is
    empty (one regular-expression pass over all names joined)."""
    every = isinstance(nodes, range) and nodes == range(len(names))
    if every and None not in names:
        raw: list[str] = names  # type: ignore[assignment]
    else:
        raw = [names[i] or "" for i in nodes]
    joined = "\n".join(raw)
    if joined.count("\n") == len(raw) - 1 or not raw:
        segs = _BAD_CHARS.sub("_", joined).split("\n") if raw else []
    else:  # a name holds a newline itself
        segs = [re.sub(r"[^A-Za-z0-9_.\-]", "_", r) for r in raw]
    if "" not in segs:
        return segs
    return [s or f"node_{i}" for s, i in zip(segs, nodes, strict=True)]
