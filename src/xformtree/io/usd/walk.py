"""The stage walk behind the USD reader: the frames of a stage, their GfMatrix4d locals and
reset flags, at USD's default time code.

Frames are the prims of ``Usd.PrimRange(pseudo-root, Usd.TraverseInstanceProxies())``
(depth first) that are UsdGeom.Xformable, and the other prims on the way to one (a Scope
above an Xform: an identity frame, so every frame's parent is its prim's parent).

Batched: one traversal gathers the prims and their depths; type names and locals are one
list comprehension of pxr calls each (no per-prim Python logic); the tree (parents, which
pass-through prims are kept, paths) is built with numpy.

Instancing: the prims below an instance are instance proxies of its prototype's prims,
with the same local. On a stage with prototypes, each prototype's subtree is walked and
evaluated once and its locals reused for every instance (worlds stay per instance); the
proxies' Usd.Prim objects are looked up on first use (:class:`PrimList`). When that walk
meets any USD diagnostic (which would name prototype paths, once), the stage is walked
again prim by prim, so warnings and errors name each instance proxy as USD does.

``UsdGeom.Xformable.GetLocalTransformation`` rather than XformCache's: the same matrix,
but it warns about an xformOpOrder entry without an attribute (XformCache skips it
silently), and that warning is passed on; finding those entries otherwise costs more per
prim than the difference.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from itertools import compress
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from .diagnostics import diagnostics

__all__ = ["PROXY", "PrimError", "PrimList", "Walk", "type_codes", "walk_stage"]

Ints = NDArray[np.int64]

#: A frame's place in ``Walk.prims`` when it is an instance proxy (looked up by path).
PROXY: Any = object()

Walk = tuple[list[str], list[int], list[Any], list[str], list[Any], list[bool]]


class PrimError(Exception):
    """A Tf error computing prim ``prim``'s local (an invalid op)."""

    def __init__(self, prim: str, error: BaseException) -> None:
        super().__init__(prim)
        self.prim = prim
        self.error = error


class PrimList(Sequence[Any]):
    """The frames' Usd.Prim objects: instance proxies (:data:`PROXY` entries) are looked up
    by path on first access; None (a PointInstancer instance) stays None."""

    def __init__(self, stage: Any, paths: list[str], prims: list[Any]) -> None:
        self._stage = stage
        self._paths = paths
        self._prims = prims

    def __len__(self) -> int:
        return len(self._prims)

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        prim = self._prims[i]
        if prim is PROXY:
            prim = self._prims[i] = self._stage.GetPrimAtPath(self._paths[i])
        return prim

    def __iter__(self) -> Iterator[Any]:
        return (self[i] for i in range(len(self)))


def walk_stage(stage: Any, file: str) -> tuple[Walk, list[str]]:
    """Paths, parents, prims (:data:`PROXY` for an instance proxy whose prototype was
    evaluated once), type names, GfMatrix4d locals and reset flags of the frames, and the
    USD warnings met. PrimError for an invalid op (naming the prim); XformtreeError for
    another Tf error."""
    if stage.GetPrototypes():
        try:
            with diagnostics(file) as diags:
                walk = _walk_instanced(stage)
            if not diags.warnings:
                return walk, []
        except (PrimError, XformtreeError):
            pass  # walked again prim by prim, which names the instance proxy
    with diagnostics(file) as diags:
        walk = _walk_all(stage)
    return walk, diags.warnings


def _visits(root: Any, predicate: Any) -> tuple[list[Any], Ints]:
    """The prims below ``root`` depth first (``root`` itself left out) and their depths
    (1 for its children)."""
    from pxr import Usd

    it = iter(Usd.PrimRange.PreAndPostVisit(root, predicate))
    post = it.IsPostVisit
    prims, flags = zip(*[(prim, post()) for prim in it], strict=True)  # root: never empty
    is_post = np.array(flags, dtype=bool)
    level = np.cumsum(np.where(is_post, -1, 1))
    depth = (level[~is_post] - 1)[1:].astype(np.int64)
    return list(compress(prims, (~is_post).tolist()))[1:], depth


