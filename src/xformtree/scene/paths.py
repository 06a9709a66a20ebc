"""Frame paths and path globs.

Paths are USD-like: ``/a/b/c``, one segment per frame name. Globs: ``*`` matches within
one segment, ``?`` one character of a segment, ``[abc]`` / ``[a-c]`` one of a set (``[!abc]``
none of it), and a ``**`` segment any number of segments, zero included (``/car/**``
matches ``/car`` and everything below it). A pattern without a leading ``/`` is taken from
the root.

Globs are matched segment by segment (:class:`Glob`: a small NFA over the pattern's
segments, its state sets memoized per (states, name)), down the frame tree from each
frame's parent: time linear in the number of frames times the pattern length, however many
``**`` a pattern has (a backtracking regex over joined paths is exponential in them).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError

if TYPE_CHECKING:
    from .compose import ComposePlan

__all__ = ["GLOB_CHARS", "Glob", "ScenePaths", "glob_regex"]

GLOB_CHARS = frozenset("*?[")


def _segment_regex(seg: str, any_char: str = "[^/]") -> str:
    """The regular expression of one glob segment (no ``/`` in it)."""
    out: list[str] = []
    i = 0
    while i < len(seg):
        c = seg[i]
        close = seg.find("]", i + 2) if c == "[" else -1
        if c == "*":
            out.append(any_char + "*")
        elif c == "?":
            out.append(any_char)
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
    return "".join(out)


def _segments(pattern: str) -> list[str]:
    """The pattern's segments, consecutive ``**`` collapsed into one (same language)."""
    body = pattern.strip("/")
    out: list[str] = []
    for seg in body.split("/") if body else []:
        if seg == "**" and out and out[-1] == "**":
            continue
        out.append(seg)
    return out


def glob_regex(pattern: str) -> str:
    """A regular expression (for ``re.MULTILINE`` over newline-joined paths) of a glob.
    For one-off use; :class:`Glob` is what ``Scene.select`` matches with."""
    out = ["^"]
    for seg in _segments(pattern):
        if seg == "**":
            out.append("(?:/[^/\n]+)*")
        else:
            out.append("/" + _segment_regex(seg, "[^/\n]"))
    out.append("$")
    return "".join(out)


class Glob:
    """A path glob as an NFA over its segments. States are positions in the segment list
    (``len`` = accepted); a ``**`` state consumes any segment and stays."""

    def __init__(self, pattern: str) -> None:
        self.pattern = pattern
        self.segs = _segments(pattern)
        self._rx = [None if s == "**" else re.compile(_segment_regex(s)) for s in self.segs]
        self.start = self._closure((0,))
        self._memo: dict[tuple[tuple[int, ...], str], tuple[int, ...]] = {}

    def _closure(self, states: Sequence[int]) -> tuple[int, ...]:
        """The states plus those reached through ``**`` matching zero segments."""
        out = set(states)
        for j in sorted(out):
            k = j
            while k < len(self.segs) and self.segs[k] == "**":
                k += 1
                out.add(k)
        return tuple(sorted(out))

    def step(self, states: tuple[int, ...], name: str) -> tuple[int, ...]:
        """The states after one more segment ``name``."""
        key = (states, name)
        got = self._memo.get(key)
        if got is None:
            nxt: list[int] = []
            for j in states:
                if j == len(self.segs):
                    continue
                rx = self._rx[j]
                if rx is None:
                    nxt.append(j)
                elif rx.fullmatch(name):
                    nxt.append(j + 1)
            got = self._memo[key] = self._closure(nxt) if nxt else ()
            if len(self._memo) > 65536:
                self._memo.clear()
        return got

    def accepts(self, states: tuple[int, ...]) -> bool:
        return len(self.segs) in states

    def matches(self, path: str) -> bool:
        """Whether one path (``/a/b``) matches."""
        states = self.start
        for name in path.strip("/").split("/") if path.strip("/") else []:
            states = self.step(states, name)
            if not states:
                return False
        return self.accepts(states)


class ScenePaths:
    """Paths, lookups and globs of a scene's frames (a base of :class:`Scene`).

    Needs ``parents`` (N,), and either ``_path_list`` (every path) or ``_names`` (paths
    joined up the parent chain on demand, for deep scenes), ``_index`` /
    ``_child_index`` (or, names all distinct, ``_name_index``) lookups, and
    ``_get_plan()`` (frames in parent-first order).
    """

    parents: NDArray[np.int64]
    _path_list: list[str] | None
    _names: list[str] | None
    _parent_list: list[int] | None
    _index: dict[str, int] | None
    _child_index: dict[tuple[int, str], int] | None
    _name_index: dict[str, int] | None
    _children: tuple[NDArray[np.int64], NDArray[np.int64]] | None

    def __len__(self) -> int:
        return len(self.parents)

    if TYPE_CHECKING:

        def _get_plan(self) -> ComposePlan: ...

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

    def _name_list(self) -> list[str]:
        if self._names is not None:
            return self._names
        return [p.rsplit("/", 1)[-1] for p in self._paths]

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
        if self._name_index is not None:
            return self._index_by_unique_names(path, self._name_index)
        assert self._child_index is not None
        get = self._child_index.get
        i: int | None = -1
        for seg in path[1:].split("/"):
            i = get((i, seg))  # type: ignore[arg-type]
            if i is None:
                return None
        return None if i == -1 else i

    def _index_by_unique_names(self, path: str, by_name: dict[str, int]) -> int | None:
        """As ``_index_by_names`` when every name is used once: each segment's frame by
        its name, then its parent checked."""
        parents = self.parents
        i = -1
        for seg in path[1:].split("/"):
            j = by_name.get(seg)
            if j is None or parents[j] != i:
                return None
            i = j
        return None if i == -1 else i

    def _suggest(self, path: str) -> str:
        if len(self) > 20000:
            return ""
        import difflib

        close = difflib.get_close_matches(path, self._paths, n=3)
        return f" (did you mean {', '.join(close)}?)" if close else ""

    def select(self, patterns: Sequence[str] | str) -> NDArray[np.int64]:
        """Indices (frame order, each once) of the frames matching any of ``patterns``.

        A plain path matches itself; globs as in the module docstring. A pattern that
        matches no frame is an XformtreeError naming it.
        """
        if isinstance(patterns, str):
            patterns = [patterns]
        hits: list[NDArray[np.int64]] = []
        for pat in patterns:
            if not GLOB_CHARS.intersection(pat):
                hits.append(np.array([self.index(pat)], dtype=np.int64))
                continue
            got = self._glob(Glob(pat))
            if len(got) == 0:
                raise XformtreeError(f"no frame matches {pat!r}")
            hits.append(got)
        if not hits:
            return np.zeros(0, dtype=np.int64)
        return np.unique(np.concatenate(hits))

    def _glob(self, glob: Glob) -> NDArray[np.int64]:
        """The frames matching ``glob``: each frame's NFA states from its parent's, in
        parent-first order (a frame whose parent has no live state is skipped)."""
        n = len(self)
        names = self._name_list()
        parents = self.parents.tolist()
        states: list[tuple[int, ...] | None] = [None] * n
        start, step, final = glob.start, glob.step, len(glob.segs)
        hit = np.zeros(n, dtype=bool)
        for i in self._get_plan().order.tolist():
            p = parents[i]
            before = start if p < 0 else states[p]
            if not before:
                continue
            s = states[i] = step(before, names[i])
            if s and final in s:
                hit[i] = True
        return np.flatnonzero(hit).astype(np.int64)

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
