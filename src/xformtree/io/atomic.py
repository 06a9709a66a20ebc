"""Atomic file output: a complete new file or the old one, never half a file.

Every output is first written to a temporary file in the same folder (so the final rename
never crosses a file system), flushed and ``fsync``-ed, then moved over the final name with
``os.replace`` (atomic on POSIX and Windows), and the folder is ``fsync``-ed so the rename
itself survives a crash. A failure or interruption before the rename removes the temporary
file; a process killed outright (SIGKILL, power loss) can leave one behind, named

    .xft-tmp.<host id>.<pid>.<run id>.<random><final suffix>

(a hidden file that no mesh glob matches; short, so it never makes a valid final name too
long). The host id is a hash of the full host name and machine id (no two hosts of a
cluster share it), the run id is per process unless a job sets one (:func:`set_run_id`).
:func:`remove_stale_temporaries` deletes those of processes on this host that no longer run
(what a batch does first in each of its output folders); :func:`remove_run_temporaries`
those of one run (what a batch does at its end, for workers killed mid-file).

Errors writing a file (a full disk, an I/O error) are XformtreeError naming the final path.

Many outputs (a batch) can share one flush: with ``WriteOptions(deferred=DeferredCommits())``
each output stays under its temporary name until :meth:`DeferredCommits.commit`, which makes
the data of all of them durable at once (their fsyncs run concurrently, so the file system
commits them together, see :func:`sync_files`), then renames them, then fsyncs their
folders. A final name still only ever holds a complete, flushed file; a kill before the
commit leaves only temporaries.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import hashlib
import os
import re
from collections.abc import Callable, Hashable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import XformtreeError
from .temporaries import (
    TEMP_MARK,
    remove_run_temporaries,
    remove_stale_temporaries,
    run_id,
    set_run_id,
    temporary_name,
)

__all__ = [
    "TEMP_MARK",
    "DeferredCommits",
    "OutputExists",
    "content_name",
    "content_pattern",
    "exists_error",
    "WriteOptions",
    "atomic_path",
    "check_writable_folder",
    "fsync_folder",
    "remove_run_temporaries",
    "remove_stale_temporaries",
    "run_id",
    "set_run_id",
    "sync_files",
    "temporary_name",
    "write_bytes",
    "write_files",
]


class OutputExists(XformtreeError):
    """The output appeared (another process wrote it) and was not to be replaced."""


def exists_error(final: str | os.PathLike[str]) -> OutputExists:
    """The error for an output that exists and is not to be replaced."""
    return OutputExists("output exists (use --overwrite or --skip-existing)", file=str(final))


def _write_error(e: OSError, final: Path) -> XformtreeError:
    """A write failure as an error naming the output (an OSError from os.write names none)."""
    return XformtreeError(f"cannot write: {e.strerror or e}", file=str(final))


#: The longest file name (bytes) most file systems allow.
NAME_MAX = 255


def _side_stem(stem: str, suffix: str) -> str:
    """``stem``, or for a name that would be too long with a content hash, a prefix of it
    plus ``~`` and a hash of the whole stem (so two long stems never share side files)."""
    room = NAME_MAX - len(f".{'0' * 16}{suffix}".encode())
    if len(stem.encode()) <= room:
        return stem
    tag = "~" + hashlib.sha256(stem.encode("utf-8", "surrogateescape")).hexdigest()[:12]
    cut = stem
    while len((cut + tag).encode("utf-8", "surrogateescape")) > room:
        cut = cut[:-1]
    return cut + tag


def content_name(stem: str, data: bytes, suffix: str) -> str:
    """``<stem>.<16 hex digits of the data's SHA-256><suffix>``: a side file named by its
    content, so a new main file never refers to an old side file (see :func:`write_files`).
    A stem too long for that is shortened (see :func:`content_pattern`)."""
    return f"{_side_stem(stem, suffix)}.{hashlib.sha256(data).hexdigest()[:16]}{suffix}"


def content_pattern(stem: str, suffix: str) -> str:
    """The regular expression every :func:`content_name` of ``stem`` and ``suffix`` matches
    (and no other stem's): the ``stale`` argument of :func:`write_files`."""
    return re.escape(_side_stem(stem, suffix)) + r"\.[0-9a-f]{16}" + re.escape(suffix)


@dataclass(frozen=True)
class WriteOptions:
    """How an output is written.

    ``overwrite``: replace an existing file (else XformtreeError). ``fsync``: flush the new
    file to the disk before the rename, so a power loss cannot leave an empty file under the
    final name (without it the write is still atomic against interruption and kills).
    ``sync_folder``: also fsync the folder after the rename, so the rename itself is on disk
    (a batch does this once per folder at the end instead, see :func:`fsync_folder`).
    ``deferred``: hold the rename back until ``deferred.commit()``, which flushes a whole
    group of outputs at once (``fsync`` is then the group's business: :class:`DeferredCommits`).
    """

    overwrite: bool = True
    fsync: bool = True
    sync_folder: bool = True
    deferred: DeferredCommits | None = field(default=None, compare=False, hash=False)


class DeferredCommits:
    """Outputs written to their temporaries, renamed together by :meth:`commit`.

    ``owner`` tags what :func:`write_bytes` / :func:`atomic_path` add next (a batch sets it
    to the file's index), so one owner's failure can be reported and its temporaries
    dropped. ``fsync``: flush the data before the renames and the folders after them.
    """

    def __init__(self, fsync: bool = True) -> None:
        self.fsync = fsync
        self.owner: Hashable = None
        self._pending: list[tuple[Hashable, Path, Path, bool]] = []
        self._after: list[tuple[Hashable, Callable[[], None]]] = []

    def __len__(self) -> int:
        return len(self._pending)

    def add(self, tmp: Path, final: Path, overwrite: bool) -> None:
        self._pending.append((self.owner, tmp, final, overwrite))

    def after(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` once the current owner's files are renamed (not if they fail)."""
        self._after.append((self.owner, fn))

    def discard(self, owner: Hashable) -> None:
        """Drop (and delete) the temporaries of ``owner`` (its output failed)."""
        keep = []
        for entry in self._pending:
            if entry[0] == owner:
                with contextlib.suppress(OSError):
                    entry[1].unlink()
            else:
                keep.append(entry)
        self._pending = keep
        self._after = [a for a in self._after if a[0] != owner]

    def abandon(self) -> None:
        """Delete every pending temporary (an interrupted run): nothing is renamed."""
        for _, tmp, _, _ in self._pending:
            with contextlib.suppress(OSError):
                tmp.unlink()
        self._pending = []
        self._after = []

    def commit(self) -> dict[Hashable, BaseException]:
        """Flush every pending file (if ``fsync``), rename each over its final name in the
        order added (side files before their main file), fsync their folders. Returns the
        owners whose flush or rename failed, with the error (their other temporaries are
        deleted; a failed flush fails the whole group, none of it renamed)."""
        pending, self._pending = self._pending, []
        after, self._after = self._after, []
        if not pending:
            return {}
        failed: dict[Hashable, BaseException] = {}
        if self.fsync:
            try:
                sync_files(tmp for _, tmp, _, _ in pending)
            except BaseException as e:  # nothing of this group is renamed
                for owner, tmp, final, _ in pending:
                    failed.setdefault(owner, _write_error(e, final) if _is_os(e) else e)
                    with contextlib.suppress(OSError):
                        tmp.unlink()
                if not _is_os(e):
                    raise
                return failed
        folders: set[Path] = set()
        for owner, tmp, final, overwrite in pending:
            if owner in failed:
                with contextlib.suppress(OSError):
                    tmp.unlink()
                continue
            try:
                _rename(tmp, final, overwrite)
                folders.add(final.parent)
            except Exception as e:
                failed[owner] = _write_error(e, final) if isinstance(e, OSError) else e
                with contextlib.suppress(OSError):
                    tmp.unlink()
        for owner, fn in after:
            if owner not in failed:
                fn()
        if self.fsync:
            _concurrently(_fsync_dir, sorted(folders))
        return failed


def _is_os(e: BaseException) -> bool:
    return isinstance(e, OSError)


#: Threads that fsync a group's files at once (the file system then commits them together).
SYNC_THREADS = 8


def sync_files(paths: Iterable[str | os.PathLike[str]]) -> None:
    """Make the data of these files durable: ``fsync`` of each, from up to
    :data:`SYNC_THREADS` threads at once, so the file system's journal commits them in a
    few shared transactions instead of one each (ext4, xfs: several times faster than one
    fsync after another for small files). The threads end before this returns (nothing is
    left running that a later fork could copy). OSError if a file cannot be flushed."""
    _concurrently(_fsync_file, [Path(p) for p in paths])


def _concurrently(fn: Callable[[Path], None], paths: list[Path]) -> None:
    """``fn`` on every path, from up to :data:`SYNC_THREADS` threads that end before this
    returns; the first exception is raised."""
    if len(paths) <= 1:
        for p in paths:
            fn(p)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(min(SYNC_THREADS, len(paths))) as pool:
        for _ in pool.map(fn, paths):
            pass


def fsync_folder(folder: str | os.PathLike[str]) -> None:
    """fsync a folder, so the renames done in it are on disk (no-op where unsupported)."""
    _fsync_dir(Path(folder))


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # not possible on every platform (Windows); the rename is still atomic
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(
    final: str | os.PathLike[str], opts: WriteOptions = WriteOptions()
) -> Iterator[Path]:
    """Yield a temporary path beside ``final``; when the block ends normally, the file
    written there is fsync-ed and renamed over ``final``. On an exception it is removed.

    ``opts.overwrite=False`` refuses (XformtreeError) if ``final`` exists at the moment of
    the rename. For writers that take a file name (pxr); :func:`write_bytes` for bytes.
    """
    final = Path(final)
    tmp = temporary_name(final)
    try:
        yield tmp
        if not tmp.exists():
            raise XformtreeError("the writer produced no file", file=str(final))
        try:
            if opts.fsync and opts.deferred is None:
                _fsync_file(tmp)
            _commit(tmp, final, opts)
        except OSError as e:
            raise _write_error(e, final) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _commit(tmp: Path, final: Path, opts: WriteOptions) -> None:
    if opts.deferred is not None:
        opts.deferred.add(tmp, final, opts.overwrite)
        return
    _rename(tmp, final, opts.overwrite)
    if opts.fsync and opts.sync_folder:
        _fsync_dir(final.parent)


def _rename(tmp: Path, final: Path, overwrite: bool) -> None:
    if overwrite:
        os.replace(tmp, final)
    else:
        # link() fails if `final` exists: an atomic "rename unless it exists".
        try:
            os.link(tmp, final)
        except FileExistsError:
            raise exists_error(final) from None
        except OSError as e:  # file systems without hard links
            if e.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV):
                raise
            if final.exists():
                raise exists_error(final) from None
            os.replace(tmp, final)
        else:
            tmp.unlink()


def write_bytes(
    final: str | os.PathLike[str], data: bytes, opts: WriteOptions = WriteOptions()
) -> None:
    """Write ``data`` to ``final`` atomically (temporary file, fsync, rename)."""
    final = Path(final)
    tmp = temporary_name(final)
    try:
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            try:
                view = memoryview(data)
                while view:
                    n = os.write(fd, view)
                    view = view[n:]
                if opts.fsync and opts.deferred is None:
                    os.fsync(fd)
            finally:
                os.close(fd)
            _commit(tmp, final, opts)
        except OSError as e:
            raise _write_error(e, final) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_files(
    final: str | os.PathLike[str],
    files: Mapping[str, bytes],
    opts: WriteOptions = WriteOptions(),
    *,
    stale: str | None = None,
) -> None:
    """Write a main file and its side files (a .gltf's buffers, an .obj's .mtl), replaced
    as a unit as far as a reader can tell: side files (names relative to ``final``'s
    folder) first, the main file renamed last, so a complete main file always finds
    complete side files. When the side files are named by their content
    (:func:`content_name`), an old main file never sees a new side file either: ``stale``
    (a regular expression on names in the folder) then says which side files the previous
    version left, removed once the new main file is in place (those it names are kept)."""
    final = Path(final)
    side = dataclasses.replace(opts, overwrite=True, sync_folder=False)
    for name, data in files.items():
        if name != final.name:
            write_bytes(final.parent / name, data, side)
    write_bytes(final, files[final.name], opts)
    if stale is None:
        return
    keep = set(files)
    pattern = re.compile(stale)

    def remove_stale() -> None:
        try:
            names = os.listdir(final.parent)
        except OSError:
            return
        for name in names:
            if name not in keep and pattern.fullmatch(name):
                with contextlib.suppress(OSError):
                    os.unlink(final.parent / name)

    if opts.deferred is not None:
        opts.deferred.after(remove_stale)
    else:
        remove_stale()


def check_writable_folder(folder: str | os.PathLike[str]) -> None:
    """Create ``folder`` (and parents) if needed and prove a file can be created in it;
    XformtreeError naming the folder otherwise (read-only, no permission, disk full)."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise XformtreeError("output folder is a file, not a folder", file=str(folder))
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = temporary_name(folder / ".write-probe")
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        try:
            os.write(fd, b"x")
        finally:
            os.close(fd)
            os.unlink(probe)
    except OSError as e:
        reason = {
            errno.EROFS: "is on a read-only file system",
            errno.EACCES: "is not writable (permission denied)",
            errno.EPERM: "is not writable (operation not permitted)",
            errno.ENOSPC: "has no space left on its device",
            errno.EDQUOT: "is over its disk quota",
        }.get(e.errno or 0, f"cannot be written: {e.strerror or e}")
        raise XformtreeError(f"output folder {reason}", file=str(folder)) from None
