"""Pausing Python's cyclic garbage collector while a reader builds a scene."""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

__all__ = ["gc_paused", "promote_survivors"]


@contextlib.contextmanager
def gc_paused(*, promote: bool = False) -> Iterator[None]:
    """The cyclic collector off for the block (restored as it was after, also on error);
    ``promote``: :func:`promote_survivors` when the block ends without an error.

    Readers build millions of small containers and no reference cycles; left on, the
    collector rescans them over and over (up to a third of a load).
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
        if promote:
            promote_survivors()
    finally:
        if enabled:
            gc.enable()


def promote_survivors() -> None:
    """Move every object the collector tracks to its oldest generation, uncollected.

    A load makes millions of objects with the collector paused; the first collection
    after it would examine all of them as young objects (for a big scene, up to half the
    time of its load), only to find no cycle: they live as long as the scene. ``freeze``
    then ``unfreeze`` moves them at no cost; cycles elsewhere are still collected by the
    next full collection. Skipped if the process keeps frozen objects of its own (an
    ``unfreeze`` would release them)."""
    if gc.get_freeze_count() == 0:
        gc.freeze()
        gc.unfreeze()
