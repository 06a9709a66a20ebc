"""``xft world SCENE [PATH…]``: world matrices of all frames or of those matching globs.

Also home of the text helpers the other scene commands share (``relative``, ``explain``,
``tree``): aligned number columns, matrix blocks, decomposition lines, convention lines.
Text is for people (rounded, aligned); json and csv carry full precision.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from typing import Any

import click
import numpy as np

from ..errors import warn
from ..options import (
    debug_option,
    euler_order_option,
    format_option,
    load_scene,
    precision_option,
    scene_argument,
    time_option,
    usd_layout_option,
)
from ..render import format as _format

__all__ = ["world"]

MATRIX_COLUMNS = [f"m{i}{j}" for i in range(4) for j in range(4)]
DECOMPOSITION_COLUMNS = [
    "tx",
    "ty",
    "tz",
    "qw",
    "qx",
    "qy",
    "qz",
    "e1",
    "e2",
    "e3",
    "sx",
    "sy",
    "sz",
    "shear_xy",
    "shear_xz",
    "shear_yz",
]


# --- shared helpers ----------------------------------------------------------------------


def write(text: str) -> None:
    if text:
        sys.stdout.write(text)
        sys.stdout.flush()


def convention(usd_layout: bool, decompose: bool = False) -> dict[str, Any]:
    """The json "convention" object (SPEC.md's keys, plus what the options changed)."""
    conv: dict[str, Any] = (
        {"vectors": "row", "layout": "rows", "usd_layout": True}
        if usd_layout
        else {"vectors": "column", "layout": "rows"}
    )
    if decompose:
        conv.update(
            {
                "angles": "degrees",
                "quaternion": "wxyz",
                "decomposition": "M = T(translate)·R·diag(scale)·H(shear xy, xz, yz)",
            }
        )
    return conv


def convention_text(usd_layout: bool) -> str:
    if usd_layout:
        return (
            "USD layout: matrices transposed, row vectors (p' = p·M), translation in the last row"
        )
    return "column vectors (p' = M·p), matrices as rows, translation in the last column"


def time_text(time: float | None) -> str:
    return "time: default (keyed frames at their first key)" if time is None else f"time: {time:g}"


def shown(mats: np.ndarray, usd_layout: bool) -> np.ndarray:
    """Matrices as printed: transposed in USD's layout."""
    return np.swapaxes(mats, -1, -2) if usd_layout else mats


def _pct(text: str) -> str:
    return text.replace("%", "%%")


def aligned(
    values: np.ndarray, precision: int, sep: str = "  ", prefix: str = "", suffix: str = ""
) -> list[str]:
    """Rows (n, w) of numbers -> n text lines, each column right-aligned across rows,
    between ``prefix`` and ``suffix``. One %-format for the whole block."""
    if len(values) == 0:
        return []
    v = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    n, w = v.shape
    tokens = _format.text_rows(v, precision).split()
    widths = np.fromiter(map(len, tokens), dtype=np.int64, count=n * w).reshape(n, w).max(0)
    row = _pct(prefix) + sep.join(f"%{int(k)}s" for k in widths) + _pct(suffix) + "\n"
    return ((row * n) % tuple(tokens)).split("\n")[:-1]


def table(columns: Sequence[Sequence[str]], sep: str = "  ") -> list[str]:
    """Columns of cells -> lines, each column left-aligned to its widest cell (trailing
    spaces trimmed). One %-format for the whole block."""
    cols = [list(c) for c in columns]
    n = len(cols[0])
    widths = [max(map(len, c)) if c else 0 for c in cols]
    row = sep.join(f"%-{k}s" for k in widths) + "\n"
    flat = np.empty((n, len(cols)), dtype=object)
    for j, c in enumerate(cols):
        flat[:, j] = c
    text = (row * n) % tuple(flat.ravel().tolist())
    return [line.rstrip() for line in text.split("\n")[:-1]]


def matrix_lines(mats: np.ndarray, precision: int, indent: str = "  ") -> np.ndarray:
    """(n, 4, 4) -> (n, 4) aligned text lines (columns aligned over all n matrices)."""
    m = np.asarray(mats).reshape(-1, 4, 4)
    rows = aligned(m.reshape(-1, 4), precision, prefix=indent)
    return np.array(rows, dtype=object).reshape(-1, 4)


def decomposition_lines(dec: Any, precision: int, indent: str = "  ") -> np.ndarray:
    """(n, 5) lines: translate, quat wxyz, euler SEQ (degrees), scale, shear xy xz yz."""
    labels = ["translate", "quat wxyz", f"euler {dec.seq.scipy}", "scale", "shear xy xz yz"]
    width = max(len(s) for s in labels)
    blocks = [dec.translate, dec.quat_wxyz, dec.euler, dec.scale, dec.shear]
    n = len(dec.valid)
    out = np.empty((n, 5), dtype=object)
    ok = np.flatnonzero(dec.valid)
    for k, (label, block) in enumerate(zip(labels, blocks, strict=True)):
        suffix = "  (degrees)" if k == 2 else ""
        if ok.size:
            prefix = f"{indent}{label.ljust(width)}  "
            out[ok, k] = aligned(block[ok], precision, prefix=prefix, suffix=suffix)
    bad = np.flatnonzero(~dec.valid)
    out[bad, 0] = f"{indent}decomposition undefined: the matrix is singular or not finite"
    return out


def warn_decomposition(dec: Any, paths: Sequence[str]) -> None:
    """Warnings for decompositions that are undefined or at a gimbal lock (one each)."""
    bad = np.flatnonzero(~dec.valid)
    if bad.size:
        more = f" (and {bad.size - 1} more)" if bad.size > 1 else ""
        warn(f"{paths[bad[0]]}{more}: singular matrix, no decomposition")
    locked = np.flatnonzero(dec.gimbal)
    if locked.size:
        more = f" (and {locked.size - 1} more)" if locked.size > 1 else ""
        warn(
            f"{paths[locked[0]]}{more}: gimbal lock in the Euler {dec.seq.scipy} "
            "decomposition: the third angle is set to 0"
        )


def decomposition_csv(dec: Any) -> np.ndarray:
    """(n, 16) decomposition columns (NaN where undefined)."""
    return np.column_stack([dec.translate, dec.quat_wxyz, dec.euler, dec.scale, dec.shear])


def join_lines(lines: Any) -> str:
    """Lines (an array or list, None entries skipped) -> text with a final newline."""
    flat = [s for s in np.asarray(lines, dtype=object).ravel().tolist() if s is not None]
    return "\n".join(flat) + "\n" if flat else ""


def json_text(doc: dict[str, Any]) -> str:
    """One JSON document whose numbers are already plain floats without -0 (from
    ``matrix_json`` / ``jsonable``): skips ``_format.json_document``'s per-value walk."""
    return json.dumps(doc) + "\n"


def matrix_json(mats: np.ndarray) -> list[Any]:
    """(…, 4, 4) -> nested lists at full precision, no -0."""
    return (np.asarray(mats, dtype=np.float64) + 0.0).tolist()


def jsonable(value: Any) -> Any:
    """A decomposition row (dict of arrays) as plain lists."""
    if value is None:
        return None
    out = {}
    for k, v in value.items():
        if isinstance(v, dict):
            out[k] = {
                kk: (np.asarray(vv) + 0.0).tolist() if not isinstance(vv, str) else vv
                for kk, vv in v.items()
            }
        else:
            out[k] = (np.asarray(v, dtype=np.float64) + 0.0).tolist()
    return out


# --- the command -------------------------------------------------------------------------


@click.command("world")
@scene_argument
@click.argument("patterns", nargs=-1, metavar="[PATH]...")
@click.option(
    "--relative-to",
    metavar="FRAME",
    default=None,
    help="Express the matrices in FRAME (W_FRAME⁻¹·W); / is the world.",
)
@click.option(
    "--decompose",
    is_flag=True,
    help="Add translate, quaternion (w x y z), Euler angles (--order, degrees), scale "
    "and shear (M = T·R·S·H).",
)
@click.option(
    "--joints-stream",
    is_flag=True,
    help="Robots: read a header of joint names and rows of joint values from stdin and "
    "stream the poses of the PATH links per row (csv path,m00..m33; text; JSON Lines).",
)
@euler_order_option
@usd_layout_option
@time_option
@format_option
@precision_option
@debug_option
def world(
    scene: str,
    patterns: tuple[str, ...],
    relative_to: str | None,
    decompose: bool,
    joints_stream: bool,
    order: str,
    usd_layout: bool,
    time: float | None,
    fmt: str,
    precision: int,
) -> None:
    """World matrices of every frame, or of the frames matching PATH globs
    (* within a name, ** any depth: '/car/**/wheel*'), in depth-first order.

    \b
    xft world samples/robot_arm.yaml
    xft world samples/robot_arm.yaml /base/shoulder/elbow --decompose --format json
    """
    from xformtree.scene.queries import decompose_matrices, select_world

    if joints_stream:
        if decompose or relative_to is not None:
            raise click.UsageError("--joints-stream prints matrices only")
        from .joints_stream import stream_poses

        return stream_poses(scene, patterns, fmt, precision, usd_layout)
    sc = load_scene(scene)
    paths, mats = select_world(sc, patterns, time=time, relative_to=relative_to)
    dec = decompose_matrices(mats, order) if decompose else None
    if dec is not None:
        warn_decomposition(dec, paths)
    out = shown(mats, usd_layout)
    if fmt == "json":
        frames = []
        for i, (p, m) in enumerate(zip(paths, matrix_json(out), strict=True)):
            entry: dict[str, Any] = {"path": p, "matrix": m}
            if dec is not None:
                row = jsonable(dec.row(i))
                entry.update(
                    row or dict.fromkeys(("translate", "quat_wxyz", "euler", "scale", "shear"))
                )
            frames.append(entry)
        doc: dict[str, Any] = {"convention": convention(usd_layout, decompose), "time": time}
        if relative_to is not None:
            doc["relative_to"] = relative_to
        doc["frames"] = frames
        write(json_text(doc))
    elif fmt == "csv":
        values = out.reshape(-1, 16)
        columns = ["path", *MATRIX_COLUMNS]
        if dec is not None:
            values = np.column_stack([values, decomposition_csv(dec)])
            columns += DECOMPOSITION_COLUMNS
        body = _format.csv_rows(values).splitlines() if len(paths) else []
        rows = [f"{p},{b}" for p, b in zip(paths, body, strict=True)]
        write(_format.csv_header(columns) + join_lines(rows))
    else:
        write(_world_text(paths, out, dec, relative_to, usd_layout, time, precision))


def _world_text(
    paths: Sequence[str],
    mats: np.ndarray,
    dec: Any,
    relative_to: str | None,
    usd_layout: bool,
    time: float | None,
    precision: int,
) -> str:
    what = "world matrices" if relative_to is None else f"matrices in frame {relative_to}"
    head = [f"{what}: {convention_text(usd_layout)}; {time_text(time)}"]
    if dec is not None:
        head.append(
            f"decomposition M = T·R·S·H: quaternion w x y z, Euler {dec.seq.scipy} "
            f"({'extrinsic' if dec.seq.extrinsic else 'intrinsic'}) in degrees, shear xy xz yz"
        )
    n = len(paths)
    blocks = [np.array(paths, dtype=object)[:, None], matrix_lines(mats, precision)]
    if dec is not None:
        blocks.append(decomposition_lines(dec, precision))
    blocks.append(np.full((n, 1), "", dtype=object))
    body = np.concatenate([b.astype(object) for b in blocks], axis=1)
    if n == 0:
        return join_lines(head) + "(no frames)\n"
    return join_lines(head) + join_lines(body).rstrip("\n") + "\n"
