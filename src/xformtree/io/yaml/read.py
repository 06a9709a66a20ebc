"""The YAML scene reader: a parsed :class:`~xformtree.io.yaml.parser.YamlDoc` -> :class:`Scene`.

The format is SPEC.md's "YAML scenes". Conventions: column vectors; a TRS frame's local
matrix is M = T(translate)·T(pivot)·R·S·T(-pivot) (USD's XformCommonAPI order), an ``ops``
frame's is M = ops[0]·ops[1]·…·ops[n-1] (USD's xformOpOrder); every angle in the file is
in degrees; quaternions are w x y z. ``rotate: [x, y, z]`` is always the angles about X, Y
and Z, ``rotate_order`` (default ``xyz``, as USD's rotateXYZ) says which is applied first.

Errors are :class:`XformtreeError` located ``FILE:LINE:COL`` at the offending value (a
list's element; a duplicate at its second occurrence; a cycle at one member, all members
listed). Missing mesh files and non-unit quaternions or axes as authored (normalized here)
are :attr:`Scene.findings`, not errors.

Speed: one pass over the parsed data collects the TRS numbers of every frame and key into
lists; the numbers are then checked and turned into quaternions and matrices with array
operations (one :func:`~xformtree.transform.ops.trs_matrices` call, rotations grouped by form).
Source locations (``Frame.source``, ``Op.source``) are computed on first use: on yamlio's
fast path a location costs a second parse of the text, which a load that reports nothing
never pays. Everything is iterative (explicit stacks): no recursion limit on nesting depth
or chain length. Frame paths are not built at load time: the Scene keeps the names and
joins a path up the parent chain when asked (a chain d levels deep would hold O(d²)
characters of paths: ~3·10^10 for 100,000 levels).
"""

from __future__ import annotations

import difflib
import math
import os
import re
from collections.abc import Iterator, Sequence
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import XformtreeError
from ...rotation.axis_angle import quat_from_axis_angle
from ...rotation.euler import parse_seq, quat_from_euler
from ...scene.model import Finding, Frame, Scene, _LazyFrame
from ...transform.affine import singular
from ...transform.keyframes import INTERPOLATIONS, Track
from ...transform.ops import (
    KINDS,
    ROTATE_ORDERS,
    SHEAR_KEYS,
    Op,
    euler_quat_about_xyz,
    ops_matrices,
    trs_matrices,
)
from ..gcpause import gc_paused
from .parser import YamlDoc, load_yaml_file

__all__ = ["MAX_FRAMES", "NAME_PATTERN", "UNIT_TOL", "load_yaml_scene", "scene_from_yaml"]

#: Frame names (and prototype names): an identifier, unique among siblings.
NAME_PATTERN = "[A-Za-z_][A-Za-z0-9_]*"
#: An authored quaternion or axis whose length differs from 1 by more than this is a finding.
UNIT_TOL = 1e-6
#: Scenes that expand (prototypes instanced in prototypes) to more frames are refused.
MAX_FRAMES = 1_000_000

_NAME_RE = re.compile(NAME_PATTERN)
_NO = object()  # "key absent" (None is an authored null)

_ROOT_KEYS = ("xformtree", "up_axis", "meters_per_unit", "interpolation", "prototypes", "frames")
_PROTO_KEYS = ("mesh", "children")
_ROT_KEYS = ("rotate", "orient", "axis_angle", "euler")
_TRS_KEYS = (
    "translate",
    "rotate",
    "rotate_order",
    "orient",
    "axis_angle",
    "euler",
    "scale",
    "pivot",
)
_STATIC_TRS = tuple(k for k in _TRS_KEYS if k != "rotate_order")
_FRAME_KEYS = (
    "name",
    "instance",
    "mesh",
    "children",
    *_TRS_KEYS,
    "ops",
    "keyframes",
    "interpolation",
)
_TOP_KEYS = ("name", "parent", *_FRAME_KEYS[1:])
_KEY_KEYS = ("time", "translate", "rotate", "orient", "axis_angle", "euler", "scale", "pivot")
_FRAME_SET = frozenset(_FRAME_KEYS)
_TOP_SET = frozenset(_TOP_KEYS)
_KEY_SET = frozenset(_KEY_KEYS)
_OP_KINDS = KINDS
_OP_VEC3 = frozenset({"translate", *(f"rotate_{o}" for o in ROTATE_ORDERS)})
_SHEAR_KEYS = SHEAR_KEYS
_CHANNELS = ((1, "translate"), (2, "rotation"), (4, "scale"), (8, "pivot"))
_HINT = {3: "[x, y, z]", 4: "[w, x, y, z]"}


# --------------------------------------------------------------------------------------------
# small helpers


def _isnum(x: Any) -> bool:
    t = type(x)
    return t is float or t is int


_NUMBER_TYPES = frozenset({int, float})  # bool is not int here: type() is exact


def _vec_ok(v: Any, n: int) -> bool:
    """A list of ``n`` numbers (booleans and strings are not numbers); finiteness is later."""
    if type(v) is not list or len(v) != n:
        return False
    for x in v:
        if type(x) not in _NUMBER_TYPES:
            return False
    return True


def _describe(v: Any) -> str:
    """What was found, for messages."""
    if v is None:
        return "null"
    if v is True or v is False:
        return "true" if v else "false"
    if isinstance(v, str):
        s = v if len(v) <= 40 else v[:37] + "..."
        return f"the string {s!r}"
    if isinstance(v, float):
        if math.isnan(v):
            return ".nan"
        if math.isinf(v):
            return ".inf" if v > 0 else "-.inf"
        return repr(v)
    if isinstance(v, int):
        return str(v) if abs(v) < 10**30 else "an integer too large for a float"
    if isinstance(v, list):
        return f"a list of {len(v)} item{'' if len(v) == 1 else 's'}" if v else "an empty list"
    if isinstance(v, dict):
        return "a mapping" if v else "an empty mapping"
    return type(v).__name__


def _show(s: str) -> str:
    """A user's string inside a message: as written if plain, else repr() (a newline or a
    backquote must not break the one-line message)."""
    return s if s.isprintable() and "`" not in s else repr(s)


def _label(rel: tuple[Any, ...]) -> str:
    """``("keyframes", 2, "translate", 1)`` -> ``keyframes[2].translate[1]``."""
    out = ""
    for p in rel:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _fmt(x: float) -> str:
    return f"{x:.10g}"


def _unknown_key_message(key: Any, allowed: tuple[str, ...], where: str) -> str:
    hint = ""
    if isinstance(key, str):
        close = difflib.get_close_matches(key, allowed, n=1)
        if close:
            hint = f" (did you mean `{close[0]}`?)"
    shown = _show(key) if isinstance(key, str) else _describe(key)
    return f"unknown key `{shown}` in {where}{hint}: expected one of {', '.join(allowed)}"


def _first_true(mask: np.ndarray) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(mask)[0])


def _trs_ops(t: Any, rot: Op | None, s: Any, p: Any) -> list[Op]:
    """``ops.trs_ops`` for values that are tuples of floats already (the same
    layout, ``[translate t, about p: [R, S]]``, without its per-call numpy conversions)."""
    ops = [] if t is None else [Op("translate", t)]
    inner = [] if rot is None else [rot]
    if s is not None:
        inner.append(Op("scale", s))
    if p is not None:
        ops.append(Op("about", p, ops=tuple(inner)))
    else:
        ops += inner
    return ops


def _leaf_ops(ops: list[Op]) -> list[Op]:
    """The same product without `about` ops, for batched evaluation (ops_matrices
    evaluates leaf ops of one kind across frames in one call, `about` ops one by one).

    ``about p: X`` is ``T(p)·X·T(-p)``; inverted, ``T(p)·X⁻¹·T(-p)``, where the inverse of
    a product is the product of the inverses in reverse order. Iterative.
    """
    if not any(op.kind == "about" for op in ops):
        return ops
    out: list[Op] = []
    stack: list[tuple[Op, bool]] = [(op, False) for op in reversed(ops)]
    while stack:
        op, inverted = stack.pop()
        if op.kind != "about":
            out.append(Op(op.kind, op.value, invert=not op.invert) if inverted else op)
            continue
        flip = inverted != op.invert
        p = op.value
        stack.append((Op("translate", (-p[0], -p[1], -p[2])), False))
        inner = op.ops if flip else op.ops[::-1]
        stack.extend((o, flip) for o in inner)
        stack.append((Op("translate", p), False))
    return out