def _xformable_mask(types: list[str], prims: list[Any]) -> NDArray[np.bool_]:
    """One IsA per type name (fallback types are stage-wide)."""
    from pxr import UsdGeom

    codes = {t: k for k, t in enumerate(dict.fromkeys(types))}
    table = np.array([bool(prims[types.index(t)].IsA(UsdGeom.Xformable)) for t in codes])
    return table[type_codes(types, codes)] if types else np.zeros(0, dtype=bool)


def type_codes(types: list[str], codes: dict[str, int]) -> Ints:
    """``codes[t]`` for each of ``types``, as an array."""
    return np.fromiter(map(codes.__getitem__, types), dtype=np.int64, count=len(types))


def _walk_all(stage: Any) -> Walk:
    """Every prim visited and evaluated (instance proxies included)."""
    from pxr import Usd

    prims, depth = _visits(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies())
    types = [p.GetTypeName() for p in prims]
    is_xf = _xformable_mask(types, prims)
    names = [p.GetName() for p in prims]
    mats, resets = _locals(prims if is_xf.all() else list(compress(prims, is_xf.tolist())))
    return _frames(depth, is_xf, names, prims, types, mats, resets, np.arange(len(mats)))


def _walk_instanced(stage: Any) -> Walk:
    """The stage without instance proxies, and each prototype once; the proxies' entries
    are their prototype prims' (see the module docstring)."""
    from pxr import Usd

    prims, depth = _visits(stage.GetPseudoRoot(), Usd.PrimDefaultPredicate)
    units = [(prims, depth)]  # the stage, then each prototype's subtree
    unit_of: dict[str, int] = {}
    for proto in stage.GetPrototypes():
        unit_of[str(proto.GetPath())] = len(units)
        units.append(_visits(proto, Usd.PrimDefaultPredicate))
    offsets = np.cumsum([0] + [len(u[0]) for u in units])
    all_prims = [p for u in units for p in u[0]]
    types = [p.GetTypeName() for p in all_prims]
    is_xf = _xformable_mask(types, all_prims)
    names = [p.GetName() for p in all_prims]
    # per unit: its instances (position -> prototype unit)
    inst: list[dict[int, int]] = []
    for u_prims, _ in units:
        found: dict[int, int] = {}
        for pos, p in enumerate(u_prims):
            if p.IsInstance():
                found[pos] = unit_of[str(p.GetPrototype().GetPath())]
        inst.append(found)
    expanded: dict[int, tuple[Ints, Ints]] = {}

    def expand(k: int) -> tuple[Ints, Ints]:
        """Global prim index and depth of unit k's prims with its instances expanded."""
        if k in expanded:
            return expanded[k]
        u_depth = units[k][1]
        base = int(offsets[k])
        idx_parts: list[Ints] = []
        depth_parts: list[Ints] = []
        prev = 0
        for pos in sorted(inst[k]):
            idx_parts.append(np.arange(base + prev, base + pos + 1, dtype=np.int64))
            depth_parts.append(u_depth[prev : pos + 1])
            sub_idx, sub_depth = expand(inst[k][pos])
            idx_parts.append(sub_idx)
            depth_parts.append(sub_depth + u_depth[pos])
            prev = pos + 1
        idx_parts.append(np.arange(base + prev, base + len(u_depth), dtype=np.int64))
        depth_parts.append(u_depth[prev:])
        expanded[k] = (np.concatenate(idx_parts), np.concatenate(depth_parts))
        return expanded[k]

    source, depth = expand(0)
    xf_source = np.flatnonzero(is_xf)
    mats, resets = _locals([all_prims[i] for i in xf_source.tolist()])
    proxy = source >= offsets[1]
    src = source.tolist()
    e_prims = [PROXY if x else all_prims[i] for i, x in zip(src, proxy.tolist(), strict=True)]
    # locals of the expanded entries: position of each source among the xformable sources
    slot = np.full(len(all_prims), -1, dtype=np.int64)
    slot[xf_source] = np.arange(len(xf_source))
    e_xf = is_xf[source]
    return _frames(
        depth,
        e_xf,
        [names[i] for i in src],
        e_prims,
        [types[i] for i in src],
        mats,
        resets,
        slot[source[e_xf]],
    )


