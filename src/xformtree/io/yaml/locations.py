"""Locations in a loaded YAML document: :class:`YamlDoc` (data plus 1-based line:column of
every value and key) and the location helpers both loaders share.

Positions are packed ``line << 32 | column`` (0-based, as libyaml's marks)."""

from __future__ import annotations

import re
from typing import Any

from xformtree.errors import XformtreeError

__all__ = ["Path", "YamlDoc"]

Path = tuple  # tuple[str | int, ...]: mapping keys and list indices from the root


class YamlDoc:
    """A loaded YAML document: ``data`` plus the locations of everything in it.

    ``name`` is the file name used in messages. ``loader`` says which loader produced
    ``data``: ``"exact"`` (libyaml events) or ``"fast"`` (rapidyaml + JSON);
    ``declined`` is why the fast path was not taken (``None`` when it was, or was not
    tried). Both loaders give identical data.
    """

    __slots__ = ("data", "name", "loader", "declined", "_src", "_exact", "_root_pos", "_shadows")

    def __init__(
        self,
        data: Any,
        name: str,
        *,
        loader: str,
        declined: str | None = None,
        src: bytes | None = None,
        root_pos: int | None = None,
        shadows: dict[int, tuple[Any, list[int], list[int] | None]] | None = None,
    ) -> None:
        self.data = data
        self._exact = data
        self.name = name
        self.loader = loader
        self.declined = declined
        self._src = src
        self._root_pos = root_pos
        self._shadows = shadows

    def __repr__(self) -> str:
        return f"YamlDoc({self.name!r}, loader={self.loader!r})"

    def _locations(self) -> tuple[Any, int, dict]:
        if self._shadows is None:
            assert self._src is not None
            # The exact loader's containers are the ones its positions are keyed by; they
            # equal `data`, which stays as it is.
            from .exact import load_exact

            self._exact, self._root_pos, self._shadows = load_exact(self._src, self.name)
            self._src = None
        assert self._root_pos is not None
        return self._exact, self._root_pos, self._shadows

    def drop_data(self) -> None:
        """Forget ``data`` (for a reader done with it). Locations stay available: a document
        from the fast path recomputes them from its text; the exact loader's keep the
        containers their positions are keyed by."""
        self.data = None
        if self._shadows is None:
            self._exact = None

    def loc(self, path: Path = (), *, key: bool = False) -> tuple[int, int]:
        """1-based (line, col) of the value at `path` (mapping keys and list indices from
        the root; ``()`` is the root), or of the mapping key itself with ``key=True``.

        A path that goes past what exists resolves to its deepest existing prefix (so a
        "missing key" error points at the mapping that lacks it); ``key=True`` applies only
        when the last step is a key of a mapping. On a document from the fast path the
        first call runs the exact loader on the kept text (locations are computed lazily).
        """
        node, pos, shadows = self._locations()
        last = len(path) - 1
        for depth, step in enumerate(path):
            sh = shadows.get(id(node))
            if sh is None or sh[0] is not node:  # a scalar: nothing below it
                break
            _, vpos, kpos = sh
            if kpos is None:  # a list
                if type(step) is not int or not -len(node) <= step < len(node):
                    break
                i = step % len(node)
                node, pos = node[i], vpos[i]
            else:
                i = _key_index(node, step)
                if i is None:
                    break
                node, pos = node[step], vpos[i]
                if key and depth == last:
                    pos = kpos[i]
        return _unpack(pos)

    def error(self, path: Path, message: str, *, key: bool = False) -> XformtreeError:
        """``XformtreeError(message, file=name, line=…, col=…)`` located at `path`."""
        line, col = self.loc(path, key=key)
        return XformtreeError(message, file=self.name, line=line, col=col)


def _key_index(mapping: dict, key: Any) -> int | None:
    try:
        if key not in mapping:
            return None
    except TypeError:  # an unhashable path step
        return None
    for i, k in enumerate(mapping):
        if k == key:
            return i
    return None  # pragma: no cover


def _unpack(pos: int) -> tuple[int, int]:
    return (pos >> 32) + 1, (pos & 0xFFFFFFFF) + 1


#: libyaml's line breaks (YAML 1.1: NEL, LS and PS are breaks too).
_BREAK = re.compile(r"\r\n|[\r\n\x85\u2028\u2029]")


def _line_col(src: bytes, offset: int) -> tuple[int, int]:
    """1-based (line, col) of byte `offset`, counted as libyaml counts (characters)."""
    prefix = src[:offset].decode("utf-8", errors="replace")
    line, start = 1, 0
    for m in _BREAK.finditer(prefix):
        line, start = line + 1, m.end()
    return line, len(prefix) - start + 1


def _fail(name: str, mark: Any, message: str) -> XformtreeError:
    return XformtreeError(message, file=name, line=mark.line + 1, col=mark.column + 1)


def _duplicate(name: str, mapping: dict, kpos: list[int], key: Any, kp: int) -> XformtreeError:
    i = _key_index(mapping, key)
    first = f" (first at line {(kpos[i] >> 32) + 1}, column {(kpos[i] & 0xFFFFFFFF) + 1})"
    line, col = _unpack(kp)
    return XformtreeError(
        f"duplicate key {key!r}{first if i is not None else ''}", file=name, line=line, col=col
    )
