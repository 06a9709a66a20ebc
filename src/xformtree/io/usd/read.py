"""OpenUSD stages as scenes: every UsdGeom.Xformable prim is a frame.

Conventions: column vectors (p' = M·p), matrices (4, 4) with the translation in
``M[:3, 3]``. USD's GfMatrix4d is the transpose (row vectors, translation in the last row):
this module transposes in exactly one place, :func:`_from_gf`.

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
- Frame ops (for ``explain`` and ``check``, read on first access): :class:`UsdOp`, one per
  ``xformOpOrder`` entry, with its full name, op type, precision and value.
- Meshes: a UsdGeom.Mesh prim's frame has ``mesh = "usd:<prim path>"``.
- ``up_axis``/``meters_per_unit`` as USD reports them (its fallbacks Y and 0.01 when not
  authored, with a finding); they never change a matrix.

Errors and warnings: USD's diagnostics are captured (a Tf diagnostic delegate), never
printed. A file that is not a stage, a layer that fails to parse (USD's FILE:LINE:COL), an
invalid op, a non-invertible ``!invert!`` op: XformtreeError naming the file and prim. What
USD only warns about and composes around (a missing sublayer, reference or payload, an
``xformOpOrder`` entry without an attribute) becomes ``Scene.findings``.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from ...scene.model import Finding, Frame, Scene
from ...transform.ops import Op, _num
from ..gcpause import gc_paused

__all__ = ["MESH_PREFIX", "UsdFrame", "UsdOp", "UsdScene", "load_usd_scene", "usd_orient_quat"]

Array = NDArray[np.float64]

#: ``Frame.mesh`` of a UsdGeom.Mesh prim: this prefix and the prim path.
MESH_PREFIX = "usd:"

RESET = "!resetXformStack!"
INVERT = "!invert!"

#: USD op type -> our op kind (ops.KINDS); the value is converted to our convention.
_KIND = {
    "translate": "translate",
    "scale": "scale",
    "rotateX": "rotate_x",
    "rotateY": "rotate_y",
    "rotateZ": "rotate_z",
    **{f"rotate{o.upper()}": f"rotate_{o}" for o in ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx")},
    "orient": "orient",
    "transform": "matrix",
}

_IDENTITY = tuple(tuple(float(i == j) for j in range(4)) for i in range(4))


def _from_gf(mats: Any) -> Array:
    """(n, 4, 4) float64 in our layout from a sequence of GfMatrix4d (USD's row-vector
    layout): the one transpose of the USD adapter."""
    from pxr import Vt

    arr = np.asarray(Vt.Matrix4dArray(list(mats)), dtype=np.float64)
    if arr.size == 0:
        return np.empty((0, 4, 4))
    return np.ascontiguousarray(arr.reshape(-1, 4, 4).transpose(0, 2, 1))


# --------------------------------------------------------------------------------------------
# ops


@dataclass(frozen=True)
class UsdOp(Op):
    """One ``xformOpOrder`` entry of a USD prim, as an :class:`~xformtree.transform.ops.Op`.

    ``authored`` is the op's value at ``time`` as USD gives it, in our convention (angles in
    degrees; ``orient`` (w, x, y, z) from GfQuat (real, i, j, k); ``transform`` as rows for
    column vectors, the transpose of USD's value), None when there is none. ``kind`` and
    ``value`` are what USD applies, as an op of ours, so ``ops_matrix(ops)`` is the prim's
    local matrix: the authored value, except that ``orient`` holds the unit quaternion USD
    reads from it (:func:`usd_orient_quat`) and an entry that contributes nothing is an
    identity ``matrix`` op.

    ``name`` is the attribute name (``xformOp:translate:pivot``), ``op_type`` USD's op type
    (``translate``, ``rotateXYZ``, ``orient``, ``transform``, … or ``resetXformStack``),
    ``precision`` half / float / double, ``type_name`` the attribute's value type
    (``half3``, ``quatf``, ``matrix4d``). ``status``: "ok"; "no-value" (no value at this
    time: at the default time an op with only time samples contributes nothing, as USD);
    "missing" (no such attribute: USD skips it, with a warning); "ignored" (before a later
    ``!resetXformStack!``: USD ignores it); "reset" (the ``!resetXformStack!`` entry
    itself). ``time`` is None for the default time.
    """

    authored: Any = None
    name: str = ""
    op_type: str = ""
    precision: str = ""
    type_name: str = ""
    time_samples: int = 0
    has_default: bool = False
    status: str = "ok"
    time: float | None = None

    @property
    def op_name(self) -> str:
        """The entry as written in ``xformOpOrder`` (``!invert!`` prefix included)."""
        if self.status == "reset":
            return RESET
        return (INVERT if self.invert else "") + self.name

    @property
    def contributes(self) -> bool:
        """False when USD leaves this entry out of the local matrix."""
        return self.status == "ok"

    def label(self) -> str:
        """``xformOp:translate:pivot (double3) = (1, 2, 3)``; ``!invert!`` ops as written in
        xformOpOrder; why an op contributes nothing when it does not."""
        if self.status == "reset":
            return f"{RESET} (the parent's transform is not inherited)"
        head = self.op_name + (f" ({self.type_name})" if self.type_name else "")
        when = "the default time" if self.time is None else f"time {_num(self.time)}"
        if self.status == "missing":
            return f"{head}: no such attribute (USD skips this entry)"
        if self.status == "ignored":
            return f"{head}: before a later {RESET} (USD ignores it)"
        if self.status == "no-value":
            return f"{head}: no value at {when} (only time samples): contributes nothing"
        text = f"{head} = {_value_text(_KIND.get(self.op_type, 'matrix'), self.authored)}"
        if self.kind == "orient" and not np.allclose(self.value, self.authored, atol=1e-12):
            text += f", applied as the unit quaternion {_value_text('orient', self.value)}"
        return text


def _usd_op(kind: str, authored: Any, invert: bool, status: str, **fields: Any) -> UsdOp:
    """A UsdOp whose (kind, value) is what USD applies for ``authored``."""
    if status != "ok" or authored is None:
        return UsdOp("matrix", _IDENTITY, invert, authored=authored, status=status, **fields)
    value = tuple(usd_orient_quat(authored).tolist()) if kind == "orient" else authored
    return UsdOp(kind, value, invert, authored=authored, status=status, **fields)


def usd_orient_quat(q: Any) -> Array:
    """The unit quaternions (w, x, y, z) USD's ``orient`` op applies for authored ``q``
    (shape (4,) or (..., 4)).

    USD (GfRotation(GfQuat)) takes the angle from the real part alone, 2·acos(clamp(w)),
    and the axis from the imaginary part, normalized; an imaginary part shorter than 1e-10
    is no rotation. For a unit quaternion that is the rotation of q; for a non-unit one it
    differs from the rotation of q/|q|.
    """
    a = np.asarray(q, dtype=np.float64)
    w = np.clip(a[..., 0], -1.0, 1.0)
    imag = a[..., 1:]
    n = np.linalg.norm(imag, axis=-1)
    ok = n > 1e-10
    out = np.zeros(a.shape)
    out[..., 0] = np.where(ok, w, 1.0)
    scale = np.sqrt(1.0 - w * w) / np.where(ok, n, 1.0)
    out[..., 1:] = np.where(ok[..., None], imag * scale[..., None], 0.0)
    return out


def _value_text(kind: str, v: Any) -> str:
    """A value of an op of our ``kind``, for people."""
    if kind == "matrix":
        rows = np.asarray(v, dtype=float).reshape(4, 4)
        return "[" + "; ".join(" ".join(_num(x) for x in r) for r in rows) + "] (column vectors)"
    if kind == "orient":
        return "(w x y z) (" + ", ".join(_num(x) for x in v) + ")"
    unit = "°" if kind.startswith("rotate_") else ""
    if np.ndim(v) == 0:
        return _num(v) + unit
    return "(" + ", ".join(_num(x) + unit for x in v) + ")"


def _op_value(kind: str, value: Any) -> Any:
    """A pxr value (Gf vector, quaternion, matrix or float) in our convention."""
    if kind == "matrix":
        return tuple(map(tuple, _from_gf([value])[0].tolist()))
    if kind == "orient":
        imag = value.GetImaginary()
        return (float(value.GetReal()), float(imag[0]), float(imag[1]), float(imag[2]))
    if kind in ("rotate_x", "rotate_y", "rotate_z"):
        return float(value)
    return tuple(float(x) for x in value)


def _read_ops(prim: Any, time: float | None) -> tuple[list[UsdOp], list[str]]:
    """The prim's ``xformOpOrder`` entries as UsdOps at ``time`` (None: default), and the
    raw entries. Per-op Python: only for explain and check, never for world matrices."""
    from pxr import Usd, UsdGeom

    if not prim.IsA(UsdGeom.Xformable):
        return [], []  # a Scope or other pass-through prim: no ops
    tc = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    xf = UsdGeom.Xformable(prim)
    order = [str(t) for t in (xf.GetXformOpOrderAttr().Get() or [])]
    last_reset = max((i for i, t in enumerate(order) if t == RESET), default=-1)
    ops: list[UsdOp] = []
    for i, token in enumerate(order):
        if token == RESET:
            ops.append(_usd_op("matrix", None, False, "reset", name=RESET, op_type=RESET[1:-1]))
            continue
        inverted = token.startswith(INVERT)
        name = token[len(INVERT) :] if inverted else token
        attr = prim.GetAttribute(name)
        parts = name.split(":")
        op_type = parts[1] if len(parts) > 1 else ""
        kind = _KIND.get(op_type, "matrix")
        if not attr:
            ops.append(
                _usd_op(kind, None, inverted, "missing", name=name, op_type=op_type, time=time)
            )
            continue
        op = UsdGeom.XformOp(attr, inverted)
        precision = str(op.GetPrecision()).rsplit("Precision", 1)[-1].lower()
        n_samples = attr.GetNumTimeSamples()
        has_default = (
            attr.GetResolveInfo(Usd.TimeCode.Default()).GetSource() == Usd.ResolveInfoSourceDefault
        )
        raw = op.Get(tc)
        status = "ignored" if i < last_reset else "ok"
        value = None if raw is None else _op_value(kind, raw)
        if status == "ok" and raw is None:
            status = "no-value"
        ops.append(
            _usd_op(
                kind,
                value,
                inverted,
                status,
                name=name,
                op_type=op_type,
                precision=precision,
                type_name=str(attr.GetTypeName()),
                time_samples=n_samples,
                has_default=has_default,
                time=time,
            )
        )
    return ops, order


# --------------------------------------------------------------------------------------------
# frames and the scene


class UsdFrame(Frame):
    """A frame read from a USD prim (``form="usd"``). ``ops`` (the prim's xformOpOrder as
    :class:`UsdOp`) are read from the stage on first access, at the default time;
    :meth:`ops_at` reads them at another time. ``prim_type`` is the prim's type name,
    ``xformable`` False for a pass-through prim (a Scope above an Xform: no ops, identity),
    ``resets_xform_stack`` whether it has ``!resetXformStack!``."""

    def __init__(
        self, scene: UsdScene, index: int, path: str, parent: int, prim_type: str, **kw: Any
    ) -> None:
        self._scene = scene
        self._index = index
        self._ops: list[Op] | None = None
        self._order: list[str] | None = None
        self.prim_type = prim_type
        self.resets_xform_stack = bool(scene._resets[index])
        self.xformable = bool(scene._xformable[index])
        super().__init__(path=path, name=path.rsplit("/", 1)[-1], parent=parent, ops=None, **kw)

    @property  # type: ignore[override]
    def ops(self) -> list[Op]:
        if self._ops is None:
            ops, self._order = self._scene._read_ops(self._index, None)
            self._ops = list(ops)
        return self._ops

    @ops.setter
    def ops(self, value: list[Op] | None) -> None:
        self._ops = None if value is None else list(value)

    @property
    def op_order(self) -> list[str]:
        """The raw ``xformOpOrder`` entries (``!invert!``, ``!resetXformStack!`` included)."""
        if self._order is None:
            _ = self.ops
        return list(self._order or [])

    def ops_at(self, time: float | None) -> list[Op]:
        """The ops with their values at ``time`` (None: the default time)."""
        if time is None:
            return self.ops
        return list(self._scene._read_ops(self._index, time)[0])


class UsdScene(Scene):
    """A Scene read from a USD stage (see the module docstring). ``stage`` is the open
    Usd.Stage; ``frames`` are :class:`UsdFrame` objects built on first access."""

    stage: Any
    _prims: list[Any]
    _types: list[str]
    _resets: NDArray[np.bool_]
    _xformable: NDArray[np.bool_]
    _is_mesh: NDArray[np.bool_]

    @property
    def frames(self) -> list[Frame]:
        if self._frames is None:
            parents = self.parents.tolist()
            is_mesh = self._is_mesh.tolist()
            frames: list[Frame] = []
            for i, path in enumerate(self._paths):
                prim = self._prims[i]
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
                        mesh=MESH_PREFIX + path if is_mesh[i] else None,
                        instance_of=instance_of,
                        form="usd",
                    )
                )
            self._frames = frames
        return self._frames

    @property
    def time_range(self) -> tuple[float, float] | None:
        """The stage's authored start/end time codes, else the first and last time sample
        of its layers; None for a stage without either (computed on first use: listing a
        big layer's time samples takes a while)."""
        if not hasattr(self, "_usd_time_range"):
            self._usd_time_range = _time_range(self.stage)
        return self._usd_time_range

    def _read_ops(self, index: int, time: float | None) -> tuple[list[UsdOp], list[str]]:
        # Warnings about these ops were reported at load time: captured and dropped here.
        with _diagnostics(self.source or "", self._paths[index]):
            return _read_ops(self._prims[index], time)


# --------------------------------------------------------------------------------------------
# diagnostics


_NAMESPACE = re.compile(r"pxrInternal_\w+?__pxrReserved__::")
_TF_ERROR = re.compile(
    r"Error in '[^']*' at line \d+ in file \S+ : '(.*?)'\s*(?=\n\s*Error in |\Z)", re.S
)
_FILE_LINE = re.compile(r"(?P<file>[^\s@'<>]+?):(?P<line>\d+):(?P<col>\d+): (?P<msg>.*)", re.S)
_CONTEXT = re.compile(r"\s*\(instantiating stage on stage @[^@]*@ <0x[0-9a-f]+>\)\s*$")
_IN_PRIM = re.compile(r"^In <(?P<prim>[^>]*)>: ")
_AT_PRIM = re.compile(r"prim at path <(?P<prim>[^>]*)>")


def _clean(text: str) -> str:
    text = _NAMESPACE.sub("", text)
    text = _CONTEXT.sub("", text)
    return " ".join(text.split())


@dataclass
class _Diagnostics:
    """USD warnings captured while a block ran (commentary strings, cleaned)."""

    warnings: list[str]


@contextlib.contextmanager
def _diagnostics(file: str, prim: str | None = None) -> Iterator[_Diagnostics]:
    """Capture USD's diagnostics (a UsdUtils.CoalescingDiagnosticDelegate: nothing is
    printed) and turn a Tf error raised inside the block into an XformtreeError naming
    ``file`` (and ``prim``), or the FILE:LINE:COL USD gives for a parse error."""
    from pxr import Tf, UsdUtils

    out = _Diagnostics([])
    delegate = UsdUtils.CoalescingDiagnosticDelegate()
    try:
        yield out
    except Tf.ErrorException as e:
        raise _tf_error(e, file, prim) from None
    finally:
        for d in delegate.TakeUncoalescedDiagnostics():
            if "WARNING" in str(d.diagnosticCodeString) or "ERROR" in str(d.diagnosticCodeString):
                out.warnings.append(_clean(str(d.commentary)))
        del delegate


def _tf_error(e: BaseException, file: str, prim: str | None) -> XformtreeError:
    """An XformtreeError from a Tf.ErrorException's text (one "Error in …" line per error)."""
    msgs = [_clean(m.group(1)) for m in _TF_ERROR.finditer(str(e))]
    if not msgs:
        msgs = [_clean(str(e)) or type(e).__name__]
    detail = [m for m in msgs if not m.startswith("Failed to open layer")] or msgs
    for m in detail:
        loc = _FILE_LINE.match(m)
        if loc:
            return XformtreeError(
                loc.group("msg").strip(),
                file=loc.group("file"),
                line=int(loc.group("line")),
                col=int(loc.group("col")),
            )
    message = "; ".join(detail)
    if prim is None and all(m.startswith("Failed to open layer") for m in msgs):
        message = "not a USD stage (USD: " + message + ")"
    elif prim is None and any("is not a valid" in m or "bootstrap" in m for m in detail):
        message = "not a USD stage (USD: " + message + ")"
    return XformtreeError(message, file=file, prim=prim)


def _finding_of(text: str, file: str) -> Finding:
    """A captured USD warning as a Finding (code by what it says; all of them are errors
    for ``check``)."""
    frame = None
    m = _IN_PRIM.match(text) or _AT_PRIM.search(text)
    if m:
        frame = m.group("prim")
    body = _IN_PRIM.sub("", text)
    if "sublayer" in text:
        code = "missing-sublayer"
    elif "for reference" in text:
        code = "missing-reference"
    elif "for payload" in text:
        code = "missing-payload"
    elif "xformOp" in text and "Unable to get attribute" in text:
        code = "missing-op-attribute"
    else:
        code = "usd-warning"
    return Finding(code, "USD: " + body, frame=frame, file=file)


def _layer_failure(text: str) -> XformtreeError | None:
    """A sublayer or referenced layer that exists but fails to parse: USD skips it with a
    warning; for us it is an error at USD's FILE:LINE:COL."""
    head, sep, reason = text.partition(" -- ")
    if not sep:
        return None
    reason = reason.rstrip(" .;").removesuffix("; skipping").rstrip(" .;")
    loc = _FILE_LINE.match(reason)
    what = head.split(" for ", 1)[0] if " for " in head else head
    if loc:
        return XformtreeError(
            f"{loc.group('msg').strip()} (a layer of this stage; USD: {_IN_PRIM.sub('', what)})",
            file=loc.group("file"),
            line=int(loc.group("line")),
            col=int(loc.group("col")),
        )
    return XformtreeError(f"USD: {_IN_PRIM.sub('', head)}: {reason}")


# --------------------------------------------------------------------------------------------
# reading


def _open_stage(file: str) -> tuple[Any, list[str]]:
    from pxr import Usd

    with open(file, "rb"):  # a missing or unreadable file is an OSError, as for YAML
        pass
    with _diagnostics(file) as diags:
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
    One Python step per prim and a few pxr calls each (its name, type name, local matrix
    and reset flag); no per-op work.

    ``UsdGeom.Xformable.GetLocalTransformation`` rather than XformCache's: the same
    matrix, but it warns about an xformOpOrder entry without an attribute (XformCache skips
    it silently), and that warning is passed on."""
    from pxr import Gf, Tf, Usd, UsdGeom

    xformable_of = UsdGeom.Xformable
    identity = Gf.Matrix4d(1.0)
    it = iter(Usd.PrimRange.PreAndPostVisit(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))
    post = it.IsPostVisit
    next(it)  # the pseudo-root
    xformable: dict[str, bool] = {}
    # One entry per prim from the pseudo-root down to the current one: its path, its frame
    # index (-2 while it is a non-xformable prim without an xformable descendant so far),
    # the prim and its type name. The pending (-2) entries are always a suffix.
    stack_path = [""]
    stack_frame = [-1]
    stack_prim: list[Any] = [None]
    stack_type = [""]
    first_pending = 0  # index of the first pending entry, 0 for none
    paths: list[str] = []
    parents: list[int] = []
    prims: list[Any] = []
    types: list[str] = []
    mats: list[Any] = []
    resets: list[bool] = []
    path = ""
    try:
        for prim in it:
            if post():
                stack_path.pop()
                stack_frame.pop()
                stack_prim.pop()
                stack_type.pop()
                if first_pending >= len(stack_path):
                    first_pending = 0
                continue
            path = stack_path[-1] + "/" + prim.GetName()
            type_name = prim.GetTypeName()
            stack_path.append(path)
            stack_prim.append(prim)
            stack_type.append(type_name)
            is_xf = xformable.get(type_name)
            if is_xf is None:  # one IsA per type name (fallback types are stage-wide)
                is_xf = xformable[type_name] = bool(prim.IsA(UsdGeom.Xformable))
            if not is_xf:
                stack_frame.append(-2)
                if not first_pending:
                    first_pending = len(stack_frame) - 1
                continue
            if first_pending:  # its non-xformable ancestors become identity frames
                for j in range(first_pending, len(stack_frame)):
                    stack_frame[j] = len(paths)
                    parents.append(stack_frame[j - 1])
                    paths.append(stack_path[j])
                    prims.append(stack_prim[j])
                    types.append(stack_type[j])
                    mats.append(identity)
                    resets.append(False)
                first_pending = 0
            stack_frame.append(len(paths))
            parents.append(stack_frame[-2])
            paths.append(path)
            prims.append(prim)
            types.append(type_name)
            xf = xformable_of(prim)
            mats.append(xf.GetLocalTransformation())
            resets.append(xf.GetResetXformStack())
    except Tf.ErrorException as e:  # an invalid op: name the prim
        raise _PrimError(path, e) from None
    return paths, parents, prims, types, mats, resets


class _PrimError(Exception):
    def __init__(self, prim: str, error: BaseException) -> None:
        super().__init__(prim)
        self.prim = prim
        self.error = error


def _type_masks(
    types: Sequence[str], prims: Sequence[Any]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(xformable, mesh) flags of the frames, one IsA per type name."""
    from pxr import UsdGeom

    flags: dict[str, tuple[bool, bool]] = {}
    for t, p in zip(types, prims, strict=True):
        if t not in flags:
            flags[t] = (bool(p.IsA(UsdGeom.Xformable)), bool(p.IsA(UsdGeom.Mesh)))
    n = len(types)
    xf = np.fromiter((flags[t][0] for t in types), dtype=bool, count=n)
    mesh = np.fromiter((flags[t][1] for t in types), dtype=bool, count=n)
    return xf, mesh


def _bad_local_error(scene_file: str, path: str, prim: Any, local: Array) -> XformtreeError:
    """The error for a non-finite or non-affine local: the inverted op that is singular
    when there is one."""
    from ...transform import affine

    ops, _ = _read_ops(prim, None)
    for op in ops:
        if not op.contributes:
            continue
        text = _value_text(_KIND.get(op.op_type, "matrix"), op.authored)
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
    if np.isfinite(local).all():
        row = " ".join(_num(x) for x in local[3])
        return XformtreeError(
            f"local matrix is not affine (a transform op with a projective part: last row "
            f"{row}, expected 0 0 0 1)",
            file=scene_file,
            prim=path,
        )
    return XformtreeError("local matrix is not finite", file=scene_file, prim=path)


def _check_locals(file: str, paths: list[str], prims: list[Any], local: Array, when: str) -> None:
    if len(local) == 0:
        return
    last = local[:, 3, :]
    bad = ~np.isfinite(local).all(axis=(1, 2)) | (last != (0.0, 0.0, 0.0, 1.0)).any(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        err = _bad_local_error(file, paths[i], prims[i], local[i])
        if when:
            err = XformtreeError(err.message + when, file=err.file, prim=err.prim)
        raise err


class _Dynamic:
    """The dynamic-local provider of a USD scene: the frames whose ops have time samples
    (found on the first numeric time; none when no layer of the stage has a time sample),
    re-evaluated with one XformCache per time."""

    def __init__(
        self,
        scene_file: str,
        stage: Any,
        paths: list[str],
        prims: list[Any],
        xformable: NDArray[np.bool_],
    ) -> None:
        self.file = scene_file
        self.stage = stage
        self.paths = paths
        self.xformable = xformable
        self.prims = prims
        self.index: NDArray[np.int64] | None = None

    def _find(self) -> NDArray[np.int64]:
        from pxr import UsdGeom

        if not any(layer.ListAllTimeSamples() for layer in self.stage.GetUsedLayers()):
            return np.zeros(0, dtype=np.int64)
        samples = UsdGeom.Xformable.GetTimeSamples
        xf = UsdGeom.Xformable
        varying = [i for i in np.flatnonzero(self.xformable).tolist() if samples(xf(self.prims[i]))]
        return np.asarray(varying, dtype=np.int64)

    def __call__(self, time: float) -> tuple[NDArray[np.int64], Array]:
        from pxr import Usd, UsdGeom

        with _diagnostics(self.file):
            if self.index is None:
                self.index = self._find()
            idx = self.index
            if len(idx) == 0:
                return idx, np.empty((0, 4, 4))
            cache = UsdGeom.XformCache(Usd.TimeCode(time))
            local_of = cache.GetLocalTransformation
            prims = [self.prims[i] for i in idx.tolist()]
            mats = []
            for i, prim in zip(idx.tolist(), prims, strict=True):
                try:
                    mats.append(local_of(prim)[0])
                except Exception as e:
                    from pxr import Tf

                    if isinstance(e, Tf.ErrorException):
                        err = _tf_error(e, self.file, self.paths[i])
                        raise XformtreeError(
                            f"{err.message} (at time {_num(time)})", file=self.file, prim=err.prim
                        ) from None
                    raise
        local = _from_gf(mats)
        paths = [self.paths[i] for i in idx.tolist()]
        _check_locals(self.file, paths, prims, local, f" (at time {_num(time)})")
        return idx, local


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


def load_usd_scene(path: str | os.PathLike[str]) -> UsdScene:
    """Read a USD stage (.usd .usda .usdc .usdz) as a :class:`UsdScene` (see the module
    docstring). Raises XformtreeError ("FILE: /prim: …", or FILE:LINE:COL for a parse
    error) for what USD cannot compose; what USD only warns about is in ``findings``."""
    file = os.fspath(path)
    stage, warnings = _open_stage(file)
    for text in warnings:
        err = _layer_failure(text)
        if err is not None:
            raise err if err.file else XformtreeError(err.message, file=file)
    with gc_paused():
        return _scene_of(stage, file, warnings)


def _scene_of(stage: Any, file: str, warnings: list[str]) -> UsdScene:
    try:
        with _diagnostics(file) as diags:
            paths, parents, prims, types, mats, resets = _traverse(stage)
    except _PrimError as e:
        raise _tf_error(e.error, file, e.prim) from None
    warnings = warnings + diags.warnings
    local = _from_gf(mats)
    _check_locals(file, paths, prims, local, "")
    up, mpu, found = _stage_metadata(stage, file)
    seen: set[str] = set()
    findings: list[Finding] = []
    for text in warnings:
        if text not in seen:
            seen.add(text)
            findings.append(_finding_of(text, file))
    findings += found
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
        dynamic=_Dynamic(file, stage, paths, prims, is_xformable),
    )
    scene.stage = stage
    scene._prims = prims
    scene._types = types
    scene._resets = reset
    scene._xformable, scene._is_mesh = is_xformable, is_mesh
    return scene
