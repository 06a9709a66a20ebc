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
from xformtree.rotation.matrix import NotOrthonormalError
from xformtree.rotation.registry import (
    REPRESENTATIONS,
    Conventions,
    GimbalLockError,
    NotNormalizedError,
)

from ..errors import warn
from ..options import (
    Command,
    debug_option,
    format_option,
    precision_option,
    rotation_options,
)
from ..render.output import write
from ..render.rotation import RotationOutput, render_slerp
from .rot_streams import StreamFlags, check_stream_flags, stream_options

__all__ = ["rot"]

_CONVERT = "convert"
_VALUE_SETTINGS = {"ignore_unknown_options": True}  # negative numbers are values
_STDIN = "<stdin>"


# --- click plumbing --------------------------------------------------------------------


class _ValuesCommand(Command):
    """A command whose trailing numbers may be negative (``-30`` is a value, not an option).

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
        formatter.write_usage(ctx.command_path, "explain [OPTIONS] SRC [VALUES]...")
        formatter.write_usage(ctx.command_path, "spline --times T,… --at T,… < QUATS")

    def format_options(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # The conversion's options are the ones `xft rot SRC DST` takes.
        convert_cmd = self.commands[_CONVERT]
        sub = click.Context(convert_cmd, info_name=ctx.info_name, parent=ctx.parent)
        convert_cmd.format_options(sub, formatter)
        self.format_commands(ctx, formatter)


def _parse_values(
    ctx: click.Context, tokens: Sequence[str], width: int, what: str, columns: Sequence[str]
) -> tuple[np.ndarray, list[str]]:
    """Argument tokens -> (width,) floats and their fields; comma-separated tokens are split
    too."""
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
    return np.asarray(numbers, dtype=np.float64), fields


def _stdin_source() -> Any:
    """The stdin file descriptor (read with os.read), or its binary buffer if it has none."""
    if sys.stdin is None:
        raise XformtreeError("stdin is closed: give the values as arguments", file=_STDIN)
    try:
        return sys.stdin.fileno()
    except (AttributeError, OSError, ValueError):
        return sys.stdin.buffer


def _reading_hint() -> None:
    if sys.stdin is not None and sys.stdin.isatty():
        click.echo(
            "xformtree: reading rows from stdin (one rotation per line; Ctrl-D to end)",
            err=True,
        )


# --- the conversion ----------------------------------------------------------------------

#: The flag that lifts or changes each refusal: the library does not know the CLI's flags.
_HINTS = {
    GimbalLockError: "remove --strict to get a valid triple with the third angle 0",
    NotNormalizedError: "remove --strict to normalize it with a warning",
    NotOrthonormalError: "--orthonormalize uses the nearest rotation",
}


def _with_hint(e: XformtreeError) -> XformtreeError:
    hint = next((h for cls, h in _HINTS.items() if isinstance(e, cls)), None)
    if hint is None:
        return e
    return XformtreeError(f"{e.message} ({hint})", file=e.file, line=e.line, index=e.index)


def _gimbal_text(conv: Conventions) -> str:
    seq = conv.target_seq
    where = "0° or 180°" if seq.proper else "±90°"
    return (
        f"gimbal lock in Euler {seq.scipy} output (middle angle at {where}): the third angle "
        "is set to 0, only the sum or difference of the first and third angles is defined "
        "(--strict makes this an error)"
    )


_ORTHO_TEXT = (
    "not orthonormal within the tolerance: replaced by the nearest rotation (SVD, --orthonormalize)"
)


def _norm_text(norm: float) -> str:
    return f"quaternion norm {norm:.10g} is not 1: normalized (--strict makes this an error)"


def _convert_one(
    ctx: click.Context,
    src: str,
    dst: str,
    tokens: Sequence[str],
    out: RotationOutput,
    conv: Conventions,
) -> None:
    from xformtree.rotation.stream import convert_fields

    rep = REPRESENTATIONS[src]
    row, fields = _parse_values(ctx, tokens, rep.width, f"{src} VALUES", rep.columns(conv))
    try:
        res = convert_fields(row, fields, src, dst, conv)
    except XformtreeError as e:
        raise _with_hint(e) from None
    if res.orthonormalized[0]:
        warn(f"input matrix {_ORTHO_TEXT}")
    if res.normalized[0]:
        warn(f"input {_norm_text(float(res.norms[0]))}")
    if dst == "euler" and res.gimbal[0]:
        warn(_gimbal_text(conv))
    write(out.document(res.values[0]))


def _flag_warning(flags: np.ndarray, line_of: Any, text: str) -> None:
    """At most one warning per chunk: the first flagged line, and how many are flagged."""
    n = int(np.count_nonzero(flags))
    if n:
        first = line_of(int(np.argmax(flags)))
        more = f"; {n} such rows in this block of input, the first at this line" if n > 1 else ""
        warn(f"{_STDIN}:{first}: {text}{more}")


def _convert_stream(
    src: str, dst: str, out: RotationOutput, conv: Conventions, stream: StreamFlags
) -> None:
    from xformtree.io.columns import open_columns
    from xformtree.rotation.continuity import Continuity
    from xformtree.rotation.stream import convert_stream

    rep = REPRESENTATIONS[src]
    _reading_hint()
    layout, chunks = open_columns(
        _stdin_source(), rep.width, name=_STDIN, labels=rep.columns(conv), **stream.columns_kwargs()
    )
    out.layout = layout
    smooth = Continuity(dst, conv.target_seq, degrees=conv.degrees) if stream.continuous else None
    write(out.header())
    normalized_said = False
    try:
        for res, chunk in convert_stream(
            None, src, dst, conv, name=_STDIN, chunks=chunks, pick=layout.pick
        ):
            write(out.rows(smooth(res.values) if smooth else res.values, chunk.values))
            if src == "matrix":
                _flag_warning(res.orthonormalized, chunk.line_of, f"matrix {_ORTHO_TEXT}")
            if not normalized_said and res.normalized.any():
                i = int(np.argmax(res.normalized))
                warn(
                    f"{_STDIN}:{chunk.line_of(i)}: {_norm_text(float(res.norms[i]))}; "
                    "said once for this input"
                )
                normalized_said = True
            if dst == "euler":
                _flag_warning(res.gimbal, chunk.line_of, _gimbal_text(conv))
    except XformtreeError as e:
        raise _with_hint(e) from None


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

    Input is judged at the precision it is written with: a matrix (or quaternion) whose
    values have n decimals must be orthonormal (of unit length) within
    max(1e-6, 3·10^-n), so this tool's own 6-decimal text reads back. Beyond that a
    quaternion is normalized with a warning (once per stream; --strict: an error) and a
    matrix is an error (--orthonormalize: its nearest rotation). Results that are not
    finite are errors.
    """


