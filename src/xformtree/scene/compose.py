"""World matrices from local matrices down a tree of frames.

Conventions: column vectors, affine (..., 4, 4) matrices with the translation in
``M[..., :3, 3]``. ``parents[i]`` is the index of frame i's parent, ``-1`` for a root.
A frame's world matrix maps its local coordinates to world coordinates::

    world[i] = world[parents[i]] · local[i]          (a root: world[i] = local[i])

so the parent's transform acts after the child's own.

The composition is batched: the frames are put in level order once (:class:`ComposePlan`,
so every tree level is one contiguous slice), then each level costs one gather of its
parents' world matrices and one batched 4x4 matmul, in cache-sized blocks. (Composing
only the 3x4 affine part measured slower: the strided output costs more than the saved
multiplications.) Runs of
single-frame levels (long thin chains) are prefix products, computed by a blocked parallel
scan instead of one Python step per level. Everything is iterative: no recursion, any depth.
"""

from __future__ import annotations

import threading

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError

__all__ = ["ComposePlan", "check_parents", "cycle_members", "depths", "world_from_local"]

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

# A run of at least this many consecutive single-frame levels is composed by a parallel
# scan (about 0.3 µs per level) instead of level by level (about 2.5 µs per level).
_CHAIN_MIN = 16
# Block length of the scan: log2(_SCAN_BLOCK) batched products per element, then one more.
_SCAN_BLOCK = 64
# Wide levels are processed in slices of this many frames, so the gathered parents and
# locals stay in cache between the gather and the product.
_LEVEL_BLOCK = 8192

