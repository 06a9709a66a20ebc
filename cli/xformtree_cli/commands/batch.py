"""``xft batch INPUTS… -o OUTDIR``: one transform applied to many mesh or USD files.

Parses the flags into a :class:`xformtree.jobs.batch.BatchTransform`, plans the run (library),
runs it with the chosen executor, prints progress and failures on stderr, writes the
``--report``, and exits 1 if any file failed. ``--dry-run`` prints the plan on stdout.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import click
import numpy as np

from xformtree.errors import XformtreeError
from xformtree.jobs.batch import UNITS, BatchTransform

from ..errors import error, warn
from ..options import Command, debug_option, rotation_options
from ..render.output import write
from ..render.progress import Progress, on_result, render_batch, summary

__all__ = ["batch"]

_WRITABLE = ("glb", "gltf", "obj", "ply", "stl", "off", "usda", "usdc", "usd")


class _Numbers(click.ParamType):
    """Comma-separated numbers (``1,2,3``); ``sizes`` says how many are accepted."""

    name = "numbers"

    def __init__(self, sizes: tuple[int, ...], metavar: str) -> None:
        self.sizes = sizes
        self.metavar = metavar

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return self.metavar

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if not isinstance(value, str):
            return value
        fields = [f for f in value.replace(",", " ").split()]
        try:
            numbers = tuple(float(f) for f in fields)
        except ValueError:
            self.fail(f"{value!r} is not a list of numbers ({self.metavar})", param, ctx)
        if len(numbers) not in self.sizes:
            want = " or ".join(str(n) for n in self.sizes)
            self.fail(f"expected {want} numbers ({self.metavar}), got {len(numbers)}", param, ctx)
        return numbers


class _Pivot(click.ParamType):
    name = "pivot"

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return "origin|center|bbox-min|X,Y,Z"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if not isinstance(value, str) or value in ("origin", "center", "bbox-min"):
            return value
        return _Numbers((3,), "X,Y,Z").convert(value, param, ctx)


class _Unit(click.ParamType):
    name = "unit"

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return "UNIT"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if not isinstance(value, str):
            return value
        if value.lower() in UNITS:
            return value.lower()
        try:
            float(value)
        except ValueError:
            self.fail(
                f"{value!r} is not a unit: expected {', '.join(UNITS)} or metres per unit",
                param,
                ctx,
            )
        return value


_UP = click.Choice(["Y", "Z"], case_sensitive=False)

HELP = """One transform applied to many mesh or USD files, written to OUTDIR.

INPUTS are files, folders (every mesh file below them) or quoted glob patterns
('assets/**/*.obj'; ** is any depth). Outputs keep the inputs' relative folders: below
OUTDIR, a pattern's or folder's files keep their path below its fixed leading folder, a
plain file goes to the top. The format is the input's unless --to.

\b
The transform (column vectors, applied to every vertex; normals by the
inverse transpose, winding reversed for a mirror):
  M = C · T(translate) · T(p) · R · S · T(-p)
  C = U(up-from -> up-to) · K(units-from / units-to)
read right to left: scale about the pivot p, rotate about it, translate,
then change units and up axis. --translate and --pivot are in the input's
units and axes. --rotate takes Euler angles in --order sequence order
(default xyz extrinsic, as `xft rot`); --orient a quaternion w,x,y,z.
Up axis Y -> Z is +90 degrees about X. The matrix of each file is in the
report.

Every output is written atomically (temporary file beside it, then rename), inputs are
never written, an existing output is refused unless --overwrite or --skip-existing
(which keeps only complete outputs: a .gltf missing its buffer is written again), no
output goes through a linked folder below OUTDIR. The --report file is an output too:
never an input or an output of the run, never an existing file without --overwrite.
Every input gets its output or a report entry saying why not. A file that fails (also a
result that overflows 32-bit floats or collapses to a point) is reported and the others
go on; the exit status is 1 if any failed.

Outputs are made durable in groups (up to 32 files or half a second per process): the
group's temporaries are flushed to the disk together, then renamed, then their folders
flushed. So a final name only ever holds a complete file, even after a kill or a power
loss; a run killed mid-way leaves only complete outputs (and hidden temporaries that the
next run deletes; those of workers killed during a run are deleted at its end), and
rerunning it with --skip-existing does the rest. When the command returns, every output
it reports written is on the disk. --no-fsync skips the flushes: still complete files
after a kill, not after a power loss.

