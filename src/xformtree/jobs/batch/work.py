"""The per-file work of a batch: read, bake, check, write; made durable in groups."""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

from ...assets.losses import ROOT_REFUSED
from ...errors import XformtreeError
from ...io import atomic, outputs
from .plan import not_regular
from .tasks import FileResult, FileTask
from .transform import BatchTransform

__all__ = [
    "GROUP_FILES",
    "GROUP_SECONDS",
    "edits_whole",
    "plan_whole",
    "process_file",
    "process_files",
]

#: A group is committed (one flush, then the renames) after this many files or seconds.
GROUP_FILES = 32
GROUP_SECONDS = 0.5


def message(e: BaseException, input_path: str) -> str:
    """One line for a file's failure, naming the file it concerns."""
    if isinstance(e, XformtreeError):
        return str(e) if e.file is not None else f"{input_path}: {e}"
    if isinstance(e, OSError):
        where = e.filename or input_path
        return f"{where}: {e.strerror or e}"
    if isinstance(e, MemoryError):
        return f"{input_path}: out of memory"
    return f"{input_path}: internal error: {type(e).__name__}: {e}"


def process_file(task: FileTask) -> FileResult:
    """Read, bake, write one file; never raises (a failure is a ``failed`` result). The
    output is flushed to the disk (unless ``task.fsync`` is False) and renamed into place
    before this returns."""
    return _process(task, None)


def _keep_existing(task: FileTask, out: Path) -> bool | None:
    """For an output that exists: True to keep it (skipped), False to redo it (an
    incomplete output under skip_existing: replaced); raises without either flag."""
    if task.skip_existing:
        return outputs.output_complete(out)
    if not task.overwrite:
        raise atomic.exists_error(out)
    return False


def _process(
    task: FileTask,
    deferred: atomic.DeferredCommits | None,
    made: set[Path] | None = None,
) -> FileResult:
    """:func:`process_file`; with ``deferred``, the output stays under its temporary name
    until ``deferred.commit()`` (see :func:`process_files`); ``made``: output folders
    created already in this run (one mkdir per folder, not per file)."""
    from ...assets.conversion import conversion_warnings
    from ...errors import XformtreeWarning
    from ...mesh.bake import bake, check_float32_result
    from ...mesh.formats import Asset, read_mesh_file, write_mesh_file

    start = time.perf_counter()
    if task.run is not None:
        atomic.set_run_id(task.run)
    result = FileResult(task.index, task.input, task.output, "failed")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", XformtreeWarning)
        try:
            out = Path(task.output)
            overwrite = task.overwrite
            if os.path.lexists(out):
                if _keep_existing(task, out):
                    result.status = "skipped"
                    return result
                if task.skip_existing:
                    warnings.warn(
                        f"{out}: the existing output is incomplete (a missing or short file): "
                        "written again",
                        XformtreeWarning,
                        stacklevel=1,
                    )
                overwrite = True
            why = not_regular(task.input)
            if why is not None:
                raise XformtreeError(why, file=task.input)
            if edits_whole(task):
                _edit_whole(task, out, overwrite, deferred, made, result)
                return result
            if task.mode == "root":
                raise XformtreeError(ROOT_REFUSED, file=task.input)
            asset = read_mesh_file(task.input)
            lost = conversion_warnings(task.input, task.fmt, task.strict, asset)  # --to
            m = task.transform.matrix(asset.bounds if task.transform.needs_bounds else None)
            baked = [bake(mesh, m) for mesh in asset.meshes]
            check_float32_result(asset.meshes, baked)
            t = task.transform
            up = t.up_to if t.up_to is not None else asset.up_axis
            mpu = t.units_to if t.units_to is not None else asset.meters_per_unit
            opts = _write_options(task, out, overwrite, deferred, made)
            write_mesh_file(Asset(baked, up, mpu), out, task.fmt, opts=opts)
            result.status = "ok"
            result.vertices = sum(b.n_vertices for b in baked)
            result.faces = sum(b.n_faces for b in baked)
            result.meshes = len(baked)
            result.matrix = m.tolist()
            result.warnings += lost
        except atomic.OutputExists as e:  # another run wrote it since: what it asked for
            if deferred is not None:
                deferred.discard(task.index)
            if task.skip_existing:
                result.status = "skipped"
            else:
                result.error = message(e, task.input)
        except Exception as e:  # one file's failure, whatever it is, must not stop the batch
            result.error = message(e, task.input)
            if deferred is not None:
                deferred.discard(task.index)
        finally:
            result.warnings += [
                str(w.message) for w in caught if issubclass(w.category, XformtreeWarning)
            ]
            result.seconds = time.perf_counter() - start
    return result


