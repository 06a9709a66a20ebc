"""What a scene picture draws, gathered once per picture or animation: the frames shown,
the lines to their parents, and each mesh source's geometry (in its frame's local space,
each source read once), then placed in world space at a time."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError

if TYPE_CHECKING:
    from ..mesh.model import Mesh
    from ..scene.model import Scene

Array = NDArray[np.float64]

# --------------------------------------------------------------------------------------------
# content: what is drawn, gathered once per picture or animation


@dataclass
class _MeshData:
    vertices: Array  # (V, 3) local
    edges: NDArray[np.int64]  # (E, 2) unique polygon edges
    triangles: NDArray[np.int64]  # (T, 3)
    corners: Array  # (8, 3) local bounding box


@dataclass
class _Content:
    scene: Any
    shown: NDArray[np.int64]  # frame indices drawn
    names: list[str]
    lines: NDArray[np.int64]  # (K, 2): (child, parent) frame indices, both shown
    meshes: list[tuple[int, _MeshData]] = field(default_factory=list)  # (frame index, mesh)


def _polygon_edges(face_counts: NDArray[np.int64], face_indices: NDArray[np.int64]) -> Any:
    """(E, 2) unique undirected edges of polygons (each face's consecutive corners)."""
    counts = np.asarray(face_counts, dtype=np.int64)
    idx = np.asarray(face_indices, dtype=np.int64)
    if idx.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    face = np.repeat(np.arange(len(counts)), counts)
    pos = np.arange(idx.size)
    first = starts[face]
    nxt = first + (pos - first + 1) % counts[face]
    edges = np.sort(np.stack([idx[pos], idx[nxt]], axis=1), axis=1)
    edges = edges[edges[:, 0] != edges[:, 1]]
    return np.unique(edges, axis=0)


def _mesh_data(mesh: Mesh) -> _MeshData:
    v = np.asarray(mesh.vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    tri = mesh.triangles() if mesh.n_faces else np.zeros((0, 3), dtype=np.int64)
    return _MeshData(v, _polygon_edges(mesh.face_counts, mesh.face_indices), tri, corners)


def _merge(datas: Sequence[_MeshData]) -> _MeshData | None:
    datas = [d for d in datas if len(d.vertices)]
    if not datas:
        return None
    if len(datas) == 1:
        return datas[0]
    offsets = np.cumsum([0] + [len(d.vertices) for d in datas[:-1]])
    verts = np.concatenate([d.vertices for d in datas])
    return _MeshData(
        verts,
        np.concatenate([d.edges + o for d, o in zip(datas, offsets, strict=True)]),
        np.concatenate([d.triangles + o for d, o in zip(datas, offsets, strict=True)]),
        np.concatenate([d.corners for d in datas]),
    )


def _missing_mesh_error(scene: Scene, index: int, path: str) -> XformtreeError:
    frame = scene.frames[index]
    for f in scene.findings:
        if f.code == "missing-mesh" and (f.frame in (None, frame.path)) and path in f.message:
            return XformtreeError(
                f"{f.message} (plot draws meshes; --meshes none draws the frames only)",
                file=f.file,
                line=f.line,
                col=f.col,
            )
    src = frame.source
    return XformtreeError(
        f"frame {frame.path}: mesh file not found: {path} (plot draws meshes; --meshes none "
        "draws the frames only)",
        file=src[0] if src else None,
        line=src[1] if src else None,
        col=src[2] if src else None,
    )


def _content(scene: Scene, frames: Sequence[str] | None, meshes: str) -> _Content:
    n = len(scene)
    if n == 0:
        raise XformtreeError("the scene has no frames: nothing to plot", file=scene.source)
    shown = scene.select(list(frames)) if frames else np.arange(n, dtype=np.int64)
    mask = np.zeros(n, dtype=bool)
    mask[shown] = True
    parents = np.asarray(scene.parents, dtype=np.int64)
    child = shown[parents[shown] >= 0]
    child = child[mask[parents[child]]]
    content = _Content(
        scene,
        shown,
        [scene.frames[i].name for i in shown.tolist()],
        np.stack([child, parents[child]], axis=1),
    )
    if meshes == "none":
        return content
    loaded: dict[int, _MeshData | None] = {}
    for i in shown.tolist():
        src = scene.frames[i].mesh
        if src is None:
            continue
        if id(src) not in loaded:
            if not src.exists():
                raise _missing_mesh_error(scene, i, src.label)
            loaded[id(src)] = _merge([_mesh_data(m) for m in src.load()])
        data = loaded[id(src)]
        if data is not None:
            content.meshes.append((i, data))
    return content


@dataclass
class _Geometry:
    origins: Array  # (S, 3) shown frames
    axes: Array  # (S, 3, 3): [frame, axis, xyz] unit directions (zero for a null column)
    meshes: list[tuple[Array, _MeshData]]  # (world vertices, mesh)
    corners: Array  # (K, 3) world bounding-box corners of the meshes


def _geometry(content: _Content, time: float | None, *, with_meshes: bool = True) -> _Geometry:
    world = np.asarray(content.scene.world(time))
    w = world[content.shown]
    origins = w[:, :3, 3].copy()
    cols = np.swapaxes(w[:, :3, :3], 1, 2)  # [frame, axis, xyz]: the columns
    norms = np.linalg.norm(cols, axis=2, keepdims=True)
    axes = np.divide(cols, norms, out=np.zeros_like(cols), where=norms > 1e-300)
    meshes: list[tuple[Array, _MeshData]] = []
    corners: list[Array] = []
    for i, data in content.meshes:
        m = world[i]
        if with_meshes:
            meshes.append((data.vertices @ m[:3, :3].T + m[:3, 3], data))
        corners.append(data.corners @ m[:3, :3].T + m[:3, 3])
    return _Geometry(
        origins, axes, meshes, np.concatenate(corners) if corners else np.zeros((0, 3))
    )


def auto_axes_length(
    scene: Scene, time: float | None = None, frames: Sequence[str] | None = None
) -> float:
    """The default triad length: 6% of the diagonal of the box around the frame origins and
    mesh boxes, at most half the median distance from a frame to its parent and at most
    0.35·diagonal/∛N for N frames (dense scenes get shorter triads); 1 when all of these
    are zero (one frame and no mesh)."""
    content = _content(scene, frames, "wire")
    return _axes_length([_geometry(content, time)], content)


def _axes_length(geoms: Sequence[_Geometry], content: _Content) -> float:
    pts = np.concatenate([np.concatenate([g.origins, g.corners]) for g in geoms])
    diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    caps = [0.06 * diag, 0.35 * diag / len(content.shown) ** (1 / 3)]
    if len(content.lines):
        pos = np.full(len(content.scene), -1, dtype=np.int64)
        pos[content.shown] = np.arange(len(content.shown))
        a, b = pos[content.lines[:, 0]], pos[content.lines[:, 1]]
        d = np.concatenate([np.linalg.norm(g.origins[a] - g.origins[b], axis=1) for g in geoms])
        d = d[d > 1e-12]
        if len(d):
            caps.append(0.5 * float(np.median(d)))
    caps = [c for c in caps if c > 0 and math.isfinite(c)]
    return min(caps) if caps else 1.0
