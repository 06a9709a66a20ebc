"""PLY baked in place: the header kept byte for byte, the same encoding (ascii, binary
little or big endian), every element and property kept with its type.

Changed: the ``vertex`` element's ``x y z`` (``A·p + t``) and ``nx ny nz`` (``A⁻ᵀ·n``
renormalized) and, on a mirror, the corner order of each ``face`` row's
``vertex_indices``/``vertex_index`` list (first corner kept) together with any per-corner
list of the same row (a ``texcoord`` list of 2 values per corner follows its corners).
Colours, UVs, face colours and every other property are kept as they are. Integer
positions are rounded (a named loss).

Binary elements are read as numpy structured arrays when their lists have one length
(all triangles: the usual case); rows of varying lists are walked one by one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from .losses import LossLog
from .mesh_text import Block, Edit, Text, reverse_faces, words

__all__ = ["PlyElement", "PlyHeader", "edit_ply", "read_header"]

_TYPES = {
    b"char": "i1", b"int8": "i1", b"uchar": "u1", b"uint8": "u1",
    b"short": "i2", b"int16": "i2", b"ushort": "u2", b"uint16": "u2",
    b"int": "i4", b"int32": "i4", b"uint": "u4", b"uint32": "u4",
    b"float": "f4", b"float32": "f4", b"double": "f8", b"float64": "f8",
}  # fmt: skip
_CORNERS = ("vertex_indices", "vertex_index")


@dataclass
class PlyProperty:
    name: str
    dtype: str  # numpy type code without byte order ("f4")
    count: str | None = None  # a list's count type; None for a scalar


@dataclass
class PlyElement:
    name: str
    count: int
    props: list[PlyProperty] = field(default_factory=list)

    def prop(self, name: str) -> PlyProperty | None:
        return next((p for p in self.props if p.name == name), None)

    @property
    def has_lists(self) -> bool:
        return any(p.count is not None for p in self.props)


@dataclass
class PlyHeader:
    encoding: str  # ascii, binary_little_endian, binary_big_endian
    elements: list[PlyElement]
    size: int  # bytes up to and including the end_header line


def read_header(data: bytes, path: str) -> PlyHeader:
    """The header of a PLY file (XformtreeError naming the line if it is not one)."""
    if not data.startswith(b"ply"):
        raise XformtreeError("not a PLY file (it does not start with 'ply')", file=path, line=1)
    end = data.find(b"end_header")
    if end < 0:
        raise XformtreeError("the PLY header has no end_header line", file=path)
    nl = data.find(b"\n", end)
    size = len(data) if nl < 0 else nl + 1
    encoding = ""
    elements: list[PlyElement] = []
    for n, line in enumerate(data[:end].split(b"\n")[1:], start=2):
        t = line.split()
        if not t or t[0] in (b"obj_info", b"comment"):  # kept as they are: the header is copied
            continue
        bad = XformtreeError(f"bad PLY header line {line.strip()!r}", file=path, line=n)
        if t[0] == b"format" and len(t) >= 2:
            encoding = t[1].decode()
            if encoding not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise XformtreeError(f"unknown PLY format {encoding!r}", file=path, line=n)
        elif t[0] == b"element" and len(t) == 3 and t[2].isdigit():
            elements.append(PlyElement(t[1].decode(), int(t[2])))
        elif t[0] == b"property" and elements:
            if len(t) == 5 and t[1] == b"list" and t[2] in _TYPES and t[3] in _TYPES:
                elements[-1].props.append(PlyProperty(t[4].decode(), _TYPES[t[3]], _TYPES[t[2]]))
            elif len(t) == 3 and t[1] in _TYPES:
                elements[-1].props.append(PlyProperty(t[2].decode(), _TYPES[t[1]]))
            else:
                raise bad
        else:
            raise bad
    if not encoding:
        raise XformtreeError("the PLY header has no format line", file=path)
    return PlyHeader(encoding, elements, size)


# ------------------------------------------------------------------------------- binary


def _dtype(el: PlyElement, order: str, lengths: dict[str, int]) -> np.dtype:
    fields: list[tuple] = []
    for p in el.props:
        if p.count is None:
            fields.append((p.name, order + p.dtype))
        else:
            fields.append((f"{p.name}#n", order + p.count))
            fields.append((p.name, order + p.dtype, (lengths[p.name],)))
    return np.dtype(fields)


def _first_lengths(el: PlyElement, buf: bytes, pos: int, order: str) -> dict[str, int]:
    out = {}
    for p in el.props:
        if p.count is None:
            pos += np.dtype(p.dtype).itemsize
        else:
            k = int(np.frombuffer(buf, order + p.count, 1, pos)[0])
            out[p.name] = k
            pos += np.dtype(p.count).itemsize + k * np.dtype(p.dtype).itemsize
    return out


@dataclass
class VaryingRows:
    """Rows of a binary element whose lists vary in length: for each list property, each
    row's count and the offset (in the buffer) of its first value."""

    counts: dict[str, np.ndarray]
    data: dict[str, np.ndarray]


