"""Worker processes for a batch: started once, fed chunks of files, replaced when one dies
or runs past the per-file timeout.

Each worker runs :func:`~xformtree.jobs.batch.work.process_files` on the chunks it is
sent and tells the parent over its own pipe when each file starts, when a group's commit
starts and each result (once committed). So the parent knows at every moment which file
each worker is on: a file that runs longer than ``timeout`` seconds, or whose worker dies,
fails alone; the worker is killed (if it still runs) and reaped, the temporaries it left
are removed, a new worker takes its place and gets the rest of its chunk. The commit of a
group (flushes and renames of files already processed) is not a file's time and is not
timed.

Chunks shrink as the work runs out (a quarter of what is left per worker, at most
:data:`CHUNK_MAX` files) so the workers finish together. On Linux the workers are forked
(they inherit the readers the parent imported, see :func:`preload`); elsewhere, or when
the parent runs threads, they start with Python's default method and import anew.

Tasks wait in two queues: *light* ones (glTF edited whole: numpy only) and *heavy* ones
(pxr or trimesh). When there are both, the first worker is forked before the heavy
readers are imported and starts on light tasks while the parent imports them (~0.3 s of
pxr that would otherwise hold every worker back); the later workers inherit them and
take heavy tasks first. A worker without the readers never gets a heavy task: when only
heavy ones are left, a fresh fork takes its place (a fork costs far less than an import).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from ...io import atomic
from .tasks import FileResult, FileTask
from .work import edits_whole, process_files

__all__ = ["CHUNK_MAX", "CRASHED", "heavy_modules", "preload", "run_pool", "timed_out"]

#: The most files one chunk holds.
CHUNK_MAX = 16
#: What a file whose worker died gets as its error (after the input path).
CRASHED = "the worker process died on this file (a crash?)"
_USD = {".usd", ".usda", ".usdc", ".usdz"}
_PXR = ("pxr.Usd", "pxr.UsdGeom", "pxr.Sdf")
_RETRIES = 2  # a file is tried again this often when its worker dies between files


def timed_out(task: FileTask, seconds: float) -> FileResult:
    """The failed result of a file that ran longer than ``seconds``."""
    return FileResult.failed(task, f"timed out after {seconds:g} s")


def _modules_of(task: FileTask) -> tuple[str, ...]:
    """The third-party readers one task needs (see :func:`heavy_modules`)."""
    usd = Path(task.input).suffix.lower() in _USD or f".{task.fmt}" in _USD
    mesh = not edits_whole(task) or (
        task.transform.needs_bounds and Path(task.input).suffix.lower() not in _USD
    )
    return (_PXR if usd else ()) + (("trimesh",) if mesh else ())


def heavy_modules(tasks: Sequence[FileTask]) -> list[str]:
    """The third-party readers ``tasks`` need: pxr for a USD input or output; trimesh for
    a file read or written through the mesh formats (not a glTF or USD file edited whole,
    unless its pivot needs the bounds of its meshes)."""
    return list(dict.fromkeys(m for t in tasks for m in _modules_of(t)))


def preload(tasks: Sequence[FileTask]) -> None:
    """Import what the workers will need before they fork (~0.3-1 s each otherwise),
    and nothing more: a glTF-only batch in root mode imports neither trimesh nor pxr."""
    import importlib

    from ...assets import edit, gltf_doc, gltf_root  # noqa: F401 (numpy only)
    from ...mesh import bake, formats  # noqa: F401

    for name in heavy_modules(tasks):
        importlib.import_module(name)


def _context() -> Any:
    """``fork`` on Linux while no other thread runs (no lock can be copied held), else
    Python's default start method."""
    import multiprocessing
    import sys
    import threading

    if sys.platform.startswith("linux") and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context()


@contextlib.contextmanager
def _sigint_held() -> Iterator[None]:
    """SIGINT blocked while a worker forks or the parent imports a heavy reader with
    workers running: a Ctrl-C inside the interpreter's at-fork hooks (logging's) prints a
    traceback and carries on, one inside an import ends the process at once (the workers
    would go on without it); held, it arrives just after, where it stops the pool."""
    import signal

    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _worker(conn: Any, inherited: Sequence[int] = ()) -> None:
    """A worker's life: chunks in, events out, until told to stop or the pipe closes.
    Ctrl-C is the parent's business: a worker ends its group (commits the files done)
    when the parent says stop, instead of dying mid-file. ``inherited``: the parent's ends
    of the pipes (this worker's and the others'), closed here: each pipe is then held by
    its worker and the parent only, so when the parent dies its workers see it and end."""
    import os
    import signal

    for fd in inherited:
        with contextlib.suppress(OSError):
            os.close(fd)

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):  # started while the parent held SIGINT
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    if hasattr(signal, "SIGPIPE"):  # the parent gone: end quietly
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    stopped = False

    def stop() -> bool:
        nonlocal stopped
        if not stopped and conn.poll():
            stopped = conn.recv() is None
        return stopped

    while not stopped:
        try:
            chunk = conn.recv()
        except EOFError:
            return
        if chunk is None:
            return
        process_files(
            chunk,
            lambda r: conn.send(("result", r)),
            on_start=lambda i: conn.send(("start", i)),
            stop=stop,
        )
        conn.send(("idle", None))