class _Def:
    """One frame entry as written (in `frames` or in a prototype's children)."""

    __slots__ = (
        "name",
        "up",
        "base",
        "idx",
        "proto",
        "top",
        "ref",
        "fp",
        "instance",
        "mesh",
        "kids",
        "flat",
        "form",
        "sample",
        "mask",
        "ops",
        "track",
    )

    def __init__(self, up: int, base: tuple[Any, ...], idx: int, proto: str | None, top: bool):
        self.name = ""
        self.up = up  # the def it is nested in, -1 at the top of its list
        self.base = base  # YAML path of the list holding it (when up == -1)
        self.idx = idx  # its index in that list
        self.proto = proto  # the prototype it belongs to, None for `frames`
        self.top = top  # a top-level entry of `frames`
        self.ref: str | None = None  # `parent:` as written
        self.fp = -1  # the def `parent:` names (by name), once resolved
        self.instance: str | None = None
        self.mesh: str | None = None  # as written
        self.kids: list[int] = []  # nested children, in file order
        self.flat: list[int] | None = None  # top-level entries naming it as `parent:`
        self.form = "trs"
        self.sample = -1  # its TRS sample (static frames) or first key's sample
        self.mask = 0  # TRS channels authored: 1 translate, 2 rotation, 4 scale, 8 pivot
        self.ops: list[Op] | None = None  # `ops` form only
        self.track: tuple[int, list[float], int] | None = None  # (n keys, times, channels)


class _Locator:
    """What a frame's or op's source location needs once the load is over: the document
    and, per def, where it sits (its nested parent, the list holding it, its index)."""

    __slots__ = ("doc", "up", "base", "idx")

    def __init__(self, doc: YamlDoc):
        self.doc = doc
        self.up: list[int] = []
        self.base: list[tuple[Any, ...]] = []
        self.idx: list[int] = []

    def freeze(self, defs: list[_Def]) -> None:
        self.up = [r.up for r in defs]
        self.base = [r.base for r in defs]
        self.idx = [r.idx for r in defs]

    def resolve(self, d: int, rel: tuple[Any, ...]) -> tuple[str, int, int]:
        parts: list[Any] = []
        while d >= 0:
            parts.append(self.idx[d])
            up = self.up[d]
            if up < 0:
                parts.reverse()
                rel = self.base[d] + tuple(parts) + rel
                break
            parts.append("children")
            d = up
        line, col = self.doc.loc(rel)
        return (self.doc.name, line, col)


class _Where:
    """A (file, line, col) source location computed on first use.

    yamlio computes locations lazily (on its fast path the first ``loc()`` parses the text
    a second time), so a load that reports nothing never pays for them. Indexing,
    unpacking (``file, line, col = where``), ``len``, equality and ``repr`` behave as the
    tuple's.
    """

    __slots__ = ("_locator", "_d", "_rel", "_value")

    def __init__(self, locator: _Locator, d: int, rel: tuple[Any, ...]):
        self._locator = locator
        self._d = d
        self._rel = rel
        self._value: tuple[str, int, int] | None = None

    def get(self) -> tuple[str, int, int]:
        """The location as a plain tuple."""
        v = self._value
        if v is None:
            v = self._value = self._locator.resolve(self._d, self._rel)
        return v

    def __getitem__(self, i: Any) -> Any:
        return self.get()[i]

    def __iter__(self) -> Iterator[Any]:
        return iter(self.get())

    def __len__(self) -> int:
        return 3

    def __bool__(self) -> bool:
        return True

    def __eq__(self, other: object) -> bool:
        if isinstance(other, _Where):
            other = other.get()
        return self.get() == other

    def __hash__(self) -> int:
        return hash(self.get())

    def __repr__(self) -> str:
        return repr(self.get())


Sequence.register(_Where)


class _Col:
    """Numbers of one TRS field collected over samples (static frames and keys)."""

    __slots__ = ("samples", "rels", "vals")

    def __init__(self) -> None:
        self.samples: list[int] = []
        self.rels: list[tuple[Any, ...]] = []
        self.vals: list[Any] = []


class _Proto:
    __slots__ = ("name", "order", "mesh", "kids", "first_use")

    def __init__(self, name: str, order: int):
        self.name = name
        self.order = order
        self.mesh: str | None = None
        self.kids: list[int] = []
        self.first_use = -1


# --------------------------------------------------------------------------------------------
# the reader


