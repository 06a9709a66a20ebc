"""What kind of file a path is: scene and mesh readers take regular files only (a link to
/dev/zero, a FIFO or a folder would be read without end or make no sense)."""

from __future__ import annotations

import stat

__all__ = ["special_kind"]


def special_kind(mode: int) -> str | None:
    """None for a regular file's ``st_mode``, else what it is ("a folder", "a FIFO",
    "a device", "a socket" or "not a regular file") for an error message."""
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "a socket" if stat.S_ISSOCK(mode) else "not a regular file"