def _frames(
    depth: Ints,
    is_xf: NDArray[np.bool_],
    names: list[str],
    prims: list[Any],
    types: list[str],
    mats: list[Any],
    resets: list[bool],
    mat_of_xf: Ints,
) -> Walk:
    """The frames from a depth-first listing: the xformable entries and their ancestors;
    ``mats[mat_of_xf[j]]`` is the local of the j-th xformable entry."""
    from pxr import Gf

    if len(depth) == 0:
        return [], [], [], [], [], []
    parent = _parents_of(depth)
    keep = _with_ancestors(is_xf, parent, depth)
    kept = np.flatnonzero(keep)
    new_index = np.full(len(keep), -1, dtype=np.int64)
    new_index[kept] = np.arange(len(kept))
    kept_parent = parent[kept]
    parents = np.where(kept_parent >= 0, new_index[np.maximum(kept_parent, 0)], -1).tolist()
    kept_list = kept.tolist()
    paths: list[str] = []
    for i, par in zip(kept_list, parents, strict=True):
        paths.append((paths[par] if par >= 0 else "") + "/" + names[i])
    kept_xf = is_xf[kept]
    if kept_xf.all() and np.array_equal(mat_of_xf, np.arange(len(mats))):
        out_mats, out_resets = mats, resets  # every frame has its own local (no instancing)
    else:
        xf_rank = np.cumsum(is_xf) - 1  # entry -> its rank among the xformable entries
        which = np.full(len(kept), -1, dtype=np.int64)
        which[kept_xf] = mat_of_xf[xf_rank[kept[kept_xf]]]
        identity = Gf.Matrix4d(1.0)
        out_mats = [mats[m] if m >= 0 else identity for m in which.tolist()]
        out_resets = [resets[m] if m >= 0 else False for m in which.tolist()]
    return (
        paths,
        parents,
        [prims[i] for i in kept_list],
        [types[i] for i in kept_list],
        out_mats,
        out_resets,
    )


def _parents_of(depth: Ints) -> Ints:
    """The parent index of each entry of a depth-first (pre-order) listing with ``depth``
    (1 for roots): the last entry before it one level up; -1 for roots."""
    parent = np.full(len(depth), -1, dtype=np.int64)
    by_depth = np.argsort(depth, kind="stable")  # grouped by depth, pre-order in each group
    top = int(depth.max())
    starts = np.searchsorted(depth[by_depth], np.arange(1, top + 2))
    for d in range(2, top + 1):
        above = by_depth[starts[d - 2] : starts[d - 1]]
        here = by_depth[starts[d - 1] : starts[d]]
        parent[here] = above[np.searchsorted(above, here) - 1]
    return parent


def _with_ancestors(mask: NDArray[np.bool_], parent: Ints, depth: Ints) -> NDArray[np.bool_]:
    """``mask`` with every ancestor of a marked entry marked too (deepest level first)."""
    out = mask.copy()
    by_depth = np.argsort(depth, kind="stable")
    top = int(depth.max())
    starts = np.searchsorted(depth[by_depth], np.arange(1, top + 2))
    for d in range(top, 1, -1):
        here = by_depth[starts[d - 1] : starts[d]]
        out[parent[here[out[here]]]] = True
    return out


def _locals(prims: list[Any]) -> tuple[list[Any], list[bool]]:
    """GfMatrix4d locals and reset flags of xformable prims at the default time: a NaN
    matrix for a singular ``!invert!`` op (an error for that prim only); PrimError for an
    invalid op."""
    from pxr import Gf, Tf, UsdGeom

    xfs = [UsdGeom.Xformable(p) for p in prims]
    try:
        mats = [x.GetLocalTransformation() for x in xfs]
        resets = [x.GetResetXformStack() for x in xfs]
        return mats, resets
    except Tf.ErrorException:
        pass  # again one by one: which prim, and is it only a singular inverse?
    nan = Gf.Matrix4d(float("nan"))
    mats, resets = [], []
    for k, x in enumerate(xfs):
        try:
            try:
                mats.append(x.GetLocalTransformation())
            except Tf.ErrorException as e:
                if "singular" not in str(e):  # an invalid op: the stage is not readable
                    raise
                mats.append(nan)
            resets.append(x.GetResetXformStack())
        except Tf.ErrorException as e:
            raise PrimError(str(prims[k].GetPath()), e) from None
    return mats, resets
