"""``ops`` lists: each op checked (kind, value, ``invert``) and built as an
:class:`~xformtree.transform.ops.Op`; nested ``about`` ops with an explicit stack."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...transform.affine import singular
from ...transform.ops import Op
from .schema import (
    _OP_KINDS,
    _OP_VEC3,
    _SHEAR_KEYS,
    _describe,
    _fmt,
    _isnum,
    _label,
    _show,
    _unknown_key_message,
    _Values,
    _vec_ok,
)

_ROTATE_1 = frozenset(("rotate_x", "rotate_y", "rotate_z"))


def _plain_value(kind: str, v: Any) -> Any:
    """The value of a translate, rotate_* or scale op written as finite plain numbers
    (what :meth:`_OpLists._op_value` would return), or None for anything else: the full
    checks (and their errors) then decide."""
    try:
        if kind in _OP_VEC3:
            if _vec_ok(v, 3):
                out = (float(v[0]), float(v[1]), float(v[2]))
                if out[0] - out[0] == 0 and out[1] - out[1] == 0 and out[2] - out[2] == 0:
                    return out
        elif kind in _ROTATE_1:
            if _isnum(v):
                f = float(v)
                if f - f == 0:
                    return f
    except OverflowError:
        pass
    return None


class _OpLists(_Values):
    """Parses `ops` lists (their source locations lazy, see :class:`~.records._Where`)."""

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
            if type(el) is dict and len(el) == 1:  # the common op: one kind, plain numbers
                ((kind, v),) = el.items()
                value = _plain_value(kind, v)
                if value is not None:
                    built.append(Op(kind, value, source=self._src(ep)))
                    continue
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