_REPR_CHOICE = click.Choice(list(REPRESENTATIONS), case_sensitive=False)


@rot.command(_CONVERT, cls=_ConvertCommand, hidden=True, context_settings=_VALUE_SETTINGS)
@click.argument("src", type=_REPR_CHOICE, metavar="SRC")
@click.argument("dst", type=_REPR_CHOICE, metavar="DST")
@click.argument("values", nargs=-1)
@format_option
@stream_options
@precision_option
@rotation_options()
@debug_option
@click.pass_context
def convert(
    ctx: click.Context,
    src: str,
    dst: str,
    values: tuple[str, ...],
    fmt: str,
    precision: int,
    conv: Conventions,
    stream: StreamFlags,
) -> None:
    """Convert rotations from SRC to DST (VALUES, or rows from stdin when none).

    \b
    xft rot euler quat 90 0 0              -> 0.707107 0.707107 0 0
    xft rot euler quat 30 45 60 --order ZYX --xyzw
    printf '10 20 30\\n40 50 60\\n' | xft rot euler quat --format csv
    """
    src, dst = src.lower(), dst.lower()
    check_stream_flags(ctx, stream, bool(values), dst)
    out = RotationOutput(src, dst, fmt, precision, conv)
    if values:
        _convert_one(ctx, src, dst, values, out, conv)
    else:
        _convert_stream(src, dst, out, conv, stream)


# --- slerp -------------------------------------------------------------------------------


def _parse_t(
    ctx: click.Context, param: click.Parameter, value: tuple[str, ...]
) -> np.ndarray | None:
    """Every --t (repeatable, each comma-separated) -> one array of parameters in [0, 1]."""
    if not value:
        return None
    try:
        t = np.array(
            [parse_number(f.strip()) for v in value for f in v.split(",")], dtype=np.float64
        )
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
    multiple=True,
    callback=_parse_t,
    metavar="T,T,…",
    help="Explicit parameters in [0, 1], comma-separated; repeat --t to add more "
    "(instead of --steps).",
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
    from xformtree.rotation.slerp import slerp_path

    if steps is not None and t_values is not None:
        raise click.UsageError("give --steps or --t, not both", ctx=ctx)
    t = t_values if t_values is not None else np.linspace(0.0, 1.0, (steps or 10) + 1)
    order = ["x", "y", "z", "w"] if conv.xyzw else ["w", "x", "y", "z"]
    columns = [f"{n}1" for n in order] + [f"{n}2" for n in order]
    q, fields = _parse_values(ctx, quats, 8, "Q1 Q2", columns)
    path = slerp_path(q[:4], q[4:], t, xyzw=conv.xyzw, canonical=conv.canonical)
    for label, k in (("Q1", 0), ("Q2", 4)):
        norm = _off_unit(q[k : k + 4], fields[k : k + 4], conv)
        if norm is not None:
            warn(f"{label}: {_norm_text(norm).replace(' (--strict makes this an error)', '')}")
    write(render_slerp(t, path, fmt, precision, conv))


def _off_unit(q: np.ndarray, fields: Sequence[str], conv: Conventions) -> float | None:
    """|q| when it is off unit length beyond the tolerance of its decimals, else None."""
    from xformtree.rotation.registry import input_deviation
    from xformtree.rotation.stream import fields_tolerance

    if input_deviation(q[None, :], "quat", conv)[0] > fields_tolerance(fields):
        return float(np.linalg.norm(q))
    return None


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
    from xformtree.rotation.stream import fields_tolerance

    from ..render.explain import format_explain

    src = src.lower()
    rep = REPRESENTATIONS[src]
    if values:
        row, fields = _parse_values(ctx, values, rep.width, f"{src} VALUES", rep.columns(conv))
        tol = fields_tolerance(fields)
    else:
        row, tol = _read_one_row(rep.width, rep.columns(conv))
    report = explain_rotation(row, src, conv, tol=tol)
    for message in report["warnings"]:
        warn(message)
    write(format_explain(report, fmt, precision))


def _read_one_row(width: int, columns: Sequence[str]) -> tuple[np.ndarray, float]:
    from xformtree.rotation.matrix import input_tolerance

    _reading_hint()
    chunks = list(iter_row_chunks(_stdin_source(), width, name=_STDIN, columns=columns))
    n = sum(len(c) for c in chunks)
    if n != 1:
        raise XformtreeError(f"explain takes one rotation, got {n} rows", file=_STDIN)
    return chunks[0].values[0], float(input_tolerance(chunks[0].decimals([0])[0]))


from .rot_spline import spline_command  # noqa: E402  (it uses this module's stdin helpers)

rot.add_command(spline_command)
