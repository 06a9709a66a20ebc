"""``apply``'s meshes: each frame's mesh source read once, the names meshes get in the
outputs, and the matrices they are baked with (W, or W_F⁻¹·W), checked before writing."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from ..scene.model import Frame, Scene
from ..transform import affine
from .apply_layout import WRITABLE_FORMATS

if TYPE_CHECKING:
    from ..mesh.model import Mesh

Array = NDArray[np.float64]

_NAME_BAD = re.compile(r"[^A-Za-z0-9_]")


def _frame_error(scene: Scene, frame: Frame, message: str) -> XformtreeError:
    """An error located at the frame: its YAML entry, or its prim in the USD file."""
    if frame.source is not None:
        file, line, col = frame.source
        return XformtreeError(f"frame {frame.path}: {message}", file=file, line=line, col=col)
    return XformtreeError(message, file=scene.source, prim=frame.path)


class _Meshes:
    """Reads each frame's meshes (in the frame's local space) through its mesh source,
    each source once."""

    def __init__(self, scene: Scene, time: float | None) -> None:
        self.scene = scene
        self.time = time
        self.loaded: dict[int, list[Mesh]] = {}

    def native_format(self, frame: Frame) -> str:
        """The format a mesh is written in without ``to``: its file's, else the scene
        file's (``.usdz``, which cannot be written, and others as usdc)."""
        assert frame.mesh is not None
        src = frame.mesh.file or self.scene.source
        ext = Path(src or "").suffix.lower().lstrip(".")
        return ext if ext in WRITABLE_FORMATS else "usdc"

    def meshes(self, frame: Frame) -> list[Mesh]:
        src = frame.mesh
        assert src is not None
        got = self.loaded.get(id(src))
        if got is None:
            if not src.exists():
                raise _frame_error(
                    self.scene, frame, f"mesh not found: {src.label} (apply needs it)"
                )
            got = self.loaded[id(src)] = src.load(self.time)
        return got


# --------------------------------------------------------------------------------------------
# mesh names


def _leaf_name(name: str) -> str:
    leaf = name.strip("/").rsplit("/", 1)[-1]
    out = _NAME_BAD.sub("_", leaf) or "mesh"
    return f"_{out}" if out[0].isdigit() else out


def _free(base: str, taken: set[str]) -> str:
    name, k = base, 0
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    taken.add(name)
    return name


def _folder_names(path: str, meshes: Sequence[Mesh]) -> list[str]:
    """Names of a frame's meshes in its own file: its path; several meshes below it."""
    if len(meshes) == 1:
        return [path]
    taken: set[str] = set()
    return [f"{path}/{_free(_leaf_name(m.name), taken)}" for m in meshes]


def _leaf_names(scene: Scene, index: int, meshes: Sequence[Mesh]) -> list[str]:
    """Prim paths of a frame's meshes in a merged or hierarchy USD file (gprims as leaves:
    see the module docstring)."""
    path = scene.frames[index].path
    kids = scene.children(index)
    if len(meshes) == 1 and not kids:
        return [path] * len(meshes)
    taken = {scene.frames[k].name for k in kids}
    if len(meshes) == 1:
        return [f"{path}/{_free('mesh', taken)}"]
    return [f"{path}/{_free(_leaf_name(m.name), taken)}" for m in meshes]


# --------------------------------------------------------------------------------------------
# matrices


def _bake_matrices(scene: Scene, time: float | None, frame: str | None) -> Array:
    """The matrix every frame's meshes are baked with (N, 4, 4): W, or W_F⁻¹·W."""
    world = scene.world(time)
    if frame is None:
        return world
    return _to_frame(scene, world, frame) @ world


def _to_frame(scene: Scene, world: Array, frame: str) -> Array:
    """W_F⁻¹ (4, 4); XformtreeError if frame F is unknown or its world matrix singular."""
    f = scene.index(frame)
    try:
        return affine.invert(world[f])
    except XformtreeError:
        raise XformtreeError(
            f"frame {scene.frames[f].path}: its world matrix is singular, so the meshes "
            "cannot be expressed in it",
            file=scene.source,
        ) from None


def _check_bakeable(
    scene: Scene, indices: Sequence[int], mats: Array, time: float | None = None
) -> None:
    """Before anything is written: every matrix a mesh is baked with must be invertible
    (normals and winding need the inverse) and affine; XformtreeError located at the first
    that is not."""
    idx = np.asarray(indices, dtype=np.int64)
    proj = np.flatnonzero((mats[idx, 3, :] != (0.0, 0.0, 0.0, 1.0)).any(axis=1))
    if proj.size:
        i = int(idx[proj[0]])
        src = scene.projective_source(i, time)
        more = f" (and {proj.size - 1} more)" if proj.size > 1 else ""
        cause = "" if src is None or src == i else f" (from {scene.path(src)}'s local)"
        raise _frame_error(
            scene,
            scene.frames[i],
            f"the matrix its meshes are baked with is projective{cause}{more}: "
            "meshes can only be baked with affine matrices (last row 0 0 0 1)",
        )
    bad = np.flatnonzero(affine.singular(mats[idx, :3, :3]))
    if bad.size:
        frame = scene.frames[int(idx[bad[0]])]
        more = f" (and {bad.size - 1} more)" if bad.size > 1 else ""
        raise _frame_error(
            scene,
            frame,
            f"the matrix its meshes are baked with is singular (a zero scale?){more}: "
            "normals and winding need its inverse",
        )


def _bake(scene: Scene, frame: Frame, meshes: Sequence[Mesh], matrix: Array) -> list[Mesh]:
    from ..mesh.bake import bake

    try:
        return [bake(m, matrix) for m in meshes]
    except XformtreeError as e:
        raise _frame_error(scene, frame, e.message) from None
