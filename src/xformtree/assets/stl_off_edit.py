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
from numpy.typing import NDArray

from ..errors import XformtreeError
from .losses import LossLog
from .mesh_text import Edit, Text, reverse_faces, rewrite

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
        v = v.reshape(-1, 3, 3)
        if edit.mirror:
            v = v[:, [0, 2, 1]]
        facets["v"] = v
        facets["normal"] = edit.normals(facets["normal"].astype(np.float64))
        log.counts = {"vertices": 3 * len(facets), "faces": len(facets), "meshes": 1}
        return data[:84] + facets.tobytes()
    return _edit_ascii_stl(src, data, edit, log)


def _edit_ascii_stl(src: Path, data: bytes, edit: Edit, log: LossLog) -> bytes:
    path = str(src)
    if not data.lstrip().startswith(b"solid"):
        raise XformtreeError("not an STL file (neither binary nor 'solid …')", file=path)
    text = Text(data)
    heads = np.array(list(map(bytes.lstrip, text.lines.tolist())), dtype="S6")
    heads = np.char.lower(heads)
    v_idx = np.flatnonzero(heads == b"vertex")
    n_idx = np.flatnonzero(heads.astype("S5") == b"facet")
    if len(v_idx) != 3 * len(n_idx):
        raise XformtreeError(
            f"{len(n_idx)} facets but {len(v_idx)} vertices: expected 3 per facet", file=path
        )

    rewrite(text, v_idx, (1, 2, 3), edit.points, path, "%.9g")
    rewrite(text, n_idx, (2, 3, 4), edit.normals, path, "%.9g")
    if edit.mirror:
        tri = v_idx.reshape(-1, 3)
        second = text.lines[tri[:, 1]].copy()
        text.lines[tri[:, 1]] = text.lines[tri[:, 2]]
        text.lines[tri[:, 2]] = second
    log.counts = {"vertices": len(v_idx), "faces": len(n_idx), "meshes": 1}
    return text.join()


# ----------------------------------------------------------------------------------- OFF

_OFF = re.compile(rb"^(ST)?(C)?(N)?(4)?(n)?OFF$")


def off_layout(
    data: bytes, path: str
) -> tuple[Text, dict[str, object], NDArray[np.int64], NDArray[np.int64]]:
    """An OFF file's lines, its header flags (``st``, ``color``, ``normals``, ``counts``),
    and the line numbers (0-based) of its vertex and face rows (comments and blank lines
    skipped)."""
    text = Text(data)
    h0 = text.head[:, 0]
    live = np.flatnonzero((h0 != 0) & (h0 != ord("#")) & (h0 != 32) & (h0 != 9) & (h0 != 13))
    odd = [
        i
        for i in text.indented().tolist()
        if text.lines[i].strip() and not text.lines[i].lstrip().startswith(b"#")
    ]
    if odd:
        live = np.union1d(live, odd).astype(np.int64)
    if not live.size:
        raise XformtreeError("empty OFF file", file=path)
    tokens = text.lines[live[0]].split(b"#")[0].split()
    match = _OFF.match(tokens[0])
    if match is None:
        raise XformtreeError(f"not an OFF file (header {tokens[0]!r})", file=path, line=live[0] + 1)
    if match.group(4) or match.group(5):
        raise XformtreeError("4D and nOFF files are not supported", file=path, line=live[0] + 1)
    rest, at = tokens[1:], 1
    if not rest and live.size > 1:
        rest, at = text.lines[live[1]].split(b"#")[0].split(), 2
    try:
        nv, nf = int(rest[0]), int(rest[1])
    except (IndexError, ValueError):
        where = int(live[min(at, live.size - 1)]) + 1
        raise XformtreeError(
            "expected the vertex, face and edge counts", file=path, line=where
        ) from None
    rows = live[at:]
    if rows.size < nv + nf:
        raise XformtreeError(
            f"the header says {nv} vertices and {nf} faces, the file has {rows.size} rows",
            file=path,
        )
    flags = {
        "st": bool(match.group(1)),
        "color": bool(match.group(2)),
        "normals": bool(match.group(3)),
        "counts": (nv, nf),
    }
    return text, flags, rows[:nv], rows[nv : nv + nf]


def edit_off(src: Path, edit: Edit, log: LossLog) -> bytes:
    """The edited OFF's bytes (see the module docstring). Counts go to ``log``."""
    path = str(src)
    text, flags, v_idx, f_idx = off_layout(src.read_bytes(), path)

    rewrite(text, v_idx, (0, 1, 2), edit.points, path)
    if flags["normals"]:
        rewrite(text, v_idx, (3, 4, 5), edit.normals, path)
    if edit.mirror:
        try:
            reverse_faces(text, f_idx, 1, counted=True)
        except XformtreeError as e:
            raise XformtreeError(e.message, file=path, line=e.line) from None
    log.counts = {"vertices": len(v_idx), "faces": len(f_idx), "meshes": 1}
    return text.join()
