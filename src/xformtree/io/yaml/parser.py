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

- the exact loader (the reference, :mod:`.exact`) consumes libyaml's event stream
  (``yaml._yaml.CParser``) in one iterative loop that builds the data and records, per
  container, the (line, column) of each value and key. No recursion: any depth up to the
  limit above. Aliased nodes are shared, as PyYAML does (no copies, bounded memory).
- the fast path (:mod:`.fast`) checks the text with libyaml's parser in C (no Python
  objects), parses it with rapidyaml, emits JSON and reads that with ``json.loads``
  (duplicate keys counted).
  rapidyaml differs from libyaml in places (it is laxer, drops tags, does not resolve
  aliases, writes some scalars differently), so the fast path declines, handing the text to
  the exact loader, wherever a rule in :func:`_fast_load` cannot rule a difference out;
  tests/test_yamlio.py checks the two against each other on random and mutated documents.
  Its documents compute locations lazily: the first ``loc()``/``error()`` runs the exact
  loader on the kept text.

:mod:`.locations` holds :class:`YamlDoc` and the location code both share,
:mod:`.core_schema` the scalar resolution. Locations are expensive only where they are
used: callers should keep *paths* and ask ``loc()`` when they report something.

Process-wide effects while a load runs (each restored afterwards): libyaml's global nesting
limit is raised from its default 1000 (a lock serialises loads); the cyclic garbage
collector is paused; during the rapidyaml call, file descriptor 2 points at /dev/null
(rapidyaml prints its parse errors there before raising).
"""

from __future__ import annotations

import os

from xformtree.errors import XformtreeError

from ..files import special_kind
from ..gcpause import gc_paused
from .core_schema import resolve_plain
from .exact import (
    ALIAS_FACTOR,
    ALIAS_NODES,
    FLOW_FREE,
    FLOW_WORK,
    MAX_DEPTH,
    load_exact,
)
from .fast import _fast_load
from .locations import Path, YamlDoc, _line_col

__all__ = [
    "ALIAS_FACTOR",
    "ALIAS_NODES",
    "FAST_MIN_BYTES",
    "FLOW_FREE",
    "FLOW_WORK",
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "Path",
    "YamlDoc",
    "load_yaml",
    "load_yaml_file",
    "read_source",
    "resolve_plain",
]


#: Largest scene file read (bytes): 512 MiB, several times a 10^6-frame scene.
MAX_FILE_BYTES = 512 * 1024 * 1024
#: Sources smaller than this skip the fast path (the exact loader takes milliseconds there
#: and rapidyaml's import would cost more than it saves).
FAST_MIN_BYTES = 64 * 1024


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
    data, root_pos, shadows = load_exact(src, name)
    return YamlDoc(
        data, name, loader="exact", declined=declined, root_pos=root_pos, shadows=shadows
    )


def load_yaml_file(path: str | os.PathLike[str], *, fast: bool | None = None) -> YamlDoc:
    """Read and parse a YAML file (bytes, decoded as UTF-8); messages name `path` as given.

    Only a regular file (or a symlink to one) of at most ``MAX_FILE_BYTES`` is read: a
    device, a FIFO or a directory is refused before anything is read from it."""
    return load_yaml(read_source(path), os.fspath(path), fast=fast)


def read_source(path: str | os.PathLike[str], limit: int | None = None) -> bytes:
    """The bytes of the regular file `path`, at most `limit` (default ``MAX_FILE_BYTES``);
    another kind of file, or a bigger one, is an XformtreeError naming the file."""
    name = os.fspath(path)
    limit = MAX_FILE_BYTES if limit is None else limit
    _check_regular(os.stat(path).st_mode, name)  # OSError (missing file …) as open() raises
    # O_NONBLOCK: a FIFO swapped in after the stat must not block the open
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        _check_regular(st.st_mode, name)
        if st.st_size > limit:
            raise _too_big(name, limit)
        src = f.read(limit + 1)
    if len(src) > limit:  # grew since the stat
        raise _too_big(name, limit)
    return src


def _check_regular(mode: int, name: str) -> None:
    kind = special_kind(mode)
    if kind is not None:
        raise XformtreeError(f"not a regular file ({kind}): expected a YAML file", file=name)


def _too_big(name: str, limit: int) -> XformtreeError:
    mib = f" ({limit >> 20} MiB)" if limit >= 1 << 20 else ""
    return XformtreeError(f"file larger than {limit:,} bytes{mib}: refused", file=name)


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
