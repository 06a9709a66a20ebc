"""Evaluation: the collected TRS numbers -> quaternions -> local matrices with array
operations (one :func:`~xformtree.transform.ops.trs_matrices` call, rotations grouped by
form), op lists through :func:`~xformtree.transform.ops.ops_matrices`, keyframe tracks,
and each frame's ops for ``explain``."""

from __future__ import annotations

from itertools import chain
from typing import Any

import numpy as np

from ...rotation.axis_angle import quat_from_axis_angle
from ...rotation.euler import quat_from_euler
from ...transform.keyframes import Track
from ...transform.ops import Op, euler_quat_about_xyz, ops_matrices, trs_matrices
from .records import _Col, _Where
from .schema import UNIT_TOL, _describe, _first_true, _fmt, _isnum, _label, _Values

#: Defs whose TRS matrices are computed at once (bounds the temporaries of a big scene).
_SLICE = 1 << 16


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


class _Evaluation(_Values):
    """Numbers -> matrices for every def."""

    def _array(self, col: _Col, n: int) -> np.ndarray:
        """The collected vectors as an (m, n) float array; the first non-finite element (or
        integer too large for a float) is an error at that element."""
        if not col.vals:
            return col.take_bulk(np.empty((0, n)))
        try:  # one flat pass: several times faster than np.array on a list of lists
            a = np.fromiter(
                chain.from_iterable(col.vals), dtype=np.float64, count=n * len(col.vals)
            ).reshape(-1, n)
        except OverflowError:
            for i, v in enumerate(col.vals):
                for j, x in enumerate(v):
                    if _isnum(x) and abs(x) > 1e308:
                        d = self._def_of_sample(col.samples[i])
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
            d = self._def_of_sample(col.samples[i])
            r = col.rels[i] + (j,)
            raise self._err(
                d, r, f"{_label(r)}: found {_describe(float(a[i, j]))}, expected a finite number"
            )
        return col.take_bulk(a)  # bulk values are finite (see columns.py)

    def _unit_rows(self, col: _Col, a: np.ndarray, what: str, code: str) -> np.ndarray:
        """Rows of ``a`` normalized (extreme lengths rescaled first); zero rows are an error,
        rows whose authored length is not 1 a finding."""
        m = np.abs(a).max(axis=1) if len(a) else np.empty(0)
        zero = m == 0
        if zero.any():
            i = int(np.argmax(zero))
            d = self._def_of_sample(col.samples[i])
            r = col.rels[i]
            raise self._err(d, r, f"{_label(r)}: found a zero {what}, expected a non-zero {what}")
        s = a / m[:, None]
        n = np.sqrt(np.einsum("ij,ij->i", s, s))
        length = m * n
        for i in np.flatnonzero(np.abs(length - 1.0) > UNIT_TOL).tolist():
            d = self._def_of_sample(col.samples[i])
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

    def _evaluate(self, def_of: np.ndarray) -> tuple[np.ndarray, dict[int, Track]]:
        """The static local matrix of each output frame (the def ``def_of[i]``; TRS in
        vectorized calls) and the tracks of keyed defs. The defs' op lists are made
        later, by :meth:`_def_ops`, only when a frame's ops are asked."""
        defs = self.defs
        n = len(self.sample_def)
        T = np.zeros((n, 3))
        Q = np.zeros((n, 4))
        Q[:, 0] = 1.0
        S = np.ones((n, 3))
        P = np.zeros((n, 3))
        # per channel, the samples that author it and their checked values (for _def_ops)
        self._channels: list[tuple[list[int], np.ndarray] | None] = []
        for col, arr in ((self.T, T), (self.S, S), (self.P, P)):
            got = None
            if col:
                a = self._array(col, 3)
                col.vals = []  # the authored lists are not needed any more
                arr[np.asarray(col.samples, dtype=np.int64)] = a
                got = (col.samples, a)
            self._channels.append(got)
        rvals: dict[Any, Any] = {}
        for key, col in self.rgroups.items():
            a = self._array(col, 3)
            col.vals = []
            if key[0] == "r":
                q = euler_quat_about_xyz(a, key[1])
            else:
                q = quat_from_euler(a, key[1], degrees=True)
            Q[np.asarray(col.samples, dtype=np.int64)] = q
            rvals[key] = a
        self._rvals = rvals
        if self.orient:
            col = self.orient
            unit = self._unit_rows(col, self._array(col, 4), "quaternion", "non-unit-quaternion")
            col.vals = []
            Q[np.asarray(col.samples, dtype=np.int64)] = unit
            rvals[("o",)] = unit
        if self.axis:
            col = self.axis
            unit = self._unit_rows(col, self._array(col, 3), "axis", "non-unit-axis")
            col.vals = []
            Q[np.asarray(col.samples, dtype=np.int64)] = quat_from_axis_angle(
                unit, np.asarray(self.angles), degrees=True
            )
            rvals[("a",)] = unit
        samples = np.fromiter((rec.sample for rec in defs), dtype=np.int64, count=len(defs))
        if self.n_virtual:  # virtual row r is sample r
            samples = np.concatenate([samples, np.arange(self.n_virtual, dtype=np.int64)])
        # Row i of the result is def defs_at[i]: the output order itself when every def
        # is output once (no instancing), so that no second copy of them all is made.
        order = np.asarray(def_of, dtype=np.int64)
        once = len(order) == len(samples) and bool(
            (np.bincount(order, minlength=len(samples)) == 1).all()
        )
        defs_at = order if once else np.arange(len(samples))
        at = samples[defs_at]
        has = at >= 0
        local = np.empty((len(at), 4, 4))
        if n:  # each def's first sample, in slices (bounded temporaries)
            at = np.where(has, at, 0)
            with np.errstate(over="ignore", invalid="ignore"):  # non-finite: error below
                for a in range(0, len(at), _SLICE):
                    s = at[a : a + _SLICE]
                    local[a : a + _SLICE] = trs_matrices(T[s], Q[s], S[s], P[s])
        ops_rows = np.flatnonzero(~has)
        col = self._column_ops(len(samples)) if len(ops_rows) else None  # type: ignore[attr-defined]
        if col is not None:  # ops items read as columns: their matrices computed there
            j = col[0][defs_at[ops_rows]]
            there = j >= 0
            local[ops_rows[there]] = col[1][j[there]]
            ops_rows = ops_rows[~there]
        if len(ops_rows):
            lists = [_leaf_ops(defs[d].ops) for d in defs_at[ops_rows].tolist()]  # type: ignore[arg-type]
            local[ops_rows] = ops_matrices(lists)
        bad = ~np.isfinite(local).all(axis=(1, 2))
        if bad.any():
            d = int(defs_at[bad].min())
            raise self._err(
                d,
                (),
                f"frame `{self._def_name(d)}`: its local matrix is not finite "
                "(the numbers overflow): expected numbers of moderate size",
            )
        if not once:
            local = local[order]

        tracks: dict[int, Track] = {}
        for d, rec in enumerate(defs):
            if rec.track is not None:
                s = rec.sample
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
        return local, tracks

    def _def_ops(self) -> list[list[Op]]:
        """Each def's ops (for ``explain``): its op list, or its TRS keys as ops with the
        values as checked by :meth:`_evaluate` (which must have run)."""
        defs = self.defs
        n = len(self.sample_def)
        rows: list[list[Any]] = []  # per channel, the value tuple of each sample or None
        for got in self._channels:
            tuples: list[Any] = [None] * n
            if got is not None:
                for s, row in zip(got[0], map(tuple, got[1].tolist()), strict=True):
                    tuples[s] = row
            rows.append(tuples)
        Tl, Sl, Pl = rows
        rvals = {key: a.tolist() for key, a in self._rvals.items()}
        rot_ref = self.rot_ref
        angles = self.angles
        locator = self.locator
        def_ops: list[list[Op]] = []
        append = def_ops.append
        trs = [(rec.form, rec.sample, rec.mask) for rec in defs]
        if self.n_virtual:
            masks = self._row_masks.tolist()
            trs += [("trs", r, masks[r]) for r in range(self.n_virtual)]
        for d, (form, s, mask) in enumerate(trs):
            if form == "ops":
                append(defs[d].ops)  # type: ignore[arg-type]
                continue
            rop = None
            if mask & 2:
                ref = rot_ref[s]
                key, i, rel = ref if ref is not None else self._row_rot_ref(s)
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
                    Tl[s] if mask & 1 else None,
                    rop,
                    Sl[s] if mask & 4 else None,
                    Pl[s] if mask & 8 else None,
                )
            )
        return def_ops
