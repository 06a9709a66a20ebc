"""The exact YAML loader: libyaml's event stream (``yaml._yaml.CParser``) consumed in one
iterative loop that builds the data and records, per container, the (line, column) of each
value and key (see :mod:`xformtree.io.yaml.parser` for what it accepts and refuses).

No recursion: any depth up to ``MAX_DEPTH``. Aliased nodes are shared, as PyYAML does.
"""

from __future__ import annotations

import ctypes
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

from .core_schema import (
    _NOKEY,
    _NUM_CHARS,
    _NUM_START,
    _NUMBER,
    _RADIX,
    _TAG,
    _WORDS,
    _resolve_tagged,
    _tag_name,
)
from .locations import _duplicate, _fail, _line_col

try:  # libyaml's C parser, as bundled with PyYAML's wheels
    from yaml._yaml import CParser as _CParser
except ImportError:  # pragma: no cover - PyYAML built without libyaml
    _CParser = None

__all__ = ["ALIAS_FACTOR", "ALIAS_NODES", "FLOW_FREE", "FLOW_WORK", "MAX_DEPTH", "load_exact"]

#: Deepest nesting accepted (block or flow), in containers.
MAX_DEPTH = 100_000
#: Aliases may expand a document to at most this many times its own node count …
ALIAS_FACTOR = 100
#: … and add at most this many nodes.
ALIAS_NODES = 1_000_000
#: libyaml re-checks every open flow level for each token, so a scan costs about
#: (tokens x flow depth) x ~5 ns. Flow levels up to FLOW_FREE deep cost time linear in the
#: file (the fast path accepts as much); the levels past it are the superlinear part: their
#: sum over all nodes is capped at FLOW_WORK (well under a second of scanning), so deeply
#: nested flow collections are refused after about 14,000 levels, whatever the file size,
#: instead of taking minutes, and nothing the fast path accepts is refused here. Ordinary
#: files never open that many flow levels.
FLOW_WORK = 100_000_000
FLOW_FREE = 64

_OPEN = object()  # an anchor whose node is still being built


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


def load_exact(src: bytes, name: str) -> tuple[Any, int, dict]:
    """(data, root position, {id(container): (value positions, key positions or None)}).

    Positions are packed ``line << 32 | column`` (0-based, as libyaml's marks)."""
    with _nesting_limit(MAX_DEPTH + 1), gc_paused():
        parser = _parser(src)
        try:
            root, root_pos, shadows = _compose(parser, name, FLOW_WORK)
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
    xdepth = 0  # flow levels past FLOW_FREE
    free = FLOW_FREE
    work = 0  # sum over events of xdepth (see FLOW_WORK)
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
                work += xdepth * (count - last)
                last = count
                check_at = _next_check(work, xdepth, fdepth, count, budget, name, ev)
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
            work += xdepth * (count - last)
            last = count
            flow = ev.flow_style
            if flow:
                fdepth += 1
                if fdepth > free:
                    xdepth += 1
            stack.append((cur, pos, kpos, is_map, anchor, flow))
            cur, pos, kpos, is_map = new, newp, newk, newk is not None
            if depth > MAX_DEPTH:
                raise _fail(name, m, f"nested deeper than {MAX_DEPTH} levels")
            check_at = _next_check(work, xdepth, fdepth, count, budget, name, ev)
        elif cls is MappingEndEvent or cls is SequenceEndEvent:
            done = cur
            cur, pos, kpos, is_map, anchor, flow = stack.pop()
            key = _NOKEY
            depth -= 1
            work += xdepth * (count - last)
            last = count
            if flow:
                if fdepth > free:
                    xdepth -= 1
                fdepth -= 1
            if anchor is not None:
                anchors[anchor[0]] = (done, count + extra - anchor[1])
            check_at = _next_check(work, xdepth, fdepth, count, budget, name, ev)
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
                work += xdepth * (count - last)
                last = count
                check_at = _next_check(work, xdepth, fdepth, count, budget, name, ev)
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


def _next_check(
    work: int, xdepth: int, fdepth: int, count: int, budget: int, name: str, ev: Any
) -> int:
    """The `count` at which the flow work must be re-checked; raises when over budget."""
    if work > budget:
        raise _fail(
            name,
            ev.start_mark,
            f"flow collections nested too deeply ({fdepth} levels here); "
            "use block style for deep nesting",
        )
    if xdepth == 0:
        return 1 << 62
    return count + (budget - work) // xdepth + 1
