"""``apply``: bake a scene's transforms into its meshes and write them (see docs/reference.md).

Conventions: column vectors (``v' = M·v``). The meshes of frame i are baked with

    M_i = W_i               world coordinates (the default)
    M_i = W_F⁻¹ · W_i       coordinates in frame F (``frame=F``; the world cancels out)

where W are the scene's world matrices at ``time`` (None: keyed frames at their first key,
USD stages at USD's default time). Baking is :func:`xformtree.mesh.bake.bake`: vertices by M,
normals by the inverse transpose of its linear part (renormalized), the winding of every
face reversed when det < 0, so outward normals stay outward under a mirror.

Where the meshes come from: each frame's mesh source (``Frame.mesh``, see
:mod:`xformtree.scene.sources`), in the frame's local space at ``time``, each source read
once however many frames use it: a YAML frame's mesh file, a USD stage's UsdGeom.Mesh prim,
or whatever another reader provides.

Output layouts
- folder (default): OUT is a folder; one file per frame with a mesh, at
  ``OUT/<frame path without the leading />.<ext>`` (``/base/shoulder`` ->
  ``OUT/base/shoulder.glb``). The format is ``to`` or, without it, the mesh's own: its
  file's extension, or a USD scene's format (``.usdz``, which cannot be written, as usdc).
- ``merge``: one file holding every mesh. OUT is that file when its extension names a mesh
  format, else a folder and the file is ``OUT/<scene file stem>.<to>``.
- ``keep_hierarchy`` (USD outputs only, one file as with merge): every frame becomes a prim
  whose xformOps are its local matrix at ``time`` (one double-precision ``transform`` op;
  ``!resetXformStack!`` kept; with ``frame=F`` the frames composed from the world get
  ``W_F⁻¹`` in front), and the meshes are written unbaked below their frames, so USD
  composes the same matrices (``UsdGeom.XformCache`` gives W, or W_F⁻¹·W).
- Mesh names: the frame path (a file with several meshes adds each one's own name below
  it). In merged and hierarchy USD files a gprim is kept a leaf, as USD recommends (and as
  ``convert`` writes): a frame with one mesh and no children *is* the Mesh prim,
  otherwise its meshes are child prims (``mesh``, or their own names, made unique among the
  frame's children), so a USD scene's Mesh prims keep their own paths.

Rules: apply needs geometry, so a missing mesh file, or a scene without
any mesh, is an XformtreeError; OUT and the files beside it (a ``.gltf``'s ``.bin``, an
``.obj``'s ``.mtl``) are never an input (the scene file, its USD layers, a mesh file); every
output is written atomically (temporary file beside it, then rename); an existing output is
refused before anything is written unless ``overwrite`` (or kept with ``skip_existing``).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError, XformtreeWarning
from ..io import atomic, outputs
from ..scene.model import Scene, refuse_missing_meshes
from .apply_layout import (
    SIDE_FILES,
    USD_FORMATS,
    WRITABLE_FORMATS,
    _single_path,
    check_output_args,
)
from .apply_meshes import (
    _bake,
    _bake_matrices,
    _check_bakeable,
    _folder_names,
    _leaf_names,
    _Meshes,
    _to_frame,
)

if TYPE_CHECKING:
    from ..mesh.formats import Mesh

__all__ = [
    "USD_FORMATS",
    "WRITABLE_FORMATS",
    "ApplyOutput",
    "ApplyReport",
    "apply_scene",
    "check_output_args",
]

Array = NDArray[np.float64]


@dataclass
class ApplyOutput:
    """One written (or kept) file: ``status`` "written" or "skipped" (it existed and
    ``skip_existing`` kept it), the frames whose meshes it holds, and counts."""

    path: str
    format: str
    status: str
    frames: list[str]
    meshes: int = 0
    vertices: int = 0
    faces: int = 0


@dataclass
class ApplyReport:
    """What ``apply`` did. ``mode`` is "folder", "merge" or "hierarchy"; ``frame`` the
    frame the meshes are expressed in (None: world); ``warnings`` to pass on (the scene's
    findings, USD's and the mesh readers' warnings)."""

    scene: str | None
    mode: str
    time: float | None
    frame: str | None
    outputs: list[ApplyOutput] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def written(self) -> list[ApplyOutput]:
        return [o for o in self.outputs if o.status == "written"]

    @property
    def skipped(self) -> list[ApplyOutput]:
        return [o for o in self.outputs if o.status == "skipped"]

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


# --------------------------------------------------------------------------------------------
# the command


def apply_scene(
    scene: str | os.PathLike[str] | Scene,
    out: str | os.PathLike[str],
    *,
    time: float | None = None,
    frame: str | None = None,
    merge: bool = False,
    to: str | None = None,
    keep_hierarchy: bool = False,
    overwrite: bool = False,
    skip_existing: bool = False,
    fsync: bool = True,
) -> ApplyReport:
    """Bake every mesh of ``scene`` (a scene file, or a loaded Scene) with its frame's world
    matrix at ``time`` — or W_F⁻¹·W with ``frame=F`` — and write them to ``out`` (layouts
    and rules in the module docstring).

    ``overwrite`` replaces existing outputs, ``skip_existing`` keeps them (status
    "skipped"); without either, an existing output is an XformtreeError and nothing is
    written. ``fsync=False`` skips flushing each output to the disk (still atomic against
    kills, not against power loss). Raises XformtreeError for bad data, located.
    """
    if overwrite and skip_existing:
        raise XformtreeError("overwrite and skip_existing exclude each other")
    single, fmt = check_output_args(out, merge=merge, to=to, keep_hierarchy=keep_hierarchy)
    if not isinstance(scene, Scene):
        from .. import load

        scene = load(scene)
    mode = "hierarchy" if keep_hierarchy else ("merge" if single else "folder")
    report = ApplyReport(scene.source, mode, time, frame)
    refuse_missing_meshes(scene, "apply bakes every mesh")
    report.warnings += [
        f"{f.location()}: {f.message}" if f.location() else f.message
        for f in scene.findings
        if f.code != "missing-mesh"
    ]
    frames = scene.frames
    with_mesh = [i for i, f in enumerate(frames) if f.mesh is not None]
    if not with_mesh:
        raise XformtreeError(
            "the scene has no mesh: apply bakes meshes, so it needs geometry",
            file=scene.source,
        )
    source = _Meshes(scene, time)
    out_s = os.fspath(out)
    if single:
        assert fmt is not None
        target = _single_path(out_s, fmt, scene.source)
        plan = [(target, fmt)]
    else:
        folder = Path(out_s)
        if folder.exists() and not folder.is_dir():
            raise XformtreeError("OUT is a file, not a folder", file=out_s)
        plan = []
        for i in with_mesh:
            f_fmt = fmt or source.native_format(frames[i])
            plan.append((folder / f"{frames[i].path.lstrip('/')}.{f_fmt}", f_fmt))
    side = [p.with_suffix(s) for p, f in plan for s in SIDE_FILES.get(f, ())]
    outputs.refuse_reads([p for p, _ in plan] + side, outputs.ReadFiles(outputs.scene_files(scene)))
    if not single:
        outputs.refuse_linked_folders(out_s, [p for p, _ in plan])
    for p, _ in plan:
        if p.is_dir():
            raise XformtreeError("this output is a folder: expected a file name", file=str(p))
    found = outputs.existing_outputs(
        [p for p, _ in plan], overwrite=overwrite, skip_existing=skip_existing
    )
    existing = {Path(p) for p in found}
    mats = None
    if not keep_hierarchy:
        mats = _bake_matrices(scene, time, frame)
        _check_bakeable(scene, with_mesh, mats, time)
    opts = atomic.WriteOptions(overwrite=overwrite, fsync=fsync, sync_folder=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", XformtreeWarning)
        if single:
            target, fmt = plan[0]
            paths = [frames[i].path for i in with_mesh]
            if target in existing and skip_existing:
                report.outputs.append(ApplyOutput(str(target), fmt, "skipped", paths))
            else:
                _prepare_folder(target.parent)
                if keep_hierarchy:
                    written = _write_hierarchy(
                        scene, source, with_mesh, target, fmt, time, frame, opts
                    )
                else:
                    assert mats is not None
                    written = _write_merged(scene, source, with_mesh, mats, target, fmt, opts)
                report.outputs.append(written)
        else:
            assert mats is not None
            keep = existing if skip_existing else set()
            _write_folder(scene, source, with_mesh, mats, plan, keep, opts, report)
    report.warnings += [str(w.message) for w in caught if issubclass(w.category, XformtreeWarning)]
    for w in caught:  # anything else is not ours to swallow
        if not issubclass(w.category, XformtreeWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if fsync:
        for folder in sorted({str(Path(o.path).parent) for o in report.written}):
            atomic.fsync_folder(folder)
    return report


def _prepare_folder(folder: Path) -> None:
    """Create an output folder (proving it writable) and remove what killed runs left."""
    atomic.check_writable_folder(folder if str(folder) else Path("."))
    atomic.remove_stale_temporaries(folder)


def _counts(out: ApplyOutput, meshes: Sequence[Mesh]) -> ApplyOutput:
    out.meshes = len(meshes)
    out.vertices = sum(m.n_vertices for m in meshes)
    out.faces = sum(m.n_faces for m in meshes)
    return out


def _asset(scene: Scene, meshes: list[Mesh]) -> Any:
    from ..mesh.formats import Asset

    return Asset(meshes, up_axis=scene.up_axis, meters_per_unit=scene.meters_per_unit)


def _write_folder(
    scene: Scene,
    source: _Meshes,
    with_mesh: Sequence[int],
    mats: Array,
    plan: Sequence[tuple[Path, str]],
    keep: set[Path],
    opts: atomic.WriteOptions,
    report: ApplyReport,
) -> None:
    """One file per frame with a mesh; outputs in ``keep`` (existing, skip_existing) are
    left as they are."""
    from ..mesh.formats import write_mesh_file

    frames = scene.frames
    prepared: set[Path] = set()
    for i, (target, fmt) in zip(with_mesh, plan, strict=True):
        f = frames[i]
        out = ApplyOutput(str(target), fmt, "written", [f.path])
        if target in keep:
            out.status = "skipped"
            report.outputs.append(out)
            continue
        meshes = source.meshes(f)
        if not meshes:
            continue
        baked = _bake(scene, f, meshes, mats[i])
        names = _folder_names(f.path, baked)
        baked = [m.replace(name=n) for m, n in zip(baked, names, strict=True)]
        if target.parent not in prepared:
            _prepare_folder(target.parent)
            prepared.add(target.parent)
        write_mesh_file(_asset(scene, baked), target, fmt, opts=opts)
        report.outputs.append(_counts(out, baked))


def _write_merged(
    scene: Scene,
    source: _Meshes,
    with_mesh: Sequence[int],
    mats: Array,
    target: Path,
    fmt: str,
    opts: atomic.WriteOptions,
) -> ApplyOutput:
    from ..mesh.formats import write_mesh_file

    frames = scene.frames
    usd = fmt in USD_FORMATS
    everything: list[Mesh] = []
    for i in with_mesh:
        f = frames[i]
        meshes = source.meshes(f)
        if not meshes:
            continue
        baked = _bake(scene, f, meshes, mats[i])
        names = _leaf_names(scene, i, baked) if usd else _folder_names(f.path, baked)
        everything += [m.replace(name=n) for m, n in zip(baked, names, strict=True)]
    if not everything:
        raise XformtreeError(
            "no mesh of the scene has any point: nothing to write", file=scene.source
        )
    write_mesh_file(_asset(scene, everything), target, fmt, opts=opts)
    return _counts(
        ApplyOutput(str(target), fmt, "written", [frames[i].path for i in with_mesh]), everything
    )


def _hierarchy_locals(
    scene: Scene, time: float | None, frame: str | None
) -> tuple[Array, NDArray[np.bool_]]:
    """(locals to write (N, 4, 4), which frames reset the xform stack (N,)).

    The frames composed from the world (compose parent -1: the roots and USD's
    ``!resetXformStack!`` prims) get W_F⁻¹ in front with ``frame=F``; the composition then
    gives W_F⁻¹·W for every frame.
    """
    local = np.array(scene.local(time))
    from_world = scene.compose_parents < 0
    reset = from_world & (scene.parents >= 0)
    if frame is not None:
        world = scene.world(time)
        local[from_world] = _to_frame(scene, world, frame) @ world[from_world]
    return local, reset


def _write_hierarchy(
    scene: Scene,
    source: _Meshes,
    with_mesh: Sequence[int],
    target: Path,
    fmt: str,
    time: float | None,
    frame: str | None,
    opts: atomic.WriteOptions,
) -> ApplyOutput:
    """The meshes (unbaked) through meshio's USD writer into the temporary file, then the
    frames' prims and xformOps authored on that layer, then the atomic rename."""
    from pxr import Sdf, Tf, Vt

    from ..io.usd.layout import to_gf
    from ..mesh.formats import write_mesh_file

    local, reset = _hierarchy_locals(scene, time, frame)
    frames = scene.frames
    meshes: list[Mesh] = []
    for i in with_mesh:
        got = source.meshes(frames[i])
        names = _leaf_names(scene, i, got)
        meshes += [m.replace(name=n) for m, n in zip(got, names, strict=True)]
    if not meshes:
        raise XformtreeError(
            "no mesh of the scene has any point: nothing to write", file=scene.source
        )
    inner = atomic.WriteOptions(overwrite=True, fsync=False, sync_folder=False)
    eye = np.eye(4)
    try:
        with atomic.atomic_path(target, opts) as tmp:
            write_mesh_file(_asset(scene, meshes), tmp, fmt, opts=inner)
            layer = Sdf.Layer.FindOrOpen(str(tmp))
            if layer is None:
                raise XformtreeError("USD could not reopen the file it wrote", file=str(target))
            matrix_t = Sdf.ValueTypeNames.Matrix4d
            tokens_t = Sdf.ValueTypeNames.TokenArray
            with Sdf.ChangeBlock():
                for i, f in enumerate(frames):
                    order = ["!resetXformStack!"] if reset[i] else []
                    if not np.array_equal(local[i], eye):
                        order.append("xformOp:transform")
                    # a pass-through frame (a USD Scope) stays one unless it needs ops now
                    kind = "Scope" if not (order or f.xformable) else "Xform"
                    spec = _frame_spec(layer, f.path, kind)
                    if "xformOp:transform" in order:
                        attr = Sdf.AttributeSpec(spec, "xformOp:transform", matrix_t)
                        attr.default = to_gf(local[i])
                    if order:
                        attr = Sdf.AttributeSpec(
                            spec, "xformOpOrder", tokens_t, Sdf.VariabilityUniform
                        )
                        attr.default = Vt.TokenArray(order)
            layer.documentation = (
                f"Written by xformtree apply --keep-hierarchy from {Path(scene.source or '').name}"
            )
            if not layer.Save():
                raise XformtreeError("USD could not write this file", file=str(target))
            del layer
    except Tf.ErrorException as e:
        detail = "; ".join(ln.strip() for ln in str(e).splitlines() if ln.strip())
        raise XformtreeError(
            f"USD refused to write this stage ({detail})", file=str(target)
        ) from None
    return _counts(
        ApplyOutput(str(target), fmt, "written", [frames[i].path for i in with_mesh]), meshes
    )


def _frame_spec(layer: Any, path: str, kind: str) -> Any:
    """The prim spec of a frame, of type ``kind`` (Xform or Scope) unless it is a Mesh
    already; missing ancestors (prims that are not frames) are made Scopes."""
    from pxr import Sdf

    spec = layer.GetPrimAtPath(path)
    if spec is None:
        sdf_path = Sdf.Path(path)
        parent = layer.pseudoRoot
        for prefix in sdf_path.GetPrefixes()[:-1]:
            got = layer.GetPrimAtPath(prefix)
            parent = (
                got
                if got is not None
                else Sdf.PrimSpec(parent, prefix.name, Sdf.SpecifierDef, "Scope")
            )
        return Sdf.PrimSpec(parent, sdf_path.name, Sdf.SpecifierDef, kind)
    if spec.typeName != "Mesh":
        spec.typeName = kind
    return spec
