"""``xft tree SCENE``: the hierarchy drawn with box-drawing characters, each frame's local
transform summarized as translate, Euler rotation (``--order``, degrees) and scale, and its
world translation and rotation with ``--world``.

The drawing is built level by level with numpy string arrays (no loop per frame); below
``MAX_DRAWN_DEPTH`` levels the indentation stops growing and the depth is printed instead.
"""

from __future__ import annotations

import csv
import io
from typing import Any

import click
import numpy as np

from ..options import (
    debug_option,
    euler_order_option,
    format_option,
    load_scene,
    precision_option,
    scene_argument,
    time_option,
)
from ..render import format as _format
from .world import (
    MATRIX_COLUMNS,
    aligned,
    convention,
    join_lines,
    json_text,
    matrix_json,
    table,
    time_text,
    write,
)

__all__ = ["tree"]

MAX_DRAWN_DEPTH = 40
_TEE, _ELBOW, _PIPE, _BLANK = "├── ", "└── ", "│   ", "    "


@click.command("tree")
@scene_argument
@click.option("--world", "with_world", is_flag=True, help="Also show world translate/rotate.")
@euler_order_option
@time_option
@format_option
@precision_option
@debug_option
def tree(
    scene: str, with_world: bool, order: str, time: float | None, fmt: str, precision: int
) -> None:
    """The hierarchy as a tree: each frame's local translate, rotate (Euler --order,
    degrees) and scale; with --world also its world translate and rotate.

    \b
    xft tree samples/robot_arm.yaml --world
    """
    from xformtree.scene.compose import depths

    sc = load_scene(scene)
    parents = np.asarray(sc.parents, dtype=np.int64)
    depth = np.asarray(depths(parents), dtype=np.int64)
    local = np.asarray(sc.local(time))
    world = np.asarray(sc.world(time)) if with_world else None
    paths = sc.paths()
    if fmt == "json":
        write(json_text(_json(sc, paths, depth, local, world, time)))
    elif fmt == "csv":
        write(_csv(sc, paths, depth, local, world))
    else:
        write(_text(sc, scene, parents, depth, local, world, order, time, precision))


def _json(sc: Any, paths: list[str], depth: np.ndarray, local: Any, world: Any, time: Any) -> Any:
    loc = matrix_json(local)
    wor = matrix_json(world) if world is not None else None
    frames = []
    for i, f in enumerate(sc.frames):
        entry = {
            "path": f.path,
            "name": f.name,
            "parent": paths[f.parent] if f.parent >= 0 else None,
            "depth": int(depth[i]),
            "form": f.form,
            "mesh": f.mesh,
            "instance_of": f.instance_of,
            "keyframed": f.track is not None,
            "local": loc[i],
        }
        if wor is not None:
            entry["world"] = wor[i]
        frames.append(entry)
    return {"convention": convention(False), "time": time, "frames": frames}


def _csv(sc: Any, paths: list[str], depth: np.ndarray, local: Any, world: Any) -> str:
    columns = ["path", "parent", "depth", "mesh", "instance_of", *MATRIX_COLUMNS]
    values = local.reshape(-1, 16)
    if world is not None:
        columns += ["w" + c[1:] for c in MATRIX_COLUMNS]
        values = np.column_stack([values, world.reshape(-1, 16)])
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerows(
        [
            f.path,
            paths[f.parent] if f.parent >= 0 else "",
            int(d),
            f.mesh or "",
            f.instance_of or "",
        ]
        for f, d in zip(sc.frames, depth.tolist(), strict=True)
    )
    text = buf.getvalue().splitlines()
    numbers = _format.csv_rows(values).splitlines() if len(text) else []
    return _format.csv_header(columns) + join_lines(
        [f"{a},{b}" for a, b in zip(text, numbers, strict=True)]
    )


