"""Text, csv and json of the scene commands: aligned number columns, matrix blocks,
decomposition lines, convention and time lines, and the ``world`` / ``relative`` reports.

Text is for people (rounded, aligned); json and csv carry full precision. Blocks are
formatted with one %-format per block, not a Python call per number.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from xformtree.scene.report import RelativeReport, TimeInfo, WorldReport

from ..errors import warn
from . import format as _format

__all__ = [
    "DECOMPOSITION_COLUMNS",
    "MATRIX_COLUMNS",
    "aligned",
    "convention",
    "convention_text",
    "decomposition_csv",
    "decomposition_lines",
    "join_lines",
    "json_text",
    "matrix_json",
    "matrix_lines",
    "render_relative",
    "render_world",
    "shown",
    "table",
    "time_json",
    "time_text",
    "warn_decomposition",
]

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


def convention(usd_layout: bool, decompose: bool = False) -> dict[str, Any]:
    """The json "convention" object (vectors and layout, plus what the options changed)."""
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


def time_text(info: TimeInfo) -> str:
    """The header phrase for the time the numbers are for (see ``scene.report.time_info``)."""
    return f"time: {info.description}"


def time_json(info: TimeInfo) -> dict[str, Any]:
    """The json keys that say which time the numbers are for."""
    doc: dict[str, Any] = {"time": info.time, "time_description": info.description}
    if info.time_codes_per_second is not None:
        doc["time_codes_per_second"] = info.time_codes_per_second
    return doc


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


def decomposition_lines(
    dec: Any, precision: int, indent: str = "  ", finite: np.ndarray | None = None
) -> np.ndarray:
    """(n, 5) lines: translate, quat wxyz, euler SEQ (degrees), scale, shear xy xz yz;
    ``finite`` (n,) tells a non-finite matrix from a singular one where undefined."""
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
    finite = np.ones(n, dtype=bool) if finite is None else np.asarray(finite, dtype=bool)
    bad = ~np.asarray(dec.valid, dtype=bool)
    out[bad & finite, 0] = f"{indent}decomposition undefined: the matrix is singular"
    out[bad & ~finite, 0] = f"{indent}decomposition undefined: the matrix is not finite"
    return out


def warn_decomposition(dec: Any, paths: Sequence[str], finite: np.ndarray) -> None:
    """Warnings for decompositions that are undefined (singular, or not finite: said
    apart) or at a gimbal lock (one warning each)."""
    finite = np.asarray(finite, dtype=bool)
    for mask, what in ((~dec.valid & finite, "singular"), (~dec.valid & ~finite, "not finite")):
        bad = np.flatnonzero(mask)
        if bad.size:
            more = f" (and {bad.size - 1} more)" if bad.size > 1 else ""
            warn(f"{paths[bad[0]]}{more}: the matrix is {what}, no decomposition")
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


def _decomposition_head(dec: Any) -> str:
    return (
        f"decomposition M = T·R·S·H: quaternion w x y z, Euler {dec.seq.scipy} "
        f"({'extrinsic' if dec.seq.extrinsic else 'intrinsic'}) in degrees, shear xy xz yz"
    )


_UNDEFINED = dict.fromkeys(("translate", "quat_wxyz", "euler", "scale", "shear"))


def render_world(report: WorldReport, fmt: str, precision: int, usd_layout: bool) -> str:
    """``xft world`` in ``fmt`` (text, json, csv)."""
    dec, paths = report.decomposition, report.paths
    out = shown(report.matrices, usd_layout)
    if fmt == "json":
        frames = []
        for i, (p, m) in enumerate(zip(paths, matrix_json(out), strict=True)):
            entry: dict[str, Any] = {"path": p, "matrix": m}
            entry.update((key, ids[i]) for key, ids in report.ids.items())
            if dec is not None:
                entry.update(jsonable(dec.row(i)) or _UNDEFINED)
            frames.append(entry)
        doc: dict[str, Any] = {"convention": convention(usd_layout, dec is not None)}
        doc.update(time_json(report.time))
        if report.relative_to is not None:
            doc["relative_to"] = report.relative_to
        doc["frames"] = frames
        return json_text(doc)
    if fmt == "csv":
        values = out.reshape(-1, 16)
        columns = ["path", *MATRIX_COLUMNS]
        if dec is not None:
            values = np.column_stack([values, decomposition_csv(dec)])
            columns += DECOMPOSITION_COLUMNS
        body = _format.csv_rows(values).splitlines() if len(paths) else []
        rows = [f"{p},{b}" for p, b in zip(paths, body, strict=True)]
        return _format.csv_header(columns) + join_lines(rows)
    rel = report.relative_to
    what = "world matrices" if rel is None else f"matrices in frame {rel}"
    head = [f"{what}: {convention_text(usd_layout)}; {time_text(report.time)}"]
    if dec is not None:
        head.append(_decomposition_head(dec))
    n = len(paths)
    if n == 0:
        return join_lines(head) + "(no frames)\n"
    blocks = [np.array(paths, dtype=object)[:, None], matrix_lines(out, precision)]
    if dec is not None:
        blocks.append(decomposition_lines(dec, precision, finite=report.finite))
    blocks.append(np.full((n, 1), "", dtype=object))
    body = np.concatenate([b.astype(object) for b in blocks], axis=1)
    return join_lines(head) + join_lines(body).rstrip("\n") + "\n"


def render_relative(report: RelativeReport, fmt: str, precision: int, usd_layout: bool) -> str:
    """``xft relative`` in ``fmt`` (text, json, csv)."""
    dec = report.decomposition
    out = shown(report.matrix, usd_layout)
    src, dst = report.from_path, report.to_path
    if fmt == "json":
        doc: dict[str, Any] = {"from": src, "to": dst, "matrix": matrix_json(out)}
        doc.update(jsonable(dec.row(0)) or _UNDEFINED)
        doc["convention"] = convention(usd_layout, decompose=True)
        doc.update(time_json(report.time))
        return _format.json_document(doc)
    if fmt == "csv":
        values = np.concatenate([out.reshape(16), decomposition_csv(dec)[0]])
        header = _format.csv_header(["from", "to", *MATRIX_COLUMNS, *DECOMPOSITION_COLUMNS])
        return header + f"{src},{dst}," + _format.csv_rows(values[None])
    head = [
        f"maps coordinates in {src} to {dst}: p_to = M·p_from, M = W_to⁻¹·W_from",
        f"{convention_text(usd_layout)}; {time_text(report.time)}",
        _decomposition_head(dec),
    ]
    finite = np.array([report.finite])
    body = [
        *matrix_lines(out[None], precision)[0],
        *decomposition_lines(dec, precision, finite=finite)[0],
    ]
    return join_lines(head) + join_lines(body)
