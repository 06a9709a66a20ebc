"""Local and world matrices of a scene at a time, composed and cached (a base of Scene).

Conventions: column vectors, (4, 4) matrices with the translation in ``M[:3, 3]``.
``world(i) = world(compose_parent(i)) · local(i)``; ``relative(A, B) = W_B⁻¹ · W_A`` maps
coordinates in frame A to coordinates in frame B. Arrays handed out are cached and
read-only (``WRITEABLE = False``): copy before editing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from ..transform import affine
from ..transform.keyframes import TrackSet
from .compose import ComposePlan, cycle_members

__all__ = ["SceneMatrices"]

Array = NDArray[np.float64]

_CACHE_SIZE = 2  # times whose locals / worlds are kept (each N x 128 bytes)


class SceneMatrices:
    """Locals (static, keyed, dynamic) and worlds at a time. Needs ``parents``,
    ``_static`` (N, 4, 4), ``_keyed`` / ``_tracks``, ``_dynamic``, the plans and caches
    (set by Scene), and ``path(i)`` / ``index(path)``."""

    parents: NDArray[np.int64]
    _path_list: list[str] | None
    _names: list[str] | None
    _static: Array
    _keyed: NDArray[np.int64]
    _tracks: TrackSet
    _dynamic: Callable[[float], tuple[ArrayLike, ArrayLike]] | None
    projective: NDArray[np.bool_]
    compose_parents: NDArray[np.int64]
    _plan: ComposePlan | None
    _compose_plan: ComposePlan | None
    _local_cache: dict[Any, Array]
    _world_cache: dict[Any, Array]
    compose_parents: NDArray[np.int64]

    if TYPE_CHECKING:

        def path(self, index: int) -> str: ...

        def index(self, path: str) -> int: ...

    def _make_plan(self) -> ComposePlan:
        try:
            return ComposePlan(self.parents)
        except XformtreeError as e:
            if e.index is None or not e.message.startswith("cycle"):
                raise
            members = cycle_members(self.parents, e.index)
            if self._path_list is not None:
                names = " -> ".join(self._path_list[m] for m in members + members[:1])
            else:  # paths of frames on a cycle are not defined: their names
                assert self._names is not None
                names = " -> ".join(self._names[m] for m in members + members[:1])
            raise XformtreeError(f"cycle in the parent links: {names}") from e

    def _get_plan(self) -> ComposePlan:
        if self._plan is None:
            self._plan = self._make_plan()
        return self._plan

    def _get_compose_plan(self) -> ComposePlan:
        """The plan world matrices are composed with (``compose_parents``)."""
        return self._get_plan() if self._compose_plan is None else self._compose_plan

    def _key(self, time: float | None) -> Any:
        """Cache key: "static" when nothing is keyed or dynamic (any time gives the same
        matrices), or when only dynamic locals exist and ``time`` is None."""
        t = None
        if time is not None:
            try:
                t = float(time)
            except (TypeError, ValueError):
                t = float("nan")
            if not np.isfinite(t):
                raise XformtreeError(f"time {time!r}: expected a finite number")
        if len(self._keyed) == 0 and (self._dynamic is None or t is None):
            return "static"
        return t

    @staticmethod
    def _remember(cache: dict[Any, Array], key: Any, value: Array) -> Array:
        value.flags.writeable = False
        cache[key] = value
        while len(cache) > _CACHE_SIZE:
            cache.pop(next(iter(cache)))
        return value

    def local(self, time: float | None = None) -> Array:
        """(N, 4, 4) local matrices at ``time`` (None: keyed frames at their first key,
        dynamic frames at their static locals), read-only."""
        key = self._key(time)
        if key == "static":
            return self._static
        got = self._local_cache.get(key)
        if got is None:
            local = self._static.copy()
            if len(self._keyed):
                local[self._keyed] = self._tracks.sample(key)
            if self._dynamic is not None and key is not None:
                self._apply_dynamic(local, key)
            got = self._remember(self._local_cache, key, local)
        return got

    def _apply_dynamic(self, local: Array, time: float) -> None:
        """Overwrite the dynamic frames' rows of ``local`` with the provider's locals at
        ``time`` (checked finite and affine; an error names the frame)."""
        assert self._dynamic is not None
        idx, mats = self._dynamic(time)
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        m = np.asarray(mats, dtype=np.float64)
        if m.shape != (len(idx), 4, 4):
            raise XformtreeError(
                f"dynamic locals: expected shape ({len(idx)}, 4, 4), got {m.shape}"
            )
        if len(idx) == 0:
            return
        checked = ~self.projective[idx]
        try:
            if checked.all():
                affine.check_affine(m, "local matrix")
            elif checked.any():
                try:
                    affine.check_affine(m[checked], "local matrix")
                except XformtreeError as e:
                    if e.index is not None:
                        e.index = int(np.flatnonzero(checked)[e.index])
                    raise
        except XformtreeError as e:
            where = "" if e.index is None else f"frame {self.path(int(idx[e.index]))}: "
            raise XformtreeError(f"{where}{e.message} at time {time:g}") from e
        local[idx] = m

    def frame_errors(self, time: float | None = None) -> dict[int, str]:
        """Frames whose local matrix cannot be computed at ``time`` (their locals, and the
        worlds at and below them, are NaN), each with why. Readers that allow it (USD: a
        singular ``!invert!`` op) override this; empty by default."""
        return {}

    def projective_source(self, index: int, time: float | None = None) -> int | None:
        """The topmost frame at or above ``index`` (along the compose parents) whose local
        is projective (last row not ``0 0 0 1``), else None: what makes a world matrix
        projective, for errors of commands that need affine matrices."""
        if not self.projective.any():
            return None
        local = self.local(time)
        found = None
        i = index
        while i >= 0:
            if (local[i, 3] != (0.0, 0.0, 0.0, 1.0)).any():
                found = i
            i = int(self.compose_parents[i])
        return found

    def world(self, time: float | None = None) -> Array:
        """(N, 4, 4) world matrices at ``time``, composed down the tree; cached, read-only."""
        key = self._key(time)
        got = self._world_cache.get(key)
        if got is None:
            local = self.local(time)
            if self.projective.any():  # NaN locals compose to NaN worlds, quietly
                with np.errstate(invalid="ignore", over="ignore"):
                    w = self._get_compose_plan().world(local, check=False)
            else:
                w = self._get_compose_plan().world(local, check=False)
            got = self._remember(self._world_cache, key, w)
        return got

    def local_of(self, path: str, time: float | None = None) -> Array:
        """(4, 4) local matrix of the frame at ``path`` (read-only)."""
        return self.local(time)[self.index(path)]

    def world_of(self, path: str, time: float | None = None) -> Array:
        """(4, 4) world matrix of the frame at ``path`` (read-only)."""
        return self.worlds_at([self.index(path)], time)[0]

    def worlds_at(self, indices: ArrayLike, time: float | None = None) -> Array:
        """(k, 4, 4) world matrices of the frames ``indices`` (a new read-only array).

        Unless every world at ``time`` is cached already, only the chains from the roots
        down to these frames are composed (one product per frame on them), when they hold
        few of the scene's frames: one frame of a million needs its ancestors only.
        """
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        n = len(self.parents)
        if len(idx) and not ((idx >= -n) & (idx < n)).all():
            raise XformtreeError(f"frame index out of range for {n} frames")
        idx = idx % n if n else idx
        got = self._world_cache.get(self._key(time))
        order = None if got is not None else self._chains(idx, max(n // 8, 64))
        if order is None:
            out = np.array(self.world(time)[idx])
        else:
            local = self.local(time)
            cp = self.compose_parents
            world: dict[int, Array] = {}
            for i in order:
                p = int(cp[i])
                world[i] = local[i] if p < 0 else world[p] @ local[i]
            out = np.array([world[i] for i in idx.tolist()]).reshape(len(idx), 4, 4)
        out.flags.writeable = False
        return out

    def _chains(self, idx: NDArray[np.int64], limit: int) -> list[int] | None:
        """The frames on the chains root -> each of ``idx`` (compose parents), each once,
        every frame after its compose parent; None when they are more than ``limit``."""
        cp = self.compose_parents
        done: set[int] = set()
        order: list[int] = []
        for i in idx.tolist():
            up: list[int] = []
            while i >= 0 and i not in done:
                done.add(i)
                up.append(i)
                i = int(cp[i])
            order += reversed(up)
            if len(order) > limit:
                return None
        return order

    def relative(self, from_path: str, to_path: str, time: float | None = None) -> Array:
        """The matrix mapping coordinates in frame FROM to coordinates in frame TO:
        ``W_TO⁻¹ · W_FROM`` (4, 4), a new array. A singular W_TO is an XformtreeError."""
        w = self.world(time)
        i, j = self.index(from_path), self.index(to_path)
        try:
            inv_to = affine.invert(w[j])
        except XformtreeError as e:
            raise XformtreeError(
                f"frame {self.path(j)}: its world matrix is singular, so coordinates "
                "cannot be expressed in it"
            ) from e
        return inv_to @ w[i]
