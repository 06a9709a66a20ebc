"""The ``--report`` document of a batch and its writing."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ...errors import XformtreeError
from ...io import atomic
from .tasks import BatchPlan, FileResult
from .transform import BatchTransform

__all__ = ["report_document", "write_report"]


def report_document(
    results: Sequence[FileResult], transform: BatchTransform, outdir: str, *, executor: str
) -> dict[str, Any]:
    """The ``--report`` JSON document: the transform, a summary and every file."""
    summary = {s: 0 for s in ("ok", "skipped", "failed", "planned")}
    for r in results:
        summary[r.status] = summary.get(r.status, 0) + 1
    return {
        "xformtree_batch_report": 1,
        "convention": {"vectors": "column", "layout": "rows"},
        "transform": transform.describe(),
        "output_dir": outdir,
        "executor": executor,
        "summary": summary,
        "files": [r.to_json() for r in results],
    }


def write_report(plan: BatchPlan, data: bytes) -> None:
    """Write the report to the path planning checked (``plan_batch(report=...)``),
    atomically; an existing file is replaced only when the plan allows overwriting (one
    created since planning is not)."""
    if plan.report is None:
        raise XformtreeError("the batch was planned without a report path")
    atomic.write_bytes(plan.report, data, atomic.WriteOptions(overwrite=plan.overwrite))
