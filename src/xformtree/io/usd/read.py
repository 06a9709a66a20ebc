"""OpenUSD stages as scenes: every UsdGeom.Xformable prim is a frame.

Conventions: column vectors (p' = M·p), matrices (4, 4) with the translation in
``M[:3, 3]``. USD's GfMatrix4d is the transpose (row vectors, translation in the last row):
every transpose goes through :mod:`xformtree.io.usd.layout`.

What a stage becomes
- Frames: the prims of ``Usd.PrimRange(pseudo-root, Usd.TraverseInstanceProxies())`` (the
  default predicate: active, defined, loaded, not abstract; instance proxies included, so
  an instanceable prim's prototype appears under each instance path) that are
  UsdGeom.Xformable. A non-xformable prim (Scope, typeless prim…) with an xformable
  descendant is a frame too, with an identity local (it passes its parent's transform
  through, as USD), so every frame's parent is its prim's parent and paths are the real
  prim paths; other non-xformable prims (materials, shaders…) are not frames.
- Locals: one pxr call per prim (``UsdGeom.XformCache.GetLocalTransformation``, which also
  says whether the prim has ``!resetXformStack!``), at ``Usd.TimeCode.Default()``. World
  matrices are composed by :mod:`xformtree.scene.compose`; a prim that resets the xform stack has
  compose parent -1 (its world matrix is its local, as USD). Prims whose ops have time
  samples are re-evaluated at each numeric ``time`` (``Scene.local(time)``); ``time=None``
  is USD's default time code, where an op with only time samples contributes nothing.
- Frame ops (for ``explain``, ``check`` and writers, read on first access):
  :class:`~xformtree.io.usd.ops.UsdOp`, one per ``xformOpOrder`` entry, with its full name,
  op type, precision and value; frames are :class:`~xformtree.io.usd.frames.UsdFrame`.
- PointInstancer instances: frames ``<instancer path>/instance_<i>`` after the
  instancer's subtree (:mod:`xformtree.io.usd.instancers`), re-evaluated at numeric times
  when their arrays have time samples.
- Variants: ``variants=`` selections are authored on the session layer before reading
  (:mod:`xformtree.io.usd.variants`).
- Projective locals (a transform op whose last USD column is not 0 0 0 1) are kept as
  XformCache computes them, with a finding; a local USD cannot compute (a singular
  ``!invert!``) is NaN and listed by ``frame_errors`` (an error for that prim only).
- Meshes: a UsdGeom.Mesh prim's frame has a
  :class:`~xformtree.io.usd.frames.UsdPrimMeshSource` (label ``prim <path>``).
- Metadata: format "usd", ``time_unit`` "time codes" with the stage's
  ``timeCodesPerSecond``; ``input_files()`` adds the stage's used layers.
- ``up_axis``/``meters_per_unit`` as USD reports them (its fallbacks Y and 0.01 when not
  authored, with a finding); they never change a matrix.

Errors and warnings: USD's diagnostics are captured (a Tf diagnostic delegate), never
printed. A file that is not a stage, a root layer that fails to parse (USD's
FILE:LINE:COL), an invalid op, a layer with a time rate <= 0
(:mod:`xformtree.io.usd.layers`): XformtreeError naming the file and prim. What USD only
warns about and composes around (a missing or unreadable sublayer, reference or payload,
such as a ``.mtlx`` without its plugin; an ``xformOpOrder`` entry without an attribute)
becomes ``Scene.findings``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from ...scene.model import Finding, Frame, PrototypeInfo, Scene
from ...transform.ops import Op, _num
from ..gcpause import gc_paused
from .diagnostics import diagnostics, finding_of, layer_finding, tf_error
from .dynamic import UsdDynamic, projective_mask, projective_text
from .frames import UsdFrame, UsdPrimMeshSource
from .instancers import Instances, add_instances
from .layers import StageLayers, read_layers
from .layout import from_gf
from .ops import KIND, UsdOp, read_ops, usd_orient_quat, value_text

__all__ = [
    "UsdFrame",
    "UsdOp",
    "UsdPrimMeshSource",
    "UsdScene",
    "load_usd_scene",
    "usd_orient_quat",
]

Array = NDArray[np.float64]


class UsdScene(Scene):
    """A Scene read from a USD stage (see the module docstring). ``stage`` is the open
    Usd.Stage (for USD's own tools; consumers use the Scene contract); ``frames`` are
    :class:`UsdFrame` objects built on first access."""

    stage: Any
    _prims: list[Any]
    _types: list[str]
    _resets: NDArray[np.bool_]
    _instances: Instances
    _xformable: NDArray[np.bool_]
    _is_mesh: NDArray[np.bool_]
    _sampled: NDArray[np.bool_] | None = None

    @property
    def frames(self) -> list[Frame]:
        if self._frames is None:
            parents = self.parents.tolist()
            is_mesh = self._is_mesh.tolist()
            frames: list[Frame] = []
            for i, path in enumerate(self._paths):
                prim = self._prims[i]
                if prim is None:  # a PointInstancer instance
                    frames.append(self._instance_frame(i, path, parents[i]))
                    continue
                instance_of = None
                if prim.IsInstance():
                    proto = prim.GetPrototype()
                    instance_of = str(proto.GetPath()) if proto else None
                frames.append(
                    UsdFrame(
                        self,
                        i,
                        path,
                        parents[i],
                        self._types[i],
                        mesh=UsdPrimMeshSource(self, i, path) if is_mesh[i] else None,
                        instance_of=instance_of,
                        form="usd",
                    )
                )
            self._frames = frames
        return self._frames

    def _instance_frame(self, i: int, path: str, parent: int) -> Frame:
        proto = self._instances.prototype[i]
        return Frame(
            path,
            path.rsplit("/", 1)[-1],
            parent,
            ops=[Op("matrix", self._static[i].copy())],
            form="usd-instance",
            note=f"a PointInstancer instance of {proto}: T(position)·R(orientation)·S(scale)"
            "·(the prototype's local), as USD computes it",
        )

    @property
    def time_range(self) -> tuple[float, float] | None:
        """The stage's authored start/end time codes, else the first and last time sample
        of its layers; None for a stage without either (computed on first use: listing a
        big layer's time samples takes a while)."""
        if not hasattr(self, "_usd_time_range"):
            self._usd_time_range = _time_range(self.stage)
        return self._usd_time_range

    @property  # type: ignore[override]
    def prototypes(self) -> Mapping[str, PrototypeInfo]:
        """Per prototype (its path): an instance takes all its children from it."""
        out: dict[str, PrototypeInfo] = {}
        for i, f in enumerate(self.frames):
            if f.instance_of is not None and f.instance_of not in out:
                out[f.instance_of] = PrototypeInfo(len(self.children(i)), False)
        return out

    def frame_errors(self, time: float | None = None) -> dict[int, str]:
        """Prims whose local matrix USD cannot compute at ``time`` (non-finite: a singular
        ``!invert!`` op), each with the op that fails."""
        local = self.local(time)
        bad = np.flatnonzero(~np.isfinite(local.reshape(len(local), 16)).all(axis=1))
        out: dict[int, str] = {}
        for i in bad.tolist():
            if self._prims[i] is None:
                out[i] = "PointInstancer instance matrix is not finite"
                continue
            with diagnostics(self.source or "", self._paths[i]):
                err = _bad_local_error(
                    self.source or "", self._paths[i], self._prims[i], local[i], time
                )
            out[i] = err.message
        return out

    def _reader_files(self) -> list[str]:
        return [layer.realPath for layer in self.stage.GetUsedLayers() if layer.realPath]

    def _read_ops(self, index: int, time: float | None) -> tuple[list[UsdOp], list[str]]:
        # Warnings about these ops were reported at load time: captured and dropped here.
        with diagnostics(self.source or "", self._paths[index]):
            return read_ops(self._prims[index], time)

    def _animated(self, index: int) -> bool:
        """Whether prim ``index``'s xformOps have time samples (all prims found at once,
        only when a layer of the stage has time samples at all)."""
        if self._sampled is None:
            from pxr import UsdGeom

            sampled = np.zeros(len(self), dtype=bool)
            if any(layer.ListAllTimeSamples() for layer in self.stage.GetUsedLayers()):
                xf = UsdGeom.Xformable
                for i in np.flatnonzero(self._xformable).tolist():
                    sampled[i] = bool(xf(self._prims[i]).GetTimeSamples())
            self._sampled = sampled
        return bool(self._sampled[index])


def _open_stage(file: str) -> tuple[Any, list[str]]:
    from pxr import Usd

    with diagnostics(file) as diags:
        stage = Usd.Stage.Open(file, Usd.Stage.LoadAll)
    if stage is None:
        raise XformtreeError("not a USD stage (pxr could not open it)", file=file)
    return stage, diags.warnings


def _traverse(
    stage: Any,
) -> tuple[list[str], list[int], list[Any], list[str], list[Any], list[bool]]:
    """Depth-first walk: paths, parents, prims, type names, GfMatrix4d locals and reset
    flags of the frames: the xformable prims, and the other prims on the way to one (a
    Scope above an Xform: an identity frame, so every frame's parent is its prim's parent).

    Batched: one traversal gathers the prims and their depths; type names, names and the
    locals are each one list comprehension of pxr calls (no per-prim Python logic); the
    tree (parents, which pass-through prims are kept, paths) is built with numpy.

    ``UsdGeom.Xformable.GetLocalTransformation`` rather than XformCache's: the same
    matrix, but it warns about an xformOpOrder entry without an attribute (XformCache skips
    it silently), and that warning is passed on; finding those entries otherwise costs
    more per prim than the difference."""
    from pxr import Gf, Usd, UsdGeom

    it = iter(Usd.PrimRange.PreAndPostVisit(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))
    post = it.IsPostVisit
    visits = [(prim, post()) for prim in it]
    is_post = np.fromiter((v[1] for v in visits), dtype=bool, count=len(visits))
    level = np.cumsum(np.where(is_post, -1, 1))
    depth = (level[~is_post] - 1)[1:]  # roots at depth 1; the pseudo-root dropped
    all_prims = [v[0] for v in visits if not v[1]][1:]
    del visits
    if not all_prims:
        return [], [], [], [], [], []
    all_types = [p.GetTypeName() for p in all_prims]
    xformable: dict[str, bool] = {}
    for t, p in zip(all_types, all_prims, strict=True):
        if t not in xformable:  # one IsA per type name (fallback types are stage-wide)
            xformable[t] = bool(p.IsA(UsdGeom.Xformable))
    is_xf = np.fromiter((xformable[t] for t in all_types), dtype=bool, count=len(all_types))
    parent = _parents_of(depth)
    keep = _with_ancestors(is_xf, parent, depth)
    kept = np.flatnonzero(keep)
    new_index = np.full(len(keep), -1, dtype=np.int64)
    new_index[kept] = np.arange(len(kept))
    kept_parent = parent[kept]
    parents = np.where(kept_parent >= 0, new_index[np.maximum(kept_parent, 0)], -1).tolist()
    kept_list = kept.tolist()
    prims = [all_prims[i] for i in kept_list]
    types = [all_types[i] for i in kept_list]
    del all_prims, all_types
    paths: list[str] = []
    for prim, par in zip(prims, parents, strict=True):
        paths.append((paths[par] if par >= 0 else "") + "/" + prim.GetName())
    kept_xf = is_xf[kept]
    if kept_xf.all():
        mats, resets = _locals(prims, paths)
    else:
        xf_index = np.flatnonzero(kept_xf).tolist()
        xf_mats, xf_resets = _locals([prims[i] for i in xf_index], [paths[i] for i in xf_index])
        mats = [Gf.Matrix4d(1.0)] * len(prims)
        resets = [False] * len(prims)
        for i, m, r in zip(xf_index, xf_mats, xf_resets, strict=True):
            mats[i] = m
            resets[i] = r
    return paths, parents, prims, types, mats, resets


def _parents_of(depth: NDArray[np.int64]) -> NDArray[np.int64]:
    """The parent index of each node of a depth-first (pre-order) listing with ``depth``
    (1 for roots): the last node before it one level up; -1 for roots."""
    n = len(depth)
    parent = np.full(n, -1, dtype=np.int64)
    by_depth = np.argsort(depth, kind="stable")  # grouped by depth, pre-order in each group
    starts = np.searchsorted(depth[by_depth], np.arange(1, int(depth.max()) + 2))
    for d in range(2, int(depth.max()) + 1):
        above = by_depth[starts[d - 2] : starts[d - 1]]
        here = by_depth[starts[d - 1] : starts[d]]
        parent[here] = above[np.searchsorted(above, here) - 1]
    return parent


def _with_ancestors(
    mask: NDArray[np.bool_], parent: NDArray[np.int64], depth: NDArray[np.int64]
) -> NDArray[np.bool_]:
    """``mask`` with every ancestor of a marked node marked too (deepest level first)."""
    out = mask.copy()
    by_depth = np.argsort(depth, kind="stable")
    starts = np.searchsorted(depth[by_depth], np.arange(1, int(depth.max()) + 2))
    for d in range(int(depth.max()), 1, -1):
        here = by_depth[starts[d - 1] : starts[d]]
        out[parent[here[out[here]]]] = True
    return out


def _locals(prims: list[Any], paths: list[str]) -> tuple[list[Any], list[bool]]:
    """GfMatrix4d locals and reset flags of xformable prims at the default time: a NaN
    matrix for a singular ``!invert!`` op (an error for that prim only); _PrimError for
    an invalid op."""
    from pxr import Gf, Tf, UsdGeom

    xfs = [UsdGeom.Xformable(p) for p in prims]
    try:
        mats = [x.GetLocalTransformation() for x in xfs]
    except Tf.ErrorException:  # again one by one: which prim, and is it only singular?
        nan = Gf.Matrix4d(float("nan"))
        mats = []
        for x, path in zip(xfs, paths, strict=True):
            try:
                mats.append(x.GetLocalTransformation())
            except Tf.ErrorException as e:
                if "singular" not in str(e):  # an invalid op: the stage is not readable
                    raise _PrimError(path, e) from None
                mats.append(nan)
    try:
        resets = [x.GetResetXformStack() for x in xfs]
    except Tf.ErrorException:
        resets = []
        for x, path in zip(xfs, paths, strict=True):
            try:
                resets.append(x.GetResetXformStack())
            except Tf.ErrorException as e:
                raise _PrimError(path, e) from None
    return mats, resets


class _PrimError(Exception):
    def __init__(self, prim: str, error: BaseException) -> None:
        super().__init__(prim)
        self.prim = prim
        self.error = error


def _type_masks(
    types: Sequence[str], prims: Sequence[Any]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(xformable, geometry) flags of the frames, one IsA per type name: a prim has
    geometry when it is a UsdGeom.Mesh or a primitive shape (Cube, Sphere, …)."""
    from pxr import UsdGeom

    from ...mesh.primitives import GPRIM_TYPES

    flags: dict[str, tuple[bool, bool]] = {}
    for t, p in zip(types, prims, strict=True):
        if p is None:  # a PointInstancer instance
            flags[t] = (False, False)
        elif t not in flags:
            shape = t in GPRIM_TYPES and bool(p.IsA(UsdGeom.Gprim))
            flags[t] = (bool(p.IsA(UsdGeom.Xformable)), shape or bool(p.IsA(UsdGeom.Mesh)))
    n = len(types)
    xf = np.fromiter((flags[t][0] for t in types), dtype=bool, count=n)
    mesh = np.fromiter((flags[t][1] for t in types), dtype=bool, count=n)
    return xf, mesh


def _bad_local_error(
    scene_file: str, path: str, prim: Any, local: Array, time: float | None = None
) -> XformtreeError:
    """The error for a non-finite local: the inverted op that is singular, or the op that
    is not finite, when there is one."""
    from ...transform import affine

    ops, _ = read_ops(prim, time)
    for op in ops:
        if not op.contributes:
            continue
        text = value_text(KIND.get(op.op_type, "matrix"), op.authored)
        if not np.isfinite(np.asarray(op.authored, dtype=np.float64)).all():
            return XformtreeError(f"{op.op_name} = {text}: not finite", file=scene_file, prim=path)
        if op.invert:
            try:
                affine.invert(Op(op.kind, op.value).matrix())
            except XformtreeError:
                return XformtreeError(
                    f"{op.op_name} = {text}: cannot invert a singular op",
                    file=scene_file,
                    prim=path,
                )
    return XformtreeError("local matrix is not finite", file=scene_file, prim=path)


def _stage_metadata(stage: Any, file: str) -> tuple[str, float, list[Finding]]:
    """upAxis and metersPerUnit as USD reports them (its fallbacks when not authored, with
    a finding each)."""
    from pxr import UsdGeom

    found: list[Finding] = []
    up = str(UsdGeom.GetStageUpAxis(stage))
    if not stage.HasAuthoredMetadata("upAxis"):
        found.append(
            Finding(
                "missing-up-axis",
                f"the stage authors no upAxis: USD's fallback {up} is used",
                file=file,
            )
        )
    if up not in ("Y", "Z"):
        found.append(Finding("usd-warning", f"upAxis {up!r} is not Y or Z: Y is used", file=file))
        up = "Y"
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    if not stage.HasAuthoredMetadata("metersPerUnit"):
        found.append(
            Finding(
                "missing-meters-per-unit",
                f"the stage authors no metersPerUnit: USD's fallback {_num(mpu)} is used",
                file=file,
            )
        )
    if not (np.isfinite(mpu) and mpu > 0):
        found.append(
            Finding(
                "usd-warning", f"metersPerUnit {mpu!r} is not a number > 0: 0.01 is used", file=file
            )
        )
        mpu = 0.01
    return up, mpu, found


def _time_range(stage: Any) -> tuple[float, float] | None:
    if stage.HasAuthoredTimeCodeRange():
        return float(stage.GetStartTimeCode()), float(stage.GetEndTimeCode())
    times = [t for layer in stage.GetUsedLayers() for t in layer.ListAllTimeSamples()]
    return (float(min(times)), float(max(times))) if times else None


def load_usd_scene(
    path: str | os.PathLike[str], *, variants: Sequence[str] | None = None
) -> UsdScene:
    """Read a USD stage (.usd .usda .usdc .usdz) as a :class:`UsdScene` (see the module
    docstring). ``variants``: selections ``SET=NAME`` (on the root prims that have the
    set) or ``/prim/path:SET=NAME``, applied in order before reading (on the session
    layer; the files are not changed). Raises XformtreeError ("FILE: /prim: …", or
    FILE:LINE:COL for a parse error) for what USD cannot compose; what USD only warns
    about is in ``findings``."""
    file = os.fspath(path)
    with open(file, "rb"):  # a missing or unreadable file is an OSError, as for YAML
        pass
    layers = read_layers(file)  # before any time query: refuses time rates <= 0
    stage, warnings = _open_stage(file)
    if variants:
        from .variants import select_variants

        with diagnostics(file) as diags:
            select_variants(stage, variants, file)
        warnings = warnings + diags.warnings
    with gc_paused():
        scene = _scene_of(stage, file, warnings, layers)
    scene._layers = layers
    return scene


def _scene_of(stage: Any, file: str, warnings: list[str], layers: StageLayers) -> UsdScene:
    try:
        with diagnostics(file) as diags:
            paths, parents, prims, types, mats, resets = _traverse(stage)
    except _PrimError as e:
        raise tf_error(e.error, file, e.prim) from None
    warnings = warnings + diags.warnings
    local = from_gf(mats)
    paths, parents, prims, types, local, resets, instances = add_instances(
        file, paths, parents, prims, types, local, resets
    )
    up, mpu, found = _stage_metadata(stage, file)
    for i in np.flatnonzero(projective_mask(local)).tolist():
        found.append(Finding("projective-matrix", projective_text(local[i]), paths[i], file))
    seen: set[str] = set()
    findings: list[Finding] = []
    for text in warnings:
        if text not in seen:
            seen.add(text)
            findings.append(layer_finding(text, file) or finding_of(text, file))
    findings += found
    findings += layers.metric_findings()
    reset = np.asarray(resets, dtype=bool)
    parent_arr = np.asarray(parents, dtype=np.int64)
    compose = np.where(reset, -1, parent_arr) if reset.any() else None
    is_xformable, is_mesh = _type_masks(types, prims)
    scene = UsdScene.from_arrays(
        paths,
        parent_arr,
        local,
        up_axis=up,
        meters_per_unit=mpu,
        source=file,
        findings=findings,
        compose_parents=compose,
        dynamic=UsdDynamic(file, stage, paths, prims, is_xformable, instances),
        projective=np.ones(len(paths), dtype=bool),  # XformCache's locals, checked here
    )
    scene.stage = stage
    tcps = float(stage.GetTimeCodesPerSecond())
    scene._set_meta(
        format="usd",
        time_unit="time codes",
        time_codes_per_second=tcps,
        time_note=f"USD time codes ({_num(tcps)} per second)",
        default_time="USD default time code (time samples not used)",
    )
    scene._prims = prims
    scene._instances = instances
    scene._types = types
    scene._resets = reset
    scene._xformable, scene._is_mesh = is_xformable, is_mesh
    return scene
