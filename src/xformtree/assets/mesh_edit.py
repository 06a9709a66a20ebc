"""OBJ, PLY, STL and OFF files baked in place (``batch --mode bake``, the only mode for
them): the file's own bytes edited, not re-authored from a mesh model, so everything the
format holds besides positions, normals and winding comes back as it was
(:mod:`~xformtree.assets.obj_edit`, :mod:`~xformtree.assets.ply_edit`,
:mod:`~xformtree.assets.stl_off_edit`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import XformtreeError
from ..io import atomic
from .losses import ROOT_REFUSED, LossLog, raise_if_strict
from .mesh_text import Edit

__all__ = ["mesh_edit"]


def mesh_edit(
    src: Path,
    dst: Path,
    m: np.ndarray,
    log: LossLog,
    *,
    mode: str,
    strict: bool,
    write: bool,
    opts: atomic.WriteOptions,
) -> list[Path]:
    """Bake ``m`` into ``src`` and write ``dst`` (same format) with its side files (an
    OBJ's material libraries and images, beside it under relative names); returns the
    main file, then the side files. ``write=False``: only the losses and counts."""
    if mode == "root":
        raise XformtreeError(ROOT_REFUSED, file=str(src))
    edit = Edit.of(m)
    ext = src.suffix.lower()
    if src.stat().st_size == 0:
        raise XformtreeError(f"no mesh found in this {ext[1:]} file (it is empty)", file=str(src))
    side: dict[str, bytes] = {}
    sources: dict[str, Path] = {}
    if ext == ".obj":
        from .obj_edit import edit_obj

        body, side, sources = edit_obj(src, edit, log)
    elif ext == ".ply":
        from .ply_edit import edit_ply

        body = edit_ply(src, edit, log)
    elif ext == ".stl":
        from .stl_off_edit import edit_stl

        body = edit_stl(src, edit, log)
    else:
        from .stl_off_edit import edit_off

        body = edit_off(src, edit, log)
    if not log.counts.get("vertices"):
        raise XformtreeError(f"no mesh found in this {ext[1:]} file", file=str(src))
    raise_if_strict(log.losses, strict, str(src))
    if not write:
        return [dst]
    dst.parent.mkdir(parents=True, exist_ok=True)
    files = {dst.name: body}
    for name, data in side.items():
        target = dst.parent / name
        origin = sources.get(name)
        if target.resolve() == src.resolve():
            raise XformtreeError("a side file would overwrite its input", file=str(target))
        if origin is not None and target.resolve() == origin.resolve():
            if data == origin.read_bytes():
                continue  # already where the output looks for it
            raise XformtreeError("a side file would overwrite its input", file=str(target))
        target.parent.mkdir(parents=True, exist_ok=True)
        files[name] = data
    atomic.write_files(dst, files, opts)
    return [dst, *(dst.parent / n for n in files if n != dst.name)]
