"""YAML 1.2 loading with exact 1-based line:column locations, fast.

``load_yaml(source, name)`` returns a :class:`YamlDoc`: ``data`` is plain Python (``dict``
in file order, ``list``, ``str``, ``int``, ``float``, ``bool``, ``None``) and
``loc(path)`` / ``error(path, message)`` point at any value or mapping key as
``FILE:LINE:COL`` (1-based; the same line and column PyYAML/libyaml report).

Scalars follow the YAML 1.2 core schema, for plain (unquoted) scalars only: ``null Null
NULL ~`` and empty are None; ``true True TRUE false False FALSE`` are booleans;
``[-+]?[0-9]+``, ``0o17``, ``0x1F`` are integers; ``1.5``, ``1e-9``, ``.5``, ``1.``,
``.inf -.inf .nan`` (and their ``Inf``/``INF``/``NaN``/``NAN`` spellings) are floats;
everything else (``yes``, ``on``, ``1_000``, ``0b101``, ``12:30``) is a string. Quoted and
block scalars are strings. Tags ``!!str !!int !!float !!bool !!null`` (and ``!!map``,
``!!seq``, and the non-specific ``!``, which makes a scalar a string: ``! 12`` is "12",
as YAML 1.2 says, where PyYAML reads 12) are honoured; any other tag is an error. Merge
keys are not part of YAML 1.2: ``<<`` is an ordinary key.

Refused, as :class:`~xformtree.errors.XformtreeError` located in the file: malformed YAML
(libyaml's message and position), invalid UTF-8, an empty or comment-only document, more
than one document, a duplicate mapping key (at the second occurrence), a key that is not a
scalar, an unknown tag or a value its tag does not allow, an alias to an unknown or
enclosing anchor, aliases expanding the document past 100x its own node count or by more
than 10^6 nodes (decided per alias in O(1): an alias bomb fails in milliseconds), nesting
deeper than 100,000 levels, and flow collections nested so deeply that libyaml's scan (whose
cost grows with the flow depth) would take more than a few seconds.

Two loaders, one result:

- the exact loader (the reference) consumes libyaml's event stream
  (``yaml._yaml.CParser``) in one iterative loop that builds the data and records, per
  container, the (line, column) of each value and key. No recursion: any depth up to the
  limit above. Aliased nodes are shared, as PyYAML does (no copies, bounded memory).
- the fast path checks the text with libyaml's parser in C (no Python objects), parses it
  with rapidyaml, emits JSON and reads that with ``json.loads`` (duplicate keys counted).
  rapidyaml differs from libyaml in places (it is laxer, drops tags, does not resolve
  aliases, writes some scalars differently), so the fast path declines, handing the text to
  the exact loader, wherever a rule in :func:`_fast_load` cannot rule a difference out;
  tests/test_yamlio.py checks the two against each other on random and mutated documents.
  Its documents compute locations lazily: the first ``loc()``/``error()`` runs the exact
  loader on the kept text.

Locations are expensive only where they are used: callers should keep *paths* and ask
``loc()`` when they report something.

Process-wide effects while a load runs (each restored afterwards): libyaml's global nesting
limit is raised from its default 1000 (a lock serialises loads); the cyclic garbage
collector is paused; during the rapidyaml call, file descriptor 2 points at /dev/null
(rapidyaml prints its parse errors there before raising).
"""

from __future__ import annotations

import ctypes
import json
import os
import re
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import yaml
from yaml.events import (
    AliasEvent,
    DocumentEndEvent,
    DocumentStartEvent,
    MappingEndEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceEndEvent,
    SequenceStartEvent,
    StreamEndEvent,
)

from xformtree.errors import XformtreeError
from xformtree.io.gcpause import gc_paused

try:  # libyaml's C parser, as bundled with PyYAML's wheels
    from yaml._yaml import CParser as _CParser
except ImportError:  # pragma: no cover - PyYAML built without libyaml
    _CParser = None

__all__ = [
    "ALIAS_FACTOR",
    "ALIAS_NODES",
    "MAX_DEPTH",
    "YamlDoc",
    "load_yaml",
    "load_yaml_file",
    "resolve_plain",
]

