"""Text, csv and json of ``xft tree``: the hierarchy drawn with box-drawing characters,
each frame's local transform summarized as translate, Euler rotation and scale, and its
world translation and rotation when the report has them.

The drawing is built level by level with numpy string arrays (no loop per frame); below
``MAX_DRAWN_DEPTH`` levels the indentation stops growing and the depth is printed instead.
"""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np

from xformtree.scene.report import TreeReport

from . import format as _format
from .scene import (
    MATRIX_COLUMNS,
    aligned,
    convention,
    join_lines,
    json_text,
    matrix_json,
    table,
    time_json,
    time_text,
)

__all__ = ["MAX_DRAWN_DEPTH", "render_tree"]

MAX_DRAWN_DEPTH = 40
_TEE, _ELBOW, _PIPE, _BLANK = "├── ", "└── ", "│   ", "    "


def render_tree(report: TreeReport, scene: str, fmt: str, precision: int) -> str:
    """``xft tree`` in ``fmt`` (text, json, csv); ``scene`` names the file in the header."""
    if fmt == "json":
        return json_text(_json(report))
    if fmt == "csv":
        return _csv(report)
    return _text(report, scene, precision)


def _json(rep: TreeReport) -> dict[str, Any]:
    paths, depth = rep.paths, rep.depth
    loc = matrix_json(rep.local)
    wor = matrix_json(rep.world) if rep.world is not None else None
    frames = []
    for i, f in enumerate(rep.frames):
        entry = {
            "path": f.path,
            "name": f.name,
            "parent": paths[f.parent] if f.parent >= 0 else None,
            "depth": int(depth[i]),
            "form": f.form,
            "mesh": f.mesh.label if f.mesh else None,
            "instance_of": f.instance_of,
            "keyframed": f.animated,
            "local": loc[i],
        }
        if wor is not None:
            entry["world"] = wor[i]
        node = getattr(f, "node", None)  # glTF: the node index (None for an instance)
        if node is not None:
            entry["node"] = node if node >= 0 else None
        frames.append(entry)
    return {"convention": convention(False), **time_json(rep.time), "frames": frames}


def _csv(rep: TreeReport) -> str:
    paths, depth, world = rep.paths, rep.depth, rep.world
    columns = ["path", "parent", "depth", "mesh", "instance_of", *MATRIX_COLUMNS]
    values = rep.local.reshape(-1, 16)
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
            f.mesh.label if f.mesh else "",
            f.instance_of or "",
        ]
        for f, d in zip(rep.frames, depth.tolist(), strict=True)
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


def _text(rep: TreeReport, scene: str, precision: int) -> str:
    parents, depth = rep.parents, rep.depth
    n = len(parents)
    dec = rep.local_decomposition
    seq = dec.seq
    kind = "extrinsic" if seq.extrinsic else "intrinsic"
    head = [
        f"{scene}: {n} frame{'s' if n != 1 else ''}; local transforms as translate, rotate "
        f"(Euler {seq.scipy} {kind}, degrees), scale; column vectors; {time_text(rep.time)}"
    ]
    if n == 0:
        return join_lines(head + ["/", "(no frames)"])
    names = np.array(rep.names, dtype=object)
    deep = np.flatnonzero(depth > MAX_DRAWN_DEPTH)
    names[deep] = names[deep] + np.array([f" (depth {d})" for d in depth[deep].tolist()])
    columns: list[tuple[str, np.ndarray]] = [("frame", _prefixes(parents, depth) + names)]
    ok = dec.valid
    fin = np.isfinite(rep.local).all(axis=(1, 2))
    columns.append(("translate", _col(dec.translate, ok, precision, fin)))
    columns.append((f"rotate {seq.scipy}", _col(dec.euler, ok, precision, fin)))
    columns.append(("scale", _col(dec.scale, ok, precision, fin)))
    if rep.world is not None and rep.world_decomposition is not None:
        wdec = rep.world_decomposition
        world_t = rep.world[:, :3, 3]
        t_ok = np.isfinite(world_t).all(axis=1)
        columns.append(("world translate", _col(world_t, t_ok, precision, t_ok)))
        wfin = np.isfinite(rep.world).all(axis=(1, 2))
        columns.append((f"world rotate {seq.scipy}", _col(wdec.euler, wdec.valid, precision, wfin)))
    columns.append(("notes", _notes(rep)))
    rows = table([[title, *col.tolist()] for title, col in columns])
    return join_lines([*head, rows[0], "/", *rows[1:]])


def _col(
    values: np.ndarray, ok: np.ndarray, precision: int, finite: np.ndarray | None = None
) -> np.ndarray:
    """Aligned cells where ``ok``; else why not: singular, or not finite."""
    finite = np.ones(len(ok), dtype=bool) if finite is None else finite
    out = np.where(finite, "singular", "not finite").astype(object)
    if ok.any():
        out[ok] = aligned(values[ok], precision, sep=" ")
    return out


def _notes(rep: TreeReport) -> np.ndarray:
    notes = np.full(len(rep.frames), "", dtype=object)
    for i, note in enumerate(rep.notes()):
        if not note:
            continue
        parts = []
        if "shear" in note:
            parts.append("shear " + _format.text_rows(note["shear"], 6).strip())
        if note.get("mirror"):
            parts.append("mirror")
        parts += note.get("reader", [])
        if "instance_of" in note:
            parts.append(f"instance of {note['instance_of']}")
        if note.get("keyframed"):
            parts.append("keyframed")
        if "mesh" in note:
            parts.append(f"mesh {note['mesh']}")
        notes[i] = "; ".join(parts)
    return notes
