"""``xft vec``: vector algebra on 3-vectors (``xformtree.vector``), from arguments or rows.

Each subcommand takes its numbers as arguments (spaces or commas) or, when none are given,
streams rows from stdin chunk by chunk, as ``xft rot`` does: a bad row stops the stream
after every good row before it, naming ``<stdin>:N``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import click
import numpy as np

from xformtree.errors import XformtreeError
from xformtree.io.textrows import iter_row_chunks, parse_number

from ..options import Command, debug_option, format_option, precision_option
from ..render import format as _format
from ..render.output import write

__all__ = ["vec"]

_STDIN = "<stdin>"
_VALUE_SETTINGS = {"ignore_unknown_options": True}  # negative numbers are values
_XYZ = ["x", "y", "z"]
_AB = ["ax", "ay", "az", "bx", "by", "bz"]


@dataclass(frozen=True)
class _Op:
    """One subcommand: ``width`` input numbers per row -> ``columns`` output numbers."""

    columns: list[str]
    key: str
    inputs: list[str]
    run: Callable[[np.ndarray], np.ndarray]


def _ops(radians: bool, frame: bool, m4: np.ndarray | None, points: bool) -> dict[str, _Op]:
    from xformtree import vector as v

    deg = not radians
    unit = "rad" if radians else "deg"

    def cosines(r: np.ndarray) -> np.ndarray:
        if frame:
            return v.matrix_from_axes(r[:, 0:3], r[:, 3:6], r[:, 6:9]).reshape(-1, 9)
        cos, ang = v.direction_cosines(r, degrees=deg)
        return np.hstack([cos, ang])

    cos_cols = (
        [f"m{i}{j}" for i in range(3) for j in range(3)]
        if frame
        else [
            "cos_alpha",
            "cos_beta",
            "cos_gamma",
            f"alpha_{unit}",
            f"beta_{unit}",
            f"gamma_{unit}",
        ]
    )
    return {
        "dot": _Op(["dot"], "dot", _AB, lambda r: v.vec_dot(r[:, :3], r[:, 3:])[:, None]),
        "cross": _Op(_XYZ, "cross", _AB, lambda r: v.vec_cross(r[:, :3], r[:, 3:])),
        "angle": _Op(
            [f"angle_{unit}"],
            f"angle_{unit}",
            _AB,
            lambda r: v.vec_angle(r[:, :3], r[:, 3:], degrees=deg)[:, None],
        ),
        "norm": _Op(["norm"], "norm", _XYZ, lambda r: v.vec_norm(r)[:, None]),
        "normalize": _Op(_XYZ, "unit", _XYZ, v.vec_normalize),
        "cosines": _Op(
            cos_cols,
            "matrix" if frame else "cosines",
            [f"{a}{c}" for a in "XYZ" for c in "xyz"] if frame else _XYZ,
            cosines,
        ),
        "apply": _Op(
            _XYZ,
            "points" if points else "directions",
            _XYZ,
            lambda r: v.apply_matrix(m4, r, points=points),
        ),
    }


def _numbers(ctx: click.Context, tokens: Sequence[str]) -> list[float]:
    out = []
    for f in (f for tok in tokens for f in tok.replace(",", " ").split()):
        try:
            out.append(parse_number(f))
        except ValueError:
            if f.startswith("-"):
                raise click.NoSuchOption(f, ctx=ctx) from None
            raise click.BadParameter(f"{f!r} is not a number", ctx=ctx) from None
    return out


class _Printer:
    def __init__(self, op: _Op, fmt: str, precision: int, convention: dict[str, Any]) -> None:
        self.op, self.fmt, self.precision, self.convention = op, fmt, precision, convention

    def rows(self, out: np.ndarray) -> str:
        if self.fmt == "text":
            return _format.text_rows(out, self.precision)
        if self.fmt == "csv":
            return _format.csv_rows(out)
        shaped = out.reshape(-1, 3, 3) if self.op.key == "matrix" else out
        if shaped.ndim == 2 and shaped.shape[1] == 1:
            shaped = shaped[:, 0]
        return _format.json_lines(shaped, self.op.key, {"convention": self.convention})

    def header(self) -> str:
        return _format.csv_header(self.op.columns) if self.fmt == "csv" else ""

    def document(self, out: np.ndarray) -> str:
        if self.fmt != "json":
            return self.header() + self.rows(out)
        value: Any = out[0].reshape(3, 3) if self.op.key == "matrix" else out[0]
        if value.shape == (1,):
            value = float(value[0])
        return _format.json_document({self.op.key: value, "convention": self.convention})


def _run(
    ctx: click.Context, name: str, tokens: Sequence[str], fmt: str, precision: int, **kw: Any
) -> None:
    """Run subcommand ``name`` on the argument tokens, or on stdin rows when there are none."""
    op = _ops(**kw)[name]
    width = len(op.inputs)
    convention = {"vectors": "column", "handedness": "right"}
    if name in ("angle", "cosines") and not kw["frame"]:
        convention["angles"] = "radians" if kw["radians"] else "degrees"
    if name == "apply":
        convention["w"] = 1 if kw["points"] else 0
    printer = _Printer(op, fmt, precision, convention)
    if tokens:
        nums = _numbers(ctx, tokens)
        if len(nums) != width:
            raise click.UsageError(
                f"{name} takes {width} numbers ({' '.join(op.inputs)}), got {len(nums)}", ctx=ctx
            )
        write(printer.document(op.run(np.asarray([nums], dtype=np.float64))))
        return
    if sys.stdin is None:
        raise XformtreeError("stdin is closed: give the values as arguments", file=_STDIN)
    write(printer.header())
    for chunk in iter_row_chunks(sys.stdin.buffer, width, name=_STDIN, columns=op.inputs):
        try:
            out = op.run(chunk.values)
        except XformtreeError as e:
            if e.index is None:
                raise
            if e.index > 0:
                write(printer.rows(op.run(chunk.values[: e.index])))
            raise XformtreeError(e.message, file=_STDIN, line=chunk.line_of(e.index)) from None
        write(printer.rows(out))


@click.group(context_settings={"max_content_width": 100}, no_args_is_help=True)
def vec() -> None:
    """Vector algebra on 3-vectors: dot, cross, angle, norm, normalize, cosines, apply.

    Numbers come as arguments (spaces or commas) or, when none are given, as rows from
    stdin (one row per line), streamed to stdout. Right-handed axes; column vectors;
    angles in degrees unless --radians.

    \b
    xft vec cross 1,0,0 0,1,0              -> 0 0 1
    xft vec angle 1,0,0 1,1,0              -> 45
    printf '3 4 0\\n' | xft vec norm --format csv
    """


def _sub(name: str, args_help: str, summary: str, radians: bool = False) -> Callable:
    def decorate(f: Callable) -> click.Command:
        f.__doc__ = f"{summary}\n\n{args_help}"
        cmd = click.argument("values", nargs=-1)(f)
        cmd = format_option(cmd)
        cmd = precision_option(cmd)
        if radians:
            cmd = click.option(
                "--radians", is_flag=True, help="Angles in radians (default: degrees)."
            )(cmd)
        cmd = debug_option(cmd)
        cmd = click.pass_context(cmd)
        return vec.command(name, cls=Command, context_settings=_VALUE_SETTINGS)(cmd)

    return decorate


_TWO = "VALUES: A then B, six numbers (ax ay az bx by bz), or rows of six from stdin."
_ONE = "VALUES: A, three numbers (x y z), or rows of three from stdin."


def _simple(name: str, args_help: str, summary: str, radians: bool = False) -> None:
    @_sub(name, args_help, summary, radians)
    def command(
        ctx: click.Context, values: tuple[str, ...], fmt: str, precision: int, **kw: Any
    ) -> None:
        _run(
            ctx,
            name,
            values,
            fmt,
            precision,
            radians=kw.get("radians", False),
            frame=False,
            m4=None,
            points=True,
        )


_simple("dot", _TWO, "The dot product A · B.")
_simple("cross", _TWO, "The cross product A × B (right-handed: x × y = z).")
_simple("angle", _TWO, "The angle between A and B, in [0, 180] degrees.", radians=True)
_simple("norm", _ONE, "The length |A|.")
_simple("normalize", _ONE, "A / |A| (a zero vector is an error).")


@vec.command("cosines", cls=Command, context_settings=_VALUE_SETTINGS)
@click.argument("values", nargs=-1)
@click.option(
    "--frame",
    is_flag=True,
    help="VALUES are three axes X, Y, Z (nine numbers): print the rotation matrix whose "
    "columns they are (9 values row by row), checked orthonormal and right-handed.",
)
@click.option("--radians", is_flag=True, help="Angles in radians (default: degrees).")
@format_option
@precision_option
@debug_option
@click.pass_context
def cosines(
    ctx: click.Context,
    values: tuple[str, ...],
    frame: bool,
    radians: bool,
    fmt: str,
    precision: int,
) -> None:
    """Direction cosines of A (cos α, cos β, cos γ with the x, y, z axes) and α, β, γ.

    VALUES: A, three numbers, or rows of three from stdin; with --frame the axes X Y Z,
    nine numbers (each axis in the parent frame), and the output is their matrix.

    \b
    xft vec cosines 1,1,0                  -> 0.707107 0.707107 0 45 45 90
    xft vec cosines --frame 0,1,0 -1,0,0 0,0,1
    """
    _run(ctx, "cosines", values, fmt, precision, radians=radians, frame=frame, m4=None, points=True)


@vec.command("apply", cls=Command, context_settings=_VALUE_SETTINGS)
@click.argument("values", nargs=-1, metavar="M4 [VALUES]...")
@click.option(
    "--points/--directions",
    default=True,
    help="Rows are points (w = 1, the translation applies; default) or directions (w = 0).",
)
@format_option
@precision_option
@debug_option
@click.pass_context
def apply(
    ctx: click.Context, values: tuple[str, ...], points: bool, fmt: str, precision: int
) -> None:
    """Rows x y z through the 4x4 M4: p' = M·p (16 numbers, row by row, column vectors).

    M4 is 16 numbers (translation in the last column; last row 0 0 0 1), then either one
    vector (three numbers) or nothing: rows of three from stdin.

    \b
    xft vec apply 1,0,0,5,0,1,0,0,0,0,1,0,0,0,0,1 1,2,3              -> 6 2 3
    xft vec apply 1,0,0,5,0,1,0,0,0,0,1,0,0,0,0,1 1,2,3 --directions -> 1 2 3
    """
    nums = _numbers(ctx, values)
    if len(nums) < 16:
        raise click.UsageError(f"M4 takes 16 numbers (4 rows of 4), got {len(nums)}", ctx=ctx)
    m4 = np.asarray(nums[:16], dtype=np.float64).reshape(4, 4)
    from xformtree.vector import apply_matrix

    apply_matrix(m4, np.empty((0, 3)))  # a bad matrix fails before any row is read
    rest = [_format.plain(x) for x in nums[16:]]
    _run(ctx, "apply", rest, fmt, precision, radians=False, frame=False, m4=m4, points=points)
