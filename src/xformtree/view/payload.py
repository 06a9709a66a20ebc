"""What the viewer page shows, computed from the Scene API only (never from the format).

Matrices are (4, 4) in the column-vector convention (translation in the last column) and
travel as little-endian float64, row by row, base64-encoded; mesh vertices (in the mesh's
frame) as float32 and triangles as uint32. Animated scenes are sampled at evenly spaced
times over ``scene.time_range``; only the frames whose matrices change are stored per
sample.
"""

from __future__ import annotations

import base64
import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from ..scene.model import Scene

__all__ = ["MAX_SAMPLES", "MAX_TRIANGLES", "view_payload"]

#: Time samples of an animated scene at most (fewer when many frames move).
MAX_SAMPLES = 241
#: Matrices stored for the animation at most (changing frames × samples × 2).
_MATRIX_BUDGET = 400_000
#: Mesh triangles embedded at most; larger meshes are left out with a warning.
MAX_TRIANGLES = 2_000_000

Array = NDArray[np.float64]


def _b64(a: NDArray[Any], dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def _sample_times(scene: Scene, n_samples: int | None) -> list[float] | None:
    tr = scene.time_range
    if tr is None or not tr[1] > tr[0]:
        return None
    n = MAX_SAMPLES if n_samples is None else n_samples
    return np.linspace(tr[0], tr[1], max(2, n)).tolist()


def _axis_length(world: Array, parents: NDArray[np.int64], mesh_corners: Array) -> float:
    """Triad length: 0.4 of the median parent-child distance, else a tenth of the extent."""
    origins = world[:, :3, 3]
    has = parents >= 0
    if has.any():
        d = np.linalg.norm(origins[has] - origins[parents[has]], axis=1)
        d = d[np.isfinite(d) & (d > 0)]
        if d.size:
            return float(np.median(d)) * 0.4
    pts = np.concatenate([origins, mesh_corners]) if mesh_corners.size else origins
    pts = pts[np.isfinite(pts).all(axis=1)]
    extent = float(np.ptp(pts, axis=0).max()) if len(pts) else 0.0
    return extent * 0.1 if extent > 0 else 1.0


def _meshes(scene: Scene, warnings: list[str]) -> list[dict[str, Any]]:
    """The frames' meshes as (vertices, triangles) in their frames' coordinates, each
    mesh source read once however many frames share it."""
    out: list[dict[str, Any]] = []
    cache: dict[int, list[Any]] = {}
    total = 0
    for i, frame in enumerate(scene.frames):
        src = frame.mesh
        if src is None:
            continue
        if id(src) not in cache:
            if not src.exists():
                warnings.append(f"{scene.path(i)}: mesh not found: {src.label} (frame shown alone)")
                cache[id(src)] = []
            else:
                cache[id(src)] = list(src.load(None))
        for m in cache[id(src)]:
            total = _add_mesh(out, i, m, total, warnings, scene.path(i))
    return out


def _add_mesh(
    out: list[dict[str, Any]], i: int, mesh: Any, total: int, warnings: list[str], path: str
) -> int:
    tri = mesh.triangles() if mesh.n_faces else np.zeros((0, 3), dtype=np.int64)
    if total + len(tri) > MAX_TRIANGLES:
        warnings.append(f"{path}: mesh left out (over {MAX_TRIANGLES} triangles in all)")
        return total
    v = np.asarray(mesh.vertices, dtype=np.float64)
    out.append(
        {
            "frame": i,
            "vertices": _b64(v, "<f4"),
            "triangles": _b64(tri, "<u4"),
            "corners": [v.min(axis=0).tolist(), v.max(axis=0).tolist()] if len(v) else None,
        }
    )
    return total + len(tri)


def view_payload(
    scene: Scene, *, samples: int | None = None, meshes: bool = True
) -> tuple[dict[str, Any], list[str]]:
    """The page's data and the warnings met building it (missing or oversized meshes)."""
    n = len(scene)
    if n == 0:
        raise XformtreeError("the scene has no frames: nothing to view", file=scene.source)
    warnings: list[str] = []
    parents = np.asarray(scene.parents, dtype=np.int64)
    times = _sample_times(scene, samples)
    world0 = np.asarray(scene.world(None if times is None else times[0]), dtype=np.float64)
    local0 = np.asarray(scene.local(None if times is None else times[0]), dtype=np.float64)
    mesh_items = _meshes(scene, warnings) if meshes else []
    anim: dict[str, Any] = {}
    if times is not None:
        worlds = np.stack([scene.world(t) for t in times])
        locals_ = np.stack([scene.local(t) for t in times])
        moving = np.flatnonzero(
            (worlds != world0).any(axis=(0, 2, 3)) | (locals_ != local0).any(axis=(0, 2, 3))
        )
        keep = max(2, _MATRIX_BUDGET // max(1, 2 * moving.size))
        if keep < len(times):
            pick = np.unique(np.linspace(0, len(times) - 1, keep).round().astype(np.int64))
            times = [times[k] for k in pick.tolist()]
            worlds, locals_ = worlds[pick], locals_[pick]
        anim = {
            "moving": moving.tolist(),
            "world": _b64(worlds[:, moving], "<f8"),
            "local": _b64(locals_[:, moving], "<f8"),
        }
    corners = [np.asarray(m["corners"], dtype=np.float64) for m in mesh_items if m["corners"]]
    world_corners = np.zeros((0, 3))
    if corners:
        w = world0[[m["frame"] for m in mesh_items if m["corners"]]]
        world_corners = np.concatenate(
            [c @ wm[:3, :3].T + wm[:3, 3] for c, wm in zip(corners, w, strict=True)]
        )
    payload = {
        "source": os.path.basename(str(scene.source)) if scene.source else "scene",
        "up_axis": scene.up_axis,
        "names": [f.name for f in scene.frames],  # the page joins the paths again
        "parents": parents.tolist(),
        "times": times,
        "world": _b64(world0, "<f8"),
        "local": _b64(local0, "<f8"),
        "animation": anim,
        "axis_length": _axis_length(world0, parents, world_corners),
        "meshes": mesh_items,
    }
    return payload, warnings