class _Reader:
    def __init__(self, doc: YamlDoc, base_dir: Path):
        self.doc = doc
        self.file = doc.name
        self.locator = _Locator(doc)
        self.base_dir = base_dir
        self.defs: list[_Def] = []
        self.protos: dict[str, _Proto] = {}
        self.sample_def: list[int] = []  # the def of each TRS sample
        self.rot_ref: list[Any] = []  # per sample: (group key, index) of its rotation
        self.T = _Col()
        self.S = _Col()
        self.P = _Col()
        self.rgroups: dict[Any, _Col] = {}  # ("r", order) rotate lists, ("e", seq) euler
        self.orient = _Col()
        self.axis = _Col()
        self.angles: list[float] = []  # aligned with self.axis
        self.seqs: set[str] = set()
        self.pending: list[tuple[int, tuple[Any, ...], str, str]] = []  # findings to place
        self.top_defs: list[int] = []  # top-level entries of `frames`, in file order
        self.proto_size: dict[str, int] = {}
        self.mesh_paths: dict[str, str] = {}
        self.interpolation = "slerp"  # the document's default for keyed frames

    # ---- locations and errors ------------------------------------------------------------

    def _yp(self, d: int) -> tuple[Any, ...]:
        """The YAML path of def ``d`` (rebuilt on demand: deep nesting stores no long paths)."""
        parts: list[Any] = []
        defs = self.defs
        while True:
            rec = defs[d]
            parts.append(rec.idx)
            if rec.up < 0:
                parts.reverse()
                return rec.base + tuple(parts)
            parts.append("children")
            d = rec.up

    def _at(self, path: tuple[Any, ...], message: str, *, key: bool = False) -> XformtreeError:
        return self.doc.error(path, message, key=key)

    def _err(self, d: int, rel: tuple[Any, ...], message: str, *, key: bool = False):
        return self.doc.error(self._yp(d) + rel, message, key=key)

    def _src(self, path: tuple[Any, ...]) -> _Where:
        return _Where(self.locator, -1, path)

    # ---- scalar and vector values, checked now ---------------------------------------------

    def _num(self, v: Any, path: tuple[Any, ...], label: str) -> float:
        if not _isnum(v):
            raise self._at(path, f"{label}: found {_describe(v)}, expected a number")
        try:
            f = float(v)
        except OverflowError:
            raise self._at(
                path, f"{label}: found an integer too large for a float, expected a finite number"
            ) from None
        if not math.isfinite(f):
            raise self._at(path, f"{label}: found {_describe(v)}, expected a finite number")
        return f

    def _vec_fail(self, v: Any, n: int, path: tuple[Any, ...], label: str) -> XformtreeError:
        """The error for ``v`` that is not a list of ``n`` finite numbers."""
        want = f"a list of {n} numbers {_HINT.get(n, '')}".rstrip()
        if type(v) is not list:
            return self._at(path, f"{label}: found {_describe(v)}, expected {want}")
        if len(v) != n:
            return self._at(path, f"{label}: found {_describe(v)}, expected {want}")
        for j, x in enumerate(v):
            self._num(x, path + (j,), f"{label}[{j}]")
        raise AssertionError("unreachable: the vector was valid")  # pragma: no cover

    def _vec(self, v: Any, n: int, path: tuple[Any, ...], label: str) -> tuple[float, ...]:
        """``v`` as a tuple of ``n`` finite floats, or the located error."""
        if _vec_ok(v, n):
            try:
                out = tuple([float(x) for x in v])
            except OverflowError:
                out = None
            if out is not None and all(x - x == 0 for x in out):  # no inf, no nan
                return out
        raise self._vec_fail(v, n, path, label)

    def _mapping(
        self, v: Any, path: tuple[Any, ...], label: str, keys: tuple[str, ...], want: str
    ) -> dict:
        """``v`` as a mapping with exactly ``keys`` (unknown or missing keys are errors)."""
        if type(v) is not dict:
            raise self._at(path, f"{label}: found {_describe(v)}, expected {want}")
        for k in v:
            if k not in keys:
                raise self._at(path + (k,), _unknown_key_message(k, keys, label), key=True)
        for k in keys:
            if k not in v:
                raise self._at(path, f"{label}: missing key `{k}`, expected {want}")
        return v

    def _seq(self, v: Any, path: tuple[Any, ...], label: str) -> str:
        if type(v) is not str:
            raise self._at(
                path,
                f"{label}: found {_describe(v)}, expected an Euler sequence "
                "such as xyz, XYZ, sxyz or rzxz",
            )
        if v not in self.seqs:
            try:
                parse_seq(v)
            except XformtreeError as e:
                raise self._at(path, f"{label}: {e.message}") from None
            self.seqs.add(v)
        return v

    def _unit(self, v: tuple[float, ...], path: tuple[Any, ...], label: str, what: str, d: int):
        """``v`` normalized; zero is an error, a non-unit length a finding."""
        m = max(abs(x) for x in v)
        if m == 0:
            raise self._at(path, f"{label}: found a zero {what}, expected a non-zero {what}")
        s = [x / m for x in v]
        n = math.sqrt(sum(x * x for x in s))
        length = m * n
        if abs(length - 1.0) > UNIT_TOL:
            code = "non-unit-quaternion" if what == "quaternion" else "non-unit-axis"
            self.pending.append(
                (
                    d,
                    path,
                    code,
                    f"{label}: authored {what} has length {_fmt(length)}, not 1: normalized",
                )
            )
        return tuple(x / n for x in s)

    # ---- the document ----------------------------------------------------------------------

    def read(self) -> Scene:
        """The whole load: structure, then numbers -> matrices, then the Frame objects."""
        def_of, parents = self.structure()
        def_local, tracks, def_ops = self._evaluate()
        frames_out = self._frames(def_of, parents, def_ops, tracks)
        if def_of:
            static_local = def_local[np.asarray(def_of, dtype=np.int64)]
        else:
            static_local = np.empty((0, 4, 4))
        scene = Scene(
            frames_out,
            static_local,
            up_axis=self.up_axis,
            meters_per_unit=self.meters_per_unit,
            source=self.file,
        )
        scene.findings = self._findings(scene, def_of)  # paths of the frames concerned only
        self.locator.freeze(self.defs)
        return scene

    def structure(self) -> tuple[list[int], list[int]]:
        """Validate the document and resolve the tree (no matrices, no paths yet): the def
        of each output frame in depth-first order, and the index of its parent."""
        data = self.doc.data
        if type(data) is not dict:
            raise self._at(
                (),
                f"the document: found {_describe(data)}, expected a mapping "
                f"with keys {', '.join(_ROOT_KEYS)}",
            )
        for k in data:
            if k not in _ROOT_KEYS:
                raise self._at((k,), _unknown_key_message(k, _ROOT_KEYS, "the document"), key=True)
        version = data.get("xformtree", 1)
        if type(version) is not int or version != 1:
            raise self._at(
                ("xformtree",), f"xformtree: found schema version {_describe(version)}, expected 1"
            )
        up_axis = data.get("up_axis", "Y")
        if up_axis not in ("Y", "Z") or type(up_axis) is not str:
            raise self._at(("up_axis",), f"up_axis: found {_describe(up_axis)}, expected Y or Z")
        mpu = data.get("meters_per_unit", 1.0)
        mpu_f = self._num(mpu, ("meters_per_unit",), "meters_per_unit")
        if not mpu_f > 0:
            raise self._at(
                ("meters_per_unit",),
                f"meters_per_unit: found {_describe(mpu)}, expected a number > 0",
            )
        if "frames" not in data:
            raise self._at(
                (),
                "the document has no `frames`: expected a list of frames "
                "(`frames: []` for an empty scene)",
            )
        frames = data["frames"]
        if type(frames) is not list:
            raise self._at(
                ("frames",), f"frames: found {_describe(frames)}, expected a list of frames"
            )

        self.interpolation = self._interpolation(data, None)
        self._read_prototypes(data.get("prototypes", _NO))
        n_authored = self._read_entries(frames, ("frames",), None, top=True)
        for p in self.protos.values():
            base = ("prototypes", p.name, "children")
            first = len(self.defs)
            self._read_entries(
                data["prototypes"][p.name].get("children", []), base, p.name, top=False
            )
            p.kids = [d for d in range(first, len(self.defs)) if self.defs[d].up < 0]
        self._check_prototype_graph(n_authored)
        roots = self._resolve_parents(n_authored)
        self.up_axis = up_axis
        self.meters_per_unit = mpu_f
        return self._order(roots)

    def _read_prototypes(self, protos: Any) -> None:
        if protos is _NO:
            return
        if type(protos) is not dict:
            raise self._at(
                ("prototypes",),
                f"prototypes: found {_describe(protos)}, expected "
                "a mapping of prototype names to {mesh, children}",
            )
        for order, (name, body) in enumerate(protos.items()):
            path = ("prototypes", name)
            if type(name) is not str or _NAME_RE.fullmatch(name) is None:
                raise self._at(
                    path,
                    f"prototype name: found {_describe(name)}, expected a "
                    f"name matching {NAME_PATTERN}",
                    key=True,
                )
            if type(body) is not dict:
                raise self._at(
                    path,
                    f"prototype `{name}`: found {_describe(body)}, expected "
                    "a mapping with mesh and/or children",
                )
            for k in body:
                if k not in _PROTO_KEYS:
                    msg = _unknown_key_message(k, _PROTO_KEYS, f"prototype `{name}`")
                    if k in _TOP_SET:
                        msg += " (a prototype has no name or transform of its own)"
                    raise self._at(path + (k,), msg, key=True)
            p = _Proto(name, order)
            if "mesh" in body:
                p.mesh = self._mesh_value(body["mesh"], path + ("mesh",))
            kids = body.get("children", [])
            if type(kids) is not list:
                raise self._at(
                    path + ("children",),
                    f"children: found {_describe(kids)}, expected a list of frames",
                )
            self._check_sibling_names(kids, path + ("children",), f"prototype `{name}`")
            self.protos[name] = p

    def _mesh_value(self, v: Any, path: tuple[Any, ...]) -> str:
        if type(v) is not str or not v:
            raise self._at(
                path,
                f"mesh: found {_describe(v)}, expected a file path (relative to this YAML file)",
            )
        return v

    def _check_sibling_names(self, kids: list, path: Any, owner: str) -> None:
        """Duplicate names in one `children` list (at the second occurrence); ``path`` is
        the list's YAML path, or the def whose `children` it is."""
        if len(kids) < 2:
            return
        seen: dict[str, int] = {}
        for j, c in enumerate(kids):
            n = c.get("name") if type(c) is dict else None
            if type(n) is not str:
                continue
            if n in seen:
                if type(path) is int:
                    path = self._yp(path) + ("children",)
                line, col = self.doc.loc(path + (seen[n], "name"))
                raise self._at(
                    path + (j, "name"),
                    f"duplicate name `{n}` among the children "
                    f"of {owner} (first at {line}:{col}): expected names unique "
                    "among siblings",
                )
            seen[n] = j

    # ---- frame entries ---------------------------------------------------------------------

    def _read_entries(
        self, entries: list, base: tuple[Any, ...], proto: str | None, *, top: bool
    ) -> int:
        """Parse a list of frame entries and all their nested children (depth-first,
        preorder, with an explicit stack); returns the number of defs made so far."""
        defs = self.defs
        parse = self._parse_frame
        work: list[tuple[Any, int, int, bool]] = [
            (entries[i], i, -1, top) for i in range(len(entries) - 1, -1, -1)
        ]
        while work:
            e, i, up, is_top = work.pop()
            d = len(defs)
            rec = _Def(up, base, i, proto, is_top)
            defs.append(rec)
            if up >= 0:
                defs[up].kids.append(d)
            elif is_top:
                self.top_defs.append(d)
            kids = parse(e, d, rec)
            if kids:
                if len(kids) > 1:
                    self._check_sibling_names(kids, d, f"`{rec.name}`")
                for j in range(len(kids) - 1, -1, -1):
                    work.append((kids[j], j, d, False))
        return len(defs)

    def _parse_frame(self, e: Any, d: int, rec: _Def) -> list | None:
        """Validate one entry; collect its transform. Returns its `children` list."""
        if type(e) is not dict:
            raise self._err(
                d, (), f"frame entry: found {_describe(e)}, expected a mapping with a `name`"
            )
        keys = e.keys()
        if not keys <= (_TOP_SET if rec.top else _FRAME_SET):
            self._bad_keys(e, d, rec)
        name = e.get("name", _NO)
        if type(name) is not str or _NAME_RE.fullmatch(name) is None:
            if name is _NO:
                raise self._err(
                    d, (), f"frame entry has no `name`: expected a name matching {NAME_PATTERN}"
                )
            raise self._err(
                d,
                ("name",),
                f"name: found {_describe(name)}, expected a name matching {NAME_PATTERN}",
            )
        rec.name = name
        kids = e.get("children")
        if kids is not None and type(kids) is not list or kids is None and "children" in e:
            raise self._err(
                d, ("children",), f"children: found {_describe(kids)}, expected a list of frames"
            )
        if "parent" in e:
            v = e["parent"]
            if type(v) is not str or not v:
                raise self._err(
                    d, ("parent",), f"parent: found {_describe(v)}, expected a frame name or /path"
                )
            rec.ref = v
        if "instance" in e:
            v = e["instance"]
            p = self.protos.get(v) if type(v) is str else None
            if p is None:
                raise self._err(d, ("instance",), self._unknown_proto(v))
            rec.instance = v
            if "mesh" in e and p.mesh is not None:
                raise self._err(
                    d,
                    ("mesh",),
                    f"mesh: frame `{name}` instances prototype "
                    f"`{v}`, which has a mesh: expected one mesh (the "
                    "prototype's)",
                    key=True,
                )
        if "mesh" in e:
            v = e["mesh"]
            if type(v) is not str or not v:
                self._mesh_value(v, self._yp(d) + ("mesh",))  # the located error
            rec.mesh = v
        if "interpolation" in e and "keyframes" not in e:
            msg = "interpolation on a frame without keyframes: expected it only with `keyframes`"
            raise self._err(d, ("interpolation",), msg, key=True)
        if "keyframes" in e:
            self._keyed_frame(e, d, rec)
        elif "ops" in e:
            for k in _TRS_KEYS:
                if k in e:
                    later = self._later(e, k, "ops")
                    raise self._err(
                        d,
                        (later,),
                        f"`ops` and TRS keys ({k}) on one frame: "
                        "expected either the TRS keys or `ops`",
                        key=True,
                    )
            rec.form = "ops"
            rec.ops = self._parse_ops(d, e["ops"], self._yp(d) + ("ops",))
        else:
            s = len(self.sample_def)
            self.sample_def.append(d)
            self.rot_ref.append(None)
            rec.sample = s
            order = e.get("rotate_order", _NO)
            if order is not _NO:
                self._check_order(order, d)
            rec.mask = self._trs(e, d, s, (), "xyz" if order is _NO else order, order is not _NO)
            if order is not _NO and not rec.mask & 2:
                raise self._err(
                    d,
                    ("rotate_order",),
                    "rotate_order without rotate: expected rotate_order only with "
                    "rotate: [x, y, z] (angles about X, Y, Z)",
                    key=True,
                )
        return kids

    @staticmethod
    def _later(m: dict, a: str, b: str) -> str:
        keys = list(m)
        return a if keys.index(a) > keys.index(b) else b

    def _bad_keys(self, e: dict, d: int, rec: _Def) -> None:
        allowed = _TOP_KEYS if rec.top else _FRAME_KEYS
        for k in e:
            if k in allowed:
                continue
            if k == "parent":
                raise self._err(
                    d,
                    ("parent",),
                    "`parent:` on a nested frame: expected it only "
                    "on top-level entries of `frames` (nest the frame under its "
                    "parent instead)",
                    key=True,
                )
            name = e.get("name")
            where = f"frame `{name}`" if type(name) is str else "a frame"
            raise self._err(d, (k,), _unknown_key_message(k, allowed, where), key=True)

    def _unknown_proto(self, v: Any) -> str:
        if type(v) is not str:
            return f"instance: found {_describe(v)}, expected a prototype name"
        if not self.protos:
            return (
                f"instance: no prototype is named `{_show(v)}`: expected a prototype name (this "
                "file defines no `prototypes`)"
            )
        close = difflib.get_close_matches(v, list(self.protos), n=1)
        hint = f" (did you mean `{close[0]}`?)" if close else ""
        return (
            f"instance: no prototype is named `{_show(v)}`{hint}: expected one of "
            f"{', '.join(self.protos)}"
        )

    def _check_order(self, order: Any, d: int) -> None:
        if type(order) is not str or order not in ROTATE_ORDERS:
            raise self._err(
                d,
                ("rotate_order",),
                f"rotate_order: found {_describe(order)}, "
                f"expected one of {', '.join(ROTATE_ORDERS)}",
            )

    def _trs(
        self, m: dict, d: int, s: int, pre: tuple[Any, ...], order: str, order_given: bool
    ) -> int:
        """Collect the TRS keys of mapping ``m`` (a frame, or a key at ``pre``) into sample
        ``s``; returns its channel bits (1 translate, 2 rotation, 4 scale, 8 pivot)."""
        mask = 0
        v = m.get("translate", _NO)
        if v is not _NO:
            r = pre + ("translate",)
            if not _vec_ok(v, 3):
                raise self._vec_fail(v, 3, self._yp(d) + r, _label(r))
            c = self.T
            c.samples.append(s)
            c.rels.append(r)
            c.vals.append(v)
            mask = 1
        rk = None
        for k in _ROT_KEYS:
            if k in m:
                if rk is not None:
                    later = self._later(m, rk, k)
                    first = k if later == rk else rk
                    where = "one key" if pre else "one frame"
                    raise self._err(
                        d,
                        pre + (later,),
                        f"`{first}` and `{later}` on {where}: expected "
                        "exactly one rotation form (rotate, orient, axis_angle or "
                        "euler)",
                        key=True,
                    )
                rk = k
        if rk is not None:
            mask |= 2
            self._rotation(m[rk], rk, d, s, pre, order, order_given)
        v = m.get("scale", _NO)
        if v is not _NO:
            r = pre + ("scale",)
            if _isnum(v):
                try:
                    f = float(v)
                except OverflowError:
                    f = math.inf
                if f - f != 0:  # inf or nan: the located error
                    self._num(v, self._yp(d) + r, _label(r))
                v = [f, f, f]
            elif not _vec_ok(v, 3):
                if type(v) is not list:
                    raise self._err(
                        d,
                        r,
                        f"{_label(r)}: found {_describe(v)}, expected a "
                        "number or a list of 3 numbers [x, y, z]",
                    )
                raise self._vec_fail(v, 3, self._yp(d) + r, _label(r))
            c = self.S
            c.samples.append(s)
            c.rels.append(r)
            c.vals.append(v)
            mask |= 4
        v = m.get("pivot", _NO)
        if v is not _NO:
            r = pre + ("pivot",)
            if not _vec_ok(v, 3):
                raise self._vec_fail(v, 3, self._yp(d) + r, _label(r))
            c = self.P
            c.samples.append(s)
            c.rels.append(r)
            c.vals.append(v)
            mask |= 8
        return mask

    def _rotation(
        self, v: Any, rk: str, d: int, s: int, pre: tuple[Any, ...], order: str, order_given: bool
    ) -> None:
        r = pre + (rk,)
        if rk == "rotate" and type(v) is list:
            if not _vec_ok(v, 3):
                raise self._vec_fail(v, 3, self._yp(d) + r, _label(r))
            key: Any = ("r", order)
            c = self.rgroups.get(key)
            if c is None:
                c = self.rgroups[key] = _Col()
            self.rot_ref[s] = (key, len(c.vals), r)
            c.samples.append(s)
            c.rels.append(r)
            c.vals.append(v)
            return
        if order_given:
            form = "rotate: {euler, seq}" if rk == "rotate" else rk
            raise self._err(
                d,
                ("rotate_order",),
                f"rotate_order with {form}: expected "
                "rotate_order only with rotate: [x, y, z] (angles about X, Y, Z)",
                key=True,
            )
        if rk == "orient":
            if not _vec_ok(v, 4):
                raise self._vec_fail(v, 4, self._yp(d) + r, _label(r))
            c = self.orient
            self.rot_ref[s] = (("o",), len(c.vals), r)
            c.samples.append(s)
            c.rels.append(r)
            c.vals.append(v)
            return
        full = self._yp(d) + r
        lab = _label(r)
        if rk in ("rotate", "euler"):
            akey = "euler" if rk == "rotate" else "angles"
            want = (
                "[x, y, z] degrees about X, Y, Z, or {euler: [a1, a2, a3], seq: XYZ}"
                if rk == "rotate"
                else "{angles: [a1, a2, a3], seq: XYZ}"
            )
            mp = self._mapping(v, full, lab, (akey, "seq"), want)
            angles = mp[akey]
            ra = r + (akey,)
            if not _vec_ok(angles, 3):
                raise self._vec_fail(angles, 3, full + (akey,), _label(ra))
            key = ("e", self._seq(mp["seq"], full + ("seq",), f"{lab}.seq"))
            c = self.rgroups.get(key)
            if c is None:
                c = self.rgroups[key] = _Col()
            self.rot_ref[s] = (key, len(c.vals), r)
            c.samples.append(s)
            c.rels.append(ra)
            c.vals.append(angles)
        else:  # axis_angle
            mp = self._mapping(v, full, lab, ("axis", "angle"), "{axis: [x, y, z], angle: degrees}")
            axis = mp["axis"]
            if not _vec_ok(axis, 3):
                raise self._vec_fail(axis, 3, full + ("axis",), f"{lab}.axis")
            angle = self._num(mp["angle"], full + ("angle",), f"{lab}.angle")
            c = self.axis
            self.rot_ref[s] = (("a",), len(c.vals), r)
            c.samples.append(s)
            c.rels.append(r + ("axis",))
            c.vals.append(axis)
            self.angles.append(angle)

    def _keyed_frame(self, e: dict, d: int, rec: _Def) -> None:
        if "ops" in e:
            later = self._later(e, "ops", "keyframes")
            raise self._err(
                d,
                (later,),
                "`ops` and `keyframes` on one frame: expected one of them (keys are TRS)",
                key=True,
            )
        for k in _STATIC_TRS:
            if k in e:
                raise self._err(
                    d,
                    (k,),
                    f"static `{k}` on a keyed frame: expected it in "
                    "each key (a keyed frame has no static TRS keys)",
                    key=True,
                )
        order = e.get("rotate_order", _NO)
        if order is not _NO:
            self._check_order(order, d)
        keys = e["keyframes"]
        if type(keys) is not list or not keys:
            raise self._err(
                d,
                ("keyframes",),
                f"keyframes: found {_describe(keys)}, expected "
                "a list of keys {time: t, translate: …, rotate: …}",
            )
        rec.form = "keyframes"
        times: list[float] = []
        first_mask = -1
        used_order = False
        for k, key in enumerate(keys):
            pre = ("keyframes", k)
            if type(key) is not dict:
                raise self._err(
                    d,
                    pre,
                    f"{_label(pre)}: found {_describe(key)}, expected a key mapping {{time: t, …}}",
                )
            for kk in key:
                if kk not in _KEY_SET:
                    msg = _unknown_key_message(kk, _KEY_KEYS, f"key {k}")
                    raise self._err(d, pre + (kk,), msg, key=True)
            if "time" not in key:
                raise self._err(
                    d,
                    pre,
                    f"{_label(pre)} has no `time`: expected a number (keys in increasing time)",
                )
            t = key["time"]
            if type(t) is not float or t - t != 0:  # not a finite float: check it properly
                t = self._num(t, self._yp(d) + pre + ("time",), f"{_label(pre)}.time")
            if times and not t > times[-1]:
                raise self._err(
                    d,
                    pre + ("time",),
                    f"{_label(pre)}.time: found {_fmt(t)} "
                    f"after {_fmt(times[-1])}, expected strictly increasing "
                    "times",
                )
            times.append(t)
            s = len(self.sample_def)
            self.sample_def.append(d)
            self.rot_ref.append(None)
            if k == 0:
                rec.sample = s
            mask = self._trs(key, d, s, pre, "xyz" if order is _NO else order, False)
            ref = self.rot_ref[s]
            if ref is not None and ref[0][0] == "r":
                used_order = True
            if first_mask < 0:
                first_mask = mask
            elif mask != first_mask:
                have = ", ".join(n for b, n in _CHANNELS if mask & b) or "none"
                want = ", ".join(n for b, n in _CHANNELS if first_mask & b) or "none"
                raise self._err(
                    d,
                    pre,
                    f"{_label(pre)} has channels ({have}) unlike the first "
                    f"key ({want}): expected the same channels in every key",
                )
        if order is not _NO and not used_order:
            raise self._err(
                d,
                ("rotate_order",),
                "rotate_order on a frame without rotate: [x, y, z] keys: expected rotate_order "
                "only with rotate keys (angles about X, Y, Z)",
                key=True,
            )
        rec.track = (len(keys), times, first_mask, self._interpolation(e, d))
        rec.mask = first_mask

    def _interpolation(self, e: dict, d: int | None) -> str:
        """`interpolation:` of keyed frame ``d`` (default: the document's) or of the root."""
        v = e.get("interpolation", self.interpolation)
        if type(v) is not str or v not in INTERPOLATIONS:
            msg = f"interpolation: found {_describe(v)}, expected {' or '.join(INTERPOLATIONS)}"
            where = ("interpolation",)
            raise self._at(where, msg) if d is None else self._err(d, where, msg)
        return v

    # ---- ops -------------------------------------------------------------------------------

    def _parse_ops(self, d: int, lst: Any, lpath: tuple[Any, ...]) -> list[Op]:
        """The ops list at ``lpath``, nested `about` ops included (explicit stack)."""
        if type(lst) is not list:
            raise self._at(
                lpath,
                f"ops: found {_describe(lst)}, expected a list of ops such "
                "as [{translate: [x, y, z]}, {rotate_y: 30}]",
            )
        # stack entries: [items, path, next index, built ops, about info or None]
        stack: list[list[Any]] = [[lst, lpath, 0, [], None]]
        while True:
            top = stack[-1]
            items, p, i, built, about = top
            if i == len(items):
                stack.pop()
                if about is None:
                    return built
                point, inv, src, epath = about
                op = Op("about", point, invert=inv, ops=tuple(built), source=src)
                if inv:
                    self._check_invertible(op, epath + ("invert",))
                stack[-1][3].append(op)
                continue
            top[2] = i + 1
            el = items[i]
            ep = p + (i,)
            lab = _label(ep[len(lpath) - 1 :])
            if type(el) is not dict or not el:
                raise self._at(
                    ep,
                    f"{lab}: found {_describe(el)}, expected an op mapping such "
                    "as {translate: [x, y, z]}",
                )
            inv = el.get("invert", False)
            if type(inv) is not bool:
                raise self._at(
                    ep + ("invert",),
                    f"{lab}.invert: found {_describe(inv)}, expected true or false",
                )
            src = self._src(ep)
            if "about" in el:
                for k in el:
                    if k not in ("about", "ops", "invert"):
                        raise self._at(
                            ep + (k,),
                            f"`{_show(str(k))}` in an `about` op: expected only about, ops "
                            "and invert",
                            key=True,
                        )
                if "ops" not in el:
                    raise self._at(
                        ep,
                        f"{lab}: `about` without `ops`: expected about: [x, y, z] with ops: [...]",
                    )
                point = self._vec(el["about"], 3, ep + ("about",), f"{lab}.about")
                sub = el["ops"]
                if type(sub) is not list:
                    raise self._at(
                        ep + ("ops",), f"{lab}.ops: found {_describe(sub)}, expected a list of ops"
                    )
                stack.append([sub, ep + ("ops",), 0, [], (point, inv, src, ep)])
                continue
            kinds = [k for k in el if k != "invert"]
            if not kinds:
                raise self._at(
                    ep, f"{lab}: only `invert`, expected an op kind: {', '.join(_OP_KINDS)}"
                )
            kind = kinds[0]
            if kind == "ops":
                raise self._at(
                    ep + (kind,),
                    f"{lab}: `ops` without `about`: expected about: [x, y, z] with ops: [...]",
                    key=True,
                )
            if kind not in _OP_KINDS:
                raise self._at(
                    ep + (kind,),
                    _unknown_key_message(kind, _OP_KINDS, "an op").replace(
                        "unknown key", "unknown op kind"
                    ),
                    key=True,
                )
            if len(kinds) > 1:
                raise self._at(
                    ep + (kinds[1],),
                    f"{lab}: two op kinds ({kind}, {_show(str(kinds[1]))}) in "
                    "one op: expected one op kind per list element",
                    key=True,
                )
            value = self._op_value(d, kind, el[kind], ep + (kind,), f"{lab}.{kind}")
            op = Op(kind, value, invert=inv, source=src)
            if inv:
                self._check_invertible(op, ep + ("invert",))
            built.append(op)

    def _op_value(self, d: int, kind: str, v: Any, path: tuple[Any, ...], lab: str) -> Any:
        if kind in _OP_VEC3:
            return self._vec(v, 3, path, lab)
        if kind in ("rotate_x", "rotate_y", "rotate_z"):
            return self._num(v, path, lab)
        if kind == "scale":
            if _isnum(v):
                f = self._num(v, path, lab)
                return (f, f, f)
            if type(v) is not list:
                raise self._at(
                    path,
                    f"{lab}: found {_describe(v)}, expected a number or a "
                    "list of 3 numbers [x, y, z]",
                )
            return self._vec(v, 3, path, lab)
        if kind == "euler":
            mp = self._mapping(v, path, lab, ("angles", "seq"), "{angles: [a1, a2, a3], seq: XYZ}")
            angles = self._vec(mp["angles"], 3, path + ("angles",), f"{lab}.angles")
            return {"angles": angles, "seq": self._seq(mp["seq"], path + ("seq",), f"{lab}.seq")}
        if kind == "orient":
            q = self._vec(v, 4, path, lab)
            return self._unit(q, path, lab, "quaternion", d)
        if kind == "axis_angle":
            mp = self._mapping(v, path, lab, ("axis", "angle"), "{axis: [x, y, z], angle: degrees}")
            axis = self._vec(mp["axis"], 3, path + ("axis",), f"{lab}.axis")
            axis = self._unit(axis, path + ("axis",), f"{lab}.axis", "axis", d)
            return {
                "axis": axis,
                "angle": self._num(mp["angle"], path + ("angle",), f"{lab}.angle"),
            }
        if kind == "shear":
            if type(v) is not dict:
                raise self._at(
                    path,
                    f"{lab}: found {_describe(v)}, expected a mapping such as "
                    "{xy: k, xz: m} (x += k·y + m·z)",
                )
            out = {}
            for k, x in v.items():
                if k not in _SHEAR_KEYS:
                    raise self._at(path + (k,), _unknown_key_message(k, _SHEAR_KEYS, lab), key=True)
                out[k] = self._num(x, path + (k,), f"{lab}.{k}")
            return out
        if kind == "matrix":
            return self._matrix(v, path, lab)
        raise AssertionError(kind)  # pragma: no cover

    def _matrix(self, v: Any, path: tuple[Any, ...], lab: str) -> tuple[tuple[float, ...], ...]:
        want = "4 rows of 4 numbers (column-vector convention, translation in the last column)"
        if type(v) is not list or len(v) != 4:
            raise self._at(path, f"{lab}: found {_describe(v)}, expected {want}")
        rows = []
        for i, row in enumerate(v):
            if not _vec_ok(row, 4):
                if type(row) is not list or len(row) != 4:
                    raise self._at(
                        path + (i,),
                        f"{lab}[{i}]: found {_describe(row)}, expected a row of 4 numbers",
                    )
            rows.append(self._vec(row, 4, path + (i,), f"{lab}[{i}]"))
        if rows[3] != (0.0, 0.0, 0.0, 1.0):
            found = ", ".join(_fmt(x) for x in rows[3])
            raise self._at(
                path + (3,), f"{lab}: last row [{found}] is not affine: expected [0, 0, 0, 1]"
            )
        if singular(np.array([r[:3] for r in rows[:3]])):
            raise self._at(
                path,
                f"{lab}: found a singular matrix (its 3x3 part has no inverse), "
                "expected an invertible affine matrix",
            )
        return tuple(rows)

    def _check_invertible(self, op: Op, path: tuple[Any, ...]) -> None:
        """``invert: true`` needs an op with an inverse (a zero scale has none)."""
        if op.kind not in ("scale", "about"):
            return  # translate, rotations and shear are invertible; matrix ops are checked
        fwd = Op(op.kind, op.value, ops=op.ops)
        m = fwd.matrix()
        if singular(m[:3, :3]):
            raise self._at(
                path, f"invert: the op ({fwd.label()}) is singular: expected an op with an inverse"
            )

    # ---- prototypes ------------------------------------------------------------------------

    def _check_prototype_graph(self, n_authored: int) -> None:
        """Cycles among prototypes (error at one member, all listed); expansion size."""
        defs = self.defs
        edges: dict[str, list[int]] = {name: [] for name in self.protos}
        for d in range(n_authored, len(defs)):
            rec = defs[d]
            if rec.instance is not None:
                edges[rec.proto].append(d)  # type: ignore[index]
        size: dict[str, int] = {}  # frames under one instance of each prototype
        state: dict[str, int] = {}  # 1 on the stack, 2 done
        for start in self.protos:
            if start in state:
                continue
            stack: list[list[Any]] = [[start, 0, -1]]  # [proto, next edge, edge taken into it]
            state[start] = 1
            while stack:
                top = stack[-1]
                name, i, _ = top
                out = edges[name]
                if i < len(out):
                    top[1] = i + 1
                    e = out[i]
                    nxt = defs[e].instance
                    st = state.get(nxt)  # type: ignore[arg-type]
                    if st == 1:
                        self._prototype_cycle(stack, nxt, e)  # type: ignore[arg-type]
                    if st is None:
                        state[nxt] = 1  # type: ignore[index]
                        stack.append([nxt, 0, e])
                    continue
                stack.pop()
                state[name] = 2
        # sizes in dependency order (every prototype's instances are done before it)
        order = self._topological(edges)
        for name in order:
            total = 0
            for d in self._proto_defs(name):
                inst = self.defs[d].instance
                total += 1 + (size[inst] if inst is not None else 0)
            size[name] = total
        total = n_authored
        worst, worst_n = -1, -1
        for d in range(n_authored):
            inst = defs[d].instance
            if inst is not None:
                n = size[inst]
                total += n
                if n > worst_n:
                    worst, worst_n = d, n
        if total > MAX_FRAMES and worst >= 0:  # frames written out are never refused here
            raise self._err(
                worst,
                ("instance",),
                f"the scene expands to {total} frames "
                f"(instance of `{defs[worst].instance}`: {worst_n + 1} frames each): "
                f"expected at most {MAX_FRAMES}",
            )
        self.proto_size = size

    def _prototype_cycle(self, stack: list[list[Any]], back_to: str, edge: int) -> None:
        names = [f[0] for f in stack]
        j = names.index(back_to)
        members = names[j:]
        into = [f[2] for f in stack[j + 1 :]] + [edge]  # into[i]: member i -> member i + 1
        k = min(range(len(members)), key=lambda i: self.protos[members[i]].order)
        cyc = members[k:] + members[:k]
        chain = " -> ".join([*cyc, cyc[0]])
        raise self._err(
            into[k],
            ("instance",),
            f"cycle among prototypes: {chain}: expected prototypes that do not instance themselves",
        )

    def _proto_defs(self, name: str) -> list[int]:
        """All defs of prototype ``name`` (children at any depth)."""
        out: list[int] = []
        stack = list(reversed(self.protos[name].kids))
        while stack:
            d = stack.pop()
            out.append(d)
            stack.extend(reversed(self.defs[d].kids))
        return out

    def _topological(self, edges: dict[str, list[int]]) -> list[str]:
        """Prototypes, each after every prototype it instances (the graph is acyclic)."""
        deps = {n: {self.defs[e].instance for e in out} for n, out in edges.items()}
        users: dict[str, list[str]] = {n: [] for n in edges}
        for n, ds in deps.items():
            for m in ds:
                users[m].append(n)  # type: ignore[index]
        left = {n: len(ds) for n, ds in deps.items()}
        ready = [n for n, c in left.items() if c == 0]
        order = []
        while ready:
            n = ready.pop()
            order.append(n)
            for u in users[n]:
                left[u] -= 1
                if left[u] == 0:
                    ready.append(u)
        return order

    # ---- flat `parent:` references -------------------------------------------------------

    def _resolve_parents(self, n_authored: int) -> list[int]:
        """Attach every top-level `parent:` entry under its parent; returns the roots.

        By name: resolved at once (the name must be unique among the frames of `frames`).
        By /path: each reference walks down the tree as frames get placed under the root
        (a frame is placed once its parent is), waiting where a name is not there yet, so
        forward references and chains of flat entries cost one pass. What stays unplaced
        is diagnosed: unknown, ambiguous, inside an instanced subtree, or a cycle.
        """
        defs = self.defs
        roots = [d for d in self.top_defs if defs[d].ref is None]
        refs = [d for d in self.top_defs if defs[d].ref is not None]
        if not refs:
            return roots
        by_name: dict[str, list[int]] = {}
        for d in range(n_authored):
            by_name.setdefault(defs[d].name, []).append(d)
        path_refs: list[tuple[int, list[str]]] = []
        ambiguous: set[int] = set()
        for d in refs:
            rec = defs[d]
            ref = rec.ref
            assert ref is not None
            if ref.startswith("/"):
                comps = ref[1:].split("/")
                if not all(_NAME_RE.fullmatch(c) for c in comps):
                    raise self._err(
                        d,
                        ("parent",),
                        f"parent: found {_describe(ref)}, expected "
                        f"a /path of frame names ({NAME_PATTERN}), e.g. /car/body",
                    )
                path_refs.append((d, comps))
                continue
            if _NAME_RE.fullmatch(ref) is None:
                raise self._err(
                    d,
                    ("parent",),
                    f"parent: found {_describe(ref)}, expected a frame name or /path",
                )
            cands = by_name.get(ref)
            if not cands:
                raise self._err(d, ("parent",), self._unknown_parent_name(ref, by_name, n_authored))
            if len(cands) > 1:
                ambiguous.add(d)
                continue
            rec.fp = cands[0]
            tgt = defs[cands[0]]
            if tgt.flat is None:
                tgt.flat = []
            tgt.flat.append(d)

        placed = bytearray(n_authored)
        placed_parent = [-1] * n_authored
        cm: dict[int, dict[str, int]] = {}  # placed children by name, -1 = the root
        waiting: dict[tuple[int, str], list[tuple[int, list[str], int]]] = {}
        for d, comps in path_refs:
            waiting.setdefault((-1, comps[0]), []).append((d, comps, 0))
        stack = [(r, -1) for r in reversed(roots)]
        while stack:
            c, par = stack.pop()
            placed[c] = 1
            placed_parent[c] = par
            rec = defs[c]
            names = cm.get(par)
            if names is None:
                names = cm[par] = {}
            names.setdefault(rec.name, c)
            for k in reversed(rec.kids):
                stack.append((k, c))
            if rec.flat:
                for k in reversed(rec.flat):
                    stack.append((k, c))
            if not waiting:
                continue
            woken = waiting.pop((par, rec.name), None)
            if not woken:
                continue
            for rd, comps, pos in woken:
                node, pos = c, pos + 1
                while pos < len(comps):
                    nxt = cm.get(node, {}).get(comps[pos])
                    if nxt is None:
                        waiting.setdefault((node, comps[pos]), []).append((rd, comps, pos))
                        break
                    node, pos = nxt, pos + 1
                else:
                    tgt = defs[node]
                    if tgt.flat is None:
                        tgt.flat = []
                    tgt.flat.append(rd)
                    stack.append((rd, node))
        for d in refs:
            if not placed[d]:
                self._diagnose(d, placed, placed_parent, cm, by_name, ambiguous)
        for d in range(n_authored):
            flat = defs[d].flat
            if flat and len(flat) > 1:
                flat.sort()  # flat children in file order
        return roots

    def _unknown_parent_name(self, ref: str, by_name: dict[str, list[int]], n_authored: int):
        for d in range(n_authored, len(self.defs)):
            rec = self.defs[d]
            if rec.name == ref:
                return (
                    f"parent: `{ref}` is a frame of prototype `{rec.proto}`, inside "
                    "instanced subtrees: expected a frame written in `frames` (a parent "
                    "inside an instanced subtree is not allowed)"
                )
        close = difflib.get_close_matches(ref, list(by_name), n=1)
        hint = f" (did you mean `{close[0]}`?)" if close else ""
        return (
            f"parent: no frame is named `{ref}`{hint}: expected the name or /path of a "
            "frame in `frames`"
        )

    def _placed_path(self, d: int, placed_parent: list[int]) -> str:
        parts = []
        while d >= 0:
            parts.append(self.defs[d].name)
            d = placed_parent[d]
        return "/" + "/".join(reversed(parts))

    def _diagnose(
        self,
        start: int,
        placed: bytearray,
        placed_parent: list[int],
        cm: dict[int, dict[str, int]],
        by_name: dict[str, list[int]],
        ambiguous: set[int],
    ) -> None:
        """Raise the error that leaves top-level entry ``start`` without a place."""
        defs = self.defs
        chain: list[int] = []
        seen: dict[int, int] = {}
        cur = start
        while True:
            if cur in seen:
                members = chain[seen[cur] :]
                flat = [m for m in members if defs[m].ref is not None]
                at = min(flat)
                k = members.index(at)
                ring = members[k:] + members[:k]
                names = " -> ".join(defs[m].name for m in [*ring, at])
                raise self._err(
                    at,
                    ("parent",),
                    f"cycle among parent: references: {names} "
                    "(each frame's parent is the next): expected a tree",
                )
            seen[cur] = len(chain)
            chain.append(cur)
            rec = defs[cur]
            if rec.up >= 0:
                cur = rec.up
                continue
            if rec.fp >= 0:
                cur = rec.fp
                continue
            ref = rec.ref
            assert ref is not None
            if cur in ambiguous:
                cands = by_name[ref]
                shown = ", ".join(
                    self._placed_path(c, placed_parent)
                    if placed[c]
                    else f"{defs[c].name} (at line {self.doc.loc(self._yp(c))[0]})"
                    for c in cands
                )
                raise self._err(
                    cur,
                    ("parent",),
                    f"parent: {len(cands)} frames are named "
                    f"`{ref}` ({shown}): expected a /path that says which",
                )
            comps = ref[1:].split("/")
            node = -1
            i = 0
            while i < len(comps):
                nxt = cm.get(node, {}).get(comps[i])
                if nxt is None:
                    break
                node, i = nxt, i + 1
            missing = comps[i]
            where = "/" + "/".join(comps[:i])
            if node >= 0 and defs[node].instance is not None:
                proto = defs[node].instance
                if any(defs[k].name == missing for k in self.protos[proto].kids):  # type: ignore[index]
                    raise self._err(
                        cur,
                        ("parent",),
                        f"parent: {ref} is inside the instanced "
                        f"subtree of {where} (prototype `{proto}`): expected a "
                        "frame written in `frames` (a parent inside an instanced "
                        "subtree is not allowed)",
                    )
            waiting_on = [x for x in by_name.get(missing, ()) if defs[x].top and not placed[x]]
            if waiting_on:
                cur = waiting_on[0]  # its own reference is what fails
                continue
            there = sorted(cm.get(node, {}))
            if node < 0:
                hint = f"top-level frames: {', '.join(there)}" if there else "no top-level frames"
            else:
                hint = (
                    f"{where} has children {', '.join(there)}"
                    if there
                    else f"{where} has no children"
                )
            raise self._err(
                cur,
                ("parent",),
                f"parent: no frame has the path {ref} ({hint}): "
                "expected the /path of a frame in `frames`",
            )

    # ---- numbers -> matrices ---------------------------------------------------------------

    def _array(self, col: _Col, n: int) -> np.ndarray:
        """The collected vectors as an (m, n) float array; the first non-finite element (or
        integer too large for a float) is an error at that element."""
        if not col.vals:
            return np.empty((0, n))
        try:  # one flat pass: several times faster than np.array on a list of lists
            a = np.fromiter(
                chain.from_iterable(col.vals), dtype=np.float64, count=n * len(col.vals)
            ).reshape(-1, n)
        except OverflowError:
            for i, v in enumerate(col.vals):
                for j, x in enumerate(v):
                    if _isnum(x) and abs(x) > 1e308:
                        d = self.sample_def[col.samples[i]]
                        r = col.rels[i] + (j,)
                        raise self._err(
                            d,
                            r,
                            f"{_label(r)}: found an integer too large for a "
                            "float, expected a finite number",
                        ) from None
            raise  # pragma: no cover
        fin = np.isfinite(a)
        if not fin.all():
            i, j = _first_true(~fin)
            d = self.sample_def[col.samples[i]]
            r = col.rels[i] + (j,)
            raise self._err(
                d, r, f"{_label(r)}: found {_describe(float(a[i, j]))}, expected a finite number"
            )
        return a

    def _unit_rows(self, col: _Col, a: np.ndarray, what: str, code: str) -> np.ndarray:
        """Rows of ``a`` normalized (extreme lengths rescaled first); zero rows are an error,
        rows whose authored length is not 1 a finding."""
        m = np.abs(a).max(axis=1) if len(a) else np.empty(0)
        zero = m == 0
        if zero.any():
            i = int(np.argmax(zero))
            d = self.sample_def[col.samples[i]]
            r = col.rels[i]
            raise self._err(d, r, f"{_label(r)}: found a zero {what}, expected a non-zero {what}")
        s = a / m[:, None]
        n = np.sqrt(np.einsum("ij,ij->i", s, s))
        length = m * n
        for i in np.flatnonzero(np.abs(length - 1.0) > UNIT_TOL).tolist():
            d = self.sample_def[col.samples[i]]
            r = col.rels[i]
            self.pending.append(
                (
                    d,
                    self._yp(d) + r,
                    code,
                    f"{_label(r)}: authored {what} has "
                    f"length {_fmt(float(length[i]))}, not 1: normalized",
                )
            )
        return s / n[:, None]

    def _evaluate(self) -> tuple[np.ndarray, dict[int, Track], list[list[Op]]]:
        """Local matrices of every def (TRS in one vectorized call), tracks, op lists."""
        defs = self.defs
        n = len(self.sample_def)
        T = np.zeros((n, 3))
        Q = np.zeros((n, 4))
        Q[:, 0] = 1.0
        S = np.ones((n, 3))
        P = np.zeros((n, 3))
        for col, arr in ((self.T, T), (self.S, S), (self.P, P)):
            if col.vals:
                arr[np.asarray(col.samples, dtype=np.int64)] = self._array(col, 3)
        rvals: dict[Any, Any] = {}
        for key, col in self.rgroups.items():
            a = self._array(col, 3)
            if key[0] == "r":
                q = euler_quat_about_xyz(a, key[1])
            else:
                q = quat_from_euler(a, key[1], degrees=True)
            Q[np.asarray(col.samples, dtype=np.int64)] = q
            rvals[key] = a.tolist()
        if self.orient.vals:
            col = self.orient
            unit = self._unit_rows(col, self._array(col, 4), "quaternion", "non-unit-quaternion")
            Q[np.asarray(col.samples, dtype=np.int64)] = unit
            rvals[("o",)] = unit.tolist()
        if self.axis.vals:
            col = self.axis
            unit = self._unit_rows(col, self._array(col, 3), "axis", "non-unit-axis")
            Q[np.asarray(col.samples, dtype=np.int64)] = quat_from_axis_angle(
                unit, np.asarray(self.angles), degrees=True
            )
            rvals[("a",)] = unit.tolist()
        with np.errstate(over="ignore", invalid="ignore"):  # non-finite results: error below
            M = trs_matrices(T, Q, S, P) if n else np.empty((0, 4, 4))

        samples = np.fromiter((rec.sample for rec in defs), dtype=np.int64, count=len(defs))
        def_local = np.empty((len(defs), 4, 4))
        has = samples >= 0
        def_local[has] = M[samples[has]]
        ops_defs = np.flatnonzero(~has)
        if len(ops_defs):
            lists = [_leaf_ops(defs[d].ops) for d in ops_defs.tolist()]  # type: ignore[arg-type]
            def_local[ops_defs] = ops_matrices(lists)
        bad = ~np.isfinite(def_local).all(axis=(1, 2))
        if bad.any():
            d = int(np.argmax(bad))
            raise self._err(
                d,
                (),
                f"frame `{defs[d].name}`: its local matrix is not finite "
                "(the numbers overflow): expected numbers of moderate size",
            )

        tracks: dict[int, Track] = {}
        Tl = T.tolist()
        Sl = S.tolist()
        Pl = P.tolist()
        rot_ref = self.rot_ref
        angles = self.angles
        locator = self.locator
        def_ops: list[list[Op]] = []
        append = def_ops.append
        for d, rec in enumerate(defs):
            if rec.form == "ops":
                append(rec.ops)  # type: ignore[arg-type]
                continue
            s = rec.sample
            mask = rec.mask
            rop = None
            if mask & 2:
                key, i, rel = rot_ref[s]
                tag = key[0]
                src = _Where(locator, d, rel)
                if tag == "r":
                    value: Any = tuple(rvals[key][i])
                    rop = Op("rotate_" + key[1], value, source=src)  # type: ignore[arg-type]
                elif tag == "e":
                    value = {"angles": tuple(rvals[key][i]), "seq": key[1]}
                    rop = Op("euler", value, source=src)  # type: ignore[arg-type]
                elif tag == "o":
                    rop = Op("orient", tuple(rvals[key][i]), source=src)  # type: ignore[arg-type]
                else:
                    value = {"axis": tuple(rvals[key][i]), "angle": angles[i]}
                    rop = Op("axis_angle", value, source=src)  # type: ignore[arg-type]
            append(
                _trs_ops(
                    tuple(Tl[s]) if mask & 1 else None,
                    rop,
                    tuple(Sl[s]) if mask & 4 else None,
                    tuple(Pl[s]) if mask & 8 else None,
                )
            )
            if rec.track is not None:
                k, times, mask, interpolation = rec.track
                sl = slice(s, s + k)
                tracks[d] = Track(
                    times=np.asarray(times, dtype=np.float64),
                    translate=T[sl].copy() if mask & 1 else None,
                    rotation=Q[sl].copy() if mask & 2 else None,
                    scale=S[sl].copy() if mask & 4 else None,
                    pivot=P[sl].copy() if mask & 8 else None,
                    interpolation=interpolation,
                )
        return def_local, tracks, def_ops

    # ---- output ------------------------------------------------------------------------------

    def _children(self, d: int) -> list[int]:
        """Children of def ``d`` in output order: the prototype's, nested, then flat ones."""
        rec = self.defs[d]
        inst = rec.instance
        if inst is None and not rec.flat:
            return rec.kids
        out = (list(self.protos[inst].kids) if inst is not None else []) + rec.kids
        out += rec.flat or []
        if len(out) > 1:
            self._check_unique(out, f"`{rec.name}`")
        return out

    def _check_unique(self, kids: list[int], owner: str) -> None:
        seen: dict[str, int] = {}
        for k in kids:
            name = self.defs[k].name
            first = seen.get(name)
            if first is not None:
                line, col = self.doc.loc(self._yp(first) + ("name",))
                place = "the top-level frames" if owner == "" else f"the children of {owner}"
                raise self._err(
                    k,
                    ("name",),
                    f"duplicate name `{name}` among {place} (first at "
                    f"{line}:{col}): expected names unique among siblings",
                )
            seen[name] = k

    def _order(self, roots: list[int]) -> tuple[list[int], list[int]]:
        """Output order, depth-first from the roots (explicit stack): the def of each frame
        and its parent's index. Sibling names are checked here, where each frame's children
        are put together (the prototype's, its nested ones, then flat ones)."""
        defs = self.defs
        protos = self.protos
        self._check_unique(roots, "")
        def_of: list[int] = []
        parents: list[int] = []
        first_out = [-1] * len(defs)
        kids_of: dict[int, list[int]] = {}
        stack: list[tuple[int, int]] = [(r, -1) for r in reversed(roots)]
        while stack:
            d, parent = stack.pop()
            i = len(def_of)
            def_of.append(d)
            parents.append(parent)
            if first_out[d] < 0:
                first_out[d] = i
            rec = defs[d]
            inst = rec.instance
            if inst is None and not rec.flat:
                kids = rec.kids
            else:
                if inst is not None and protos[inst].first_use < 0:
                    protos[inst].first_use = i
                kids = kids_of.get(d)  # type: ignore[assignment]
                if kids is None:
                    kids = kids_of[d] = self._children(d)
            for k in reversed(kids):
                stack.append((k, i))
        self.first_out = first_out
        return def_of, parents

    def _frames(
        self,
        def_of: list[int],
        parents: list[int],
        def_ops: list[list[Op]],
        tracks: dict[int, Track],
    ) -> list[Frame]:
        """The Frame objects, without paths (the Scene joins them from the names)."""
        defs = self.defs
        protos = self.protos
        locator = self.locator
        mesh_path = self._mesh_path
        sources: dict[int, _Where] = {}
        frames: list[Frame] = []
        for i, d in enumerate(def_of):
            rec = defs[d]
            src = sources.get(d)
            if src is None:
                src = sources[d] = _Where(locator, d, ())
            inst = rec.instance
            mesh = rec.mesh
            if mesh is None and inst is not None:
                mesh = protos[inst].mesh
            frames.append(
                _LazyFrame(
                    None,
                    rec.name,
                    parents[i],
                    list(def_ops[d]),
                    tracks.get(d),
                    None if mesh is None else mesh_path(mesh),
                    inst,
                    src,  # type: ignore[arg-type]
                    rec.form,
                )
            )
        return frames

    def _mesh_path(self, mesh: str) -> str:
        full = self.mesh_paths.get(mesh)
        if full is None:
            full = self.mesh_paths[mesh] = os.path.join(self.base_dir, mesh)
        return full

    def _findings(self, scene: Scene, def_of: list[int]) -> list[Finding]:
        """Load-time findings (missing meshes, non-unit quaternions and axes), by location."""
        out: list[tuple[int, int, Finding]] = []
        file = self.file

        def add(code: str, message: str, frame: int, path: tuple[Any, ...]) -> None:
            line, col = self.doc.loc(path)
            where = scene.path(frame) if frame >= 0 else None
            out.append((line, col, Finding(code, message, where, file, line, col)))

        for d, path, code, message in self.pending:
            add(code, message, self.first_out[d], path)
        exists: dict[str, bool] = {}

        def missing(mesh: str) -> str | None:
            full = self._mesh_path(mesh)
            ok = exists.get(full)
            if ok is None:
                ok = exists[full] = os.path.isfile(full)
            return None if ok else full

        for p in self.protos.values():
            if p.mesh is not None and (full := missing(p.mesh)) is not None:
                add(
                    "missing-mesh",
                    f"mesh file not found: {_show(p.mesh)} (looked for {_show(full)})",
                    p.first_use,
                    ("prototypes", p.name, "mesh"),
                )
        for d, rec in enumerate(self.defs):
            if rec.mesh is not None and (full := missing(rec.mesh)) is not None:
                add(
                    "missing-mesh",
                    f"mesh file not found: {_show(rec.mesh)} (looked for {_show(full)})",
                    self.first_out[d],
                    self._yp(d) + ("mesh",),
                )
        out.sort(key=lambda t: (t[0], t[1]))
        return [f for _, _, f in out]


# --------------------------------------------------------------------------------------------
# public API


def scene_from_yaml(doc: YamlDoc, base_dir: str | os.PathLike[str]) -> Scene:
    """The scene a parsed YAML document describes (SPEC.md "YAML scenes").

    ``base_dir`` is the folder mesh paths are relative to (the YAML file's folder). Raises
    XformtreeError located in the document for anything SPEC.md calls an error; missing
    mesh files and non-unit quaternions or axes as authored are ``Scene.findings``.
    """
    with gc_paused():
        return _Reader(doc, Path(base_dir)).read()


def load_yaml_scene(path: str | os.PathLike[str]) -> Scene:
    """Read a YAML scene file; mesh paths in it are relative to its folder."""
    doc = load_yaml_file(path)
    return scene_from_yaml(doc, Path(path).parent)
