"""``xft rot spline``: squad through quaternion keys read from stdin, sampled at ``--at``."""

from __future__ import annotations

import click
import numpy as np

from xformtree.errors import XformtreeError
from xformtree.io.textrows import iter_row_chunks, parse_number
from xformtree.rotation.registry import Conventions

from ..options import Command, debug_option, format_option, precision_option, rotation_options
from ..render import format as _format

__all__ = ["spline_command"]

_STDIN = "<stdin>"


def _numbers(ctx: click.Context, param: click.Parameter, value: str | None) -> np.ndarray | None:
    if value is None:
        return None
    try:
        t = np.array([parse_number(f.strip()) for f in value.split(",")], dtype=np.float64)
    except ValueError as e:
        raise click.BadParameter(f"{e} (expected comma-separated numbers)") from None
    if not np.isfinite(t).all():
        raise click.BadParameter("expected finite numbers", ctx=ctx, param=param)
    return t


@click.command("spline", cls=Command)
@click.option(
    "--times",
    required=True,
    callback=_numbers,
    metavar="T,T,…",
    help="The key times, strictly increasing, one per quaternion row on stdin.",
)
@click.option(
    "--at",
    "at",
    required=True,
    callback=_numbers,
    metavar="T,T,…",
    help="Times to sample (outside the keys the first or last key is held).",
)
@format_option
@precision_option
@rotation_options("xyzw", "no_canonical")
@debug_option
def spline_command(
    times: np.ndarray, at: np.ndarray, fmt: str, precision: int, conv: Conventions
) -> None:
    """Squad (smooth, through every key) of quaternion keys on stdin; rows t,w,x,y,z.

    One key per stdin line (w x y z, or x y z w with --xyzw), at the --times given. Key
    signs are made continuous first; the angular velocity is continuous at every
    interior key. Output as for ``rot slerp``.

    \b
    printf '1 0 0 0\\n0.7071068 0 0.7071068 0\\n0 0 1 0\\n' |
      xft rot spline --times 0,1,2 --at 0,0.5,1,1.5,2
    """
    from xformtree.rotation.quaternion import (
        check_quat,
        quat_canonical,
        quat_wxyz_from_xyzw,
        quat_xyzw_from_wxyz,
    )
    from xformtree.rotation.squad import SquadKeys

    from ..render.output import write
    from .rot import _stdin_source

    xyzw, canonical = conv.xyzw, conv.canonical
    order = ["x", "y", "z", "w"] if xyzw else ["w", "x", "y", "z"]
    chunks = []
    for c in iter_row_chunks(_stdin_source(), 4, name=_STDIN, columns=order):
        try:
            check_quat(c.values, "quaternion")
        except XformtreeError as e:
            raise XformtreeError(e.message, file=_STDIN, line=c.line_of(e.index or 0)) from None
        chunks.append(c.values)
    keys = np.concatenate(chunks) if chunks else np.empty((0, 4))
    if len(keys) != len(times):
        raise XformtreeError(
            f"{len(keys)} quaternion rows for {len(times)} key times: expected one row per time",
            file=_STDIN,
        )
    if xyzw:
        keys = quat_wxyz_from_xyzw(keys)
    path = SquadKeys(times, keys).sample(at)
    if canonical:
        path = quat_canonical(path)
    if xyzw:
        path = quat_xyzw_from_wxyz(path)
    if fmt == "json":
        key = "quat_xyzw" if xyzw else "quat_wxyz"
        convention = {
            "quaternion": "xyzw" if xyzw else "wxyz",
            "canonical": canonical,
            "interpolation": "squad, key signs made continuous",
        }
        write(_format.json_document({"t": at, key: path, "convention": convention}))
        return
    rows = np.column_stack([at, path])
    if fmt == "csv":
        write(_format.csv_header(["t", *order]) + _format.csv_rows(rows))
    else:
        write(_format.text_rows(rows, precision))
