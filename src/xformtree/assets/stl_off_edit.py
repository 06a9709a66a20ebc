"""STL and OFF baked in place.

STL, binary (80-byte header, a count, 50-byte facets) or ascii (``solid NAME`` blocks),
kept as it is: the header (a colour dialect's ``COLOR=`` included), every facet's
2 attribute bytes, the solid names, indentation and line ends. Changed: vertices
(``A·p + t``) and facet normals (``A⁻ᵀ·n`` renormalized; a zero normal, which tells readers
to compute one, stays zero); on a mirror, each facet's second and third vertex swap.

OFF (``OFF``, ``COFF``, ``NOFF``, ``CNOFF``, ``STOFF`` …): the header and comments kept;
vertex rows' ``x y z`` (and the normals of an ``N`` header) changed, their colours and UVs
kept as written; on a mirror each face row's indices are reversed (first kept), its colour
kept.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import XformtreeError
from .losses import LossLog
from .mesh_text import Edit, floats, format_rows, split_lines

__all__ = ["STL_DTYPE", "edit_off", "edit_stl", "off_layout", "stl_is_binary"]

#: One binary STL facet.
STL_DTYPE = np.dtype([("normal", "<f4", (3,)), ("v", "<f4", (3, 3)), ("attr", "<u2")])


def stl_is_binary(data: bytes) -> bool:
    """A binary STL: its size is exactly what its facet count says (an ascii file that
    happens to match is read as binary by every reader too)."""
    if len(data) < 84:
        return False
    n = int(np.frombuffer(data, "<u4", 1, 80)[0])
    return len(data) == 84 + 50 * n


def edit_stl(src: Path, edit: Edit, log: LossLog) -> bytes:
    """The edited STL's bytes (see the module docstring). Counts go to ``log``."""
    data = src.read_bytes()
    if stl_is_binary(data):
        facets = np.frombuffer(data, STL_DTYPE, offset=84).copy()
        v = edit.points(facets["v"].reshape(-1, 3).astype(np.float64))
        _finite(v, src)
        v = v.reshape(-1, 3, 3)
        if edit.mirror:
            v = v[:, [0, 2, 1]]
        facets["v"] = v
        facets["normal"] = edit.normals(facets["normal"].astype(np.float64))
        log.counts = {"vertices": 3 * len(facets), "faces": len(facets), "meshes": 1}
        return data[:84] + facets.tobytes()
    return _edit_ascii_stl(src, data, edit, log)


def _finite(values: np.ndarray, src: Path) -> None:
    if not np.isfinite(values).all():
        raise XformtreeError("the transformed positions are not finite", file=str(src))
    if np.abs(values).max(initial=0.0) > float(np.finfo(np.float32).max):
        raise XformtreeError("the transformed positions overflow 32-bit floats", file=str(src))


def _indent(line: bytes) -> bytes:
    return line[: len(line) - len(line.lstrip())]


def _edit_ascii_stl(src: Path, data: bytes, edit: Edit, log: LossLog) -> bytes:
    path = str(src)
    if not data.lstrip().startswith(b"solid"):
        raise XformtreeError("not an STL file (neither binary nor 'solid …')", file=path)
    lines, ends = split_lines(data)
    heads = [line.lstrip()[:6].lower() for line in lines]
    v_idx = [i for i, h in enumerate(heads) if h.startswith(b"vertex")]
    n_idx = [i for i, h in enumerate(heads) if h.startswith(b"facet")]
    if len(v_idx) != 3 * len(n_idx):
        raise XformtreeError(
            f"{len(n_idx)} facets but {len(v_idx)} vertices: expected 3 per facet", file=path
        )
    rows = [lines[i].split() for i in v_idx]
    v = edit.points(floats(rows, 1, 3, path, [i + 1 for i in v_idx]))
    _finite(v, src)
    for i, text in zip(v_idx, format_rows(v, single=True), strict=True):
        lines[i] = _indent(lines[i]) + b"vertex " + text
    nrows = [lines[i].split() for i in n_idx]
    nrm = edit.normals(floats(nrows, 2, 3, path, [i + 1 for i in n_idx]))
    for i, r, text in zip(n_idx, nrows, format_rows(nrm, single=True), strict=True):
        lines[i] = _indent(lines[i]) + r[0] + b" " + r[1] + b" " + text
    if edit.mirror:
        tri = np.asarray(v_idx).reshape(-1, 3)
        second = [lines[i] for i in tri[:, 1]]
        for a, b in zip(tri[:, 1].tolist(), tri[:, 2].tolist(), strict=True):
            lines[a] = lines[b]
        for b, text in zip(tri[:, 2].tolist(), second, strict=True):
            lines[b] = text
    log.counts = {"vertices": len(v_idx), "faces": len(n_idx), "meshes": 1}
    return b"".join(line + end for line, end in zip(lines, ends, strict=True))


