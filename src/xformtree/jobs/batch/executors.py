"""Where a batch's files are processed: this process, worker processes, or a Dask cluster."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ...errors import XformtreeError
from ...io import atomic
from .tasks import BatchPlan, FileResult, FileTask
from .work import process_file, process_files

__all__ = ["DASK_INSTALL", "run_batch"]

Progress = Callable[[FileResult, int, int], None]


def _crashed(task: FileTask, why: str) -> FileResult:
    return FileResult(task.index, task.input, task.output, "failed", error=f"{task.input}: {why}")


def _preload(tasks: Sequence[FileTask]) -> None:
    """Import the readers' libraries before the pool starts: forked workers (Linux) then
    inherit them instead of each importing trimesh or pxr again (~0.3-1 s per worker)."""
    import multiprocessing

    ctx = _start_method()
    method = ctx.get_start_method() if ctx is not None else None
    if method is None:
        method = multiprocessing.get_start_method(allow_none=True) or "fork"
    if method != "fork":
        return
    usd = {"usda", "usdc", "usd", "usdz"}
    exts = {Path(t.input).suffix.lower().lstrip(".") for t in tasks} | {t.fmt for t in tasks}
    from ...mesh import formats as meshio  # noqa: F401

    if exts - usd:
        import trimesh  # noqa: F401
    if exts & usd:
        import pxr.Usd  # noqa: F401
        import pxr.UsdGeom  # noqa: F401


_CHUNK_MAX = 16


def _process_chunk(tasks: Sequence[FileTask]) -> list[FileResult]:
    return process_files(tasks)


def _quiet_worker() -> None:
    """Pool initializer: Ctrl-C is the parent's business (it cancels what has not
    started); a worker finishes the file it is writing instead of dying mid-way."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _start_method() -> Any:
    """The ``fork`` context on Linux when it is safe (no thread but this one runs, so no
    lock can be copied held): workers start in milliseconds and inherit the imported
    readers. Else None (Python's default: spawn or forkserver, each worker imports anew)."""
    import multiprocessing
    import sys
    import threading

    if sys.platform.startswith("linux") and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return None


def _pool(workers: int) -> Any:
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(
        max_workers=workers, mp_context=_start_method(), initializer=_quiet_worker
    )


def _run_local(tasks: Sequence[FileTask], jobs: int, report: Progress) -> list[FileResult]:
    """In this process (jobs=1) or in worker processes. A worker that dies (a crash inside
    a reader, a kill) breaks the whole pool; the files it had not finished are then run one
    process each, so only the file that crashes fails."""
    done: dict[int, FileResult] = {}

    def record(r: FileResult) -> None:
        done[r.index] = r
        report(r, len(done), len(tasks))

    if jobs <= 1 or len(tasks) <= 1:
        process_files(tasks, record)
        return [done[t.index] for t in tasks]
    from concurrent.futures import as_completed
    from concurrent.futures.process import BrokenProcessPool

    _preload(tasks)
    broken = False
    workers = min(jobs, len(tasks))
    # a few files per submission: one round trip per file costs as much as a small file
    size = max(1, min(_CHUNK_MAX, len(tasks) // (workers * 8)))
    chunks = [list(tasks[i : i + size]) for i in range(0, len(tasks), size)]
    pool = _pool(workers)
    try:
        futures = {pool.submit(_process_chunk, c): c for c in chunks}
        for fut in as_completed(futures):
            try:
                for r in fut.result():
                    record(r)
            except BrokenProcessPool:
                broken = True
            except Exception as e:  # pickling problems and the like: these files fail
                for t in futures[fut]:
                    record(_crashed(t, f"worker error: {type(e).__name__}: {e}"))
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    if broken:
        for task in (t for t in tasks if t.index not in done):
            if not task.output_existed:
                # its chunk may have written it before the crash: this run's own output
                task = dataclasses.replace(task, overwrite=True, skip_existing=False)
            single = _pool(1)
            try:
                record(single.submit(_process_chunk, [task]).result()[0])
            except BrokenProcessPool:
                record(_crashed(task, "the worker process died on this file (a crash?)"))
            finally:
                single.shutdown(wait=True)
    return [done[t.index] for t in tasks]


DASK_INSTALL = "pip install 'xformtree[dask]'  (or: pip install 'dask[distributed]')"


def _run_dask(tasks: Sequence[FileTask], scheduler: str, report: Progress) -> list[FileResult]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise XformtreeError(
            f"--executor dask needs Dask's distributed scheduler, which is not installed: "
            f"{DASK_INSTALL}"
        ) from None
    import dask

    timeout = dask.config.get("distributed.comm.timeouts.connect", "30s")
    try:
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as e:
        raise XformtreeError(f"cannot connect to the Dask scheduler at {scheduler}: {e}") from None
    done: dict[int, FileResult] = {}
    try:
        futures = client.map(
            process_file, list(tasks), pure=False, key=[f"xft-{t.index}-{id(t)}" for t in tasks]
        )
        by_key = {f.key: t for f, t in zip(futures, tasks, strict=True)}
        for fut in as_completed(futures, loop=client.loop):
            task = by_key[fut.key]
            try:
                r = fut.result()
            except Exception as e:  # a worker died or could not run the task
                r = _crashed(task, f"Dask task failed: {type(e).__name__}: {e}")
            done[task.index] = r
            report(r, len(done), len(tasks))
    finally:
        client.close()
    return [done[t.index] for t in tasks]


def run_batch(
    plan: BatchPlan,
    *,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    progress: Progress | None = None,
) -> list[FileResult]:
    """Run every task of ``plan``; return all results (planning's entries included) in
    input order. ``progress(result, done, total)`` is called as each file finishes. At the
    end, the temporaries of this run's killed workers are removed."""
    total = len(plan.tasks)

    def report(r: FileResult, n: int, _total: int) -> None:
        if progress is not None:
            progress(r, n, total)

    if plan.tasks:
        atomic.check_writable_folder(plan.outdir)
        # what a killed run left (hidden temporaries of dead processes), once per folder
        for folder in sorted({str(Path(t.output).parent) for t in plan.tasks}):
            atomic.remove_stale_temporaries(folder)
    if executor == "local":
        results = _run_local(plan.tasks, jobs, report)
    elif executor == "dask":
        if not scheduler:
            raise XformtreeError("--executor dask needs --scheduler ADDRESS (tcp://host:8786)")
        results = _run_dask(plan.tasks, scheduler, report) if plan.tasks else []
    else:
        raise XformtreeError(f"unknown executor {executor!r}: expected local or dask")
    if plan.run is not None:  # what workers killed mid-file left: the run is over
        for folder in sorted({str(Path(t.output).parent) for t in plan.tasks}):
            atomic.remove_run_temporaries(folder, plan.run)
    folders = {str(Path(r.output).parent) for r in results if r.status == "ok" and r.output}
    # the local executor fsyncs folders with each group (process_files); Dask's
    # process_file does not
    if executor == "dask" and any(t.fsync for t in plan.tasks):
        for folder in sorted(folders):  # the renames done in them, on disk
            atomic.fsync_folder(folder)
    return sorted([*plan.planned(), *results], key=lambda r: r.index)
