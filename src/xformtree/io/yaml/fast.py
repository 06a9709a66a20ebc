"""The YAML fast path: libyaml checks the text (in C, no Python objects), rapidyaml parses
it and emits JSON, ``json.loads`` builds the data. It declines, handing the text to the
exact loader, wherever rapidyaml's reading could differ from libyaml's (see
:func:`_fast_load`)."""

from __future__ import annotations

import json
import os
import re
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import yaml

from .exact import _CParser, _nesting_limit

__all__ = ["CHUNK_BYTES", "FAST_DEPTH"]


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
FAST_DEPTH = 64


def _libyaml_accepts(src: bytes) -> str | None:
    """None if libyaml parses `src` (events only, in C: no Python objects), else why not.

    rapidyaml accepts some text libyaml refuses (`name: ]x`, `[x:]`, `[%0]` …); running
    libyaml's parser first leaves every syntax error to the exact loader, which reports it
    as CSafeLoader would. The nesting limit is kept at rapidyaml's emitter depth, which
    also bounds libyaml's flow-depth-dependent scan cost here (see FLOW_WORK)."""
    if _CParser is None:  # pragma: no cover
        return "libyaml is not available"
    with _nesting_limit(FAST_DEPTH):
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
    if len(body) >= 2 * CHUNK_BYTES and not leading:
        parts = _frames_parts(body)
        if parts is not None:
            data, why = _chunked(ryml, body, *parts)
            if why is None or why != _NO_SPLIT:
                return data, why
    return _one_part(ryml, body, leading)


def _node_estimate(body: bytes) -> int:
    """About the number of nodes rapidyaml makes of ``body``, a little over (one per line,
    flow element and collection, two per block sequence item)."""
    n = body.count(b"\n") + body.count(b",") + body.count(b"- ")
    return n + 2 * (body.count(b"[") + body.count(b"{")) + 64


def _one_part(ryml: Any, body: bytes, leading: bool) -> tuple[Any, str | None]:
    """rapidyaml -> JSON -> data for one document (rules 4 to 7 of :func:`_fast_load`)."""
    try:
        with _ryml_lock, _quiet_stderr():
            tree = ryml.Tree()
            tree.reserve(_node_estimate(body))  # growing the tree costs more than parsing
            ryml.parse_in_arena(body, tree=tree)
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


# --------------------------------------------------------------------------------------
# Big scenes: the top-level `frames:` block sequence in chunks


#: Sources of at least twice this size have the items of their top-level ``frames:`` block
#: sequence parsed in chunks of about this many bytes (one rapidyaml tree per chunk: the
#: tree of a whole 100 MB file takes ~2 GB, and growing it costs more than parsing).
CHUNK_BYTES = 4 << 20

_NO_SPLIT = "the frames list cannot be split"
_FRAMES_KEY = re.compile(rb"frames:[ ]*(?:#[^\n]*)?\n")


def _frames_parts(body: bytes) -> tuple[int, int, list[int]] | None:
    """(start, end, item starts) of the items of the top-level ``frames:`` block sequence,
    or None when the text is not laid out so that they can be parsed apart.

    The text has passed libyaml's parser and :func:`_source_decline` (no anchors, tags,
    tabs, several documents). A line at the items' indentation k starting with ``- `` is
    then a new item, whatever came before: block scalars and multi-line plain scalars of an
    item are indented deeper than k, and libyaml allows no block entry inside a flow
    collection. What could still span items, a multi-line quoted scalar or flow collection,
    is ruled out: no quote in the items, brackets balanced in each chunk.
    """
    at = 0 if body.startswith(b"frames:") else body.find(b"\nframes:") + 1
    if at == 0 and not body.startswith(b"frames:") or body.find(b"\nframes:", at) >= 0:
        return None  # no top-level `frames:` key, or more than one
    m = _FRAMES_KEY.match(body, at)
    if m is None:
        return None
    start = _NOTHING.match(body, m.end()).end()  # type: ignore[union-attr]
    first = re.compile(rb"( *)-[ \n]").match(body, start)
    if first is None:
        return None
    k = len(first.group(1))
    item = b" " * k + rb"-[ \n]"
    ends = re.compile(rb"\n(?!" + item + b"|" + b" " * (k + 1) + rb"| *(?:#|\n|\Z))")
    e = ends.search(body, start)
    end = len(body) if e is None else e.start() + 1
    if body.find(b'"', start, end) >= 0 or body.find(b"'", start, end) >= 0:
        return None
    starts = [start]
    next_item = re.compile(rb"\n" + item)
    target = start + CHUNK_BYTES
    while target < end - CHUNK_BYTES // 2:
        n = next_item.search(body, target, end)
        if n is None:
            break
        starts.append(n.start() + 1)
        target = n.start() + 1 + CHUNK_BYTES
    if len(starts) < 2:
        return None
    return start, end, starts


def _chunked(
    ryml: Any, body: bytes, start: int, end: int, starts: list[int]
) -> tuple[Any, str | None]:
    """The document with its frames items parsed chunk by chunk: the rest (``frames:``
    then null) as one document, each chunk as a sequence; ``(None, _NO_SPLIT)`` when a part
    is not what the split promised (the caller parses the whole text instead)."""
    pairs = list(zip(starts, [*starts[1:], end], strict=True))
    for a, b in pairs:
        brackets = body.count(b"[", a, b) - body.count(b"]", a, b)
        if brackets or body.count(b"{", a, b) != body.count(b"}", a, b):
            return None, _NO_SPLIT
    head, why = _one_part(ryml, body[:start] + body[end:], False)
    if why is not None:
        return None, why
    if type(head) is not dict or "frames" not in head or head["frames"] is not None:
        return None, _NO_SPLIT
    items: list[Any] = []
    for a, b in pairs:
        part, why = _one_part(ryml, body[a:b], False)
        if why is not None:
            return None, why
        if type(part) is not list:
            return None, _NO_SPLIT
        items += part
    head["frames"] = items
    return head, None
