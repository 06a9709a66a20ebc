"""Frame entries of `frames` and of prototypes' `children`: walked depth-first with an
explicit stack (any nesting depth), each validated (keys, name, children, parent, instance,
mesh, the transform form) and recorded as a :class:`~.records._Def`."""

from __future__ import annotations

import difflib
from typing import Any

from ...transform.keyframes import INTERPOLATIONS
from ...transform.ops import ROTATE_ORDERS
from .records import _Def
from .schema import (
    _CHANNELS,
    _FRAME_KEYS,
    _FRAME_SET,
    _KEY_KEYS,
    _KEY_SET,
    _NAME_RE,
    _NO,
    _STATIC_TRS,
    _TOP_KEYS,
    _TOP_SET,
    _TRS_KEYS,
    NAME_PATTERN,
    _describe,
    _fmt,
    _label,
    _show,
    _unknown_key_message,
)
from .trs import _Trs


class _Entries(_Trs):
    """Reads frame entries into ``defs`` (TRS values through :class:`~.trs._Trs`, op lists
    through :class:`~.op_lists._OpLists`)."""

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
        self, entries: list, base: tuple[Any, ...], proto: str | None, *, top: bool, first: int = 0
    ) -> int:
        """Parse a list of frame entries and all their nested children (depth-first,
        preorder, with an explicit stack); returns the number of defs made so far.
        ``first``: the index of ``entries[0]`` in the list at ``base``."""
        defs = self.defs
        parse = self._parse_frame
        work: list[tuple[Any, int, int, bool]] = [
            (entries[i], first + i, -1, top) for i in range(len(entries) - 1, -1, -1)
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
            if type(t) is int and -(1 << 1000) < t < 1 << 1000:
                t = float(t)
            elif type(t) is not float or t - t != 0:  # not a finite float: check it properly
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