#: Deepest nesting accepted (block or flow), in containers.
MAX_DEPTH = 100_000
#: Aliases may expand a document to at most this many times its own node count …
ALIAS_FACTOR = 100
#: … and add at most this many nodes.
ALIAS_NODES = 1_000_000
#: libyaml re-checks every open flow level for each token, so a scan costs about
#: (tokens x flow depth) x ~3 ns. The sum of the flow depth over all nodes is capped at
#: FLOW_WORK + FLOW_WORK_PER_BYTE x the file size (~0.3 s of scanning, plus what a file
#: nested as deep as the fast path allows could need: at most 64 levels x one node per
#: byte, doubled), so deeply nested flow collections are refused after about 14,000 levels
#: instead of taking minutes, and nothing the fast path accepts is refused here. Ordinary
#: files stay far below it (a 20 MB scene with flow lists: ~10^7).
FLOW_WORK = 100_000_000
FLOW_WORK_PER_BYTE = 128
#: Sources smaller than this skip the fast path (the exact loader takes milliseconds there
#: and rapidyaml's import would cost more than it saves).
FAST_MIN_BYTES = 64 * 1024

_TAG = "tag:yaml.org,2002:"
_NOKEY = object()  # "the next scalar of this mapping is a key"
_OPEN = object()  # an anchor whose node is still being built


# --------------------------------------------------------------------------------------
# YAML 1.2 core schema
# --------------------------------------------------------------------------------------

_INF, _NAN = float("inf"), float("nan")
#: Plain scalars whose value is not a number: every null/bool spelling, inf and nan.
_WORDS: dict[str, Any] = {"": None, "~": None, "null": None, "Null": None, "NULL": None}
_WORDS.update(dict.fromkeys(("true", "True", "TRUE"), True))
_WORDS.update(dict.fromkeys(("false", "False", "FALSE"), False))
for _s in (".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF"):
    _WORDS[_s] = _INF
for _s in ("-.inf", "-.Inf", "-.INF"):
    _WORDS[_s] = -_INF
for _s in (".nan", ".NaN", ".NAN"):
    _WORDS[_s] = _NAN
#: First characters of a plain scalar that may be a number.
_NUM_START = frozenset("0123456789+-.")
#: The characters of a core decimal int or float.
_NUM_CHARS = "0123456789+-.eE"
#: Octal and hexadecimal ints (core schema: no sign).
_RADIX = frozenset(("0o", "0x"))
_NUMBER = re.compile(r"0o([0-7]+)|0x([0-9a-fA-F]+)")


def resolve_plain(value: str) -> Any:
    """The YAML 1.2 core-schema value of a plain scalar (see the module docstring).

    Numbers: Python's float() grammar restricted to ASCII digits, sign, dot and exponent
    (no ``_``, no ``inf``/``nan`` words) is exactly the core float grammar; without a dot
    or an exponent it is the core int grammar ``[-+]?[0-9]+``. The exact loader inlines
    this function."""
    r = _WORDS.get(value, _NOKEY)
    if r is not _NOKEY:
        return r
    if value[:1] in _NUM_START:
        try:
            f = float(value)
        except ValueError:
            if value[:2] in _RADIX:
                m = _NUMBER.fullmatch(value)
                if m is not None:
                    return int(m.group(m.lastindex), 8 if value[1] == "o" else 16)
            return value
        if not value.strip(_NUM_CHARS):
            if "." in value or "e" in value or "E" in value:
                return f
            return int(value)
    return value


def _tag_name(tag: str) -> str:
    return "!!" + tag[len(_TAG) :] if tag.startswith(_TAG) else tag


def _resolve_tagged(value: str, tag: str) -> Any:
    """The value of an explicitly tagged scalar; ValueError (with a message) if it does not
    fit its tag or the tag is not supported."""
    if tag == "!" or tag == _TAG + "str":
        return value
    kind = tag[len(_TAG) :] if tag.startswith(_TAG) else None
    if kind not in ("int", "float", "bool", "null"):
        raise ValueError(
            f"unsupported tag {_tag_name(tag)} (supported: !!str, !!int, !!float, "
            "!!bool, !!null, !!map, !!seq)"
        )
    r = resolve_plain(value)
    ok = {
        "int": type(r) is int,
        "float": type(r) in (int, float),
        "bool": type(r) is bool,
        "null": r is None,
    }[kind]
    if not ok:
        raise ValueError(f"{value!r} is not a valid !!{kind}")
    return float(r) if kind == "float" else r


# --------------------------------------------------------------------------------------
# The document
# --------------------------------------------------------------------------------------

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
            self._exact, self._root_pos, self._shadows = _load_exact(self._src, self.name)
            self._src = None
        assert self._root_pos is not None
        return self._exact, self._root_pos, self._shadows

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


# --------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------


