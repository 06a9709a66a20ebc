"""Scene readers, chosen by file extension.

A reader is one subpackage of :mod:`xformtree.io` whose ``__init__`` calls
:func:`register_reader` with its extensions and the ``module:function`` that loads a file
into a :class:`xformtree.scene.Scene`. The loader module is imported only when a file of
that format is read, so registering costs no heavy import (pxr, trimesh, pygltflib).

Every loader has the signature ``load(path, **options) -> Scene``; ``options`` are the
reader options it declared (``scene``, ``animation``, ``variants``, ``joints``, …). An
option given as None counts as not given; one that the format does not take is an error.
:func:`reader_options` sets options for every ``load`` in a block (a command line's flags
that apply to whatever scene it reads).
"""

from __future__ import annotations

import contextvars
import importlib
import os
import pkgutil
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import XformtreeError

if TYPE_CHECKING:
    from ..scene.model import Scene

__all__ = ["Reader", "load", "reader_for", "reader_options", "readers", "register_reader"]


@dataclass(frozen=True)
class Reader:
    """One scene format: its name, extensions (lowercase, with the dot), the loader as
    ``"module:function"``, and the reader options the loader accepts."""

    format: str
    extensions: tuple[str, ...]
    target: str
    options: frozenset[str] = frozenset()

    def loader(self) -> Callable[..., Scene]:
        module, _, attr = self.target.partition(":")
        return getattr(importlib.import_module(module), attr)  # type: ignore[no-any-return]


_BY_EXTENSION: dict[str, Reader] = {}
_DISCOVERED = False
_CONTEXT: contextvars.ContextVar[tuple[dict[str, Any], dict[str, Any]]] = contextvars.ContextVar(
    "xformtree_reader_options", default=({}, {})
)


@contextmanager
def reader_options(
    given: Mapping[str, Any] | None = None, fallback: Mapping[str, Any] | None = None
) -> Iterator[None]:
    """Options for every :func:`load` inside the block: ``given`` ones as if passed to
    ``load`` (a format that does not take one is an error), ``fallback`` ones only to the
    formats that take them. Options passed to ``load`` itself win; blocks nest (an inner
    block adds to the outer one's options)."""
    outer_given, outer_fallback = _CONTEXT.get()
    given = {**outer_given, **{k: v for k, v in (given or {}).items() if v is not None}}
    token = _CONTEXT.set((given, {**outer_fallback, **(fallback or {})}))
    try:
        yield
    finally:
        _CONTEXT.reset(token)


def register_reader(
    format: str, extensions: Iterable[str], target: str, *, options: Iterable[str] = ()
) -> Reader:
    """Register a scene format (called once, from the format's package ``__init__``)."""
    reader = Reader(format, tuple(e.lower() for e in extensions), target, frozenset(options))
    for ext in reader.extensions:
        other = _BY_EXTENSION.get(ext)
        if other is not None and other.format != format:
            raise RuntimeError(f"{ext} is registered by both {other.format} and {format}")
        _BY_EXTENSION[ext] = reader
    return reader


def _discover() -> None:
    """Import every format package below xformtree.io once (each registers itself)."""
    global _DISCOVERED
    if _DISCOVERED:
        return
    from .. import io

    for info in pkgutil.iter_modules(io.__path__):
        if info.ispkg:
            importlib.import_module(f"{io.__name__}.{info.name}")
    _DISCOVERED = True


def readers() -> list[Reader]:
    """Every registered format, each once, in registration order."""
    _discover()
    return list(dict.fromkeys(_BY_EXTENSION.values()))


def reader_for(path: str | os.PathLike[str]) -> Reader:
    """The reader for ``path`` by its extension; an XformtreeError lists the known ones."""
    _discover()
    ext = os.path.splitext(os.fspath(path))[1].lower()
    reader = _BY_EXTENSION.get(ext)
    if reader is None:
        known = ", ".join(e for r in readers() for e in r.extensions)
        raise XformtreeError(
            f"unknown scene format {ext or '(no extension)'!r}: expected one of {known}",
            file=os.fspath(path),
        )
    return reader


def _refuse_special_file(path: str | os.PathLike[str]) -> None:
    """A scene is a regular file: a device (a link to /dev/zero), a FIFO or a folder would
    be read without end or make no sense, so it is refused before any reader opens it. A
    missing file is left to the reader (its own FileNotFoundError)."""
    from .files import special_kind

    try:
        mode = os.stat(path).st_mode
    except OSError:
        return
    kind = special_kind(mode)
    if kind is not None:
        raise XformtreeError(
            f"not a regular file ({kind}): expected a scene file", file=os.fspath(path)
        )


def load(path: str | os.PathLike[str], **options: Any) -> Scene:
    """Read a scene file with the reader its extension selects.

    ``options`` are reader options (None = not given); one the format does not take is an
    XformtreeError. Bad data raises XformtreeError with its location.
    """
    reader = reader_for(path)
    _refuse_special_file(path)
    ctx_given, ctx_fallback = _CONTEXT.get()
    given = {k: v for k, v in ctx_fallback.items() if k in reader.options and v is not None}
    given.update(ctx_given)
    given.update({k: v for k, v in options.items() if v is not None})
    extra = sorted(set(given) - reader.options)
    if extra:
        raise XformtreeError(
            f"{', '.join(extra)}: not an option of {reader.format} scenes", file=os.fspath(path)
        )
    scene = reader.loader()(path, **given)
    if not scene.format:
        scene.format = reader.format
    return scene
