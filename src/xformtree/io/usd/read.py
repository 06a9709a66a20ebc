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
- Locals: ``UsdGeom.Xformable.GetLocalTransformation`` and ``GetResetXformStack`` per
  prim, batched (:mod:`xformtree.io.usd.walk`; a prototype's prims evaluated once for all
  its instances), at ``Usd.TimeCode.Default()``. World matrices are composed by
  :mod:`xformtree.scene.compose`; a prim that resets the xform stack has compose parent -1
  (its world matrix is its local, as USD). Prims whose ops have time samples are
  re-evaluated at each numeric ``time`` (``Scene.local(time)``); ``time=None`` is USD's
  default time code, where an op with only time samples contributes nothing.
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
from ...scene.op_table import OpTable
from ...transform.ops import Op, _num
from ..gcpause import gc_paused
from .diagnostics import diagnostics, finding_of, layer_finding, tf_error
from .dynamic import UsdDynamic, projective_mask, projective_text
from .frames import UsdFrame, UsdPrimMeshSource
from .instance_meshes import PrototypeMeshSource, drawn_by_instancers
from .instancers import Instances, add_instances
from .layers import StageLayers, stage_layers
from .layout import from_gf
from .ops import KIND, UsdOp, read_ops, usd_orient_quat, value_text
from .walk import PROXY, PrimError, PrimList, type_codes, walk_stage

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
    _prims: PrimList
    _types: list[str]
    _resets: NDArray[np.bool_]
    _instances: Instances
    _usd_dynamic: UsdDynamic
    _hidden: set[int] | None
    _proto_sources: dict[str, PrototypeMeshSource]
    _xformable: NDArray[np.bool_]
    _is_mesh: NDArray[np.bool_]
    _sampled: NDArray[np.bool_] | None = None

    @property
    def frames(self) -> list[Frame]:
        if self._frames is None:
            parents = self.parents.tolist()
            self._frames = [self._make_frame(i, p, parents[i]) for i, p in enumerate(self._paths)]
        return self._frames

    def frame(self, i: int) -> Frame:
        if self._frames is not None:
            return self._frames[i]
        return self._make_frame(i, self._paths[i], int(self.parents[i]))  # just this one

    def _drawn_by_instancers(self) -> set[int]:
        """Frames of prototypes below their PointInstancer (computed on first use)."""
        if self._hidden is None:
            instancers = [(g, self._prims[g]) for g, _ in self._instances.groups]
            self._hidden = drawn_by_instancers(self._paths, instancers)
        return self._hidden

    def _make_frame(self, i: int, path: str, parent: int) -> Frame:
        prim = self._prims[i]
        hidden = self._drawn_by_instancers()
        if prim is None:  # a PointInstancer instance
            proto = self._instances.prototype[i]
            if proto not in self._proto_sources:
                self._proto_sources[proto] = PrototypeMeshSource(self, proto)
            mesh = None if i in hidden else self._proto_sources[proto]
            return self._instance_frame(i, path, parent, proto, mesh)
        instance_of = None
        if prim.IsInstance():
            proto = prim.GetPrototype()
            instance_of = str(proto.GetPath()) if proto else None
        return UsdFrame(
            self,
            i,
            path,
            parent,
            self._types[i],
            mesh=UsdPrimMeshSource(self, i, path) if self._is_mesh[i] and i not in hidden else None,
            instance_of=instance_of,
            form="usd",
        )

    def _instance_frame(
        self, i: int, path: str, parent: int, proto: str, mesh: PrototypeMeshSource | None
    ) -> Frame:
        return Frame(
            path,
            path.rsplit("/", 1)[-1],
            parent,
            ops=[Op("matrix", self._static[i].copy())],
            mesh=mesh,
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
                why = self._usd_dynamic.instance_errors.get(int(self.parents[i]))
                out[i] = why or "PointInstancer instance matrix is not finite"
                continue
            with diagnostics(self.source or "", self._paths[i]):
                err = _bad_local_error(
                    self.source or "", self._paths[i], self._prims[i], local[i], time
                )
            out[i] = err.message
        return out

    def _reader_files(self) -> list[str]:
        return [layer.realPath for layer in self.stage.GetUsedLayers() if layer.realPath]

    def op_table(self, time: float | None = None) -> OpTable:
        """The prims' ops as arrays, for ``check`` (:mod:`xformtree.io.usd.op_table`)."""
        from .op_table import usd_op_table

        with diagnostics(self.source or ""):
            return usd_op_table(self, time)

    def _read_ops(self, index: int, time: float | None) -> tuple[list[UsdOp], list[str]]:
        # Warnings about these ops were reported at load time: captured and dropped here.
        with diagnostics(self.source or "", self._paths[index]):
            return read_ops(self._prims[index], time)

    def _animated(self, index: int) -> bool:
        """Whether prim ``index``'s xformOps have time samples (in a layer or through value
        clips: :meth:`UsdDynamic.varying`, all prims found at once)."""
        if self._sampled is None:
            sampled = np.zeros(len(self), dtype=bool)
            sampled[self._usd_dynamic.varying()] = True
            self._sampled = sampled
        return bool(self._sampled[index])


def _open_stage(file: str) -> tuple[Any, list[str]]:
    from pxr import Usd

    with diagnostics(file) as diags:
        stage = Usd.Stage.Open(file, Usd.Stage.LoadAll)
    if stage is None:
        raise XformtreeError("not a USD stage (pxr could not open it)", file=file)
    return stage, diags.warnings


def _type_masks(
    types: list[str], prims: Sequence[Any]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(xformable, geometry) flags of the frames, one IsA per type name (on the first prim
    of that type): a prim has geometry when it is a UsdGeom.Mesh or a primitive shape
    (Cube, Sphere, …)."""
    from pxr import UsdGeom

    from ...mesh.primitives import GPRIM_TYPES

    codes = {t: k for k, t in enumerate(dict.fromkeys(types))}
    table = np.zeros((len(codes), 2), dtype=bool)
    for t, k in codes.items():
        p = prims[types.index(t)]
        if p is not None:  # None: a PointInstancer instance, neither
            shape = t in GPRIM_TYPES and bool(p.IsA(UsdGeom.Gprim))
            table[k] = (bool(p.IsA(UsdGeom.Xformable)), shape or bool(p.IsA(UsdGeom.Mesh)))
    flags = table[type_codes(types, codes)] if types else table[:0]
    return flags[:, 0].copy(), flags[:, 1].copy()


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
    stage, warnings = _open_stage(file)
    if variants:
        from .variants import select_variants

        with diagnostics(file) as diags:
            select_variants(stage, variants, file)
        warnings = warnings + diags.warnings
    layers = stage_layers(stage)  # before any time query: refuses time rates <= 0
    with gc_paused():
        scene = _scene_of(stage, file, warnings, layers)
    scene._layers = layers
    return scene


def _scene_of(stage: Any, file: str, warnings: list[str], layers: StageLayers) -> UsdScene:
    try:
        (paths, parents, prims, types, mats, resets), walk_warnings = walk_stage(stage, file)
    except PrimError as e:
        raise tf_error(e.error, file, e.prim) from None
    warnings = warnings + walk_warnings
    local = from_gf(mats)
    for i, t in enumerate(types):
        if t == "PointInstancer" and prims[i] is PROXY:  # its arrays are read now
            prims[i] = stage.GetPrimAtPath(paths[i])
    paths, parents, prims, types, local, resets, instances = add_instances(
        file, paths, parents, prims, types, local, resets
    )
    prims = PrimList(stage, paths, prims)
    up, mpu, found = _stage_metadata(stage, file)
    for path, reason in instances.failed:
        text = f"{reason} at the default time: no instance frames (USD computes none)"
        found.append(Finding("bad-point-instancer", text, path, file))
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
        dynamic=(dynamic := UsdDynamic(file, stage, paths, prims, is_xformable, instances)),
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
    scene._usd_dynamic = dynamic
    scene._hidden = None
    scene._proto_sources = {}
    scene._types = types
    scene._resets = reset
    scene._xformable, scene._is_mesh = is_xformable, is_mesh
    return scene
