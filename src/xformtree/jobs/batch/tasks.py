"""What a batch plans and what each file's work returns (picklable records)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from .transform import BatchTransform

__all__ = ["BatchPlan", "FileResult", "FileTask"]


@dataclass(frozen=True)
class FileTask:
    """One file's work (picklable: sent to worker processes and Dask workers). ``run``:
    the batch's run id, which the temporaries of its outputs carry."""

    index: int
    input: str
    output: str
    fmt: str
    transform: BatchTransform
    overwrite: bool = False
    skip_existing: bool = False
    fsync: bool = True
    output_existed: bool = False  # when the run was planned
    run: str | None = None
    # glTF and USD files kept whole (xformtree.assets.edit_asset): "root" or "bake"
    # (None: root for those, bake for the others); flatten, stage metrics instead of a
    # matrix, any loss an error, the time bake mode freezes animations at
    mode: str | None = None
    flatten: bool = False
    metrics: bool = False
    strict: bool = False
    time: float | None = None


@dataclass
class FileResult:
    """What happened to one input. ``status``: ok, skipped, failed, or planned (dry run);
    ``note`` says why a file was skipped when it is not an existing output."""

    index: int
    input: str
    output: str | None
    status: str
    vertices: int | None = None
    faces: int | None = None
    meshes: int | None = None
    matrix: list[list[float]] | None = None
    error: str | None = None
    warnings: list[str] = field(default_factory=list)
    seconds: float = 0.0
    note: str | None = None

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def failed(cls, task: FileTask, why: str) -> FileResult:
        """The failed result of ``task``: ``why``, after the input path."""
        return cls(task.index, task.input, task.output, "failed", error=f"{task.input}: {why}")


@dataclass
class BatchPlan:
    """Tasks to run; the inputs that failed while planning (missing files, unknown formats,
    patterns that match nothing, files that are not regular files); those left out with a
    note (``skipped``: an input given twice). ``report``: the checked report path, if any;
    ``run``: the run id."""

    tasks: list[FileTask]
    failed: list[FileResult]
    outdir: str
    skipped: list[FileResult] = field(default_factory=list)
    report: str | None = None
    run: str | None = None
    overwrite: bool = False

    def planned(self) -> list[FileResult]:
        """The entries planning decided already (failed and skipped)."""
        return [*self.failed, *self.skipped]