def load_yaml(source: str | bytes, name: str, *, fast: bool | None = None) -> YamlDoc:
    """Parse one YAML 1.2 document; `name` is the file name used in error messages.

    ``fast=None`` (default) tries the rapidyaml fast path for sources of at least
    ``FAST_MIN_BYTES``; ``True`` tries it whatever the size; ``False`` uses only the
    exact loader. The data is the same either way. Raises XformtreeError (see the module
    docstring for what is refused).
    """
    src = _as_utf8(source, name)
    if fast is None:
        fast = len(src) >= FAST_MIN_BYTES
    declined = None
    if fast:
        with gc_paused():
            data, declined = _fast_load(src)
        if declined is None:
            return YamlDoc(data, name, loader="fast", src=src)
    data, root_pos, shadows = _load_exact(src, name)
    return YamlDoc(
        data, name, loader="exact", declined=declined, root_pos=root_pos, shadows=shadows
    )


def load_yaml_file(path: str | os.PathLike[str], *, fast: bool | None = None) -> YamlDoc:
    """Read and parse a YAML file (bytes, decoded as UTF-8); messages name `path` as given."""
    with open(path, "rb") as f:
        src = f.read()
    return load_yaml(src, os.fspath(path), fast=fast)


# --------------------------------------------------------------------------------------
# Text checks shared by both loaders
# --------------------------------------------------------------------------------------

#: libyaml's line breaks (YAML 1.1: NEL, LS and PS are breaks too).
_BREAK = re.compile(r"\r\n|[\r\n\x85\u2028\u2029]")


def _line_col(src: bytes, offset: int) -> tuple[int, int]:
    """1-based (line, col) of byte `offset`, counted as libyaml counts (characters)."""
    prefix = src[:offset].decode("utf-8", errors="replace")
    line, start = 1, 0
    for m in _BREAK.finditer(prefix):
        line, start = line + 1, m.end()
    return line, len(prefix) - start + 1


def _as_utf8(source: str | bytes, name: str) -> bytes:
    """The source as UTF-8 bytes, validated (invalid UTF-8 is an error at its position)."""
    if isinstance(source, str):
        try:
            return source.encode("utf-8")
        except UnicodeEncodeError as e:  # lone surrogates
            src = source[: e.start].encode("utf-8")
            line, col = _line_col(src, len(src))
            raise XformtreeError(
                f"invalid character U+{ord(source[e.start]):04X} (a lone surrogate)",
                file=name,
                line=line,
                col=col,
            ) from None
    src = bytes(source)
    if not src.isascii():
        try:
            src.decode("utf-8")
        except UnicodeDecodeError as e:
            line, col = _line_col(src, e.start)
            raise XformtreeError(
                f"invalid UTF-8 (byte 0x{src[e.start]:02x}); YAML files must be UTF-8",
                file=name,
                line=line,
                col=col,
            ) from None
    return src


# --------------------------------------------------------------------------------------
# The exact loader: libyaml events
# --------------------------------------------------------------------------------------

_nest_lock = threading.Lock()


def _libyaml_nest_api() -> tuple[Any, Any] | None:
    """libyaml's (get, set) of its global nesting limit (1000 by default; we need more),
    from the libyaml linked into PyYAML's extension, or None."""
    if _CParser is None:
        return None
    try:
        lib = ctypes.CDLL(sys.modules[_CParser.__module__].__file__)
        get, set_ = lib.yaml_get_max_nest_level, lib.yaml_set_max_nest_level
    except (OSError, AttributeError):  # pragma: no cover - older libyaml: no limit
        return None
    get.restype, get.argtypes = ctypes.c_int, []
    set_.restype, set_.argtypes = None, [ctypes.c_int]
    return get, set_


_NEST_API = _libyaml_nest_api()


@contextmanager
def _nesting_limit(depth: int) -> Iterator[None]:
    """Set libyaml's nesting limit for the duration (process-wide; restored after)."""
    if _NEST_API is None:
        yield
        return
    get, set_ = _NEST_API
    with _nest_lock:
        old = get()
        set_(depth)
        try:
            yield
        finally:
            set_(old)


def _parser(src: bytes) -> Any:
    if _CParser is not None:
        return _CParser(src)
    return yaml.SafeLoader(src)  # pragma: no cover - pure-Python events, same marks


def _fail(name: str, mark: Any, message: str) -> XformtreeError:
    return XformtreeError(message, file=name, line=mark.line + 1, col=mark.column + 1)


