"""One ``batch`` run from start to end: plan, run (or dry run), write the report file.

Built on ``jobs.batch`` (planning, executors, results); this module only strings its steps
together so that a caller makes one call and gets every file's result back.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .batch import (
    BatchPlan,
    BatchTransform,
    FileResult,
    dry_run,
    plan_batch,
    report_document,
    write_report,
)
from .batch import run_batch as _run_batch

__all__ = ["BatchOutcome", "batch_job"]

STATUSES = ("ok", "skipped", "failed", "planned")


@dataclass(frozen=True)
class BatchOutcome:
    """Every file's result in input order (planning failures included)."""

    results: list[FileResult]
    dry_run: bool

    @property
    def counts(self) -> dict[str, int]:
        """Files per status: ok, skipped, failed, planned."""
        return {s: sum(r.status == s for r in self.results) for s in STATUSES}


def _plain(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return (obj.astype(np.float64) + 0.0).tolist()
    if isinstance(obj, np.generic):
        return _plain(obj.item())
    if isinstance(obj, float):
        return obj + 0.0  # no -0.0
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    return obj


def batch_job(
    inputs: Sequence[str],
    outdir: str,
    transform: BatchTransform,
    *,
    to: str | None = None,
    overwrite: bool = False,
    skip_existing: bool = False,
    fsync: bool = True,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    dry: bool = False,
    report_path: str | None = None,
    on_plan: Callable[[BatchPlan], None] | None = None,
    on_result: Callable[[FileResult, int, int], None] | None = None,
    mode: str | None = None,
    flatten: bool = False,
    metrics: bool = False,
    strict: bool = False,
    time: float | None = None,
    timeout: float | None = None,
) -> BatchOutcome:
    """Plan the run, then run it (``dry``: only say what would be written), then write
    the JSON report to ``report_path`` (checked with the plan, written atomically).
    ``on_plan(plan)`` is called once before any file is processed (not for a dry run:
    its ``failed`` and ``skipped`` entries are then known); ``on_result(result, done, total)``
    as each file finishes. ``mode``, ``flatten``, ``metrics``, ``strict``, ``time``: how
    glTF and USD files are edited whole (see :func:`plan_batch`). ``timeout``: seconds
    one file may take (see :func:`~xformtree.jobs.batch.run_batch`)."""
    plan = plan_batch(
        inputs,
        outdir,
        transform,
        to=to,
        overwrite=overwrite,
        skip_existing=skip_existing,
        fsync=fsync,
        report=report_path,
        mode=mode,
        flatten=flatten,
        metrics=metrics,
        strict=strict,
        time=time,
    )
    if dry:
        results = dry_run(plan)
    else:
        if on_plan is not None:
            on_plan(plan)
        results = _run_batch(
            plan,
            jobs=jobs,
            executor=executor,
            scheduler=scheduler,
            progress=on_result,
            timeout=timeout,
        )
    if report_path:
        doc = report_document(results, transform, outdir, executor=executor)
        write_report(plan, (json.dumps(_plain(doc)) + "\n").encode())
    return BatchOutcome(results, dry)
