"""Planning a batch: inputs expanded, each mapped to its output, every rule checked before
any file is written (see :mod:`xformtree.jobs.batch`)."""

from __future__ import annotations

import glob
import os
import stat
from collections.abc import Sequence
from pathlib import Path

from ...assets import EDITABLE_EXTENSIONS
from ...errors import XformtreeError
from ...io import atomic, outputs
from .tasks import BatchPlan, FileResult, FileTask
from .transform import BatchTransform

__all__ = ["dry_run", "plan_batch"]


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
    file), and an error message when it yields nothing. Entries with a mesh extension that
    are not folders are kept even when they are not regular files (they fail, reported)."""

    def mesh_files(paths: Sequence[str]) -> list[Path]:
        out = [Path(p) for p in paths]
        return sorted(p for p in out if p.suffix.lower().lstrip(".") in readable and not p.is_dir())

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


def not_regular(path: str | os.PathLike[str]) -> str | None:
    """Why ``path`` cannot be read as a mesh file (a FIFO, a device, a socket), else None."""
    try:
        mode = os.stat(path).st_mode
    except OSError as e:
        return e.strerror or str(e)
    if stat.S_ISREG(mode):
        return None
    kind = (
        "a FIFO"
        if stat.S_ISFIFO(mode)
        else "a device"
        if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
        else "a socket"
        if stat.S_ISSOCK(mode)
        else "not a regular file"
    )
    return f"{kind}, not a regular file: only mesh files are read"


def _inside(child: Path, parent: Path) -> bool:
    return child == parent or parent in child.parents


def _failed(index: int, path: str, output: str | None, message: str) -> FileResult:
    return FileResult(index, path, output, "failed", error=message)


def plan_batch(
    inputs: Sequence[str],
    outdir: str | os.PathLike[str],
    transform: BatchTransform,
    *,
    to: str | None = None,
    overwrite: bool = False,
    skip_existing: bool = False,
    fsync: bool = True,
    report: str | os.PathLike[str] | None = None,
    mode: str | None = None,
    flatten: bool = False,
    metrics: bool = False,
    strict: bool = False,
    time: float | None = None,
) -> BatchPlan:
    """Expand inputs (files, folders, quoted globs with ``**``), map each to its output and
    check the plan before any file is written.

    XformtreeError (nothing is written) for: the output folder inside an input folder, two
    inputs with one output, an output that is an input, existing outputs without
    ``overwrite`` or ``skip_existing``, an output folder that is a file, a symbolically
    linked folder below the output folder, a ``report`` path that is an input, an output,
    an existing file without ``overwrite``, or in a folder that is missing or not writable.
    Every input path gets a task or an entry saying why not. ``fsync=False`` skips
    flushing each output to the disk (still atomic against kills, not power loss).
    ``mode``, ``flatten``, ``metrics``, ``strict``, ``time``: how glTF and USD files are
    edited whole (see :class:`FileTask`); ``mode="root"`` needs the input's format out.
    """
    from ...mesh.formats import FORMATS, format_of, readable_extensions

    if overwrite and skip_existing:
        raise XformtreeError("--overwrite and --skip-existing exclude each other")
    if mode not in (None, "root", "bake"):
        raise XformtreeError(f"unknown mode {mode!r}: expected root or bake")
    edit = {"mode": mode, "flatten": flatten, "metrics": metrics, "strict": strict, "time": time}
    out_root = Path(outdir)
    out_abs = Path(os.path.abspath(out_root)).resolve()
    if out_root.exists() and not out_root.is_dir():
        raise XformtreeError("the output folder is a file", file=str(out_root))
    if to is not None:
        fmt = format_of(f"x.{to}", to)
        if fmt.write is None:
            raise XformtreeError(f"writing {fmt.name} files is not supported")
    run = atomic.run_id()
    readable = set(readable_extensions())
    tasks: list[FileTask] = []
    failed: list[FileResult] = []
    skipped: list[FileResult] = []
    seen: dict[str, int] = {}  # absolute input path -> index of its entry
    outs: dict[Path, str] = {}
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
            failed.append(_failed(index, spec, None, f"{spec}: {problem}"))
            index += 1
            continue
        for f in files:
            key = os.path.normpath(os.path.abspath(f))
            if key in seen:  # the same path through two arguments: written once
                note = f"the same input path as entry {seen[key]}: written once"
                skipped.append(FileResult(index, str(f), None, "skipped", note=note))
                index += 1
                continue
            seen[key] = index
            why = not_regular(f)
            if why is not None:
                failed.append(_failed(index, str(f), None, f"{f}: {why}"))
                index += 1
                continue
            rel = Path(f.name) if base is None else Path(os.path.relpath(f, base))
            if rel.parts and rel.parts[0] == "..":
                rel = Path(f.name)
            ext = f.suffix.lower().lstrip(".")
            if ext not in FORMATS:
                err = XformtreeError(
                    f"unknown mesh format {f.suffix or '(no extension)'}: expected "
                    f"one of {', '.join('.' + e for e in FORMATS)}",
                    file=str(f),
                )
                failed.append(_failed(index, str(f), None, str(err)))
                index += 1
                continue
            out_fmt = to or ext
            out_path = out_root / rel.with_suffix(f".{out_fmt}")
            whole = out_fmt == ext and f".{ext}" in EDITABLE_EXTENSIONS
            if FORMATS[out_fmt].write is None and not whole:
                message = (
                    f"{f}: writing {out_fmt} files is not supported: choose an output "
                    "format with --to"
                )
                failed.append(_failed(index, str(f), str(out_path), message))
                index += 1
                continue
            okey = Path(os.path.abspath(out_path))
            if okey in outs:
                raise XformtreeError(
                    f"{outs[okey]} and {f} would both be written to {out_path}: batch them "
                    "separately or rename one"
                )
            outs[okey] = str(f)
            existed = os.path.lexists(out_path)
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
                    existed,
                    run,
                    **edit,
                )  # fmt: skip
            )
            index += 1
    reads = outputs.ReadFiles(seen)
    reads.add(s for p in seen for s in outputs.side_files(p))
    written = [t.output for t in tasks]
    written += [str(Path(t.output).with_suffix(".mtl")) for t in tasks if t.fmt == "obj"]
    outputs.refuse_reads(written, reads)
    outputs.refuse_linked_folders(out_root, [t.output for t in tasks])
    outputs.existing_outputs(
        [t.output for t in tasks], overwrite=overwrite, skip_existing=skip_existing
    )
    checked = None
    if report is not None:
        checked = _check_report(report, reads, written, overwrite)
    return BatchPlan(tasks, failed, str(out_root), skipped, checked, run, overwrite)


def _check_report(
    report: str | os.PathLike[str],
    reads: outputs.ReadFiles,
    written: Sequence[str],
    overwrite: bool,
) -> str:
    """The report is an output like any other: never an input or one of the run's outputs,
    an existing file only with ``overwrite``, its folder there and writable (checked now,
    before any output is written)."""
    path = os.fspath(report)
    outputs.refuse_reads([path], reads)
    mine = outputs.ReadFiles(written)
    if mine.which(path) is not None:
        raise XformtreeError(
            "the report is one of the batch's outputs: choose another report file", file=path
        )
    if os.path.isdir(path):
        raise XformtreeError("the report is a folder: expected a file name", file=path)
    outputs.existing_outputs([path], overwrite=overwrite)
    folder = Path(path).parent
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise XformtreeError(f"the report's folder {what}", file=str(folder))
    atomic.check_writable_folder(folder)
    return path


def dry_run(plan: BatchPlan) -> list[FileResult]:
    """What a run would do, touching nothing: planned or skipped (a complete existing
    output). A glTF or USD file edited whole also gets what its mode would lose (its
    ``warnings``), or fails with the reason its mode would refuse it."""
    from .work import plan_whole

    results = []
    for t in plan.tasks:
        done = t.skip_existing and outputs.output_complete(t.output)
        r = FileResult(t.index, t.input, t.output, "skipped" if done else "planned")
        if not done:
            plan_whole(t, r)
        results.append(r)
    return sorted([*plan.planned(), *results], key=lambda r: r.index)