# ----------------------------------------------------------------------------------- OFF

_OFF = re.compile(rb"^(ST)?(C)?(N)?(4)?(n)?OFF$")


def off_layout(
    data: bytes, path: str
) -> tuple[list[bytes], list[bytes], dict[str, object], list[int], list[int]]:
    """An OFF file's lines and ends, its header flags (``st``, ``color``, ``normals``,
    ``counts``), and the line numbers (0-based) of its vertex and face rows."""
    lines, ends = split_lines(data)
    live = [i for i, line in enumerate(lines) if line.strip() and not line.lstrip()[:1] == b"#"]
    if not live:
        raise XformtreeError("empty OFF file", file=path)
    tokens = lines[live[0]].split(b"#")[0].split()
    match = _OFF.match(tokens[0])
    if match is None:
        raise XformtreeError(f"not an OFF file (header {tokens[0]!r})", file=path, line=live[0] + 1)
    if match.group(4) or match.group(5):
        raise XformtreeError("4D and nOFF files are not supported", file=path, line=live[0] + 1)
    rest, at = tokens[1:], 1
    if not rest:
        rest, at = lines[live[1]].split(b"#")[0].split() if len(live) > 1 else [], 2
    try:
        nv, nf = int(rest[0]), int(rest[1])
    except (IndexError, ValueError):
        raise XformtreeError(
            "expected the vertex, face and edge counts",
            file=path,
            line=live[min(at, len(live) - 1)] + 1,
        ) from None
    rows = live[at:]
    if len(rows) < nv + nf:
        raise XformtreeError(
            f"the header says {nv} vertices and {nf} faces, the file has {len(rows)} rows",
            file=path,
        )
    flags = {
        "st": bool(match.group(1)),
        "color": bool(match.group(2)),
        "normals": bool(match.group(3)),
        "counts": (nv, nf),
    }
    return lines, ends, flags, rows[:nv], rows[nv : nv + nf]


def edit_off(src: Path, edit: Edit, log: LossLog) -> bytes:
    """The edited OFF's bytes (see the module docstring). Counts go to ``log``."""
    path = str(src)
    lines, ends, flags, v_idx, f_idx = off_layout(src.read_bytes(), path)
    rows = [lines[i].split() for i in v_idx]
    numbers = [i + 1 for i in v_idx]
    v = edit.points(floats(rows, 0, 3, path, numbers))
    _finite(v, src)
    texts = format_rows(v)
    if flags["normals"]:
        n = edit.normals(floats(rows, 3, 3, path, numbers))
        texts = [a + b" " + b for a, b in zip(texts, format_rows(n), strict=True)]
    skip = 6 if flags["normals"] else 3
    for i, r, text in zip(v_idx, rows, texts, strict=True):
        tail = r[skip:]
        lines[i] = _indent(lines[i]) + text + (b" " + b" ".join(tail) if tail else b"")
    if edit.mirror:
        for i in f_idx:
            t = lines[i].split()
            try:
                k = int(t[0])
            except ValueError:
                raise XformtreeError(
                    "expected a face row: a vertex count, then the indices", file=path, line=i + 1
                ) from None
            corners = t[1 : 1 + k]
            lines[i] = _indent(lines[i]) + b" ".join(
                [t[0], *corners[:1], *corners[:0:-1], *t[1 + k :]]
            )
    log.counts = {"vertices": len(v_idx), "faces": len(f_idx), "meshes": 1}
    return b"".join(line + end for line, end in zip(lines, ends, strict=True))
