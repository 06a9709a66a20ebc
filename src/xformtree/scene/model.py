"""The scene model: frames with USD-like paths, local matrices at a time, world matrices.

Conventions: column vectors, (4, 4) matrices with the translation in ``M[:3, 3]``.
``world(i) = world(parent(i)) · local(i)``: a frame's world matrix maps its local
coordinates to world coordinates. ``relative(A, B) = W_B⁻¹ · W_A`` maps coordinates in
frame A to coordinates in frame B (the world frame cancels out in the middle).

Arrays handed out by :class:`Scene` (locals, worlds) are cached and read-only
(``WRITEABLE = False``, as trimesh's SceneGraph does): copy before editing.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError, location_text
from ..transform import affine
from ..transform.keyframes import Track, TrackSet
from ..transform.ops import Op
from .compose import ComposePlan, check_parents, cycle_members

__all__ = ["Finding", "Frame", "Scene", "glob_regex"]

Array = NDArray[np.float64]

#: A dynamic-local provider: ``time -> (indices (k,), locals (k, 4, 4))``, the frames whose
#: local matrices change with time and their locals at that (numeric) time.
DynamicLocals = Callable[[float], tuple[ArrayLike, ArrayLike]]

_CACHE_SIZE = 2  # times whose locals / worlds are kept (each N x 128 bytes)


@dataclass(frozen=True)
class Finding:
    """Something legal but worth saying at load time, or a problem for ``check``.

    ``code`` is a stable identifier ("missing-mesh", "non-unit-quaternion", …); where: the
    frame path and the authored file:line:col, as far as known. ``severity`` is "warning"
    or "error" (``check`` decides it for what readers report).
    """

    code: str
    message: str
    frame: str | None = None
    file: str | None = None
    line: int | None = None
    col: int | None = None
    severity: str = "warning"

    def location(self) -> str:
        """``FILE:LINE:COL`` (or as much of it as is known), else the frame path, else ""."""
        return location_text(self.file, self.line, self.col, self.frame or "")

    def as_dict(self) -> dict[str, Any]:
        return {
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
            "frame": self.frame,
            "location": self.location() or None,
            "file": self.file,
            "line": self.line,
            "col": self.col,
        }


@dataclass
class Frame:
    """One frame of a scene. ``parent`` indexes ``Scene.frames`` (-1 for a root); ``ops``
    describe its local transform (for ``explain``; [] = identity; for a keyed frame, its
    first key); ``form`` is how it was authored: "trs", "ops", "keyframes" or "usd"."""

    path: str
    name: str
    parent: int
    ops: list[Op] = field(default_factory=list)
    track: Track | None = None
    mesh: str | None = None
    instance_of: str | None = None
    source: tuple[str, int, int] | None = None
    form: str = "trs"


class _LazyFrame(Frame):
    """A Frame whose path is joined from its scene's names on first access (``path=None``
    when built; the Scene it is given to binds it). Readers of deep scenes use it: a chain
    d levels deep would otherwise hold O(d²) characters of paths."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._scene: Scene | None = None
        self._index = -1
        super().__init__(*args, **kwargs)

    @property  # type: ignore[override]
    def path(self) -> str:
        if self._path is None:
            if self._scene is None:
                raise XformtreeError(f"frame {self.name!r} has no path until it is in a Scene")
            self._path = self._scene.path(self._index)
        return self._path

    @path.setter
    def path(self, value: str | None) -> None:
        self._path = value


