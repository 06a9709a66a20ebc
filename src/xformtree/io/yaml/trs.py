"""TRS keys of a frame or a key (translate, one rotation form, scale, pivot): checked and
collected into per-field columns of samples, turned into matrices later in one batch
(:mod:`.evaluate`)."""

from __future__ import annotations

import math
from typing import Any

from .records import _Col
from .schema import _NO, _ROT_KEYS, _describe, _isnum, _label, _Values, _vec_ok


class _Trs(_Values):
    """Collects TRS values into ``T``, ``S``, ``P``, ``rgroups``, ``orient``, ``axis``."""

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
