"""One transform applied to one asset file, the rest of the file kept.

``edit_asset(src, dst, M, mode="root"|"bake", …)`` reads a glTF (``.gltf``/``.glb``) or
USD (``.usd``/``.usda``/``.usdc``/``.usdz``) file and writes the same kind of file with
every world-space point p mapped to M·p (M: 4x4, column vectors, affine):

- ``mode="root"`` (the default for glTF and USD): the transform is put above the roots
  (glTF: the roots' own matrices or a new root node; USD: an op on the topmost Xformable
  prims of the root layer, or the stage metrics with ``metrics``). Everything else is kept.
- ``mode="bake"``: world-space geometry with identity node transforms
  (:mod:`xformtree.assets.gltf_bake`, :mod:`xformtree.assets.usd_bake`). ``time``
  freezes animations (glTF: seconds, skins posed too; USD: time codes). OBJ, PLY, STL
  and OFF files (``.obj .ply .stl .off``) have only this mode, their default: the file's
  bytes are edited in place (:mod:`xformtree.assets.mesh_edit`).

Losses are returned by name; ``strict=True`` turns any loss into an XformtreeError before
anything is written. Outputs are written atomically (side files first, the main file
last) with :mod:`xformtree.io.atomic`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from ..errors import XformtreeError
from ..io import atomic
from .losses import EditResult, LossLog, raise_if_strict

__all__ = ["GLTF_EXTENSIONS", "USD_EXTENSIONS", "edit_asset", "plan_losses"]

GLTF_EXTENSIONS = (".gltf", ".glb")
USD_EXTENSIONS = (".usd", ".usda", ".usdc", ".usdz")
Mode = Literal["root", "bake"]
_MESH_EXTENSIONS = (".obj", ".ply", ".stl", ".off")  # assets.mesh_edit, imported when used
_DEFAULT_WRITE = atomic.WriteOptions()


def _check_matrix(matrix: ArrayLike, det: bool = True) -> np.ndarray:
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape != (4, 4):
        raise XformtreeError(f"Expected `matrix` to have shape (4, 4), got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise XformtreeError("the transform has non-finite entries")
    if not np.allclose(m[3], (0.0, 0.0, 0.0, 1.0), rtol=0, atol=1e-12):
        raise XformtreeError("the transform is projective (last row is not 0 0 0 1)")
    if det and abs(np.linalg.det(m[:3, :3])) < 1e-300:
        raise XformtreeError("the transform is singular (det = 0)")
    return m


@dataclass(frozen=True)
class _Edit:
    """How one file is edited (the keyword arguments of :func:`edit_asset`), and whether
    it is written (False: :func:`plan_losses`)."""

    mode: Mode | None
    time: float | None
    flatten: bool
    metrics: dict[str, Any] | None
    metrics_only: bool
    strict: bool
    animation: int | str
    write: bool
    opts: atomic.WriteOptions


def _run(src: Path, dst: Path, matrix: ArrayLike, e: _Edit) -> EditResult:
    ext = src.suffix.lower()
    # mesh files: a relative singularity test, then whether the 32-bit result collapses
    m = _check_matrix(matrix, det=ext not in _MESH_EXTENSIONS)
    mode, time, flatten, strict, write = e.mode, e.time, e.flatten, e.strict, e.write
    if mode is None:
        mode = "bake" if ext in _MESH_EXTENSIONS else "root"
    if mode not in ("root", "bake"):
        raise XformtreeError(f"unknown mode {mode!r}: expected root or bake")
    if dst.suffix.lower() != ext:
        raise XformtreeError(
            f"an edited asset keeps its format: {ext} in, {dst.suffix or 'no extension'} out",
            file=str(dst),
        )
    if write and dst.resolve() == src.resolve():
        raise XformtreeError("the output would overwrite its input", file=str(dst))
    log = LossLog()
    if ext in GLTF_EXTENSIONS:
        outputs = _gltf(src, dst, m, mode, e, log)
    elif ext in USD_EXTENSIONS:
        from .usd_root import usd_edit

        outputs = usd_edit(
            src,
            dst,
            m,
            log,
            mode=mode,
            time=time,
            metrics=e.metrics,
            metrics_only=e.metrics_only,
            flatten=flatten,
            strict=strict,
            write=write,
            opts=e.opts,
        )
    elif ext in _MESH_EXTENSIONS:
        from .mesh_edit import mesh_edit

        if time is not None:
            log.note("time ignored: the file has no animation")
        if flatten:
            log.note("flatten ignored: the file has no hierarchy")
        outputs = mesh_edit(src, dst, m, log, mode=mode, strict=strict, write=write, opts=e.opts)
    else:
        raise XformtreeError(
            f"not an asset format this edit knows ({ext or 'no extension'}): expected "
            + ", ".join(GLTF_EXTENSIONS + USD_EXTENSIONS + _MESH_EXTENSIONS),
            file=str(src),
        )
    return EditResult(
        outputs=outputs,
        losses=list(log.losses),
        notes=list(log.notes),
        vertices=log.counts.get("vertices", 0),
        faces=log.counts.get("faces", 0),
        meshes=log.counts.get("meshes", 0),
    )


def _gltf(src: Path, dst: Path, m: np.ndarray, mode: Mode, e: _Edit, log: LossLog) -> list[Path]:
    from .gltf_doc import mesh_counts, read_gltf, write_gltf

    time, flatten = e.time, e.flatten
    doc = read_gltf(src)
    if not doc.gltf.get("meshes"):
        log.note("the file has no mesh")
    if e.metrics:
        log.note(
            "glTF has no up-axis or unit metadata (always +Y up, metres): applied as a transform"
        )
    if mode == "root":
        from .gltf_root import root_edit

        if time is not None:
            log.note("time ignored in root mode: animations are kept")
        if flatten:
            log.note("flatten ignored in root mode: the hierarchy is kept")
        root_edit(doc, m, log)
    else:
        from .gltf_bake import bake_edit

        bake_edit(doc, m, log, time=time, flatten=flatten, animation=e.animation)
    raise_if_strict(log.losses, e.strict, str(src))
    log.counts = mesh_counts(doc)
    if not e.write:
        return [dst]
    return write_gltf(doc, dst, e.opts)


def edit_asset(
    src: str | os.PathLike[str],
    dst: str | os.PathLike[str],
    matrix: ArrayLike,
    *,
    mode: Mode | None = None,
    time: float | None = None,
    flatten: bool = False,
    metrics: dict[str, Any] | None = None,
    metrics_only: bool = False,
    strict: bool = False,
    animation: int | str = 0,
    write_options: atomic.WriteOptions = _DEFAULT_WRITE,
) -> EditResult:
    """Write ``src`` with the transform ``matrix`` applied to ``dst`` (same format).

    ``matrix``: (4, 4), column vectors, affine and invertible; world-space points p of
    the output are M·p. ``mode``: ``"root"`` or ``"bake"`` (see the module docstring;
    None: the format's default).
    ``time``: bake mode's frozen time (glTF: seconds, animated nodes and skins; USD: time
    codes). ``flatten``:
    glTF bake: every node a root; USD: one flattened layer. ``metrics``: USD only,
    ``{"upAxis": "Y"|"Z", "metersPerUnit": float}``, the output stage's metadata (what the
    transform leads to); ``metrics_only``: root mode authors them instead of the matrix
    (pass it only when the matrix is nothing but that change; glTF, which has no such
    metadata, gets the matrix). ``strict``: any loss is an
    XformtreeError and nothing is written. ``animation``: which glTF animation ``time``
    samples. Returns the outputs written, the named losses and notes.
    """
    edit = _Edit(mode, time, flatten, metrics, metrics_only, strict, animation, True, write_options)
    return _run(Path(src), Path(dst), matrix, edit)


def plan_losses(
    src: str | os.PathLike[str],
    matrix: ArrayLike,
    *,
    mode: Mode | None = None,
    time: float | None = None,
    flatten: bool = False,
    metrics: dict[str, Any] | None = None,
    metrics_only: bool = False,
    animation: int | str = 0,
) -> EditResult:
    """What :func:`edit_asset` would keep and lose, without writing anything (a dry run):
    ``outputs`` is empty; an edit that would be refused raises the same error."""
    src = Path(src)
    edit = _Edit(
        mode, time, flatten, metrics, metrics_only, False, animation, False, _DEFAULT_WRITE
    )
    result = _run(src, src, matrix, edit)
    result.outputs = []
    return result
