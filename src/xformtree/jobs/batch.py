"""One transform applied to many mesh files: planning, the per-file work, executors.

The transform (:class:`BatchTransform`), column vectors, applied to every vertex::

    M = C · T(translate) · T(p) · R · S · T(-p)        C = U(up_from -> up_to) · K(units)

read right to left: scale about the pivot p, rotate about it, translate, then change units
(K = diag(k, k, k), k = metres per input unit / metres per output unit) and up axis
(U: Y -> Z is +90° about X, Z -> Y is -90° about X). ``translate`` and the pivot are in the
input's units and axes. The pivot is ``origin`` (0, 0, 0), ``center`` (of the file's
axis-aligned bounding box), ``bbox-min`` (its minimum corner) or a point; it depends on the
file, so M is computed per file (and written to the report).

Outputs mirror the inputs' relative folders: a pattern (``assets/**/*.obj``) or a folder
input keeps the path below its fixed leading folder (``assets``); a plain file goes to the
top of the output folder. Every output is written atomically; inputs are never written.

The per-file function :func:`process_file` never raises: it returns a :class:`FileResult`
(status ``ok``, ``skipped`` or ``failed`` with the message), so one bad file never stops the
others; :func:`process_files` runs many of them and makes their outputs durable in
groups (one concurrent flush per group, then the renames: a final name only ever holds a
complete, flushed file, and a kill leaves only complete outputs plus hidden temporaries
that the next run deletes). :func:`run_batch` runs them in this process (``jobs=1``), in
worker processes (``concurrent.futures.ProcessPoolExecutor``) or on a Dask distributed
cluster, whose workers must see the same input and output paths (a shared file system).
Results come back in input order whatever the executor, and the outputs are the same bytes.
"""

from __future__ import annotations

import dataclasses
import glob
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from ..io import atomic
from ..transform.affine import singular

__all__ = [
    "ORDER_TEXT",
    "UNITS",
    "BatchPlan",
    "BatchTransform",
    "FileResult",
    "FileTask",
    "meters_per_unit",
    "plan_batch",
    "process_file",
    "process_files",
    "report_document",
    "run_batch",
    "up_axis_matrix",
]

Array = NDArray[np.float64]

#: How the flags compose (the same words as the module docstring and ``xft batch --help``).
ORDER_TEXT = (
    "M = C · T(translate) · T(p) · R · S · T(-p), C = U(up-from -> up-to) · K(units-from / "
    "units-to): scale about the pivot p, rotate about it, translate, then change units and up "
    "axis; translate and pivot are in the input's units and axes"
)

#: Unit names -> metres per unit.
UNITS: dict[str, float] = {
    "km": 1000.0,
    "m": 1.0,
    "dm": 0.1,
    "cm": 0.01,
    "mm": 0.001,
    "um": 1e-6,
    "in": 0.0254,
    "ft": 0.3048,
    "yd": 0.9144,
    "mi": 1609.344,
}

PIVOTS = ("origin", "center", "bbox-min")


def meters_per_unit(spec: str | float) -> float:
    """A unit name from :data:`UNITS` or a positive number of metres per unit."""
    if isinstance(spec, str):
        key = spec.strip().lower()
        if key in UNITS:
            return UNITS[key]
        try:
            value = float(key)
        except ValueError:
            raise XformtreeError(
                f"unknown unit {spec!r}: expected one of {', '.join(UNITS)} or metres per "
                "unit as a positive number"
            ) from None
    else:
        value = float(spec)
    if not (math.isfinite(value) and value > 0):
        raise XformtreeError(f"metres per unit must be a positive finite number, got {spec!r}")
    return value