def _binary_element(  # noqa: ANN202
    el: PlyElement, buf: bytes, pos: int, order: str, path: str
):
    """(structured array or None, :class:`VaryingRows` or None, end offset)."""
    if el.count == 0:
        return np.zeros(0, _dtype(el, order, {p.name: 0 for p in el.props})), None, pos
    lengths = _first_lengths(el, buf, pos, order) if el.has_lists else {}
    dt = _dtype(el, order, lengths)
    end = pos + dt.itemsize * el.count
    if end <= len(buf):
        arr = np.frombuffer(buf, dt, el.count, pos)
        if all((arr[f"{n}#n"] == k).all() for n, k in lengths.items()):
            return arr, None, end
    if not el.has_lists:
        raise XformtreeError(f"the PLY file ends inside its {el.name} element", file=path)
    # lists of varying length: walk the rows (each row's offsets depend on the last)
    steps = []
    for p in el.props:
        size = np.dtype(p.dtype).itemsize
        if p.count is None:
            steps.append((None, size, 0))
        else:
            steps.append((np.dtype(order + p.count), np.dtype(p.count).itemsize, size))
    lists = [p.name for p in el.props if p.count is not None]
    counts = {n: np.empty(el.count, dtype=np.int64) for n in lists}
    data = {n: np.empty(el.count, dtype=np.int64) for n in lists}
    view = memoryview(buf)
    single = len(steps) == 1 and steps[0][0] is not None and steps[0][1] == 1
    try:
        if single:  # one list with a uchar count: the common face element
            c_name, s = lists[0], steps[0][2]
            cnt, dat = counts[c_name], data[c_name]
            for i in range(el.count):
                k = view[pos]
                cnt[i] = k
                dat[i] = pos + 1
                pos += 1 + k * s
        else:
            for i in range(el.count):
                j = 0
                for kind, csize, size in steps:
                    if kind is None:
                        pos += csize
                        continue
                    k = int(np.frombuffer(buf, kind, 1, pos)[0])
                    counts[lists[j]][i] = k
                    data[lists[j]][i] = pos + csize
                    pos += csize + k * size
                    j += 1
    except (IndexError, ValueError):
        pos = len(buf) + 1
    if pos > len(buf):
        raise XformtreeError(f"the PLY file ends inside its {el.name} element", file=path)
    return None, VaryingRows(counts, data), pos


def _reverse_varying(
    el: PlyElement, buf: bytes, start: int, end: int, rows: VaryingRows, corners: str
) -> bytes:
    """The element's bytes with each row's corner lists reversed (first corner kept): a
    byte permutation built with array code. A list whose length is not a multiple of the
    row's corner count is left as it is."""
    body = np.frombuffer(buf, np.uint8, end - start, start)
    perm = np.arange(end - start, dtype=np.int64)
    k = rows.counts[corners]
    for p in el.props:
        if p.count is None:
            continue
        kp, dp = rows.counts[p.name], rows.data[p.name] - start
        ok = (k > 0) & (kp % np.maximum(k, 1) == 0) & (kp > 0)
        if not ok.any():
            continue
        kr, width = k[ok], kp[ok] // k[ok]
        block = width * np.dtype(p.dtype).itemsize
        first = np.cumsum(kr) - kr
        row = np.repeat(np.arange(kr.size), kr)
        c = np.arange(row.size) - first[row]
        src_c = (kr[row] - c) % kr[row]
        base, size = dp[ok][row], block[row]
        if np.all(size == size[0]):
            b = np.arange(size[0])
            dst = (base + c * size)[:, None] + b
            src = (base + src_c * size)[:, None] + b
            perm[dst.ravel()] = src.ravel()
        else:
            owner = np.repeat(np.arange(size.size), size)
            offset = np.arange(owner.size) - (np.cumsum(size) - size)[owner]
            perm[(base + c * size)[owner] + offset] = (base + src_c * size)[owner] + offset
    return body[perm].tobytes()


