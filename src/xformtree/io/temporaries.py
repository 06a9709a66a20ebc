"""Temporary output names, and removing the ones dead processes left.

A temporary output is ``.xft-tmp.<host id>.<pid>.<run id>.<random><final suffix>`` beside
its final name: hidden, short (it never makes a valid final name too long), and saying
who wrote it. The host id is a hash of the full host name and machine id (no two hosts of
a cluster share it); the run id is per process unless a job sets one (:func:`set_run_id`).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import secrets
import socket
import uuid
from pathlib import Path
from typing import Any

__all__ = [
    "TEMP_MARK",
    "remove_run_temporaries",
    "remove_stale_temporaries",
    "run_id",
    "set_run_id",
    "temporary_name",
]

#: The marker every temporary output name carries.
TEMP_MARK = ".xft-tmp"

_TEMP_RE = re.compile(
    r"^\.xft-tmp\.(?P<host>[0-9a-f]{12})\.(?P<pid>\d+)\.(?P<run>[0-9a-f]{12})\.[0-9a-f]{8}"
)


def _host_id() -> str:
    machine = ""
    for name in ("/etc/machine-id", "/var/lib/dbus/machine-id"):
        try:
            with open(name, encoding="ascii", errors="replace") as fh:
                machine = fh.read().strip()
            break
        except OSError:
            continue
    text = f"{socket.gethostname()}\0{machine}\0{uuid.getnode()}"
    return hashlib.sha256(text.encode("utf-8", "replace")).hexdigest()[:12]


_HOST = _host_id()
_RUN = uuid.uuid4().hex[:12]


def run_id() -> str:
    """The run id temporaries of this process carry (12 hex digits)."""
    return _RUN


def set_run_id(run: str) -> None:
    """Tag this process's next temporaries with ``run`` (a batch's id, set in each worker
    so the batch can remove what its killed workers left)."""
    global _RUN
    if not re.fullmatch(r"[0-9a-f]{12}", run):
        raise ValueError(f"a run id is 12 lowercase hex digits, got {run!r}")
    _RUN = run


def temporary_name(final: str | os.PathLike[str]) -> Path:
    """A fresh temporary path beside ``final`` that keeps its extension (pxr picks a file
    format by extension): ``dir/.xft-tmp.<host>.<pid>.<run>.<random><ext>``."""
    final = Path(final)
    ext = final.suffix if len(final.suffix) <= 16 else ""
    tag = secrets.token_hex(4)
    return final.with_name(f"{TEMP_MARK}.{_HOST}.{os.getpid()}.{_RUN}.{tag}{ext}")


def _scan_temporaries(folder: str | os.PathLike[str]) -> list[tuple[os.DirEntry[str], Any]]:
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return []
    out = []
    for entry in entries:
        m = _TEMP_RE.match(entry.name)
        if m is not None:
            out.append((entry, m))
    return out


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> int:
    """Delete the temporary files in ``folder`` that processes of this host left when they
    died. Returns how many were removed.

    Files of running processes (another batch writing the same folder now) and of other
    hosts (a shared file system) are left alone. One scan of the folder: a batch calls it
    once per output folder, not once per file.
    """
    removed = 0
    for entry, m in _scan_temporaries(folder):
        if m["host"] != _HOST or _pid_alive(int(m["pid"])):
            continue
        with contextlib.suppress(OSError):
            os.unlink(entry.path)
            removed += 1
    return removed


def remove_run_temporaries(folder: str | os.PathLike[str], run: str) -> int:
    """Delete the temporary files in ``folder`` of run ``run`` (on any host): what its
    workers left when they were killed mid-file. Only once the run's processes are done.
    Returns how many were removed."""
    removed = 0
    for entry, m in _scan_temporaries(folder):
        if m["run"] != run:
            continue
        with contextlib.suppress(OSError):
            os.unlink(entry.path)
            removed += 1
    return removed


def _pid_alive(pid: int) -> bool:
    """Whether a process with this pid runs (a zombie, killed but not yet reaped, does not)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # PermissionError: it exists, owned by someone else
        pass
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            state = fh.read().rsplit(b")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True  # no /proc (macOS): trust kill(pid, 0)
    return state not in (b"Z", b"X")