def _write_options(
    task: FileTask,
    out: Path,
    overwrite: bool,
    deferred: atomic.DeferredCommits | None,
    made: set[Path] | None,
) -> atomic.WriteOptions:
    """The output's folder made (once per run) and how it is written: the folder is
    fsync-ed once at the end of the run (or of the group), not after every file."""
    parent = out.parent
    if made is None or parent not in made:
        parent.mkdir(parents=True, exist_ok=True)
        if made is not None:
            made.add(parent)
    if deferred is not None:
        deferred.owner = task.index
    return atomic.WriteOptions(overwrite, task.fsync, sync_folder=False, deferred=deferred)


def edits_whole(task: FileTask) -> bool:
    """A file of a format :func:`xformtree.assets.edit_asset` edits (glTF, USD, OBJ, PLY,
    STL, OFF) written in its own format: edited whole, not converted."""
    from ...assets import EDITABLE_EXTENSIONS

    ext = Path(task.input).suffix.lower()
    return ext in EDITABLE_EXTENSIONS and Path(task.output).suffix.lower() == ext


def _edit_whole(
    task: FileTask,
    out: Path,
    overwrite: bool,
    deferred: atomic.DeferredCommits | None,
    made: set[Path] | None,
    result: FileResult,
) -> None:
    """:func:`xformtree.assets.edit_asset` for one file: the transform above the roots
    (root mode, the default) or baked, everything else in the file kept; its losses are
    the file's warnings."""
    from ...assets import edit_asset
    from ...mesh.formats import read_mesh_file

    t = task.transform
    bounds = read_mesh_file(task.input).bounds if t.needs_bounds else None
    m = t.matrix(bounds)
    metrics, only = _metrics(task, result)
    opts = _write_options(task, out, overwrite, deferred, made)
    edited = edit_asset(
        task.input,
        out,
        m,
        mode=task.mode,  # type: ignore[arg-type]  # None: the format's default
        time=task.time,
        flatten=task.flatten,
        metrics=metrics,
        metrics_only=only,
        strict=task.strict,
        write_options=opts,
    )
    result.status = "ok"
    result.vertices, result.faces, result.meshes = edited.vertices, edited.faces, edited.meshes
    result.matrix = m.tolist()
    result.warnings += [f"{task.input}: {w}" for w in edited.warnings]
    if edited.meshes == 0:
        result.note = "the file has no mesh"


def plan_whole(task: FileTask, result: FileResult) -> None:
    """For a dry run: what editing ``task``'s file whole would lose (``result.warnings``)
    or why it would fail (``result`` failed); other files are left as they are."""
    if not edits_whole(task) and task.mode != "root":
        _plan_conversion(task, result)
        return
    from ...assets import plan_losses

    try:
        if not edits_whole(task):
            raise XformtreeError(ROOT_REFUSED, file=task.input)
        metrics, only = _metrics(task, result)
        t = task.transform
        if t.needs_bounds:
            from ...mesh.formats import read_mesh_file

            m = t.matrix(read_mesh_file(task.input).bounds)
        else:
            m = t.matrix(None)
        planned = plan_losses(
            task.input,
            m,
            mode=task.mode,  # type: ignore[arg-type]  # None: the format's default
            time=task.time,
            flatten=task.flatten,
            metrics=metrics,
            metrics_only=only,
        )
        result.warnings += [f"{task.input}: {w}" for w in planned.warnings]
        result.matrix = m.tolist()
    except Exception as e:  # the reason the run would fail this file
        result.status, result.error = "failed", message(e, task.input)