def _reverse_lists(vals: np.ndarray, corners: int | None) -> np.ndarray:
    """Rows (n, k) of per-corner values (k = corners · width) in reversed corner order,
    first corner kept; lists of another length are returned as they are."""
    if not corners or vals.shape[1] % corners:
        return vals
    width = vals.shape[1] // corners
    order = (corners - np.arange(corners)) % corners
    return vals.reshape(vals.shape[0], corners, width)[:, order].reshape(vals.shape)


# ------------------------------------------------------------------------------- editing


def _xyz(el: PlyElement, names: tuple[str, str, str]) -> bool:
    return all(el.prop(n) is not None and el.prop(n).count is None for n in names)  # type: ignore[union-attr]


def _check_positions(el: PlyElement, log: LossLog) -> None:
    if any(el.prop(n).dtype[0] != "f" for n in "xyz"):  # type: ignore[union-attr]
        log.loss(
            "integer-positions", "vertex positions are integers in this file: rounded", "vertex"
        )


def _edit_struct(el: PlyElement, arr: np.ndarray, edit: Edit, log: LossLog) -> np.ndarray:
    arr = arr.copy()
    if el.name == "vertex" and _xyz(el, ("x", "y", "z")):
        _check_positions(el, log)
        p = np.stack([arr[n].astype(np.float64) for n in "xyz"], axis=1)
        q = edit.points(p)
        if not np.isfinite(q).all():
            raise XformtreeError("the transformed positions are not finite")
        for j, n in enumerate("xyz"):
            arr[n] = np.rint(q[:, j]) if arr.dtype[n].kind != "f" else q[:, j]
        if _xyz(el, ("nx", "ny", "nz")):
            nrm = np.stack([arr[n].astype(np.float64) for n in ("nx", "ny", "nz")], axis=1)
            out = edit.normals(nrm)
            for j, n in enumerate(("nx", "ny", "nz")):
                arr[n] = out[:, j]
    if el.name == "face" and edit.mirror:
        corners = next((p for p in el.props if p.name in _CORNERS and p.count), None)
        if corners is not None:
            k = arr.dtype[corners.name].shape[0]
            for p in el.props:
                if p.count is not None:
                    arr[p.name] = _reverse_lists(arr[p.name], k)
    return arr


def edit_ply(src: Path, edit: Edit, log: LossLog) -> bytes:
    """The edited PLY's bytes (see the module docstring). Counts go to ``log``."""
    path = str(src)
    data = src.read_bytes()
    head = read_header(data, path)
    vertex = next((e for e in head.elements if e.name == "vertex"), None)
    if vertex is None or not _xyz(vertex, ("x", "y", "z")):
        raise XformtreeError("the PLY file has no vertex element with x, y, z", file=path)
    face = next((e for e in head.elements if e.name == "face"), None)
    log.counts = {
        "vertices": vertex.count,
        "faces": face.count if face else 0,
        "meshes": 1,
    }
    if head.encoding == "ascii":
        base = data[: head.size].count(b"\n")
        return data[: head.size] + _edit_ascii(head, data[head.size :], edit, log, path, base)
    order = "<" if head.encoding == "binary_little_endian" else ">"
    out = [data[: head.size]]
    buf = data[head.size :]
    pos = 0
    for el in head.elements:
        arr, rows, end = _binary_element(el, buf, pos, order, path)
        if arr is not None:
            out.append(_edit_struct(el, arr, edit, log).tobytes())
        elif el.name == "face" and edit.mirror:
            corners = next((p.name for p in el.props if p.name in _CORNERS and p.count), None)
            if corners is None or rows is None:
                out.append(buf[pos:end])
            else:
                out.append(_reverse_varying(el, buf, pos, end, rows, corners))
        elif el.name == "vertex":
            raise XformtreeError(
                "the PLY vertex element has lists of varying length: not supported", file=path
            )
        else:
            out.append(buf[pos:end])
        pos = end
    out.append(buf[pos:])
    return b"".join(out)