def _syntax_error(e: yaml.YAMLError, src: bytes, name: str) -> XformtreeError:
    """libyaml's error as one located line."""
    if isinstance(e, yaml.MarkedYAMLError) and e.problem_mark is not None:
        mark = e.problem_mark
        problem = e.problem or "malformed YAML"
        if "maximum nesting depth" in problem:
            problem = f"nested deeper than {MAX_DEPTH} levels"
        msg = f"malformed YAML: {problem}"
        if e.context:
            msg += f" ({e.context}"
            cm = e.context_mark
            if cm is not None and (cm.line, cm.column) != (mark.line, mark.column):
                msg += f" started at line {cm.line + 1}, column {cm.column + 1}"
            msg += ")"
        return _fail(name, mark, msg)
    if isinstance(e, yaml.reader.ReaderError):
        line, col = _line_col(src, e.position)
        what = f"#x{e.character:04x}" if isinstance(e.character, int) else repr(e.character)
        return XformtreeError(
            f"invalid character {what}: {e.reason}", file=name, line=line, col=col
        )
    return XformtreeError(f"malformed YAML: {e}", file=name)  # pragma: no cover


def _load_exact(src: bytes, name: str) -> tuple[Any, int, dict]:
    """(data, root position, {id(container): (value positions, key positions or None)}).

    Positions are packed ``line << 32 | column`` (0-based, as libyaml's marks)."""
    with _nesting_limit(MAX_DEPTH + 1), gc_paused():
        parser = _parser(src)
        try:
            budget = FLOW_WORK + FLOW_WORK_PER_BYTE * len(src)
            root, root_pos, shadows = _compose(parser, name, budget)
            if root is None and not shadows and _root_is_empty(src):
                # `---` (or `...`) and comments, no node: libyaml reads an empty scalar.
                raise XformtreeError(
                    "empty document: the file has no YAML content", file=name, line=1, col=1
                )
            return root, root_pos, shadows
        except yaml.YAMLError as e:
            raise _syntax_error(e, src, name) from None
        finally:
            dispose = getattr(parser, "dispose", None)
            if dispose is not None:
                dispose()


def _root_is_empty(src: bytes) -> bool:
    """Whether the (single-scalar) document's root is an empty plain scalar."""
    parser = _parser(src)
    ev = parser.get_event()
    while ev.__class__ is not ScalarEvent:
        ev = parser.get_event()
    return ev.value == "" and bool(ev.implicit[0])