def _prefixes(parents: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """The drawn prefix of every frame (roots hang below a ``/`` line), level by level.

    Object arrays of str: ``+`` concatenates element-wise without copying into fixed-width
    numpy strings.
    """
    n = len(parents)
    # The last child of each parent (frames are depth-first, children in order).
    last_of = np.full(n + 1, -1, dtype=np.int64)
    np.maximum.at(last_of, parents + 1, np.arange(n))
    is_last = last_of[parents + 1] == np.arange(n)
    branch = np.where(is_last, _ELBOW, _TEE).astype(object)
    carry = np.where(is_last, _BLANK, _PIPE).astype(object)
    line = np.empty(n, dtype=object)
    cont = np.empty(n, dtype=object)  # what the children of a frame draw before theirs
    by_level = np.argsort(depth, kind="stable")
    bounds = np.searchsorted(depth[by_level], np.arange(int(depth.max()) + 2))
    for d in range(len(bounds) - 1):
        idx = by_level[bounds[d] : bounds[d + 1]]
        base = np.full(idx.size, "", dtype=object) if d == 0 else cont[parents[idx]]
        line[idx] = base + branch[idx]
        cont[idx] = base + carry[idx] if d < MAX_DRAWN_DEPTH else base
    return line


def _text(
    sc: Any,
    scene: str,
    parents: np.ndarray,
    depth: np.ndarray,
    local: np.ndarray,
    world: np.ndarray | None,
    order: str,
    time: float | None,
    precision: int,
) -> str:
    from xformtree.scene.queries import decompose_matrices

    n = len(parents)
    dec = decompose_matrices(local, order)
    seq = dec.seq
    kind = "extrinsic" if seq.extrinsic else "intrinsic"
    head = [
        f"{scene}: {n} frame{'s' if n != 1 else ''}; local transforms as translate, rotate "
        f"(Euler {seq.scipy} {kind}, degrees), scale; column vectors; {time_text(time)}"
    ]
    if n == 0:
        return join_lines(head + ["/", "(no frames)"])
    names = np.array([f.name for f in sc.frames], dtype=object)
    deep = np.flatnonzero(depth > MAX_DRAWN_DEPTH)
    names[deep] = names[deep] + np.array([f" (depth {d})" for d in depth[deep].tolist()])
    columns: list[tuple[str, np.ndarray]] = [("frame", _prefixes(parents, depth) + names)]
    ok = dec.valid
    columns.append(("translate", _col(dec.translate, ok, precision)))
    columns.append((f"rotate {seq.scipy}", _col(dec.euler, ok, precision)))
    columns.append(("scale", _col(dec.scale, ok, precision)))
    if world is not None:
        wdec = decompose_matrices(world, order)
        columns.append(("world translate", _col(world[:, :3, 3], np.ones(n, bool), precision)))
        columns.append((f"world rotate {seq.scipy}", _col(wdec.euler, wdec.valid, precision)))
    columns.append(("notes", _notes(sc, dec)))
    rows = table([[title, *col.tolist()] for title, col in columns])
    return join_lines([*head, rows[0], "/", *rows[1:]])


def _col(values: np.ndarray, ok: np.ndarray, precision: int) -> np.ndarray:
    out = np.full(len(ok), "singular", dtype=object)
    if ok.any():
        out[ok] = aligned(values[ok], precision, sep=" ")
    return out


def _notes(sc: Any, dec: Any) -> np.ndarray:
    notes = np.full(len(sc.frames), "", dtype=object)
    shear = dec.valid & (np.abs(np.nan_to_num(dec.shear)) > 1e-12).any(axis=1)
    mirror = dec.valid & (np.nan_to_num(dec.scale[:, 0]) < 0)
    for i in np.flatnonzero(shear | mirror).tolist():
        parts = []
        if shear[i]:
            parts.append("shear " + _format.text_rows(dec.shear[i], 6).strip())
        if mirror[i]:
            parts.append("mirror")
        notes[i] = "; ".join(parts)
    extra = [
        (i, f)
        for i, f in enumerate(sc.frames)
        if f.mesh or f.instance_of or f.track is not None or getattr(f, "notes", None)
    ]
    for i, f in extra:
        parts = [notes[i]] if notes[i] else []
        parts += getattr(f, "notes", None) or []  # a reader's own lines (URDF joints)
        if f.instance_of:
            parts.append(f"instance of {f.instance_of}")
        if f.track is not None:
            parts.append("keyframed")
        if f.mesh:
            parts.append(f"mesh {f.mesh}")
        notes[i] = "; ".join(parts)
    return notes
