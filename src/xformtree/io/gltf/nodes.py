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
from dataclasses import dataclass, field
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


@dataclass
class NodeGraph:
    """Every node's parent (-1 for none), and per node its static TRS or matrix.

    ``translation`` (N, 3), ``rotation`` (N, 4) w x y z normalized, ``scale`` (N, 3);
    ``matrix`` (N, 4, 4) for the nodes in ``has_matrix`` (their TRS rows are the defaults);
    ``local`` (N, 4, 4) each node's local matrix; ``authored`` per node the TRS keys it
    authors (for ``explain``)."""

    parent: IntArray
    translation: Array
    rotation: Array
    scale: Array
    has_matrix: NDArray[np.bool_]
    local: Array
    names: list[str | None]
    children: list[list[int]]
    meshes: list[int | None]
    findings: list[Finding] = field(default_factory=list)
    authored: list[tuple[str, ...]] = field(default_factory=list)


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
    """(len(rows), n) float64 of the ``key`` values of nodes ``rows``; one numpy call on the
    common (valid) path, a per-node check to name the bad one otherwise."""
    try:
        arr = np.array(vals)
        ok = (
            arr.dtype.kind in "iuf" and arr.shape == (len(rows), n) and bool(np.isfinite(arr).all())
        )
    except (TypeError, ValueError):
        ok = False
    if ok and all(type(v) is list for v in vals):
        return arr.reshape(len(rows), n)
    for i, v in zip(rows, vals, strict=True):
        _numbers(doc, f"nodes[{i}].{key}", v, n)
    return np.array(vals, dtype=np.float64).reshape(len(rows), n)


def node_graph(doc: GltfDocument) -> NodeGraph:
    """Parents and static locals of every node of ``doc`` (see :class:`NodeGraph`)."""
    nodes = doc.items("nodes")
    n = len(nodes)
    parent = np.full(n, -1, dtype=np.int64)
    names: list[str | None] = [None] * n
    children: list[list[int]] = [[]] * n
    meshes: list[int | None] = [None] * n
    findings: list[Finding] = []
    trs: dict[str, tuple[list[int], list[Any]]] = {
        k: ([], []) for k in ("translation", "rotation", "scale", "matrix")
    }
    authored: list[tuple[str, ...]] = [()] * n
    keys = ("translation", "rotation", "scale", "matrix")
    for i, node in enumerate(nodes):
        if type(node) is not dict:
            raise doc.error(f"nodes[{i}]", f"expected an object, got {type(node).__name__}")
        name = node.get("name")
        if name is not None:
            if not isinstance(name, str):
                raise doc.error(f"nodes[{i}].name", f"expected a string, got {name!r}")
            names[i] = name
        kids = node.get("children")
        if kids is not None:
            children[i] = _children(doc, i, kids, parent, findings)
        mesh = node.get("mesh")
        if mesh is not None:
            if isinstance(mesh, bool) or not isinstance(mesh, int):
                raise doc.error(f"nodes[{i}].mesh", f"expected an index, got {mesh!r}")
            doc.item("meshes", mesh, f"nodes[{i}].mesh")
            meshes[i] = mesh
        got = tuple(k for k in keys if k in node)
        if got:
            authored[i] = got
            for k in got:
                rows, vals = trs[k]
                rows.append(i)
                vals.append(node[k])
    _check_cycles(doc, parent, children)
    t = np.zeros((n, 3))
    q = np.zeros((n, 4))
    q[:, 0] = 1.0
    s = np.ones((n, 3))
    rows, vals = trs["translation"]
    if rows:
        t[rows] = _stack(doc, "translation", rows, vals, 3)
    rows, vals = trs["scale"]
    if rows:
        s[rows] = _stack(doc, "scale", rows, vals, 3)
    rows, vals = trs["rotation"]
    if rows:
        xyzw = _stack(doc, "rotation", rows, vals, 4)
        norm = np.linalg.norm(xyzw, axis=1)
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
        q[rows] = (xyzw / norm[:, None])[:, [3, 0, 1, 2]]
    from ...transform.ops import trs_matrices

    local = trs_matrices(t, q, s, None)
    has_matrix = np.zeros(n, dtype=bool)
    rows, vals = trs["matrix"]
    if rows:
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
        has_matrix[rows] = True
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
        for i in rows:
            extra = [k for k in authored[i] if k != "matrix"]
            if extra:
                findings.append(
                    Finding(
                        "matrix-and-trs",
                        f"nodes[{i}] has both `matrix` and {', '.join(extra)}: glTF allows "
                        "one or the other; the matrix is used",
                        file=doc.file,
                    )
                )
    return NodeGraph(
        parent, t, q, s, has_matrix, local, names, children, meshes, findings, authored
    )


def _children(
    doc: GltfDocument, i: int, kids: Any, parent: IntArray, findings: list[Finding]
) -> list[int]:
    where = f"nodes[{i}].children"
    if not isinstance(kids, list):
        raise doc.error(where, f"expected an array of node indices, got {kids!r}")
    n = len(parent)
    out: list[int] = []
    for k, c in enumerate(kids):
        if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < n:
            raise doc.error(f"{where}[{k}]", f"expected a node index below {n}, got {c!r}")
        if c == i:
            raise doc.error(f"{where}[{k}]", f"node {i} is its own child (a cycle)")
        p = int(parent[c])
        if p == i:
            findings.append(
                Finding(
                    "node-used-twice",
                    f"{where}[{k}]: node {c} is listed twice among the children of node {i}; "
                    "the second entry is ignored",
                    file=doc.file,
                )
            )
            continue
        if p >= 0:
            raise doc.error(
                f"{where}[{k}]",
                f"node {c} already has parent node {p}: a node has at most one parent",
            )
        parent[c] = i
        out.append(c)
    return out


def _check_cycles(doc: GltfDocument, parent: IntArray, children: list[list[int]]) -> None:
    """Nodes whose parent chain never ends (pointer doubling, O(N log N) in numpy)."""
    n = len(parent)
    if n == 0:
        return
    up = np.where(parent < 0, n, parent)
    up = np.append(up, n)
    for _ in range(int(np.ceil(np.log2(n + 1))) + 1):
        up = up[up]
    stuck = np.flatnonzero(up[:n] != n)
    if not len(stuck):
        return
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


def segment_names(names: list[str | None], nodes: list[int]) -> list[str]:
    """Path segments of the given nodes: the name with every character outside
    ``[A-Za-z0-9_.-]`` replaced by ``_``; ``node_<index>`` when there is no name or it is
    empty (one regular-expression pass over all names joined)."""
    raw = [names[i] or "" for i in nodes]
    joined = "\n".join(raw)
    if joined.count("\n") == len(raw) - 1 or not raw:
        segs = _BAD_CHARS.sub("_", joined).split("\n") if raw else []
    else:  # a name holds a newline itself
        segs = [re.sub(r"[^A-Za-z0-9_.\-]", "_", r) for r in raw]
    return [s or f"node_{i}" for s, i in zip(segs, nodes, strict=True)]