def glob_regex(pattern: str) -> str:
    """Regular expression (for re.MULTILINE over newline-joined paths) of a path glob.

    ``*`` matches within one path segment, ``?`` one character of a segment, ``[abc]`` /
    ``[a-c]`` one of a set (``[!abc]`` none of it), and a ``**`` segment any number of
    segments, zero included (``/car/**`` matches ``/car`` and everything below it). A
    pattern without a leading ``/`` is taken from the root.
    """
    body = pattern.strip("/")
    out = ["^"]
    for seg in body.split("/") if body else []:
        if seg == "**":
            out.append("(?:/[^/\n]+)*")
            continue
        out.append("/")
        i = 0
        while i < len(seg):
            c = seg[i]
            close = seg.find("]", i + 2) if c == "[" else -1
            if c == "*":
                out.append("[^/\n]*")
            elif c == "?":
                out.append("[^/\n]")
            elif close > 0:
                chars = seg[i + 1 : close]
                neg = chars.startswith("!") and len(chars) > 1
                if neg:
                    chars = chars[1:]
                cls = "".join("-" if ch == "-" else re.escape(ch) for ch in chars)
                out.append("[" + ("^/\n" if neg else "") + cls + "]")
                i = close
            else:
                out.append(re.escape(c))
            i += 1
    out.append("$")
    return "".join(out)


_GLOB_CHARS = frozenset("*?[")


