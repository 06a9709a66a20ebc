"""``xft rot``: convert rotations between representations; ``rot slerp``; ``rot explain``.

``xft rot SRC DST [VALUES…]`` converts one rotation given as arguments, or, with no values,
streams rows from stdin to stdout chunk by chunk (``xformtree.io.textrows``): each chunk is
converted as one array and written and flushed before the next read. ``rot`` is a group
whose subcommands are ``slerp`` and ``explain``; any other first word is the conversion.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import click
import numpy as np

from xformtree.errors import XformtreeError
from xformtree.io.textrows import iter_row_chunks, parse_number
from xformtree.rotation.registry import REPRESENTATIONS, Conventions, convert_rotations

from ..errors import warn
from ..options import debug_option, format_option, precision_option, rotation_options
from ..render import format as _format
from .rot_streams import StreamFlags, check_stream_flags, kept_json_rows, stream_options

__all__ = ["rot"]

_CONVERT = "convert"
_VALUE_SETTINGS = {"ignore_unknown_options": True}  # negative numbers are values
_STDIN = "<stdin>"


# --- click plumbing --------------------------------------------------------------------


class _ValuesCommand(click.Command):
    """A command whose trailing numbers may be negative (``-30``), as SPEC.md requires.

    Unknown ``-x`` tokens reach the VALUES argument; those that are not numbers are
    reported as unknown options (exit 2), with click's "did you mean" suggestions.
    """

    def option_names(self, ctx: click.Context) -> list[str]:
        names: list[str] = []
        for p in self.get_params(ctx):
            if isinstance(p, click.Option):
                names += p.opts + p.secondary_opts
        return names


class _ConvertCommand(_ValuesCommand):
    """The conversion, reached as ``xft rot SRC DST …`` (its own name never shows)."""

    def display_path(self, ctx: click.Context) -> str:
        return ctx.parent.command_path if ctx.parent is not None else ctx.command_path

    def format_usage(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        formatter.write_usage(self.display_path(ctx), " ".join(self.collect_usage_pieces(ctx)))


class _RotGroup(click.Group):
    """``rot``: ``slerp`` and ``explain`` by name; any other first word is ``SRC``."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ctx.help_option_names:
            args = [_CONVERT, *args]
        return super().parse_args(ctx, args)

    def format_usage(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        formatter.write_usage(ctx.command_path, "[OPTIONS] SRC DST [VALUES]...")
        formatter.write_usage(ctx.command_path, "slerp [OPTIONS] Q1 Q2")
        formatter.write_usage(ctx.command_path, "spline --times T,… --at T,… < QUATS")
        formatter.write_usage(ctx.command_path, "explain [OPTIONS] SRC [VALUES]...")

    def format_options(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # The conversion's options are the ones `xft rot SRC DST` takes.
        convert_cmd = self.commands[_CONVERT]
        sub = click.Context(convert_cmd, info_name=ctx.info_name, parent=ctx.parent)
        convert_cmd.format_options(sub, formatter)
        self.format_commands(ctx, formatter)


def _parse_values(
    ctx: click.Context, tokens: Sequence[str], width: int, what: str, columns: Sequence[str]
) -> np.ndarray:
    """Argument tokens -> (width,) floats; comma-separated tokens are split too."""
    fields = [f for tok in tokens for f in tok.replace(",", " ").split()]
    numbers = []
    for f in fields:
        try:
            numbers.append(parse_number(f))
        except ValueError:
            if f.startswith("-"):
                command = ctx.command
                possibilities = (
                    command.option_names(ctx) if isinstance(command, _ValuesCommand) else None
                )
                raise click.NoSuchOption(f, possibilities=possibilities, ctx=ctx) from None
            raise click.BadParameter(f"{f!r} is not a number", ctx=ctx, param_hint=what) from None
    if len(numbers) != width:
        raise click.UsageError(
            f"{what} takes {width} numbers ({' '.join(columns)}), got {len(numbers)}", ctx=ctx
        )
    return np.asarray(numbers, dtype=np.float64)


def _stdin_source() -> Any:
    """The stdin file descriptor (read with os.read), or its binary buffer if it has none."""
    if sys.stdin is None:
        raise XformtreeError("stdin is closed: give the values as arguments", file=_STDIN)
    try:
        return sys.stdin.fileno()
    except (AttributeError, OSError, ValueError):
        return sys.stdin.buffer


def _write(text: str) -> None:
    if text:
        sys.stdout.write(text)
        sys.stdout.flush()


def _reading_hint() -> None:
    if sys.stdin is not None and sys.stdin.isatty():
        click.echo(
            "xformtree: reading rows from stdin (one rotation per line; Ctrl-D to end)",
            err=True,
        )


# --- the conversion ----------------------------------------------------------------------


class _Output:
    """Formats converted rows in the chosen format (a whole block per call)."""

    def __init__(self, src: str, dst: str, fmt: str, precision: int, conv: Conventions) -> None:
        rep = REPRESENTATIONS[dst]
        self.fmt = fmt
        self.precision = precision
        self.columns = rep.columns(conv)
        self.key = rep.json_key(conv)
        self.convention = conv.describe(src, dst)
        self.matrix = dst == "matrix"

    layout: Any = None  # a ColumnLayout when streamed rows keep other columns

    def header(self) -> str:
        if self.fmt != "csv":
            return ""
        cols = self.layout.out_columns(self.columns) if self.layout else self.columns
        return _format.csv_header(cols)

    def rows(self, values: np.ndarray, raw: np.ndarray | None = None) -> str:
        if self.layout is not None and self.layout.keep and raw is not None:
            return self._kept_rows(values, raw)
        if self.fmt == "text":
            return _format.text_rows(values, self.precision)
        if self.fmt == "csv":
            return _format.csv_rows(values)
        shaped = values.reshape(-1, 3, 3) if self.matrix else values
        return _format.json_lines(shaped, self.key, {"convention": self.convention})

    def _kept_rows(self, values: np.ndarray, raw: np.ndarray) -> str:
        """Converted values with the kept columns in place (json: under "kept")."""
        if self.fmt != "json":
            return self.rows(self.layout.assemble(raw, values))
        shape = (3, 3) if self.matrix else values.shape[1:]
        extra = {"convention": self.convention}
        return kept_json_rows(values, raw, self.layout, self.key, shape, extra)

    def document(self, row: np.ndarray) -> str:
        """One rotation given as arguments: json is one document, not JSON Lines."""
        if self.fmt != "json":
            return self.header() + self.rows(row[None, :])
        value = row.reshape(3, 3) if self.matrix else row
        return _format.json_document({self.key: value, "convention": self.convention})


def _gimbal_text(conv: Conventions) -> str:
    seq = conv.target_seq
    where = "0° or 180°" if seq.proper else "±90°"
    return (
        f"gimbal lock in Euler {seq.scipy} output (middle angle at {where}): the third angle "
        "is set to 0, only the sum or difference of the first and third angles is defined "
        "(--strict makes this an error)"
    )


_ORTHO_TEXT = (
    "not orthonormal within 1e-6: replaced by the nearest rotation (SVD, --orthonormalize)"
)


def _convert_one(
    ctx: click.Context, src: str, dst: str, tokens: Sequence[str], out: _Output, conv: Conventions
) -> None:
    rep = REPRESENTATIONS[src]
    row = _parse_values(ctx, tokens, rep.width, f"{src} VALUES", rep.columns(conv))
    res = convert_rotations(row[None, :], src, dst, conv)
    if res.orthonormalized[0]:
        warn(f"input matrix {_ORTHO_TEXT}")
    if dst == "euler" and res.gimbal[0]:
        warn(_gimbal_text(conv))
    _write(out.document(res.values[0]))


def _flag_warning(flags: np.ndarray, line_of: Any, text: str) -> None:
    """At most one warning per chunk: the first flagged line, and how many are flagged."""
    n = int(np.count_nonzero(flags))
    if n:
        first = line_of(int(np.argmax(flags)))
        more = f"; {n} such rows in this block of input, the first at this line" if n > 1 else ""
        warn(f"{_STDIN}:{first}: {text}{more}")


def _convert_stream(
    src: str, dst: str, out: _Output, conv: Conventions, stream: StreamFlags
) -> None:
    from xformtree.io.columns import open_columns
    from xformtree.rotation.continuity import Continuity

    rep = REPRESENTATIONS[src]
    _reading_hint()
    layout, chunks = open_columns(
        _stdin_source(), rep.width, name=_STDIN, labels=rep.columns(conv), **stream.columns_kwargs()
    )
    out.layout = layout
    smooth = None
    if stream.continuous:
        smooth = Continuity(dst, conv.target_seq, degrees=conv.degrees)
    _write(out.header())
    for chunk in chunks:
        values = layout.pick(chunk.values)
        try:
            res = convert_rotations(values, src, dst, conv)
        except XformtreeError as e:
            if e.index is None:
                raise
            if e.index > 0:  # every good row before the bad one goes out first
                good = convert_rotations(values[: e.index], src, dst, conv).values
                _write(out.rows(smooth(good) if smooth else good, chunk.values[: e.index]))
            raise XformtreeError(e.message, file=_STDIN, line=chunk.line_of(e.index)) from None
        _write(out.rows(smooth(res.values) if smooth else res.values, chunk.values))
        if src == "matrix":
            _flag_warning(res.orthonormalized, chunk.line_of, f"matrix {_ORTHO_TEXT}")
        if dst == "euler":
            _flag_warning(res.gimbal, chunk.line_of, _gimbal_text(conv))


@click.group(
    cls=_RotGroup,
    invoke_without_command=False,
    no_args_is_help=True,
    context_settings={"max_content_width": 100},
)
def rot() -> None:
    """Convert rotations between euler, quat, matrix, axis-angle and rotvec.

    \b
    xft rot SRC DST [VALUES]...   one rotation from the arguments, or, without
                                  values, one rotation per stdin line (spaces or
                                  commas; blank lines and # comments skipped),
                                  streamed to stdout.

    Values, in the order of each representation: euler a1 a2 a3 (angles of --order's
    axes in sequence order), quat w x y z (x y z w with --xyzw), matrix 9 values row
    by row, axis-angle ax ay az angle, rotvec x y z. Degrees unless --radians; active
    rotations unless --passive; output quaternions have w >= 0 unless --no-canonical.
    """


_REPR_CHOICE = click.Choice(list(REPRESENTATIONS), case_sensitive=False)


@rot.command(_CONVERT, cls=_ConvertCommand, hidden=True, context_settings=_VALUE_SETTINGS)
@click.argument("src", type=_REPR_CHOICE, metavar="SRC")
@click.argument("dst", type=_REPR_CHOICE, metavar="DST")
@click.argument("values", nargs=-1)
@stream_options
@format_option
@precision_option
@rotation_options()
@debug_option
@click.pass_context
def convert(
    ctx: click.Context,
    src: str,
    dst: str,
    values: tuple[str, ...],
    stream: StreamFlags,
    fmt: str,
    precision: int,
    conv: Conventions,
) -> None:
    """Convert rotations from SRC to DST (VALUES, or rows from stdin when none).

    \b
    xft rot euler quat 90 0 0              -> 0.707107 0.707107 0 0
    xft rot euler quat 30 45 60 --order ZYX --xyzw
    printf '10 20 30\\n40 50 60\\n' | xft rot euler quat --format csv
    """
    src, dst = src.lower(), dst.lower()
    out = _Output(src, dst, fmt, precision, conv)
    check_stream_flags(ctx, stream, bool(values), dst)
    if values:
        _convert_one(ctx, src, dst, values, out, conv)
    else:
        _convert_stream(src, dst, out, conv, stream)


# --- slerp -------------------------------------------------------------------------------


def _parse_t(ctx: click.Context, param: click.Parameter, value: str | None) -> np.ndarray | None:
    if value is None:
        return None
    try:
        t = np.array([parse_number(f.strip()) for f in value.split(",")], dtype=np.float64)
    except ValueError as e:
        raise click.BadParameter(f"{e} (expected comma-separated numbers)") from None
    bad = ~((t >= 0.0) & (t <= 1.0))
    if bad.any():
        raise click.BadParameter(
            f"{float(t[bad][0])!r} is outside [0, 1] (0 is Q1, 1 is Q2)", ctx=ctx, param=param
        )
    return t


@rot.command("slerp", cls=_ValuesCommand, context_settings=_VALUE_SETTINGS)
@click.argument("quats", nargs=-1, metavar="Q1 Q2")
@click.option(
    "--steps",
    type=click.IntRange(min=1),
    default=None,
    metavar="N",
    help="N intervals: N+1 rows at t = 0, 1/N, …, 1 (default 10).",
)
@click.option(
    "--t",
    "t_values",
    callback=_parse_t,
    metavar="T,T,…",
    help="Explicit parameters in [0, 1], comma-separated (instead of --steps).",
)
@format_option
@precision_option
@rotation_options("xyzw", "no_canonical")
@debug_option
@click.pass_context
def slerp_command(
    ctx: click.Context,
    quats: tuple[str, ...],
    steps: int | None,
    t_values: np.ndarray | None,
    fmt: str,
    precision: int,
    conv: Conventions,
) -> None:
    """SLERP from Q1 to Q2 along the shortest arc; rows t,w,x,y,z (t,x,y,z,w with --xyzw).

    Q1 and Q2 are four numbers each, in the order --xyzw selects (8 numbers in all).

    \b
    xft rot slerp 1 0 0 0  0 0 0 1 --steps 4
    xft rot slerp 1 0 0 0  0 0 0 1 --t 0,0.25,1 --format csv
    """
    from xformtree.rotation.quaternion import (
        check_quat,
        quat_canonical,
        quat_wxyz_from_xyzw,
        quat_xyzw_from_wxyz,
    )
    from xformtree.rotation.slerp import slerp

    if steps is not None and t_values is not None:
        raise click.UsageError("give --steps or --t, not both", ctx=ctx)
    t = t_values if t_values is not None else np.linspace(0.0, 1.0, (steps or 10) + 1)
    order = ["x", "y", "z", "w"] if conv.xyzw else ["w", "x", "y", "z"]
    q = _parse_values(ctx, quats, 8, "Q1 Q2", [f"{n}1" for n in order] + [f"{n}2" for n in order])
    q1, q2 = q[:4], q[4:]
    if conv.xyzw:
        q1, q2 = quat_wxyz_from_xyzw(q1), quat_wxyz_from_xyzw(q2)
    q1, q2 = check_quat(q1, "Q1"), check_quat(q2, "Q2")
    path = slerp(q1[None, :], q2[None, :], t)
    if conv.canonical:
        path = quat_canonical(path)
    if conv.xyzw:
        path = quat_xyzw_from_wxyz(path)
    if fmt == "json":
        key = "quat_xyzw" if conv.xyzw else "quat_wxyz"
        convention = {
            "quaternion": "xyzw" if conv.xyzw else "wxyz",
            "canonical": conv.canonical,
            "interpolation": "slerp, shortest arc",
        }
        _write(_format.json_document({"t": t, key: path, "convention": convention}))
        return
    rows = np.column_stack([t, path])
    if fmt == "csv":
        _write(_format.csv_header(["t", *order]) + _format.csv_rows(rows))
    else:
        _write(_format.text_rows(rows, precision))


# --- explain -----------------------------------------------------------------------------


@rot.command("explain", cls=_ValuesCommand, context_settings=_VALUE_SETTINGS)
@click.argument("src", type=_REPR_CHOICE, metavar="SRC")
@click.argument("values", nargs=-1)
@format_option(choices=("text", "json"))
@precision_option
@rotation_options("order", "extrinsic", "passive", "radians", "xyzw")
@debug_option
@click.pass_context
def explain_command(
    ctx: click.Context,
    src: str,
    values: tuple[str, ...],
    fmt: str,
    precision: int,
    conv: Conventions,
) -> None:
    """One rotation in every dialect: matrix, quaternion in both orders, axis-angle, and
    the Euler angles as scipy, transformations.py/ROS, USD, glTF, Blender and Maya name
    them, with warnings (gimbal lock, near 180°, not normalized, not orthonormal, det < 0).

    VALUES as for ``xft rot SRC DST``, or one row from stdin when none are given.
    """
    from xformtree.rotation.dialects import explain_rotation

    from ..render.explain import format_explain

    src = src.lower()
    rep = REPRESENTATIONS[src]
    if values:
        row = _parse_values(ctx, values, rep.width, f"{src} VALUES", rep.columns(conv))
    else:
        row = _read_one_row(rep.width, rep.columns(conv))
    report = explain_rotation(row, src, conv)
    for message in report["warnings"]:
        warn(message)
    _write(format_explain(report, fmt, precision))


def _read_one_row(width: int, columns: Sequence[str]) -> np.ndarray:
    _reading_hint()
    rows = [c.values for c in iter_row_chunks(_stdin_source(), width, name=_STDIN, columns=columns)]
    values = np.concatenate(rows) if rows else np.empty((0, width))
    if len(values) != 1:
        raise XformtreeError(f"explain takes one rotation, got {len(values)} rows", file=_STDIN)
    return values[0]


from .rot_spline import spline_command  # noqa: E402  (it uses this module's stdin helpers)

rot.add_command(spline_command)
