"""Where a batch's files are processed: this process, worker processes, or a Dask cluster."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

from ...errors import XformtreeError
from ...io import atomic
from .tasks import BatchPlan, FileResult, FileTask
from .work import process_file, process_files

__all__ = ["DASK_INSTALL", "run_batch"]

Progress = Callable[[FileResult, int, int], None]


def _run_local(
    tasks: Sequence[FileTask], jobs: int, report: Progress, timeout: float | None
) -> list[FileResult]:
    """In this process (one job, no timeout) or in worker processes (:mod:`.pool`: one
    worker at least when a file may be stopped after ``timeout`` seconds)."""
    done: dict[int, FileResult] = {}

    def record(r: FileResult) -> None:
        done[r.index] = r
        report(r, len(done), len(tasks))

    if timeout is None and (jobs <= 1 or len(tasks) <= 1):
        process_files(tasks, record)
    elif tasks:
        from .pool import run_pool

        run_pool(tasks, min(jobs, len(tasks)), record, timeout=timeout)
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
                r = FileResult.failed(task, f"Dask task failed: {type(e).__name__}: {e}")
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
    timeout: float | None = None,
) -> list[FileResult]:
    """Run every task of ``plan``; return all results (planning's entries included) in
    input order. ``progress(result, done, total)`` is called as each file finishes.
    ``timeout``: seconds one file may take (local executor only): a file that takes longer
    fails ("timed out after S s"), its worker is replaced and the others go on. At the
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
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise XformtreeError(f"a per-file timeout is a positive number of seconds, got {timeout!r}")
    if executor == "local":
        results = _run_local(plan.tasks, jobs, report, timeout)
    elif executor == "dask":
        if timeout is not None:
            raise XformtreeError(
                "a per-file timeout needs the local executor (a Dask task cannot be stopped)"
            )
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
