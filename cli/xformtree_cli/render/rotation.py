"""Text, csv and json of ``xft rot``: converted rows and SLERP paths."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from xformtree.rotation.registry import REPRESENTATIONS, Conventions

from . import format as _format

__all__ = ["RotationOutput", "render_slerp"]


class RotationOutput:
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
        """Converted rows; with a layout that keeps columns, ``raw`` holds the input rows."""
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
        return _kept_json_rows(values, raw, self.layout, self.key, shape, self.convention)

    def document(self, row: np.ndarray) -> str:
        """One rotation given as arguments: json is one document, not JSON Lines."""
        if self.fmt != "json":
            return self.header() + self.rows(row[None, :])
        value = row.reshape(3, 3) if self.matrix else row
        return _format.json_document({self.key: value, "convention": self.convention})


def _kept_json_rows(
    values: np.ndarray, raw: np.ndarray, layout: Any, key: str, shape: tuple[int, ...], conv: dict
) -> str:
    """JSON Lines: ``{key: value, "kept": {name: number, …}, "convention": …}`` per row, one
    ``%``-template filled for the whole block."""
    kept = list(layout.kept)
    names = ", ".join(f"{json.dumps(layout.name(i))}: %r" for i in kept)
    tail = json.dumps({"convention": conv})[1:-1].replace("%", "%%")
    template = (
        f'{{{json.dumps(key)}: {_format._nested_template(shape)}, "kept": {{{names}}}, {tail}}}\n'
    )
    return _format._repeat(np.hstack([values, raw[:, kept]]), template)


def render_slerp(
    t: np.ndarray, path: np.ndarray, fmt: str, precision: int, conv: Conventions
) -> str:
    """Rows t, w, x, y, z (t, x, y, z, w with ``conv.xyzw``), or one json document."""
    order = ["x", "y", "z", "w"] if conv.xyzw else ["w", "x", "y", "z"]
    if fmt == "json":
        key = "quat_xyzw" if conv.xyzw else "quat_wxyz"
        convention = {
            "quaternion": "xyzw" if conv.xyzw else "wxyz",
            "canonical": conv.canonical,
            "interpolation": "slerp, shortest arc",
        }
        return _format.json_document({"t": t, key: path, "convention": convention})
    rows = np.column_stack([t, path])
    if fmt == "csv":
        return _format.csv_header(["t", *order]) + _format.csv_rows(rows)
    return _format.text_rows(rows, precision)