def up_axis_matrix(up_from: str, up_to: str) -> Array:
    """(3, 3) rotation taking ``up_from`` to ``up_to`` (Y or Z): Y -> Z is +90° about X."""
    a, b = up_from.upper(), up_to.upper()
    for v in (a, b):
        if v not in ("Y", "Z"):
            raise XformtreeError(f"unknown up axis {v!r}: expected Y or Z")
    if a == b:
        return np.eye(3)
    if a == "Y":  # Rx(+90): y -> z, z -> -y
        return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _vec3(value: ArrayLike, name: str) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (3,):
        raise XformtreeError(f"expected `{name}` to have 3 numbers, got {arr.shape[0]}")
    if not np.isfinite(arr).all():
        raise XformtreeError(f"`{name}` is not finite: {arr.tolist()}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclass(frozen=True)
class BatchTransform:
    """The one transform of a batch (see the module docstring for the order).

    ``rotation`` is a (3, 3) matrix (rows), ``scale`` three factors, ``pivot`` one of
    :data:`PIVOTS` or a point; up axes are "Y"/"Z" and units metres per unit, both None
    for no change. Validated on construction: finite, a proper rotation, and a non-singular
    result (a zero scale is an error).
    """

    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    pivot: str | tuple[float, float, float] = "origin"
    up_from: str | None = None
    up_to: str | None = None
    units_from: float | None = None
    units_to: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "translate", _vec3(self.translate, "translate"))
        set_(self, "scale", _vec3(self.scale, "scale"))
        rot = np.asarray(self.rotation, dtype=np.float64)
        if rot.shape != (3, 3) or not np.isfinite(rot).all():
            raise XformtreeError("expected `rotation` to be a finite (3, 3) matrix")
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
            raise XformtreeError("`rotation` is not a proper rotation matrix")
        set_(self, "rotation", tuple(tuple(float(x) for x in row) for row in rot))
        if isinstance(self.pivot, str):
            if self.pivot not in PIVOTS:
                raise XformtreeError(
                    f"unknown pivot {self.pivot!r}: expected {', '.join(PIVOTS)} or x,y,z"
                )
        else:
            set_(self, "pivot", _vec3(self.pivot, "pivot"))
        if (self.up_from is None) != (self.up_to is None):
            raise XformtreeError("--up-from and --up-to go together: give both or neither")
        if (self.units_from is None) != (self.units_to is None):
            raise XformtreeError("--units-from and --units-to go together: give both or neither")
        if self.up_from is not None:
            up_axis_matrix(self.up_from, self.up_to or "")
            set_(self, "up_from", self.up_from.upper())
            set_(self, "up_to", (self.up_to or "").upper())
        if self.units_from is not None:
            set_(self, "units_from", meters_per_unit(self.units_from))
            set_(self, "units_to", meters_per_unit(self.units_to or 0.0))
        lin = self.matrix(np.zeros((2, 3)))[:3, :3]
        if singular(lin):
            raise XformtreeError(
                f"the transform is singular (scale {list(self.scale)}): it would flatten "
                "every mesh and has no inverse for the normals"
            )

    @property
    def needs_bounds(self) -> bool:
        return self.pivot in ("center", "bbox-min")

    def conversion(self) -> Array:
        """C (4, 4): units then up axis (identity when neither is asked)."""
        c = np.eye(4)
        if self.up_from is not None and self.up_to is not None:
            c[:3, :3] = up_axis_matrix(self.up_from, self.up_to)
        if self.units_from is not None and self.units_to is not None:
            c[:3, :3] *= self.units_from / self.units_to
        return c

    def pivot_point(self, bounds: ArrayLike | None) -> Array:
        """The pivot for a file with these bounds ((2, 3) min/max; None for an empty file)."""
        if not isinstance(self.pivot, str):
            return np.asarray(self.pivot, dtype=np.float64)
        if self.pivot == "origin" or bounds is None:
            return np.zeros(3)
        b = np.asarray(bounds, dtype=np.float64)
        return b[0] if self.pivot == "bbox-min" else 0.5 * (b[0] + b[1])

    def matrix(self, bounds: ArrayLike | None = None) -> Array:
        """M (4, 4), column vectors, for a file with these bounds."""
        p = self.pivot_point(bounds)
        rs = np.asarray(self.rotation) * np.asarray(self.scale)  # R · diag(s)
        m = np.eye(4)
        m[:3, :3] = rs
        m[:3, 3] = np.asarray(self.translate) + p - rs @ p  # T(t)·T(p)·R·S·T(-p)
        return self.conversion() @ m

    def describe(self) -> dict[str, Any]:
        """The transform for the report (JSON-ready)."""
        return {
            "order": ORDER_TEXT,
            "translate": list(self.translate),
            "rotation_matrix": [list(r) for r in self.rotation],
            "scale": list(self.scale),
            "pivot": self.pivot if isinstance(self.pivot, str) else list(self.pivot),
            "up_from": self.up_from,
            "up_to": self.up_to,
            "meters_per_unit_from": self.units_from,
            "meters_per_unit_to": self.units_to,
        }