_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def check_parents(parents: ArrayLike) -> IntArray:
    """``parents`` as a 1-D int64 array; raise XformtreeError unless each is -1 or a valid
    index (``index`` = first offending frame). A frame that is its own parent is a cycle,
    found by :func:`depths`."""
    arr = np.asarray(parents)
    if arr.ndim != 1:
        raise XformtreeError(f"expected `parents` to have shape (N,), got {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        if not (np.issubdtype(arr.dtype, np.floating) and np.all(arr == np.round(arr))):
            raise XformtreeError(f"expected integer parent indices, got dtype {arr.dtype}")
    p = arr.astype(np.int64, copy=False)
    n = len(p)
    if n == 0 or (p.min() >= -1 and p.max() < n):
        return p  # a frame that is its own parent is a cycle: _depths reports it
    bad = (p < -1) | (p >= n)
    i = int(np.argmax(bad))
    raise XformtreeError(f"frame {i} has parent {int(p[i])}, outside [-1, {n})", index=i)


def cycle_members(parents: ArrayLike, start: int) -> list[int]:
    """The frames of the cycle reached by following parents from ``start``, in the order
    the parent links go (for error messages; a walk of at most N steps)."""
    p = np.asarray(parents)
    seen: dict[int, int] = {}
    node = start
    while node not in seen:
        seen[node] = len(seen)
        node = int(p[node])
    order = list(seen)
    return order[seen[node] :]


def _depths(p: IntArray) -> IntArray:
    """Depth of each frame (roots 0) by pointer jumping: O(N log depth), no recursion."""
    n = len(p)
    # Sentinel n stands for "above the roots": jump[n] = n, dist[n] = 0.
    jump = np.empty(n + 1, dtype=np.int64)
    np.copyto(jump[:n], p)
    jump[:n][p < 0] = n
    jump[n] = n
    dist = np.ones(n + 1, dtype=np.int64)
    dist[:n][p < 0] = 0
    dist[n] = 0
    # dist[i] = number of edges from i up to jump[i]; each round doubles the reach.
    for _ in range(n.bit_length() + 1):
        if (jump == n).all():
            return dist[:n]
        dist += dist[jump]
        jump = jump[jump]
    stuck = int(np.argmax(jump[:n] != n))
    members = cycle_members(p, stuck)
    raise XformtreeError(
        "cycle in the parent links (each frame -> its parent): frames "
        + " -> ".join(str(i) for i in members + members[:1]),
        index=members[0],
    )


def depths(parents: ArrayLike) -> IntArray:
    """Depth of every frame: 0 for a root, 1 for its children, … (N,) int64.

    Iterative (pointer jumping), any depth. A cycle is an XformtreeError naming its members.
    """
    return _depths(check_parents(parents))


def _prefix_products(m: Array) -> Array:
    """Inclusive left-to-right prefix products of (n, 4, 4): out[k] = m[0]·m[1]·…·m[k].

    Blocked Hillis-Steele scan: log2(B) batched products inside blocks of B, a scan of the
    block totals, and one batched product applying each block's carry.
    """
    n = len(m)
    b = _SCAN_BLOCK
    nb = -(-n // b)
    x = np.empty((nb * b, 4, 4))
    x[:n] = m
    x[n:] = np.eye(4)
    x = x.reshape(nb, b, 4, 4)
    s = 1
    while s < b:
        x[:, s:] = np.matmul(x[:, :-s], x[:, s:])
        s *= 2
    if nb > 1:
        totals = x[:, -1].copy()  # (nb, 4, 4): product of each block
        s = 1
        while s < nb:
            totals[s:] = np.matmul(totals[:-s], totals[s:])
            s *= 2
        # totals[j] is now the product of blocks 0..j: block j+1's carry.
        x[1:] = np.matmul(totals[:-1, None], x[1:])
    return x.reshape(nb * b, 4, 4)[:n]


class ComposePlan:
    """The composition order of one tree, computed once and reused for every ``world`` call.

    Frames are placed roots first, then the frames that have children level by level, then
    every other leaf (a leaf's world matrix is needed by nobody, so all leaves are composed
    in one batch at the end and a comb — a chain with leaves along it — is still a chain).
    ``order[k]`` is the frame at position k (stable within a level), ``position`` its
    inverse, ``depths`` every frame's depth (roots 0). After the first ``world`` call the
    plan keeps an (N, 4, 4) scratch array (128 bytes per frame) for the next ones.
    """

    def __init__(self, parents: ArrayLike) -> None:
        p = check_parents(parents)
        self.parents: IntArray = p
        self.n = n = len(p)
        self.depths: IntArray = _depths(p)
        dep = self.depths
        max_depth = int(dep.max()) if n else 0
        has_child = np.zeros(n, dtype=bool)
        has_child[p[p >= 0]] = True
        # Roots and inner frames by depth, then the other leaves by depth (one stable radix
        # sort on a small key): within a level, parents' positions then increase, so the
        # gathers of the parents' world matrices read memory in order.
        inner = has_child | (p < 0)
        key = np.where(inner, dep, dep + (max_depth + 1))
        n_keys = 2 * max_depth + 2
        sort_key = key.astype(np.uint16) if n_keys < 65535 else key
        order = np.argsort(sort_key, kind="stable").astype(np.int64)
        counts = np.bincount(key, minlength=n_keys)
        starts = np.zeros(n_keys + 1, dtype=np.int64)
        np.cumsum(counts, out=starts[1:])
        n_inner = int(starts[max_depth + 1])
        self.order: IntArray = order
        self.identity_order = bool(n == 0 or (order == np.arange(n)).all())
        if self.identity_order:
            self.position: IntArray = order
        else:
            self.position = np.empty(n, dtype=np.int64)
            self.position[order] = np.arange(n)
        # Parent of each position, as a position (-1 for roots).
        po = p[self.order]
        self._parent_pos: IntArray = np.where(po >= 0, self.position[np.maximum(po, 0)], -1)
        self._n_roots = int(starts[1])
        self._scratch: Array | None = None
        self._scratch_lock = threading.Lock()
        self._steps = self._make_steps(counts[: max_depth + 1], starts)
        # All non-root leaves in one last step: their parents are done by then.
        if n_inner < n:
            self._steps.append((False, n_inner, n))

    @staticmethod
    def _make_steps(counts: IntArray, starts: IntArray) -> list[tuple[bool, int, int]]:
        """(is_chain, begin, end) position slices of the inner levels 1..D; a chain is a run
        of at least _CHAIN_MIN consecutive levels with one inner frame each (then each one's
        parent is the previous one)."""
        steps: list[tuple[bool, int, int]] = []
        if len(counts) <= 1:
            return steps
        single = counts[1:] == 1
        # Runs of single-frame levels among levels 1..D (vectorized run-length encoding).
        edges = np.flatnonzero(np.diff(np.concatenate([[0], single.astype(np.int8), [0]])))
        runs = edges.reshape(-1, 2) + 1  # [first level, end level) of each run
        long_runs = runs[(runs[:, 1] - runs[:, 0]) >= _CHAIN_MIN]
        level = 1
        for first, end in long_runs.tolist():
            steps.extend(
                (False, int(starts[d]), int(starts[d + 1]))
                for d in range(level, first)
                if starts[d + 1] > starts[d]
            )
            steps.append((True, int(starts[first]), int(starts[end])))
            level = end
        steps.extend(
            (False, int(starts[d]), int(starts[d + 1]))
            for d in range(level, len(counts))
            if starts[d + 1] > starts[d]
        )
        return steps

    def world(self, local: ArrayLike, *, check: bool = True) -> Array:
        """World matrices (N, 4, 4) of local matrices (N, 4, 4) given in frame order.

        ``check`` validates finiteness and the affine last row ``0 0 0 1`` (block by block,
        while each block is in cache); pass False for locals that are known good. The shape
        is always checked.
        """
        n = self.n
        loc = np.asarray(local, dtype=np.float64)
        if loc.shape != (n, 4, 4):
            raise XformtreeError(f"expected `local` to have shape ({n}, 4, 4), got {loc.shape}")
        if n == 0:
            return np.empty((0, 4, 4))
        if self.identity_order:
            # Position order is frame order: compose in place, no gathers of locals.
            w = np.empty((n, 4, 4))
            self._compose(w, loc, None, check)
            return w
        # The position-order scratch is kept between calls: a fresh one costs a page fault
        # per 4 kB (about 15 ms per million frames), more than a tenth of the composition.
        # (A call running in another thread at the same time gets a fresh one.)
        mine = self._scratch_lock.acquire(blocking=False)
        try:
            if not mine:
                w = np.empty((n, 4, 4))
            else:
                if self._scratch is None:
                    self._scratch = np.empty((n, 4, 4))
                w = self._scratch
            self._compose(w, loc, self.order, check)
            out = np.empty((n, 4, 4))
            np.take(w, self.position, axis=0, out=out, mode="clip")
        finally:
            if mine:
                self._scratch_lock.release()
        return out

    def _compose(self, w: Array, loc: Array, order: IntArray | None, check: bool) -> None:
        """Fill ``w`` (position order) from ``loc`` (frame order, or position order when
        ``order`` is None).

        Gathers go through np.take into small reused buffers (``mode="clip"``: with the
        default mode numpy buffers ``out`` once more), so each block stays in cache. (Measured
        alternatives that were slower: composing the 3x4 part only, scattering the leaves
        straight to frame order, validating all locals in a separate pass.)
        """
        take, matmul = np.take, np.matmul
        n_roots = self._n_roots
        if order is None:
            w[:n_roots] = loc[:n_roots]
        else:
            take(loc, order[:n_roots], axis=0, out=w[:n_roots], mode="clip")
        if check:
            _check_block(w[:n_roots], loc)
        pp = self._parent_pos
        blk = _LEVEL_BLOCK
        par_buf = np.empty((blk, 4, 4))
        loc_buf = np.empty((blk, 4, 4))
        for chain, begin, end in self._steps:
            if chain:
                seq = np.array(loc[begin:end] if order is None else loc[order[begin:end]])
                if check:
                    _check_block(seq, loc)
                seq[0] = w[pp[begin]] @ seq[0]
                w[begin:end] = _prefix_products(seq)
                continue
            for a in range(begin, end, blk):
                b = min(a + blk, end)
                k = b - a
                take(w, pp[a:b], axis=0, out=par_buf[:k], mode="clip")
                if order is None:
                    block = loc[a:b]
                else:
                    block = loc_buf[:k]
                    take(loc, order[a:b], axis=0, out=block, mode="clip")
                if check:
                    _check_block(block, loc)
                matmul(par_buf[:k], block, out=w[a:b])


def _check_block(block: Array, loc: Array) -> None:
    """Raise (via :func:`_check_locals` on all of ``loc``, so the error names the first bad
    frame in frame order) if a block of locals holds a non-finite or non-affine matrix.

    The fast test is one sum (non-finite if any entry is, or on overflow of huge finite
    entries: then the exact test decides) and the last row.
    """
    last = block[:, 3, :]
    with np.errstate(over="ignore", invalid="ignore"):
        total = block.sum()
    if np.isfinite(total) and not last[:, :3].any() and (last[:, 3] == 1.0).all():
        return
    finite = np.isfinite(block).all()
    if not finite or (last != _LAST_ROW).any():
        _check_locals(loc, len(loc))


def _check_locals(local: ArrayLike, n: int) -> Array:
    """``local`` as float64 (n, 4, 4); raise XformtreeError(index=first bad frame) unless
    every matrix is finite and affine."""
    loc = np.asarray(local, dtype=np.float64)
    if loc.shape != (n, 4, 4):
        raise XformtreeError(f"expected `local` to have shape ({n}, 4, 4), got {loc.shape}")
    if n == 0:
        return loc
    bad = ~np.isfinite(loc.reshape(n, 16)).all(axis=1)
    if bad.any():
        raise XformtreeError("local matrix is not finite", index=int(np.argmax(bad)))
    not_affine = (loc[:, 3, :] != _LAST_ROW).any(axis=1)
    if not_affine.any():
        i = int(np.argmax(not_affine))
        row = " ".join(repr(float(x)) for x in loc[i, 3])
        raise XformtreeError(
            f"local matrix is not affine: expected last row 0 0 0 1, got {row}", index=i
        )
    return loc


def world_from_local(
    parents: ArrayLike, local: ArrayLike, *, plan: ComposePlan | None = None
) -> Array:
    """World matrices (N, 4, 4): ``world[i] = world[parents[i]] · local[i]``.

    ``parents`` (N,) with -1 for roots, in any order (a parent need not precede its child);
    ``local`` (N, 4, 4) affine. Pass a :class:`ComposePlan` of the same parents to skip the
    level ordering (it costs about as much as one composition). Any depth, no recursion.
    """
    if plan is None:
        plan = ComposePlan(parents)
    return plan.world(local)
