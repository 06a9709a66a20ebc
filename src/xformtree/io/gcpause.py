"""Pausing Python's cyclic garbage collector while a reader builds a scene."""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

__all__ = ["gc_paused"]


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """The cyclic collector off for the block (restored as it was after, also on error).

    Readers build millions of small containers and no reference cycles; left on, the
    collector rescans them over and over (up to a third of a load).
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