class Scene:
    """Frames in depth-first order (children in file order) and their static locals.

    ``static_local`` (N, 4, 4) holds the local matrices of the static frames (rows of keyed
    frames are ignored: their tracks are sampled). ``parents`` (N,) int64, -1 for roots.

    Optional, for readers whose model needs them (USD):

    - ``compose_parents`` (N,): the parent each frame's world matrix is composed from,
      ``world[i] = world[compose_parents[i]] · local[i]``, when it differs from the
      hierarchy parent (USD's ``!resetXformStack!``: -1, the world is the local). Default:
      ``parents``. Paths, ``children`` and ``depths`` always follow ``parents``.
    - ``dynamic``: a provider ``time -> (indices, locals (k, 4, 4))`` called for numeric
      times only; its rows replace the static locals at that time (``time=None`` keeps the
      static locals: for USD, the default time code).
    - ``time_range``: (first, last) reported by ``time_range`` when there are no keyframes.
    """

    def __init__(
        self,
        frames: Sequence[Frame],
        static_local: ArrayLike,
        *,
        up_axis: str = "Y",
        meters_per_unit: float = 1.0,
        source: str | None = None,
        findings: Sequence[Finding] = (),
        compose_parents: ArrayLike | None = None,
        dynamic: DynamicLocals | None = None,
        time_range: tuple[float, float] | None = None,
    ) -> None:
        frames = list(frames)
        n = len(frames)
        parents = np.fromiter((f.parent for f in frames), dtype=np.int64, count=n)
        keyed = [i for i, f in enumerate(frames) if f.track is not None]
        lazy = [f for f in frames if isinstance(f, _LazyFrame) and f._path is None]
        if lazy and len(lazy) != n:
            raise XformtreeError("frames without paths cannot be mixed with frames with paths")
        self._init(
            None if lazy else [f.path for f in frames],
            parents,
            static_local,
            keyed,
            [frames[i].track for i in keyed],  # type: ignore[misc]
            up_axis=up_axis,
            meters_per_unit=meters_per_unit,
            source=source,
            findings=findings,
            compose_parents=compose_parents,
            dynamic=dynamic,
            time_range=time_range,
            names=[f.name for f in frames] if lazy else None,
        )
        for i, f in enumerate(lazy):
            f._scene, f._index = self, i
        self._frames: list[Frame] | None = frames

    def _init(
        self,
        paths: list[str] | None,
        parents: ArrayLike,
        static_local: ArrayLike,
        keyed: list[int],
        tracks: list[Track],
        *,
        up_axis: str,
        meters_per_unit: float,
        source: str | None,
        findings: Sequence[Finding],
        compose_parents: ArrayLike | None = None,
        dynamic: DynamicLocals | None = None,
        time_range: tuple[float, float] | None = None,
        names: list[str] | None = None,
    ) -> None:
        # Paths are kept either as given (``paths``) or as names (``names``, paths=None),
        # joined up the parent chain on demand (see ``path``).
        self._path_list = paths
        self._names = names
        self._parent_list: list[int] | None = None  # parents as a list, for path()
        n = len(paths) if paths is not None else len(names or ())
        if up_axis not in ("Y", "Z"):
            raise XformtreeError(f"up_axis {up_axis!r}: expected Y or Z")
        mpu = float(meters_per_unit)
        if not (np.isfinite(mpu) and mpu > 0):
            raise XformtreeError(f"meters_per_unit {meters_per_unit!r}: expected a number > 0")
        self.up_axis = up_axis
        self.meters_per_unit = mpu
        self.source = source
        self.findings: list[Finding] = list(findings)
        self.parents = check_parents(parents)
        if len(self.parents) != n:
            raise XformtreeError(f"expected {n} parents, got {len(self.parents)}")
        local = np.array(static_local, dtype=np.float64)  # our own copy
        if local.shape != (n, 4, 4):
            raise XformtreeError(f"expected `static_local` of shape ({n}, 4, 4), got {local.shape}")
        self._keyed = np.asarray(keyed, dtype=np.int64)
        self._tracks = TrackSet(tracks)
        if len(self._keyed):
            local[self._keyed] = np.eye(4)
        if n:
            try:
                affine.check_affine(local, "static local matrix")
            except XformtreeError as e:
                where = "" if e.index is None else f"frame {self.path(e.index)}: "
                raise XformtreeError(where + e.message, index=e.index) from e
        local.flags.writeable = False
        self._static = local
        self._plan: ComposePlan | None = None
        if n and not (self.parents < np.arange(n)).all():
            self._plan = self._make_plan()  # parents after children: find cycles now
        self.compose_parents = self.parents
        self._compose_plan: ComposePlan | None = None
        if compose_parents is not None:
            cp = np.array(check_parents(compose_parents))  # our own copy
            if len(cp) != n:
                raise XformtreeError(f"expected {n} compose parents, got {len(cp)}")
            if not np.array_equal(cp, self.parents):
                cp.flags.writeable = False
                self.compose_parents = cp
                self._compose_plan = ComposePlan(cp)
        self._dynamic = dynamic
        self._time_range = (
            None if time_range is None else (float(time_range[0]), float(time_range[1]))
        )
        self._index: dict[str, int] | None = None
        self._child_index: dict[tuple[int, str], int] | None = None
        if paths is not None:
            self._index = {p: i for i, p in enumerate(paths)}
            if len(self._index) != n:
                seen: set[str] = set()
                for p in paths:
                    if p in seen:
                        raise XformtreeError(f"two frames have the path {p}")
                    seen.add(p)
        else:
            assert names is not None
            keys = list(zip(self.parents.tolist(), names, strict=True))
            self._child_index = dict(zip(keys, range(n), strict=True))
            if len(self._child_index) != n:
                seen_keys: set[tuple[int, str]] = set()
                for i, k in enumerate(keys):
                    if k in seen_keys:
                        raise XformtreeError(f"two frames have the path {self.path(i)}")
                    seen_keys.add(k)
        self._joined: tuple[str, NDArray[np.int64]] | None = None
        self._children: tuple[NDArray[np.int64], NDArray[np.int64]] | None = None
        self._local_cache: dict[Any, Array] = {}
        self._world_cache: dict[Any, Array] = {}
        self._frames = None

    @classmethod
    def from_arrays(
        cls, paths: Sequence[str], parents: ArrayLike, local: ArrayLike, **kwargs: Any
    ) -> Scene:
        """A static scene from paths (N,), parent indices (N,) (-1 for roots, any order)
        and local matrices (N, 4, 4). Frames keep the given order; each frame's ops are one
        ``matrix`` op, form "ops" (built on first access to ``frames``). Paths are taken as given
        (unique, ``/``-separated); keyword arguments as for the constructor."""
        scene = cls.__new__(cls)
        paths = [p if p.startswith("/") else "/" + p for p in paths]
        scene._init(
            paths,
            parents,
            local,
            [],
            [],
            up_axis=kwargs.pop("up_axis", "Y"),
            meters_per_unit=kwargs.pop("meters_per_unit", 1.0),
            source=kwargs.pop("source", None),
            findings=kwargs.pop("findings", ()),
            compose_parents=kwargs.pop("compose_parents", None),
            dynamic=kwargs.pop("dynamic", None),
            time_range=kwargs.pop("time_range", None),
        )
        if kwargs:
            raise TypeError(f"unexpected keyword arguments: {', '.join(kwargs)}")
        return scene

    # ---- frames and paths ------------------------------------------------------------------

    @property
    def frames(self) -> list[Frame]:
        """The frames, depth-first (as given to from_arrays)."""
        if self._frames is None:
            static, parents = self._static, self.parents.tolist()
            self._frames = [
                Frame(
                    path=p,
                    name=p.rsplit("/", 1)[-1],
                    parent=parents[i],
                    ops=[Op("matrix", tuple(map(tuple, static[i].tolist())))],
                    form="ops",
                )
                for i, p in enumerate(self._paths)
            ]
        return self._frames

    def __len__(self) -> int:
        return len(self.parents)

    def __iter__(self) -> Iterator[Frame]:
        return iter(self.frames)

    def __repr__(self) -> str:
        src = f" from {self.source}" if self.source else ""
        return f"<Scene{src}: {len(self)} frames>"

    @property
    def _paths(self) -> list[str]:
        """Every frame's path (built once on first use; do not modify)."""
        if self._path_list is None:
            self._path_list = self._build_paths()
        return self._path_list

    def _build_paths(self) -> list[str]:
        """All paths joined from the names: each parent's path is built before its
        children's (an explicit stack up each unbuilt chain, no recursion)."""
        names = self._names
        assert names is not None
        parents = self.parents.tolist()
        out: list[str | None] = [None] * len(names)
        for i in range(len(names)):
            if out[i] is not None:
                continue
            chain = [i]
            p = parents[i]
            while p >= 0 and out[p] is None:
                chain.append(p)
                p = parents[p]
                if len(chain) > len(names):
                    raise XformtreeError("cycle in the parent links")
            prefix = "" if p < 0 else out[p]
            for j in reversed(chain):
                prefix = out[j] = f"{prefix}/{names[j]}"
        return out  # type: ignore[return-value]

    def path(self, index: int) -> str:
        """The path of frame ``index`` (``/a/b``). For a scene read from names (a deep YAML
        chain) it is joined up the parent chain on each call: O(depth)."""
        n = len(self)
        if not -n <= index < n:
            raise XformtreeError(f"frame index {index} out of range for {n} frames")
        i = int(index) % n
        if self._path_list is not None:
            return self._path_list[i]
        names = self._names
        assert names is not None
        if self._parent_list is None:
            self._parent_list = self.parents.tolist()
        parents = self._parent_list
        parts: list[str] = []
        while i >= 0:
            parts.append(names[i])
            i = parents[i]
            if len(parts) > n:
                raise XformtreeError("cycle in the parent links")
        parts.append("")
        parts.reverse()
        return "/".join(parts)

    def paths(self) -> list[str]:
        """Every frame's path, in frame order (a new list)."""
        return list(self._paths)

    def index(self, path: str) -> int:
        """Index of the frame at ``path`` (``/a/b``; a missing leading ``/`` is added)."""
        key = path if path.startswith("/") else "/" + path
        if self._index is not None:
            i = self._index.get(key)
        else:
            i = self._index_by_names(key)
        if i is None:
            raise XformtreeError(f"no frame at {path!r}" + self._suggest(key))
        return i

    def _index_by_names(self, path: str) -> int | None:
        """The frame at ``path`` found segment by segment ((parent, name) lookups)."""
        assert self._child_index is not None
        get = self._child_index.get
        i: int | None = -1
        for seg in path[1:].split("/"):
            i = get((i, seg))  # type: ignore[arg-type]
            if i is None:
                return None
        return None if i == -1 else i

    def _suggest(self, path: str) -> str:
        if len(self) > 20000:
            return ""
        import difflib

        close = difflib.get_close_matches(path, self._paths, n=3)
        return f" (did you mean {', '.join(close)}?)" if close else ""

    def select(self, patterns: Sequence[str] | str) -> NDArray[np.int64]:
        """Indices (frame order, each once) of the frames matching any of ``patterns``.

        A plain path matches itself; globs: ``*`` within a segment, ``?``, ``[…]``, ``**``
        any number of segments (see :func:`glob_regex`). A pattern that matches no frame
        is an XformtreeError naming it.
        """
        if isinstance(patterns, str):
            patterns = [patterns]
        hits: list[NDArray[np.int64]] = []
        for pat in patterns:
            if not _GLOB_CHARS.intersection(pat):
                hits.append(np.array([self.index(pat)], dtype=np.int64))
                continue
            text, starts = self._joined_paths()
            rx = re.compile(glob_regex(pat), re.MULTILINE)
            pos = np.fromiter((m.start() for m in rx.finditer(text)), dtype=np.int64)
            if len(pos) == 0:
                raise XformtreeError(f"no frame matches {pat!r}")
            hits.append(np.searchsorted(starts, pos))
        if not hits:
            return np.zeros(0, dtype=np.int64)
        return np.unique(np.concatenate(hits))

    def _joined_paths(self) -> tuple[str, NDArray[np.int64]]:
        """All paths joined by newlines, and where each starts (one regex scan per glob)."""
        if self._joined is None:
            lengths = np.fromiter(map(len, self._paths), dtype=np.int64, count=len(self))
            starts = np.zeros(len(self), dtype=np.int64)
            np.cumsum(lengths[:-1] + 1, out=starts[1:])
            self._joined = ("\n".join(self._paths), starts)
        return self._joined

    def children(self, index: int) -> list[int]:
        """Indices of the children of frame ``index``, in frame order."""
        n = len(self)
        if not -n <= index < n:
            raise XformtreeError(f"frame index {index} out of range for {n} frames")
        if self._children is None:
            order = np.argsort(self.parents, kind="stable")
            counts = np.bincount(self.parents + 1, minlength=n + 1)
            starts = np.zeros(n + 2, dtype=np.int64)
            np.cumsum(counts, out=starts[1:])
            self._children = (order, starts)
        order, starts = self._children
        i = int(index) % n + 1  # parents + 1: roots are group 0
        return order[starts[i] : starts[i + 1]].tolist()  # type: ignore[no-any-return]

    @property
    def depths(self) -> NDArray[np.int64]:
        """Depth of every frame (roots 0), read-only."""
        d = self._get_plan().depths
        d.flags.writeable = False
        return d

    @property
    def time_range(self) -> tuple[float, float] | None:
        """(first, last) key time over all keyframes (else the reader's ``time_range``);
        None for a static scene."""
        keyed = self._tracks.time_range
        return keyed if keyed is not None else self._time_range

    # ---- matrices --------------------------------------------------------------------------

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
        try:
            affine.check_affine(m, "local matrix")
        except XformtreeError as e:
            where = "" if e.index is None else f"frame {self.path(int(idx[e.index]))}: "
            raise XformtreeError(f"{where}{e.message} at time {time:g}") from e
        local[idx] = m

    def world(self, time: float | None = None) -> Array:
        """(N, 4, 4) world matrices at ``time``, composed down the tree; cached, read-only."""
        key = self._key(time)
        got = self._world_cache.get(key)
        if got is None:
            w = self._get_compose_plan().world(self.local(time), check=False)
            got = self._remember(self._world_cache, key, w)
        return got

    def local_of(self, path: str, time: float | None = None) -> Array:
        """(4, 4) local matrix of the frame at ``path`` (read-only)."""
        return self.local(time)[self.index(path)]

    def world_of(self, path: str, time: float | None = None) -> Array:
        """(4, 4) world matrix of the frame at ``path`` (read-only)."""
        return self.world(time)[self.index(path)]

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


def refuse_missing_meshes(scene: Scene, why: str) -> None:
    """Raise for the first missing mesh file of ``scene`` (commands that need geometry).

    ``why`` completes the message: "apply bakes every mesh".
    """
    missing = [f for f in scene.findings if f.code == "missing-mesh"]
    if not missing:
        return
    first = missing[0]
    more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
    raise XformtreeError(
        f"{first.message}{more}: {why}, so every mesh file must exist",
        file=first.file,
        line=first.line,
        col=first.col,
        prim=first.frame if first.file is None else None,
    )