@dataclass(frozen=True)
class FileTask:
    """One file's work (picklable: sent to worker processes and Dask workers)."""

    index: int
    input: str
    output: str
    fmt: str
    transform: BatchTransform
    overwrite: bool = False
    skip_existing: bool = False
    fsync: bool = True
    output_existed: bool = False  # when the run was planned


@dataclass
class FileResult:
    """What happened to one input. ``status``: ok, skipped, failed, or planned (dry run)."""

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

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass
class BatchPlan:
    """Tasks to run and the inputs that failed already while planning (missing files,
    unknown formats, patterns that match nothing)."""

    tasks: list[FileTask]
    failed: list[FileResult]
    outdir: str


# --------------------------------------------------------------------------------------------
# planning


def _static_base(pattern: str) -> Path:
    """The leading folders of a glob pattern that hold no wildcard."""
    parts = Path(pattern).parts
    fixed: list[str] = []
    for part in parts[:-1]:
        if glob.has_magic(part):
            break
        fixed.append(part)
    return Path(*fixed) if fixed else Path(".")


def _expand(spec: str, readable: set[str]) -> tuple[list[Path], Path | None, str | None]:
    """Files of one input argument, the folder relative paths start from (None: a plain
    file), and an error message when it yields nothing."""

    def mesh_files(paths: Sequence[str]) -> list[Path]:
        out = [Path(p) for p in paths]
        return sorted(p for p in out if p.suffix.lower().lstrip(".") in readable and p.is_file())

    if glob.has_magic(spec):
        files = mesh_files(glob.glob(spec, recursive=True))
        if not files:
            return [], _static_base(spec), f"no mesh file matches {spec!r}"
        return files, _static_base(spec), None
    path = Path(spec)
    if path.is_dir():
        files = mesh_files(glob.glob(os.path.join(glob.escape(spec), "**", "*"), recursive=True))
        if not files:
            return [], path, "no mesh file in this folder"
        return files, path, None
    if not path.exists():
        return [], None, "no such file"
    return [path], None, None


