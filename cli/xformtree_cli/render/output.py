"""Writing to stdout: whole blocks, flushed at once (a reader sees each block complete)."""

from __future__ import annotations

import sys

__all__ = ["write"]


def write(text: str) -> None:
    """Write ``text`` to stdout and flush it (nothing for an empty string)."""
    if text:
        sys.stdout.write(text)
        sys.stdout.flush()