def _plan_conversion(task: FileTask, result: FileResult) -> None:
    """For a dry run: what converting ``task``'s file to another format would lose."""
    from ...assets.conversion import conversion_warnings

    try:
        result.warnings += conversion_warnings(task.input, task.fmt, task.strict)
    except Exception as e:  # the reason the run would fail this file
        result.status, result.error = "failed", message(e, task.input)


def _metrics(task: FileTask, result: FileResult) -> tuple[dict[str, object] | None, bool]:
    """The output stage's metrics, and whether they alone stand for the transform."""
    t = task.transform
    metrics: dict[str, object] = {}
    if t.up_to is not None:
        metrics["upAxis"] = t.up_to.upper()
    if t.units_to is not None:
        metrics["metersPerUnit"] = t.units_to
    only = task.metrics and bool(metrics) and _only_metrics(t)
    if task.metrics and not only:
        result.warnings.append(
            f"{task.input}: stage metrics alone cannot hold this transform (it moves, turns "
            "or scales): authored as a matrix"
        )
    return metrics or None, only


def _only_metrics(t: BatchTransform) -> bool:
    """Whether a batch transform is nothing but an up-axis and unit change."""
    identity = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    return (
        tuple(t.translate) == (0.0, 0.0, 0.0)
        and tuple(map(tuple, t.rotation)) == identity
        and tuple(t.scale) == (1.0, 1.0, 1.0)
    )


def process_files(
    tasks: Sequence[FileTask],
    on_result: Callable[[FileResult], None] | None = None,
    *,
    on_start: Callable[[int | None], None] | None = None,
    stop: Callable[[], bool] | None = None,
) -> list[FileResult]:
    """:func:`process_file` for many files, made durable in groups: each group's outputs
    are written under their temporary names, flushed together (concurrent fsyncs, see
    :class:`xformtree.io.atomic.DeferredCommits`), then renamed into place. Same guarantee as
    one file at a time (a final name only ever holds a complete, flushed file; a kill
    leaves temporaries that the run or the next one deletes) at a fraction of the cost of
    one fsync per file. ``on_result`` sees each result once its group is committed;
    ``on_start(index)`` is called as each file starts and ``on_start(None)`` as each group's
    commit starts; ``stop()``, asked before each file, ends the run early when True (the
    files done so far committed, the others left out of the results)."""
    results: list[FileResult] = []
    group: list[FileResult] = []
    by_index = {t.index: t for t in tasks}
    deferred = atomic.DeferredCommits(fsync=any(t.fsync for t in tasks))
    made: set[Path] = set()

    def commit() -> None:
        if on_start is not None and group:
            on_start(None)
        errors = deferred.commit()
        for r in group:
            e = errors.get(r.index)
            if e is not None:
                r.vertices = r.faces = r.meshes = r.matrix = None
                if isinstance(e, atomic.OutputExists) and by_index[r.index].skip_existing:
                    r.status = "skipped"  # a concurrent run wrote it first
                else:
                    r.status, r.error = "failed", message(e, r.input)
            results.append(r)
            if on_result is not None:
                on_result(r)
        group.clear()

    started = time.perf_counter()
    try:
        for task in tasks:
            if stop is not None and stop():
                break
            if on_start is not None:
                on_start(task.index)
            group.append(_process(task, deferred, made))
            if len(group) >= GROUP_FILES or time.perf_counter() - started >= GROUP_SECONDS:
                commit()
                started = time.perf_counter()
        commit()
    except BaseException:
        deferred.abandon()
        raise
    return results