def _file_id(path: str) -> tuple[int, int] | None:
    """(device, inode) of an existing file (hard links and symlinks included), else None."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino)


def _inside(child: Path, parent: Path) -> bool:
    return child == parent or parent in child.parents


def plan_batch(
    inputs: Sequence[str],
    outdir: str | os.PathLike[str],
    transform: BatchTransform,
    *,
    to: str | None = None,
    overwrite: bool = False,
    skip_existing: bool = False,
    fsync: bool = True,
) -> BatchPlan:
    """Expand inputs (files, folders, quoted globs with ``**``), map each to its output and
    check the plan before any file is written.

    XformtreeError (nothing is written) for: the output folder inside an input folder, two
    inputs with one output, an output that is an input, existing outputs without
    ``overwrite`` or ``skip_existing``, an output folder that is a file. ``fsync=False``
    skips flushing each output to the disk (still atomic against kills, not power loss).
    """
    from ..mesh.formats import FORMATS, format_of, readable_extensions

    if overwrite and skip_existing:
        raise XformtreeError("--overwrite and --skip-existing exclude each other")
    out_root = Path(outdir)
    out_abs = Path(os.path.abspath(out_root)).resolve()
    if out_root.exists() and not out_root.is_dir():
        raise XformtreeError("the output folder is a file", file=str(out_root))
    if to is not None:
        fmt = format_of(f"x.{to}", to)
        if fmt.write is None:
            raise XformtreeError(f"writing {fmt.name} files is not supported")
    readable = set(readable_extensions())
    tasks: list[FileTask] = []
    failed: list[FileResult] = []
    seen: dict[Path, str] = {}
    outputs: dict[Path, str] = {}
    index = 0
    for spec in inputs:
        files, base, problem = _expand(spec, readable)
        if base is not None and _inside(out_abs, Path(os.path.abspath(base)).resolve()):
            raise XformtreeError(
                f"the output folder {str(out_root)!r} is inside the input folder "
                f"{str(base)!r} of {spec!r}: outputs would be mixed with (and become) inputs; "
                "choose an output folder outside it",
            )
        if problem is not None:
            failed.append(FileResult(index, spec, None, "failed", error=f"{spec}: {problem}"))
            index += 1
            continue
        for f in files:
            real = f.resolve()
            if real in seen:
                continue  # the same file through two arguments: once
            seen[real] = str(f)
            rel = Path(f.name) if base is None else Path(os.path.relpath(f, base))
            if rel.parts and rel.parts[0] == "..":
                rel = Path(f.name)
            ext = f.suffix.lower().lstrip(".")
            if ext not in FORMATS:
                failed.append(
                    FileResult(
                        index,
                        str(f),
                        None,
                        "failed",
                        error=str(
                            XformtreeError(
                                f"unknown mesh format {f.suffix or '(no extension)'}: expected "
                                f"one of {', '.join('.' + e for e in FORMATS)}",
                                file=str(f),
                            )
                        ),
                    )
                )
                index += 1
                continue
            out_fmt = to or ext
            out_path = out_root / rel.with_suffix(f".{out_fmt}")
            if FORMATS[out_fmt].write is None:
                failed.append(
                    FileResult(
                        index,
                        str(f),
                        str(out_path),
                        "failed",
                        error=f"{f}: writing {out_fmt} files is not supported: choose an "
                        "output format with --to",
                    )
                )
                index += 1
                continue
            key = Path(os.path.abspath(out_path))
            if key in outputs:
                raise XformtreeError(
                    f"{outputs[key]} and {f} would both be written to {out_path}: batch them "
                    "separately or rename one"
                )
            outputs[key] = str(f)
            tasks.append(
                FileTask(
                    index,
                    str(f),
                    str(out_path),
                    out_fmt,
                    transform,
                    overwrite,
                    skip_existing,
                    fsync,
                    os.path.lexists(out_path),
                )
            )
            index += 1
    input_ids = {_file_id(p) for p in seen.values()} - {None}
    for task in tasks:
        if _file_id(task.output) in input_ids:
            raise XformtreeError(
                f"the output {task.output} is an input: inputs are never overwritten"
            )
    if not overwrite and not skip_existing:
        existing = [t.output for t in tasks if os.path.lexists(t.output)]
        if existing:
            more = f" and {len(existing) - 1} more" if len(existing) > 1 else ""
            raise XformtreeError(
                f"output exists: {existing[0]}{more} (use --overwrite to replace or "
                "--skip-existing to keep them)"
            )
    return BatchPlan(tasks, failed, str(out_root))


# --------------------------------------------------------------------------------------------
# the per-file work


def _message(e: BaseException, input_path: str) -> str:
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


def _process(
    task: FileTask,
    deferred: atomic.DeferredCommits | None,
    made: set[Path] | None = None,
) -> FileResult:
    """:func:`process_file`; with ``deferred``, the output stays under its temporary name
    until ``deferred.commit()`` (see :func:`process_files`); ``made``: output folders
    created already in this run (one mkdir per folder, not per file)."""
    from ..errors import XformtreeWarning
    from ..mesh.bake import bake
    from ..mesh.formats import Asset, read_mesh_file, write_mesh_file

    start = time.perf_counter()
    result = FileResult(task.index, task.input, task.output, "failed")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", XformtreeWarning)
        try:
            out = Path(task.output)
            if out.exists():
                if task.skip_existing:
                    result.status = "skipped"
                    return result
                if not task.overwrite:
                    raise XformtreeError(
                        "output exists (use --overwrite or --skip-existing)", file=str(out)
                    )
            asset = read_mesh_file(task.input)
            m = task.transform.matrix(asset.bounds if task.transform.needs_bounds else None)
            baked = [bake(mesh, m) for mesh in asset.meshes]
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
            opts = atomic.WriteOptions(
                task.overwrite, task.fsync, sync_folder=False, deferred=deferred
            )
            if deferred is not None:
                deferred.owner = task.index
            write_mesh_file(Asset(baked, up, mpu), out, task.fmt, opts=opts)
            result.status = "ok"
            result.vertices = sum(b.n_vertices for b in baked)
            result.faces = sum(b.n_faces for b in baked)
            result.meshes = len(baked)
            result.matrix = m.tolist()
        except Exception as e:  # one file's failure, whatever it is, must not stop the batch
            result.error = _message(e, task.input)
            if deferred is not None:
                deferred.discard(task.index)
        finally:
            result.warnings = [
                str(w.message) for w in caught if issubclass(w.category, XformtreeWarning)
            ]
            result.seconds = time.perf_counter() - start
    return result


#: A group is committed (one flush, then the renames) after this many files or seconds.
GROUP_FILES = 32
GROUP_SECONDS = 0.5


def process_files(
    tasks: Sequence[FileTask], on_result: Callable[[FileResult], None] | None = None
) -> list[FileResult]:
    """:func:`process_file` for many files, made durable in groups: each group's outputs
    are written under their temporary names, flushed together (concurrent fsyncs, see
    :class:`xformtree.io.atomic.DeferredCommits`), then renamed into place. Same guarantee as
    one file at a time (a final name only ever holds a complete, flushed file; a kill
    leaves temporaries that the next run deletes) at a fraction of the cost of one fsync
    per file. ``on_result`` sees each result once its group is committed."""
    results: list[FileResult] = []
    group: list[FileResult] = []
    deferred = atomic.DeferredCommits(fsync=any(t.fsync for t in tasks))
    made: set[Path] = set()

    def commit() -> None:
        errors = deferred.commit()
        for r in group:
            e = errors.get(r.index)
            if e is not None:
                r.status, r.error = "failed", _message(e, r.input)
                r.vertices = r.faces = r.meshes = r.matrix = None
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


# --------------------------------------------------------------------------------------------
# executors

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
    from ..mesh import formats as meshio  # noqa: F401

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
    """Run every task of ``plan``; return all results (planning failures included) in
    input order. ``progress(result, done, total)`` is called as each file finishes."""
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
    folders = {str(Path(r.output).parent) for r in results if r.status == "ok" and r.output}
    # the local executor fsyncs folders with each group (process_files); Dask's
    # process_file does not
    if executor == "dask" and any(t.fsync for t in plan.tasks):
        for folder in sorted(folders):  # the renames done in them, on disk
            atomic.fsync_folder(folder)
    return sorted([*plan.failed, *results], key=lambda r: r.index)


def dry_run(plan: BatchPlan) -> list[FileResult]:
    """What a run would do, touching nothing: planned or skipped (existing output)."""
    results = [
        FileResult(
            t.index,
            t.input,
            t.output,
            "skipped" if t.skip_existing and os.path.exists(t.output) else "planned",
        )
        for t in plan.tasks
    ]
    return sorted([*plan.failed, *results], key=lambda r: r.index)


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
