"""The YAML scene schema: the keys each mapping may have, names, and the checks of single
values (numbers, vectors, mappings with fixed keys, Euler sequences, unit vectors) with the
located error for each way a value can be wrong (docs/reference.md "YAML scenes")."""

from __future__ import annotations

import difflib
import math
import re
from typing import Any

import numpy as np

from ...errors import XformtreeError
from ...rotation.euler import parse_seq
from ...transform.ops import KINDS, ROTATE_ORDERS, SHEAR_KEYS
from .records import _ReaderBase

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


class _Values(_ReaderBase):
    """Checks of single values, each raising the error located at the value's YAML path."""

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