def _compose(parser: Any, name: str, budget: int) -> tuple[Any, int, dict]:
    get = parser.get_event
    get()  # StreamStartEvent
    ev = get()
    if ev.__class__ is StreamEndEvent:
        raise XformtreeError(
            "empty document: the file has no YAML content", file=name, line=1, col=1
        )

    holder: list[Any] = []  # the root goes in here: a one-element pseudo-list
    hpos: list[int] = []
    shadows: dict[int, tuple[Any, list[int], list[int] | None]] = {}
    anchors: dict[str, Any] = {}
    stack: list[tuple[Any, ...]] = []
    cur: Any = holder
    pos: list[int] = hpos
    kpos: list[int] | None = None
    is_map = False
    key: Any = _NOKEY
    kp = 0
    count = 0  # nodes in the event stream (the document's own size)
    extra = 0  # nodes added by aliases
    biggest_alias: tuple[int, Any] | None = None
    depth = fdepth = 0  # open containers, open flow containers
    work = 0  # sum over events of the flow depth (see FLOW_WORK)
    last = 0  # `count` when `work` was last brought up to date
    check_at = 1 << 62  # next `count` at which the flow work must be re-checked

    words = _WORDS
    num_start = _NUM_START
    num_chars = _NUM_CHARS
    number = _NUMBER.fullmatch

    while True:
        ev = get()
        cls = ev.__class__
        if cls is ScalarEvent:
            count += 1
            v = ev.value
            if ev.implicit[0]:  # plain, untagged (or `!`): the core schema (see resolve_plain)
                r = words.get(v, _NOKEY)
                if r is not _NOKEY:
                    v = r
                elif v[:1] in num_start:
                    try:
                        f = float(v)
                    except ValueError:
                        if v[:2] in _RADIX:
                            m = number(v)
                            if m is not None:
                                v = int(m.group(m.lastindex), 8 if v[1] == "o" else 16)
                    else:
                        if not v.strip(num_chars):
                            if "." in v or "e" in v or "E" in v:
                                v = f
                            else:
                                try:
                                    v = int(v)
                                except ValueError:  # more than sys.get_int_max_str_digits()
                                    raise _fail(
                                        name, ev.start_mark, f"integer too long: {v[:20]}…"
                                    ) from None
                if v.__class__ is not str and ev.tag is not None:
                    v = ev.value  # `! 12`: libyaml calls it implicit, YAML 1.2 a string
            elif ev.tag is not None:
                try:
                    v = _resolve_tagged(v, ev.tag)
                except ValueError as e:
                    raise _fail(name, ev.start_mark, str(e)) from None
            if ev.anchor is not None:
                anchors[ev.anchor] = (v, 1)
            m = ev.start_mark
            p = (m.line << 32) | m.column
            if is_map:
                if key is _NOKEY:
                    key, kp = v, p
                    continue
                n = len(cur)
                cur[key] = v
                if len(cur) == n:
                    raise _duplicate(name, cur, kpos, key, kp)
                kpos.append(kp)
                pos.append(p)
                key = _NOKEY
            else:
                cur.append(v)
                pos.append(p)
            if count >= check_at:
                work += fdepth * (count - last)
                last = count
                check_at = _next_check(work, fdepth, count, budget, name, ev)
        elif cls is MappingStartEvent or cls is SequenceStartEvent:
            count += 1
            depth += 1
            m = ev.start_mark
            p = (m.line << 32) | m.column
            if cls is MappingStartEvent:
                new: Any = {}
                newk: list[int] | None = []
                ok_tag = "map"
            else:
                new, newk, ok_tag = [], None, "seq"
            tag = ev.tag
            if tag is not None and tag != "!" and tag != _TAG + ok_tag:
                raise _fail(
                    name,
                    m,
                    f"unsupported tag {_tag_name(tag)} on a "
                    f"{'mapping' if ok_tag == 'map' else 'sequence'}",
                )
            newp: list[int] = []
            shadows[id(new)] = (new, newp, newk)
            if is_map:
                if key is _NOKEY:
                    raise _fail(
                        name,
                        m,
                        "a mapping key must be a scalar, not a "
                        f"{'mapping' if ok_tag == 'map' else 'sequence'}",
                    )
                n = len(cur)
                cur[key] = new
                if len(cur) == n:
                    raise _duplicate(name, cur, kpos, key, kp)
                kpos.append(kp)
                pos.append(p)
                key = _NOKEY
            else:
                cur.append(new)
                pos.append(p)
            anchor = ev.anchor
            if anchor is not None:
                anchors[anchor] = _OPEN
                anchor = (anchor, count + extra - 1)
            # flow depth bookkeeping (libyaml's scan cost, see FLOW_WORK)
            work += fdepth * (count - last)
            last = count
            flow = ev.flow_style
            if flow:
                fdepth += 1
            stack.append((cur, pos, kpos, is_map, anchor, flow))
            cur, pos, kpos, is_map = new, newp, newk, newk is not None
            if depth > MAX_DEPTH:
                raise _fail(name, m, f"nested deeper than {MAX_DEPTH} levels")
            check_at = _next_check(work, fdepth, count, budget, name, ev)
        elif cls is MappingEndEvent or cls is SequenceEndEvent:
            done = cur
            cur, pos, kpos, is_map, anchor, flow = stack.pop()
            key = _NOKEY
            depth -= 1
            work += fdepth * (count - last)
            last = count
            if flow:
                fdepth -= 1
            if anchor is not None:
                anchors[anchor[0]] = (done, count + extra - anchor[1])
            check_at = _next_check(work, fdepth, count, budget, name, ev)
        elif cls is AliasEvent:
            count += 1
            m = ev.start_mark
            target = anchors.get(ev.anchor)
            if target is None:
                raise _fail(
                    name, m, f"unknown alias *{ev.anchor} (no anchor &{ev.anchor} before it)"
                )
            if target is _OPEN:
                raise _fail(name, m, f"alias *{ev.anchor} refers to a node that contains it")
            v, size = target
            extra += size - 1
            if biggest_alias is None or size > biggest_alias[0]:
                biggest_alias = (size, m)
            if extra > ALIAS_NODES:
                raise _fail(
                    name,
                    m,
                    f"aliases expand this document by more than "
                    f"{ALIAS_NODES:,} nodes (an alias bomb?); refused",
                )
            p = (m.line << 32) | m.column
            if is_map:
                if key is _NOKEY:
                    if type(v) is dict or type(v) is list:
                        raise _fail(
                            name,
                            m,
                            f"a mapping key must be a scalar, but *{ev.anchor} is a collection",
                        )
                    key, kp = v, p
                    continue
                n = len(cur)
                cur[key] = v
                if len(cur) == n:
                    raise _duplicate(name, cur, kpos, key, kp)
                kpos.append(kp)
                pos.append(p)
                key = _NOKEY
            else:
                cur.append(v)
                pos.append(p)
            if count >= check_at:
                work += fdepth * (count - last)
                last = count
                check_at = _next_check(work, fdepth, count, budget, name, ev)
        elif cls is DocumentEndEvent:
            break
        # DocumentStartEvent cannot occur here (libyaml ends a document first)

    ev = get()
    if ev.__class__ is DocumentStartEvent:
        raise _fail(
            name,
            ev.start_mark,
            "a second YAML document starts here; a scene file holds exactly one",
        )
    root = holder[0]
    root_pos = hpos[0]
    if extra > (ALIAS_FACTOR - 1) * count:
        assert biggest_alias is not None
        raise _fail(
            name,
            biggest_alias[1],
            f"aliases expand this document to "
            f"{count + extra:,} nodes, more than {ALIAS_FACTOR}x its own {count:,} "
            "(an alias bomb?); refused",
        )
    return root, root_pos, shadows