-j N starts N worker processes once and feeds them files in chunks. --timeout S: a file
that takes longer than S seconds (a file that hangs or is too big to parse) fails with
"timed out after S s", its worker is replaced, nothing of it is left, the others go on
(then even -j 1 runs in one worker process).
--executor dask runs the same per-file work on a Dask cluster whose workers see the same
input and output paths (a shared file system); -j is then ignored, --timeout refused.

glTF and USD files written in their own format come back whole. --mode root (their
default) puts the transform above the roots (glTF: the roots' matrices or a new root
node; USD: an op on the root layer's topmost prims, with --metrics only the stage's
upAxis/metersPerUnit when nothing but those change); --mode bake (the only mode for OBJ,
PLY, STL, OFF) writes world-space geometry with identity transforms (--flatten: one
level). Materials, textures, UV sets, skins, animations, cameras, extensions, variants,
references and payloads are kept; what a mode cannot keep is a warning per file
(--strict: the file fails). Animated or skinned files are baked only at --time T
(glTF: seconds; USD: time codes). OBJ, PLY, STL and OFF files are edited in place:
UVs, colours, groups, materials (.mtl and images copied beside the output), PLY
properties and encoding, STL headers and attribute bytes are kept. --to FORMAT converts,
and each file's warnings name what it lost.

\b
Example:
  xft batch 'assets/**/*.obj' -o converted/ --up-from Y --up-to Z \\
      --units-from cm --units-to m -j 2
