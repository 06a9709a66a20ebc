"""Text, csv and json of ``xft rot``: converted rows and SLERP paths."""

from __future__ import annotations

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

    def header(self) -> str:
        return _format.csv_header(self.columns) if self.fmt == "csv" else ""

    def rows(self, values: np.ndarray) -> str:
        if self.fmt == "text":
            return _format.text_rows(values, self.precision)
        if self.fmt == "csv":
            return _format.csv_rows(values)
        shaped = values.reshape(-1, 3, 3) if self.matrix else values
        return _format.json_lines(shaped, self.key, {"convention": self.convention})

    def document(self, row: np.ndarray) -> str:
        """One rotation given as arguments: json is one document, not JSON Lines."""
        if self.fmt != "json":
            return self.header() + self.rows(row[None, :])
        value = row.reshape(3, 3) if self.matrix else row
        return _format.json_document({self.key: value, "convention": self.convention})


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
