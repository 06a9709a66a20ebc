"""The per-file work of a batch: read, bake, check, write; made durable in groups."""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

from ...errors import XformtreeError
from ...io import atomic, outputs
from .plan import not_regular
from .tasks import FileResult, FileTask

__all__ = ["GROUP_FILES", "GROUP_SECONDS", "process_file", "process_files"]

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
            asset = read_mesh_file(task.input)
            m = task.transform.matrix(asset.bounds if task.transform.needs_bounds else None)
            baked = [bake(mesh, m) for mesh in asset.meshes]
            check_float32_result(asset.meshes, baked)
            t = task.transform
            up = t.up_to if t.up_to is not None else asset.up_axis
            mpu = t.units_to if t.units_to is not None else asset.meters_per_unit
            parent = out.parent
            if made is None or parent not in made:
                parent.mkdir(parents=True, exist_ok=True)
                if made is not None:
                    made.add(parent)
            # the folder is fsync-ed once at the end of the run (or of the group), not
            # after every file
            opts = atomic.WriteOptions(overwrite, task.fsync, sync_folder=False, deferred=deferred)
            if deferred is not None:
                deferred.owner = task.index
            write_mesh_file(Asset(baked, up, mpu), out, task.fmt, opts=opts)
            result.status = "ok"
            result.vertices = sum(b.n_vertices for b in baked)
            result.faces = sum(b.n_faces for b in baked)
            result.meshes = len(baked)
            result.matrix = m.tolist()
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
            result.warnings = [
                str(w.message) for w in caught if issubclass(w.category, XformtreeWarning)
            ]
            result.seconds = time.perf_counter() - start
    return result


def process_files(
    tasks: Sequence[FileTask], on_result: Callable[[FileResult], None] | None = None
) -> list[FileResult]:
    """:func:`process_file` for many files, made durable in groups: each group's outputs
    are written under their temporary names, flushed together (concurrent fsyncs, see
    :class:`xformtree.io.atomic.DeferredCommits`), then renamed into place. Same guarantee as
    one file at a time (a final name only ever holds a complete, flushed file; a kill
    leaves temporaries that the run or the next one deletes) at a fraction of the cost of
    one fsync per file. ``on_result`` sees each result once its group is committed."""
    results: list[FileResult] = []
    group: list[FileResult] = []
    by_index = {t.index: t for t in tasks}
    deferred = atomic.DeferredCommits(fsync=any(t.fsync for t in tasks))
    made: set[Path] = set()

    def commit() -> None:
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
            group.append(_process(task, deferred, made))
            if len(group) >= GROUP_FILES or time.perf_counter() - started >= GROUP_SECONDS:
                commit()
                started = time.perf_counter()
        commit()
    except BaseException:
        deferred.abandon()
        raise
    return results