"""


@click.command(
    "batch", cls=Command, help=HELP, short_help="Apply one transform to many mesh/USD files."
)
@click.argument("inputs", nargs=-1, required=True, metavar="INPUTS...")
@click.option("-o", "--output", "outdir", required=True, metavar="OUTDIR", help="Output folder.")
@click.option("--to", "to", type=click.Choice(_WRITABLE), help="Output format (default: input's).")
@click.option("--translate", type=_Numbers((3,), "X,Y,Z"), help="Translation (input units).")
@click.option("--rotate", type=_Numbers((3,), "A1,A2,A3"), help="Euler angles, --order sequence.")
@click.option("--orient", type=_Numbers((4,), "W,X,Y,Z"), help="Rotation as a quaternion.")
@rotation_options("order", "extrinsic", "radians", "xyzw")
@click.option("--scale", type=_Numbers((1, 3), "S|X,Y,Z"), help="Scale: one factor or three.")
@click.option(
    "--pivot", type=_Pivot(), default="origin", show_default=True, help="Rotate/scale about it."
)
@click.option("--up-from", type=_UP, help="Up axis of the inputs (with --up-to).")
@click.option("--up-to", type=_UP, help="Up axis of the outputs (with --up-from).")
@click.option("--units-from", type=_Unit(), help=f"Input unit ({', '.join(UNITS)} or m/unit).")
@click.option("--units-to", type=_Unit(), help="Output unit (with --units-from).")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Worker processes (local executor).")  # fmt: skip
@click.option("--executor", type=click.Choice(["local", "dask"]), default="local",
              show_default=True, help="Where files are processed.")  # fmt: skip
@click.option("--scheduler", metavar="ADDRESS", help="Dask scheduler (tcp://host:8786).")
@click.option("--progress/--no-progress", default=None,
              help="Progress bar on stderr (default: only on a terminal).")  # fmt: skip
@click.option("--report", "report_path", metavar="FILE.json", help="Per-file JSON report.")
@click.option("--skip-existing", is_flag=True, help="Keep outputs that exist; do the rest.")
@click.option("--overwrite", is_flag=True, help="Replace outputs that exist.")
@click.option("--dry-run", is_flag=True, help="Print what would be written; write nothing.")
@click.option("--mode", type=click.Choice(["root", "bake"]),
              help="glTF/USD: transform above the roots or baked (default: root).")  # fmt: skip
@click.option("--flatten", is_flag=True, help="Bake: one level of nodes; USD: one layer.")
@click.option("--metrics", is_flag=True,
              help="USD: up-axis/unit changes as stage metadata, not a matrix.")  # fmt: skip
@click.option("--strict", is_flag=True, help="A file the mode cannot keep whole fails.")
@click.option("--time", "time_", type=float, metavar="T",
              help="Bake animated/skinned files at T (glTF s, USD time codes).")  # fmt: skip
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), metavar="S",
              help="A file that takes longer than S seconds fails; the others go on.")  # fmt: skip
@click.option("--no-fsync", is_flag=True,
              help="Do not flush outputs to the disk before their rename: faster; still "
              "atomic if the run is killed, not if the machine loses power.")  # fmt: skip
@debug_option
def batch(
    inputs: Sequence[str],
    outdir: str,
    to: str | None,
    translate: tuple[float, ...] | None,
    rotate: tuple[float, ...] | None,
    orient: tuple[float, ...] | None,
    conv: Any,
    scale: tuple[float, ...] | None,
    pivot: Any,
    up_from: str | None,
    up_to: str | None,
    units_from: str | None,
    units_to: str | None,
    jobs: int,
    executor: str,
    scheduler: str | None,
    progress: bool | None,
    report_path: str | None,
    skip_existing: bool,
    overwrite: bool,
    dry_run: bool,
    mode: str | None,
    flatten: bool,
    metrics: bool,
    strict: bool,
    time_: float | None,
    timeout: float | None,
    no_fsync: bool,
) -> int:
    from xformtree.jobs.batch_run import batch_job

    ctx = click.get_current_context()
    if rotate is not None and orient is not None:
        raise click.UsageError("--rotate and --orient exclude each other", ctx=ctx)
    if overwrite and skip_existing:
        raise click.UsageError("--overwrite and --skip-existing exclude each other", ctx=ctx)
    pairs = (("--up-from", up_from, "--up-to", up_to),
             ("--units-from", units_from, "--units-to", units_to))  # fmt: skip
    for a, a_value, b, b_value in pairs:
        if (a_value is None) != (b_value is None):
            raise click.UsageError(f"{a} and {b} go together: give both", ctx=ctx)
    if scheduler and executor != "dask":
        raise click.UsageError("--scheduler needs --executor dask", ctx=ctx)
    if executor == "dask" and not scheduler:
        raise click.UsageError("--executor dask needs --scheduler ADDRESS", ctx=ctx)
    if executor == "dask" and timeout is not None:
        raise click.UsageError("--timeout needs the local executor", ctx=ctx)

    transform = BatchTransform(
        translate=translate or (0.0, 0.0, 0.0),
        rotation=_rotation(rotate, orient, conv),
        scale=(scale * 3 if scale is not None and len(scale) == 1 else scale) or (1.0, 1.0, 1.0),
        pivot=pivot,
        up_from=up_from,
        up_to=up_to,
        units_from=units_from,
        units_to=units_to,
    )
    show = not dry_run and (progress if progress is not None else sys.stderr.isatty())
    bars: list[Progress] = []

    def start(plan: Any) -> None:
        if show:
            bars.append(Progress(len(plan.tasks)))
        for r in plan.failed:
            error(r.error or r.input)
        for r in plan.skipped:
            warn(f"{r.input}: {r.note}")

    outcome = batch_job(
        inputs,
        outdir,
        transform,
        to=to,
        overwrite=overwrite,
        skip_existing=skip_existing,
        fsync=not no_fsync,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        dry=dry_run,
        report_path=report_path,
        on_plan=start,
        on_result=lambda r, n, total: on_result(r, n, total, bars[0] if bars else None),
        mode=mode,
        flatten=flatten,
        metrics=metrics,
        strict=strict,
        time=time_,
        timeout=timeout,
    )
    if bars:
        bars[0].close()
    write(render_batch(outcome, outdir))
    if dry_run:
        for r in outcome.results:
            for w in r.warnings:  # what a glTF/USD file's mode would lose
                warn(w)
            if r.status == "failed":
                error(r.error or r.input)
    closing = summary(outcome, outdir)
    if closing:
        click.echo(closing, err=True)
    return 1 if outcome.counts["failed"] else 0


def _rotation(
    rotate: tuple[float, ...] | None, orient: tuple[float, ...] | None, conv: Any
) -> np.ndarray:
    from xformtree.rotation.spec import matrix_from_euler_or_quat

    try:
        return matrix_from_euler_or_quat(
            rotate,
            orient,
            seq=conv.seq,
            extrinsic=conv.extrinsic,
            degrees=conv.degrees,
            xyzw=conv.xyzw,
        )
    except XformtreeError as e:
        flag = "--rotate" if rotate is not None else "--orient"
        raise XformtreeError(f"{flag}: {e.message}") from None