def _edit_ascii(
    head: PlyHeader, body: bytes, edit: Edit, log: LossLog, path: str, base: int
) -> bytes:
    """ASCII PLY: one row per line (blank lines kept as they are); ``base``: the header's
    line count, for line numbers in errors."""
    text = Text(body)
    live = np.flatnonzero(text.head[:, 0] != 0)
    blank = [i for i in text.indented().tolist() if not text.lines[i].strip()]
    if blank:
        live = np.setdiff1d(live, blank)
    at = 0
    for el in head.elements:
        idx = live[at : at + el.count]
        if len(idx) < el.count:
            raise XformtreeError(f"the PLY file ends inside its {el.name} element", file=path)
        at += el.count
        if el.name == "vertex":
            _ascii_vertex(el, text, idx, edit, log, path, base)
        elif el.name == "face" and edit.mirror:
            _ascii_faces(el, text, idx)
    return text.join()


def _ascii_vertex(
    el: PlyElement,
    text: Text,
    idx: NDArray[np.int64],
    edit: Edit,
    log: LossLog,
    path: str,
    base: int,
) -> None:
    if el.has_lists:
        raise XformtreeError("the PLY vertex element has lists: not supported", file=path)
    names = [p.name for p in el.props]
    _check_positions(el, log)
    groups = [(("x", "y", "z"), edit.points)]
    if all(n in names for n in ("nx", "ny", "nz")):
        groups.append((("nx", "ny", "nz"), edit.normals))
    for group, fn in groups:
        cols = [names.index(n) for n in group]
        block = Block(text, idx, cols, path)
        block.idx = idx + base  # line numbers in the whole file
        new = fn(block.numbers(cols))
        block.idx = idx
        if not np.isfinite(new).all():
            raise XformtreeError("the transformed positions are not finite", file=path)
        for j, c in enumerate(cols):
            kind = el.props[c].dtype
            fmt = "%.9g" if kind == "f4" else "%r" if kind == "f8" else "%d"
            column = np.rint(new[:, j : j + 1]) if fmt == "%d" else new[:, j : j + 1]
            block.put([c], words(column, fmt))
        block.store()


def _ascii_faces(el: PlyElement, text: Text, idx: NDArray[np.int64]) -> None:
    corners = next((p for p in el.props if p.name in _CORNERS and p.count), None)
    if corners is None:
        return
    if el.props[0] is corners and len([p for p in el.props if p.count]) == 1:
        reverse_faces(text, idx, 1, counted=True)  # the usual layout: one list, first
        return
    for i in idx.tolist():
        text.lines[i] = _walk_reverse(el, text.lines[i], corners.name)


def _walk_reverse(el: PlyElement, line: bytes, corners: str) -> bytes:
    """One ascii face row with its corner lists reversed, walked property by property."""
    t = line.split()
    parts: list[list[bytes]] = []
    pos, k = 0, None
    for p in el.props:
        if p.count is None:
            parts.append(t[pos : pos + 1])
            pos += 1
            continue
        n = int(t[pos])
        parts.append([t[pos], *t[pos + 1 : pos + 1 + n]])
        if p.name == corners:
            k = n
        pos += 1 + n
    out: list[bytes] = []
    for p, part in zip(el.props, parts, strict=True):
        if p.count is not None and k and (len(part) - 1) % k == 0 and len(part) > 1:
            vals = np.array(part[1:], dtype=object).reshape(1, -1)
            part = [part[0], *_reverse_lists(vals, k)[0].tolist()]
        out += part
    return _indent(line) + b" ".join(out + t[pos:])


def _indent(line: bytes) -> bytes:
    return line[: len(line) - len(line.lstrip())]