@dataclasses.dataclass
class _Slot:
    """One worker process as the parent sees it."""

    process: Any
    conn: Any
    chunk: dict[int, FileTask] = dataclasses.field(default_factory=dict)  # sent, no result
    current: int | None = None  # the file it is on (None: idle or committing)
    since: float = 0.0
    light: bool = False  # forked before the heavy readers were imported: light tasks only


class _Pool:
    def __init__(self, workers: int, timeout: float | None, record: Callable[[FileResult], None]):
        self.ctx = _context()
        self.timeout = timeout
        self.record = record
        self.size = workers
        self.slots: list[_Slot] = []
        self.light: deque[FileTask] = deque()  # tasks that need no third-party reader
        self.heavy: deque[FileTask] = deque()  # tasks that need pxr or trimesh
        self.loaded = False  # the heavy readers are imported here (forks inherit them)
        self.tries: dict[int, int] = {}

    def start(self) -> _Slot:
        mine, theirs = self.ctx.Pipe(duplex=True)
        forked = self.ctx.get_start_method() == "fork"
        inherited = [c.fileno() for c in [mine, *(s.conn for s in self.slots)]] if forked else []
        process = self.ctx.Process(target=_worker, args=(theirs, inherited), daemon=True)
        with _sigint_held():
            process.start()
        theirs.close()
        slot = _Slot(process, mine, light=not self.loaded)
        self.slots.append(slot)
        return slot

    def _queue_of(self, task: FileTask) -> deque[FileTask]:
        return self.heavy if _modules_of(task) else self.light

    def feed(self, slot: _Slot, size: int | None = None) -> None:
        """Give an idle worker its next chunk (or tell it to stop). A worker forked
        before the heavy readers were imported takes light tasks only: when none is
        left but heavy ones are, a fresh fork (with the readers) takes its place, which
        costs far less than importing them again."""
        queue = self.heavy if self.heavy and not slot.light else self.light
        if not queue:
            self.retire(slot, None)
            if self.heavy and self.loaded:
                self.feed(self.start())
            return
        if size is None:
            left = len(self.light) + len(self.heavy)
            size = max(1, min(CHUNK_MAX, left // (4 * self.size)))
        chunk = [queue.popleft() for _ in range(min(size, len(queue)))]
        slot.chunk = {t.index: t for t in chunk}
        slot.current = None
        with contextlib.suppress(OSError):  # a worker just died: its sentinel tells
            slot.conn.send(chunk)

    def retire(self, slot: _Slot, message: Any) -> None:
        with contextlib.suppress(OSError):
            slot.conn.send(message)
        slot.process.join()
        slot.conn.close()
        self.slots.remove(slot)

    def events(self, slot: _Slot) -> bool:
        """Read what ``slot`` sent; False when its worker is gone."""
        try:
            while slot.conn.poll():
                kind, value = slot.conn.recv()
                if kind == "start":
                    slot.current, slot.since = value, time.monotonic()
                elif kind == "result":
                    slot.chunk.pop(value.index, None)
                    slot.current = None
                    self.record(value)
                else:  # idle: the chunk is done (the worker is retired when none is left)
                    self.feed(slot)
                    return True
        except Exception:  # EOF, or a message cut short by the worker's death
            return False
        return slot.process.is_alive()

    def replace(self, slot: _Slot, fail: Callable[[FileTask], FileResult]) -> None:
        """``slot``'s worker is dead or overran: kill and reap it, remove its temporaries,
        fail its current file (``fail(task)``), put the rest of its chunk back first in
        line (a file is tried again at most :data:`_RETRIES` times when its worker died
        between files, where no file is to blame)."""
        if slot.process.is_alive():
            slot.process.kill()
        slot.process.join()
        slot.conn.close()
        self.slots.remove(slot)
        for folder in sorted({str(Path(t.output).parent) for t in slot.chunk.values()}):
            atomic.remove_stale_temporaries(folder)
        back = []
        for index, task in slot.chunk.items():
            if index == slot.current:
                self.record(fail(task))
                continue
            if slot.current is None:  # died between files: none of them is to blame
                self.tries[index] = self.tries.get(index, 0) + 1
                if self.tries[index] > _RETRIES:
                    self.record(FileResult.failed(task, CRASHED))
                    continue
            if not task.output_existed:  # a group cut mid-commit may have renamed it
                task = dataclasses.replace(task, overwrite=True, skip_existing=False)
            back.append(task)
        for task in reversed(back):
            self._queue_of(task).appendleft(task)
        if (self.light or self.heavy) and len(self.slots) < self.size:
            self.feed(self.start())

    def overdue(self, now: float) -> list[_Slot]:
        if self.timeout is None:
            return []
        return [s for s in self.slots if s.current is not None and now - s.since > self.timeout]

    def wait_seconds(self, now: float) -> float | None:
        if self.timeout is None:
            return None
        starts = [s.since for s in self.slots if s.current is not None]
        return max(0.0, min(starts) + self.timeout - now) + 0.01 if starts else None

    def run(self, tasks: Sequence[FileTask]) -> None:
        from multiprocessing.connection import wait

        for task in tasks:
            self._queue_of(task).append(task)
        workers = min(self.size, len(tasks))
        early = 0  # only forks inherit what this process imports
        fork = self.ctx.get_start_method() == "fork"
        if fork and self.light and self.heavy and workers > 1:
            early = min(workers - 1, math.ceil(workers * len(self.light) / len(tasks)))
        # The first workers start on light tasks while this process imports the heavy
        # readers, which the others inherit: their first chunk covers that import.
        preload(())
        for _ in range(early):
            self.feed(self.start(), size=max(1, len(self.light) // (2 * early)))
        if fork:
            with _sigint_held() if early else contextlib.nullcontext():
                preload(self.heavy)
        self.loaded = True
        for _ in range(workers - early):
            self.feed(self.start())
        while self.slots:
            handles = [s.conn for s in self.slots] + [s.process.sentinel for s in self.slots]
            ready = set(wait(handles, self.wait_seconds(time.monotonic())))
            for slot in list(self.slots):
                if slot in self.slots and (slot.conn in ready or slot.process.sentinel in ready):
                    if not self.events(slot) and slot in self.slots:
                        self.replace(slot, lambda t: FileResult.failed(t, CRASHED))
            for slot in self.overdue(time.monotonic()):
                self.replace(slot, lambda t: timed_out(t, self.timeout or 0.0))

    def stop(self) -> None:
        """Ctrl-C: no new file starts; each worker commits the files it finished and
        exits (killed if it does not within a minute, or on a second Ctrl-C)."""
        from multiprocessing.connection import wait

        try:
            for slot in self.slots:
                with contextlib.suppress(OSError):
                    slot.conn.send(None)
            deadline = time.monotonic() + 60
            live = {s.process.sentinel: s for s in self.slots}
            while live and time.monotonic() < deadline:  # results read and dropped
                for ready in wait([*live, *(s.conn for s in live.values())], 1.0):
                    slot = live.get(ready)  # type: ignore[call-overload]
                    if slot is not None:
                        del live[ready]
                        continue
                    with contextlib.suppress(Exception):
                        while ready.poll():  # type: ignore[union-attr]
                            ready.recv()  # type: ignore[union-attr]
        finally:
            for slot in self.slots:
                if slot.process.is_alive():
                    slot.process.kill()
                slot.process.join()
                slot.conn.close()
            self.slots.clear()


def run_pool(
    tasks: Sequence[FileTask],
    workers: int,
    record: Callable[[FileResult], None],
    *,
    timeout: float | None = None,
) -> None:
    """Process ``tasks`` in ``workers`` worker processes; ``record(result)`` for each file
    as it is committed (in completion order). ``timeout``: seconds one file may take."""
    pool = _Pool(max(1, workers), timeout, record)
    with _pipes_raise():
        try:
            pool.run(tasks)
        except BaseException:
            pool.stop()
            raise


@contextlib.contextmanager
def _pipes_raise() -> Iterator[None]:
    """While the pool runs, a write to a worker that just died raises (handled) instead of
    killing this process with SIGPIPE (which a command-line tool restores)."""
    import signal

    old = None
    if hasattr(signal, "SIGPIPE"):
        with contextlib.suppress(ValueError):  # not the main thread: left as it is
            old = signal.signal(signal.SIGPIPE, signal.SIG_IGN)
    try:
        yield
    finally:
        if old is not None:
            signal.signal(signal.SIGPIPE, old)