def _next_check(work: int, fdepth: int, count: int, budget: int, name: str, ev: Any) -> int:
    """The `count` at which the flow work must be re-checked; raises when over budget."""
    if work > budget:
        raise _fail(
            name,
            ev.start_mark,
            "flow collections nested too deeply for a file this "
            f"size ({fdepth} levels here); use block style for deep nesting",
        )
    if fdepth == 0:
        return 1 << 62
    return count + (budget - work) // fdepth + 1


def _duplicate(name: str, mapping: dict, kpos: list[int], key: Any, kp: int) -> XformtreeError:
    i = _key_index(mapping, key)
    first = f" (first at line {(kpos[i] >> 32) + 1}, column {(kpos[i] & 0xFFFFFFFF) + 1})"
    line, col = _unpack(kp)
    return XformtreeError(
        f"duplicate key {key!r}{first if i is not None else ''}", file=name, line=line, col=col
    )


# --------------------------------------------------------------------------------------
# The fast path: rapidyaml -> JSON -> json.loads
# --------------------------------------------------------------------------------------


class _Decline(Exception):
    pass


#: Source features the fast path leaves to the exact loader (a match declines; a false
#: alarm, e.g. inside a quoted string, only costs speed):
#: - `& * !` at the start of a token: anchors, aliases, tags (rapidyaml's JSON ignores
#:   tags and does not resolve aliases); `@` and backquote there (reserved: libyaml refuses
#:   them, rapidyaml reads a string). Inside comments they are fine (see _in_comment).
_INDICATOR = re.compile(rb"(?<![^ \n\r\[\]{},:])[&*!@`]")
_INDICATOR_CHARS = (b"&", b"*", b"!", b"@", b"`")
#: - a tab (libyaml refuses tabs in indentation, rapidyaml may not), control characters;
_SOURCE_BYTES = re.compile(rb"[\t\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
#: - a CR that is not part of a CRLF (CRLF line breaks are rewritten as LF for rapidyaml,
#:   which folds `[\r\na\r\n\r\n]` to "a "; YAML normalises line breaks in content to LF,
#:   so the data is the same);
#: - `---`, `...` or `%` at the start of a line: several documents, or directives (one
#:   leading `---` after nothing but comments is fine, see _leading_marker);
_SOURCE_LINES = re.compile(rb"\n(?:---|\.\.\.|%)")
#: - C1 controls and NEL, LS, PS (line breaks to libyaml, not to rapidyaml), a BOM that is
#:   not the first character, U+FFFE/U+FFFF.
_SOURCE_UNICODE = re.compile(rb"\xc2[\x80-\x9f]|\xe2\x80[\xa8\xa9]|\xef\xbb\xbf|\xef\xbf[\xbe\xbf]")
#: - a comment after a block scalar header (`key: | # note`): rapidyaml reads a `-` or a
#:   digit in that comment as a chomping or indentation indicator;
_BLOCK_HEADER_COMMENT = re.compile(rb"[|>][-+0-9]*[ ]*#")
#: Lines before a leading `---` that carry nothing: blank or comment.
_NOTHING = re.compile(rb"(?:[ ]*(?:#[^\n]*)?\r?\n)*")

#: JSON string tokens whose content YAML 1.2 core would not read as that string if it came
#: from a plain scalar — rapidyaml writes `True`, `~`, `0x1F`, `0o17`, `01`, `.inf` … (and
#: plain `inf`/`nan` as ".inf"/".nan") as JSON strings, and every mapping key as a JSON
#: string (`1:` or `true:` keys) — plus the empty string (an empty key `: x`, which libyaml
#: refuses). Quoted YAML strings with such content decline too (rare; only costs speed).
_JSON_DECLINE = re.compile(
    r'"(?:|~|null|Null|NULL|true|True|TRUE|false|False|FALSE'
    r"|[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+"
    r"|[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
    r'|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))"'
)
#: A key token followed by whitespace before its colon (rapidyaml writes `"key": `; the
#: duplicate-key count below relies on that).
_JSON_SPACED_KEY = re.compile(r'"\s+:')


def _in_comment(src: bytes, i: int) -> bool:
    """Whether byte `i` can only be comment or scalar content, never live syntax: a `#`
    at the start of its line or after a space comes before it on the line, with no quote
    character in between. (Outside scalars that `#` starts a comment; inside a quoted
    scalar, the scalar cannot close before `i` without a quote; inside a block scalar the
    whole line is content. So the answer is right whatever the state at the line start.)"""
    start = src.rfind(b"\n", 0, i) + 1
    j = i
    while True:
        j = src.rfind(b"#", start, j)
        if j < 0:
            return False
        if j == start or src[j - 1] in b" \r":
            break
    return src.find(b'"', j, i) < 0 and src.find(b"'", j, i) < 0


def _source_decline(body: bytes) -> tuple[str | None, bool]:
    """(why the fast path must decline or None, whether there is one leading `---`)."""
    m = _SOURCE_BYTES.search(body)
    if m is not None:
        return f"source has {m.group()!r}", False
    if any(c in body for c in _INDICATOR_CHARS):
        for m in _INDICATOR.finditer(body):
            if not _in_comment(body, m.start()):
                return f"source has {m.group().decode()!r} at the start of a token", False
    if b"\r" in body:
        return "source has a CR not followed by LF", False
    if not body.isascii():
        m = _SOURCE_UNICODE.search(body)
        if m is not None:
            return f"source has {m.group().decode('utf-8')!r}", False
    if (b"|" in body or b">" in body) and _BLOCK_HEADER_COMMENT.search(body):
        return "source has a comment after a block scalar header", False
    if not body.endswith(b"\n") and (b"|" in body or b">" in body):
        # a block scalar may end the file without a line break: rapidyaml adds one
        return "source has a block scalar indicator and no final line break", False
    lead = _NOTHING.match(body).end()
    leading = body.startswith(b"---", lead) and body[lead + 3 : lead + 4] in (
        b"",
        b" ",
        b"\n",
        b"\r",
    )
    first = lead + 3 if leading else 0
    if body.startswith((b"---", b"...", b"%")) and not leading:
        return "source has a document marker or a directive", False
    m = _SOURCE_LINES.search(body, first)
    if m is not None:
        return "source has a document marker or a directive", False
    return None, leading


_ryml_lock = threading.Lock()
_ryml: Any = None


def _import_ryml() -> Any:
    global _ryml
    if _ryml is None:
        try:
            import ryml
        except ImportError:
            _ryml = False
        else:
            _ryml = ryml
    return _ryml


@contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence file descriptor 2: rapidyaml prints its parse errors there before raising
    (the exact loader then reports the error properly). Process-wide while it lasts."""
    try:
        sys.stderr.flush()
    except (AttributeError, ValueError, OSError):
        pass
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _no_constant(name: str) -> Any:
    raise _Decline(f"JSON constant {name}")


#: Nesting the fast path validates with libyaml (rapidyaml's JSON emitter stops at 64).
_FAST_DEPTH = 64


def _libyaml_accepts(src: bytes) -> str | None:
    """None if libyaml parses `src` (events only, in C: no Python objects), else why not.

    rapidyaml accepts some text libyaml refuses (`name: ]x`, `[x:]`, `[%0]` …); running
    libyaml's parser first leaves every syntax error to the exact loader, which reports it
    as CSafeLoader would. The nesting limit is kept at rapidyaml's emitter depth, which
    also bounds libyaml's flow-depth-dependent scan cost here (see FLOW_WORK)."""
    if _CParser is None:  # pragma: no cover
        return "libyaml is not available"
    with _nesting_limit(_FAST_DEPTH):
        try:
            _CParser(src).raw_parse()
        except yaml.YAMLError as e:
            return f"libyaml: {type(e).__name__}"
    return None


def _fast_load(src: bytes) -> tuple[Any, str | None]:
    """(data, None) from rapidyaml, or (None, why it declined).

    Declines (the exact loader then decides, errors included), in this order, when:
    1. rapidyaml is not importable;
    2. the source (after a BOM, CRLF rewritten as LF) has, per _source_decline: `& * ! @`
       or a backquote at the start of a token outside a comment (anchors, aliases, tags,
       reserved indicators), a tab, a control character, a lone CR, NEL/LS/PS, U+FFFE/
       U+FFFF or an inner BOM, a comment after a block scalar header, a block scalar
       indicator with no final line break, or `---`/`...`/`%` starting a line (several
       documents, directives) other than one leading `---`;
    3. libyaml's own parser (events in C, no objects) refuses the text or finds it nested
       deeper than 64 levels (see _libyaml_accepts): every syntax error is the exact
       loader's to report;
    4. rapidyaml refuses the text or cannot emit it as JSON (nesting past its emitter's 64
       levels, an empty document, a non-scalar key), or reads a stream of documents;
    5. the JSON has an escaped quote (a string with a quote or ending in a backslash), a
       string that YAML 1.2 core would read otherwise if it came from a plain scalar
       (``_JSON_DECLINE``, which also covers every non-string key), the empty string, a
       string starting with ``?`` (a flow key to libyaml) or ending with a line break, or
       a key spaced from its colon;
    6. ``json.loads`` refuses the JSON (``+1``, ``1.e5``, ``-nan``: rapidyaml copies some
       plain scalars verbatim), meets NaN/Infinity constants or nesting past the recursion
       limit; or fewer keys arrive than the JSON has (a duplicate key);
    7. the document is a scalar (or null), not a mapping or a list.
    What remains: plain scalars rapidyaml writes as JSON numbers/true/false/null, which
    YAML 1.2 core reads identically (every JSON number is a core int or float, and
    rapidyaml rewrites ``1.`` and ``.5`` as ``1.0``/``0.5``), and strings, which are strings
    in both. tests/test_yamlio.py checks this against the exact loader on random documents.
    """
    ryml = _import_ryml()
    if not ryml:
        return None, "rapidyaml is not installed"
    body = src[3:] if src.startswith(b"\xef\xbb\xbf") else src
    if b"\r" in body:
        body = body.replace(b"\r\n", b"\n")  # a lone CR left over declines below
    why, leading = _source_decline(body)
    if why is not None:
        return None, why
    why = _libyaml_accepts(src)
    if why is not None:
        return None, why
    try:
        with _ryml_lock, _quiet_stderr():
            tree = ryml.parse_in_arena(body)
            node = tree.root_id()
            if leading:  # `--- …`: a stream of one document
                if not tree.is_stream(node) or tree.num_children(node) != 1:
                    return None, "rapidyaml did not read one document"
                node = tree.first_child(node)
            elif tree.is_stream(node):
                return None, "rapidyaml read a stream"
            text = ryml.emit_json_malloc(tree, node)
            del tree
    except Exception as e:  # rapidyaml's own exceptions, TypeError on an empty tree, …
        return None, f"rapidyaml: {type(e).__name__}"
    if not isinstance(text, str):
        return None, "rapidyaml emitted no JSON"
    if '\\"' in text:
        return None, 'JSON has \\" (a string with a quote or a trailing backslash)'
    m = _JSON_DECLINE.search(text)
    if m is not None:
        return None, f"JSON has {m.group()} (YAML 1.2 may read it otherwise)"
    if '"?' in text:  # `[?x]`: a key to libyaml (YAML 1.1 flow rules), "?x" to rapidyaml
        return None, "JSON has a string starting with '?'"
    if '\\n"' in text:  # `{\na\n\n}`: rapidyaml keeps a line break libyaml folds away
        return None, "JSON has a string ending with a line break"
    if _JSON_SPACED_KEY.search(text):
        return None, "JSON has a key spaced from its colon"
    n_keys = 0

    def count_keys(obj: dict[str, Any]) -> dict[str, Any]:
        nonlocal n_keys
        n_keys += len(obj)
        return obj

    try:
        data = json.loads(text, object_hook=count_keys, parse_constant=_no_constant)
    except _Decline as e:
        return None, str(e)
    except (ValueError, RecursionError) as e:
        return None, f"JSON: {type(e).__name__}"
    # With no escaped quote in the text every `"` delimits a token, so `":` follows keys
    # only: one per key written. json.loads keeps the last of duplicate keys.
    if n_keys != text.count('":'):
        return None, "duplicate key"
    if type(data) is not dict and type(data) is not list:
        # `---` and nothing, `null`, a top-level block scalar (`--- |` then `# x` at column
        # 1: a comment to libyaml, content to rapidyaml): not a scene; the exact loader
        # decides
        return None, "the document is a scalar"
    return data, None
