"""``xft points SCENE --from A --to B``: rows of x, y, z from stdin (or ``--input FILE``)
mapped from frame A to frame B (M = W_B⁻¹·W_A), streamed chunk by chunk to stdout.

Points have w = 1, ``--vectors`` w = 0, ``--normals`` use the inverse transpose and are
renormalized. Text output starts with a ``#`` comment naming the conventions (comments are
skipped on input, so the output can be piped back in); csv has a header x,y,z; json is
JSON Lines, one object per row.
"""

from __future__ import annotations

import contextlib
import sys
from typing import Any

import click

from ..options import load_scene, scene_command
from ..render import format as _format
from ..render.output import write

__all__ = ["points"]

_STDIN = "<stdin>"
_KEY = {"points": "point", "vectors": "vector", "normals": "normal"}
_W = {
    "points": "points (w = 1: A·p + t)",
    "vectors": "vectors (w = 0: A·v)",
    "normals": "normals (inverse transpose A⁻ᵀ·n, renormalized)",
}


def _stdin_source() -> Any:
    from xformtree.errors import XformtreeError

    if sys.stdin is None:
        raise XformtreeError("stdin is closed: give --input FILE", file=_STDIN)
    if sys.stdin.isatty():
        click.echo("xformtree: reading x y z rows from stdin (Ctrl-D to end)", err=True)
    try:
        return sys.stdin.fileno()
    except (AttributeError, OSError, ValueError):
        return sys.stdin.buffer


@scene_command("points")
@click.option(
    "--from",
    "from_path",
    default="/",
    show_default=True,
    metavar="A",
    help="Frame the input coordinates are in (/ is the world).",
)
@click.option(
    "--to",
    "to_path",
    default="/",
    show_default=True,
    metavar="B",
    help="Frame to express them in (/ is the world).",
)
@click.option("--vectors", is_flag=True, help="Rows are directions (w = 0): no translation.")
@click.option("--normals", is_flag=True, help="Rows are normals: inverse transpose, renormalized.")
@click.option(
    "--input",
    "input_file",
    metavar="FILE",
    default=None,
    help="Read rows from FILE instead of stdin.",
)
@click.pass_context
def points(
    ctx: click.Context,
    scene: str,
    from_path: str,
    to_path: str,
    vectors: bool,
    normals: bool,
    input_file: str | None,
    time: float | None,
    fmt: str,
    precision: int,
) -> None:
    """Transform rows of x y z (spaces or commas; blank lines and # comments skipped)
    from frame A to frame B: p_B = W_B⁻¹·W_A·p_A.

    \b
    printf '0 0 0\\n1 0 0\\n' | xft points samples/robot_arm.yaml --from /base/shoulder
    xft points scene.yaml --from /a --to /b --normals --input normals.txt --format csv
    """
    from xformtree.jobs.points import frame_change, iter_transformed_rows
    from xformtree.scene.report import time_info

    from ..render.scene import time_text

    if vectors and normals:
        raise click.UsageError("give --vectors or --normals, not both", ctx=ctx)
    kind = "vectors" if vectors else "normals" if normals else "points"
    sc = load_scene(scene)
    a2b = frame_change(sc, from_path, to_path, time)
    conv = {
        "vectors": "column",
        "kind": kind,
        "from": from_path,
        "to": to_path,
        "time": time,
    }
    with contextlib.ExitStack() as stack:
        if input_file is None:
            blocks = iter_transformed_rows(_stdin_source(), a2b, kind, name=_STDIN)
        else:
            f = stack.enter_context(open(input_file, "rb"))
            blocks = iter_transformed_rows(f, a2b, kind, name=input_file)
        if fmt == "csv":
            write(_format.csv_header(["x", "y", "z"]))
        elif fmt == "text":
            when = time_text(time_info(sc, time))
            write(f"# {_W[kind]} from {from_path} to {to_path}; column vectors; {when}\n")
        _emit(blocks, fmt, precision, conv)


def _emit(blocks: Any, fmt: str, precision: int, conv: dict[str, Any]) -> None:
    key = _KEY[conv["kind"]]
    for values in blocks:
        if fmt == "text":
            write(_format.text_rows(values, precision))
        elif fmt == "csv":
            write(_format.csv_rows(values))
        else:
            write(_format.json_lines(values, key, {"convention": conv}))
