"""A glTF 2.0 document read and written whole: the JSON as it is, every buffer as bytes.

Nothing is interpreted that an edit does not touch: unknown extensions, ``extras``, the
order of keys and arrays, accessors, buffers and images stay as they were. ``.glb`` keeps
its chunk layout (JSON chunk, BIN chunk, and any further chunks byte for byte); ``.gltf``
keeps data URIs as data URIs and external files as external files. Edits append new
accessors to buffer 0 (the GLB BIN chunk) and leave the old bytes in place, so no other
accessor or bufferView moves.

Accessors are read as (count, components) numpy arrays; ``normalized`` integers become
floats by the glTF rules (c / 255, max(c / 127, -1), …), sparse accessors are densified.
"""

from __future__ import annotations

import base64
import json
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import quote, unquote

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from ..io import atomic
from ..io.gltf.document import COMPONENT_TYPES

__all__ = [
    "COMPONENTS",
    "FLOAT",
    "GltfDocument",
    "mesh_counts",
    "read_gltf",
    "write_gltf",
]

GLB_MAGIC = 0x46546C67
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942

FLOAT = 5126
UINT16 = 5123
UINT32 = 5125
DTYPES = COMPONENT_TYPES  # componentType -> numpy dtype (little-endian)
#: Components per element of each accessor type.
COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0, 5125: 4294967295.0}

ARRAY_BUFFER = 34962
_DEFAULT_WRITE = atomic.WriteOptions()
ELEMENT_ARRAY_BUFFER = 34963


@dataclass
class GltfDocument:
    """One glTF file in memory.

    ``gltf``: the JSON document (edited in place by the operations). ``buffers``: the bytes
    of each buffer, index-aligned with ``gltf["buffers"]`` (``None`` for a buffer with no
    data). ``glb``: read from a binary ``.glb``; ``chunks``: its chunks after the BIN chunk,
    kept as they were. ``edited``: indices of buffers whose bytes changed.
    """

    path: Path
    gltf: dict[str, Any]
    buffers: list[bytes | bytearray | None]
    glb: bool
    chunks: list[tuple[int, bytes]] = field(default_factory=list)
    edited: set[int] = field(default_factory=set)

    # -- reading ---------------------------------------------------------------------

    def accessor(self, index: int) -> NDArray[Any]:
        """Accessor ``index`` as a (count, components) array: float64 for float and
        normalized accessors, the stored integer type otherwise; sparse ones densified."""
        acc = self.gltf["accessors"][index]
        ctype = acc["componentType"]
        dtype = DTYPES[ctype]
        ncomp = COMPONENTS[acc["type"]]
        count = int(acc["count"])
        if "bufferView" in acc:
            offset = acc.get("byteOffset", 0)
            out = self._view_elements(acc["bufferView"], offset, dtype, ncomp, count)
        else:
            out = np.zeros((count, ncomp), dtype)
        sparse = acc.get("sparse")
        if sparse:
            idx_info, val_info = sparse["indices"], sparse["values"]
            n = int(sparse["count"])
            idx = self._view_elements(
                idx_info["bufferView"],
                idx_info.get("byteOffset", 0),
                DTYPES[idx_info["componentType"]],
                1,
                n,
            )[:, 0]
            vals = self._view_elements(
                val_info["bufferView"], val_info.get("byteOffset", 0), dtype, ncomp, n, packed=True
            )
            out = np.array(out)
            out[idx.astype(np.int64)] = vals
        if ctype == FLOAT:
            return out.astype(np.float64)
        if acc.get("normalized"):
            scaled = out.astype(np.float64) / _NORMALIZE[ctype]
            return np.maximum(scaled, -1.0) if dtype.kind == "i" else scaled
        return np.array(out)

    def _view_elements(
        self,
        view_index: int,
        offset: int,
        dtype: np.dtype[Any],
        ncomp: int,
        count: int,
        packed: bool = False,
    ) -> NDArray[Any]:
        view = self.gltf["bufferViews"][view_index]
        data = self.buffers[view["buffer"]]
        if data is None:
            raise XformtreeError(
                f"bufferView {view_index} points at a buffer with no data", file=str(self.path)
            )
        elem = dtype.itemsize * ncomp
        stride = elem if packed else view.get("byteStride", elem)
        start = view.get("byteOffset", 0) + offset
        end = start + (count - 1) * stride + elem if count else start
        if end > view.get("byteOffset", 0) + view["byteLength"] or end > len(data):
            raise XformtreeError(
                f"accessor data runs past the end of bufferView {view_index}", file=str(self.path)
            )
        if count == 0:
            return np.zeros((0, ncomp), dtype)
        arr: NDArray[Any] = np.ndarray(
            (count, ncomp), dtype, buffer=bytes(data[start:end]), strides=(stride, dtype.itemsize)
        )
        return arr

    # -- writing new data ------------------------------------------------------------

    def add_accessor(
        self,
        values: NDArray[Any],
        acc_type: str,
        component_type: int = FLOAT,
        *,
        target: int | None = None,
        bounds: bool = False,
        like: dict[str, Any] | None = None,
    ) -> int:
        """Append ``values`` (count, components) as a new tightly packed accessor in buffer
        0 (created if the file has none) and return its index. ``bounds`` writes min/max
        (required for POSITION); ``like`` copies ``name``/``extras`` of the accessor it
        replaces."""
        dtype = DTYPES[component_type]
        arr = np.ascontiguousarray(values, dtype=dtype)
        buf_index = self._data_buffer()
        data = self.buffers[buf_index]
        assert isinstance(data, bytearray)
        data.extend(b"\0" * (-len(data) % 4))
        offset = len(data)
        data.extend(arr.tobytes())
        self.edited.add(buf_index)
        self.gltf["buffers"][buf_index]["byteLength"] = len(data)
        view: dict[str, Any] = {"buffer": buf_index, "byteOffset": offset, "byteLength": arr.nbytes}
        if target is not None:
            view["target"] = target
        views = self.gltf.setdefault("bufferViews", [])
        views.append(view)
        acc: dict[str, Any] = {
            "bufferView": len(views) - 1,
            "componentType": component_type,
            "count": int(arr.shape[0]),
            "type": acc_type,
        }
        if bounds and arr.shape[0]:
            as_num = float if component_type == FLOAT else int
            acc["max"] = [as_num(v) for v in arr.max(axis=0)]
            acc["min"] = [as_num(v) for v in arr.min(axis=0)]
        for key in ("name", "extras"):
            if like and key in like:
                acc[key] = like[key]
        accessors = self.gltf.setdefault("accessors", [])
        accessors.append(acc)
        return len(accessors) - 1

    def _data_buffer(self) -> int:
        """The buffer new data goes to: buffer 0, made editable (a .glb without buffers
        gets a BIN chunk)."""
        buffers = self.gltf.setdefault("buffers", [])
        if not buffers:
            buffers.append({"byteLength": 0})
            self.buffers.append(bytearray())
        data = self.buffers[0]
        if not isinstance(data, bytearray):
            self.buffers[0] = bytearray(data or b"")
        return 0

    # -- references ------------------------------------------------------------------

    def uri_path(self, uri: str) -> Path:
        """The file a relative or absolute (non-data) URI names."""
        if uri.startswith("file://"):
            uri = uri[len("file://") :]
        return self.path.parent / unquote(uri)


def _is_data_uri(uri: str) -> bool:
    return uri.startswith("data:")


def _decode_data_uri(uri: str, file: str) -> bytes:
    head, _, payload = uri.partition(",")
    if ";base64" not in head:
        raise XformtreeError("a data URI that is not base64", file=file)
    try:
        return base64.b64decode(payload, validate=False)
    except ValueError as e:
        raise XformtreeError(f"bad base64 data URI: {e}", file=file) from None


def read_gltf(path: str | os.PathLike[str]) -> GltfDocument:
    """Read a ``.gltf`` (JSON) or ``.glb`` (binary) file and every buffer it uses."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise XformtreeError(f"cannot read: {e.strerror or e}", file=str(path)) from None
    chunks: list[tuple[int, bytes]] = []
    bin_chunk: bytes | None = None
    glb = raw[:4] == b"glTF"
    if glb:
        if len(raw) < 20:
            raise XformtreeError("cannot read this glb file (truncated header)", file=str(path))
        magic, version, length = struct.unpack_from("<III", raw, 0)
        if magic != GLB_MAGIC or version != 2:
            raise XformtreeError(
                f"cannot read this glb file (version {version}: only glTF 2.0 is read)",
                file=str(path),
            )
        pos, json_bytes = 12, None
        while pos + 8 <= min(length, len(raw)):
            size, ctype = struct.unpack_from("<II", raw, pos)
            body = raw[pos + 8 : pos + 8 + size]
            if len(body) < size:
                raise XformtreeError("cannot read this glb file (truncated chunk)", file=str(path))
            if json_bytes is None and ctype == CHUNK_JSON:
                json_bytes = body
            elif bin_chunk is None and ctype == CHUNK_BIN and not chunks:
                bin_chunk = body
            else:
                chunks.append((ctype, body))
            pos += 8 + size
        if json_bytes is None:
            raise XformtreeError("cannot read this glb file (no JSON chunk)", file=str(path))
        text = json_bytes
    else:
        text = raw
    kind = "glb" if glb else "gltf"
    try:
        gltf = json.loads(text.decode("utf-8-sig"))
    except UnicodeDecodeError as e:
        raise XformtreeError(
            f"cannot read this {kind} file (JSON not UTF-8: {e})", file=str(path)
        ) from None
    except json.JSONDecodeError as e:
        raise XformtreeError(
            f"cannot read this {kind} file (not JSON: {e.msg})",
            file=str(path),
            line=e.lineno,
            col=e.colno,
        ) from None
    version = str(gltf.get("asset", {}).get("version", "")) if isinstance(gltf, dict) else ""
    if not version.startswith("2"):
        raise XformtreeError(
            f"cannot read this {kind} file (not glTF 2.0: asset.version)", file=str(path)
        )
    doc = GltfDocument(path, gltf, [], glb, chunks)
    for i, buf in enumerate(gltf.get("buffers", [])):
        uri = buf.get("uri")
        if uri is None:
            doc.buffers.append(bin_chunk if (glb and i == 0) else None)
        elif _is_data_uri(uri):
            doc.buffers.append(_decode_data_uri(uri, f"{path}: /buffers/{i}"))
        else:
            try:
                doc.buffers.append(doc.uri_path(uri).read_bytes())
            except OSError as e:
                raise XformtreeError(
                    f"buffer {i} ({uri}) cannot be read: {e.strerror or e}", file=str(path)
                ) from None
    return doc


def _safe_relative(uri: str) -> bool:
    """A URI that names a file at or below the document's folder."""
    if "://" in uri or uri.startswith(("/", "\\")) or _is_data_uri(uri):
        return False
    parts = Path(unquote(uri)).parts
    return ".." not in parts and not Path(unquote(uri)).is_absolute()


def _relative_uri(target: Path, folder: Path) -> str:
    return quote(os.path.relpath(target.resolve(), folder.resolve()).replace(os.sep, "/"))


def write_gltf(
    doc: GltfDocument, dst: str | os.PathLike[str], opts: atomic.WriteOptions = _DEFAULT_WRITE
) -> list[Path]:
    """Write ``doc`` to ``dst`` (same container as it was read: .glb or .gltf) with its
    external buffers and images. A buffer that is written (edited, or copied to another
    folder) is named by its content, ``<dst stem>.<hash>.bin``, so an old document never
    pairs with a new buffer, and the ones a previous version left are removed; images that
    a relative URI names are copied beside ``dst`` under the same relative name; files
    already where the output looks for them (the source folder), and files outside the
    source folder, are referenced where they are. Side files are
    committed first and the document last (:func:`xformtree.io.atomic.write_files`).
    Returns the main file, then the side files."""
    dst = Path(dst)
    gltf = doc.gltf
    side: dict[str, bytes] = {}

    def place(uri: str, data: bytes | None, holder: dict[str, Any], buffer: bool) -> None:
        """Put an external file's new ``data`` (or, None, the source file unchanged)
        where the output's URI resolves from ``dst``."""
        src = doc.uri_path(uri)
        relative = _safe_relative(uri)
        if data is None and (
            not relative or (dst.parent / unquote(uri)).resolve() == src.resolve()
        ):
            if not relative and not uri.startswith(("http://", "https://")):
                holder["uri"] = _relative_uri(src, dst.parent)
            return  # referenced where it is
        if data is None:
            try:
                data = src.read_bytes()
            except OSError as e:
                raise XformtreeError(
                    f"{uri} cannot be read: {e.strerror or e}", file=str(doc.path)
                ) from None
        if buffer:  # named by its content: an old .gltf never meets a new buffer
            name = atomic.content_name(dst.stem, data, ".bin")
            holder["uri"] = quote(name)
        else:
            name = unquote(uri)
        side[name] = bytes(data)

    bin_payload: bytes | None = None
    for i, buf in enumerate(gltf.get("buffers", [])):
        uri = buf.get("uri")
        data = doc.buffers[i] if i < len(doc.buffers) else None
        edited = i in doc.edited
        if uri is None:
            if doc.glb and i == 0:
                bin_payload = bytes(data or b"")
            elif edited:  # new data for a .gltf: embed it
                buf["uri"] = "data:application/octet-stream;base64," + base64.b64encode(
                    bytes(data or b"")
                ).decode("ascii")
        elif _is_data_uri(uri):
            if edited:
                buf["uri"] = "data:application/octet-stream;base64," + base64.b64encode(
                    bytes(data or b"")
                ).decode("ascii")
        else:
            place(uri, bytes(data) if edited and data is not None else None, buf, True)
    for img in gltf.get("images", []):
        uri = img.get("uri")
        if uri and not _is_data_uri(uri):
            place(uri, None, img, False)

    if doc.glb:
        body = json.dumps(gltf, ensure_ascii=False, separators=(",", ":")).encode("utf-8")
        main = _glb_bytes(body, bin_payload, doc.chunks, edited=0 in doc.edited)
    else:
        main = (json.dumps(gltf, ensure_ascii=False, indent=2) + "\n").encode("utf-8")
    side.pop(dst.name, None)
    for name in side:
        (dst.parent / name).parent.mkdir(parents=True, exist_ok=True)
    stale = atomic.content_pattern(dst.stem, ".bin") if not doc.glb else None
    atomic.write_files(dst, {**side, dst.name: main}, opts, stale=stale)
    return [dst, *(dst.parent / name for name in side)]


def _glb_bytes(
    json_body: bytes, bin_payload: bytes | None, chunks: list[tuple[int, bytes]], edited: bool
) -> bytes:
    json_body += b" " * (-len(json_body) % 4)
    parts = [struct.pack("<II", len(json_body), CHUNK_JSON), json_body]
    if bin_payload is not None:
        if edited:
            bin_payload += b"\0" * (-len(bin_payload) % 4)
        parts += [struct.pack("<II", len(bin_payload), CHUNK_BIN), bin_payload]
    for ctype, body in chunks:
        parts += [struct.pack("<II", len(body), ctype), body]
    total = 12 + sum(len(p) for p in parts)
    return struct.pack("<III", GLB_MAGIC, 2, total) + b"".join(parts)


def mesh_counts(doc: GltfDocument) -> dict[str, int]:
    """Vertices, triangles (or points, lines) and mesh primitives of the meshes the
    scenes' nodes place, counted once per placement."""
    gltf = doc.gltf
    nodes = gltf.get("nodes", [])
    accessors = gltf.get("accessors", [])
    counts = {"vertices": 0, "faces": 0, "meshes": 0}
    stack = [r for scene in gltf.get("scenes", []) for r in scene.get("nodes", [])]
    if not gltf.get("scenes"):
        children = {c for n in nodes for c in n.get("children", [])}
        stack = [i for i in range(len(nodes)) if i not in children]
    seen: set[int] = set()
    while stack:
        i = stack.pop()
        if i in seen or not 0 <= i < len(nodes):
            continue
        seen.add(i)
        stack.extend(nodes[i].get("children", []))
        if "mesh" not in nodes[i]:
            continue
        for prim in gltf["meshes"][nodes[i]["mesh"]].get("primitives", []):
            n = (
                accessors[prim["attributes"]["POSITION"]]["count"]
                if "POSITION" in prim.get("attributes", {})
                else 0
            )
            k = accessors[prim["indices"]]["count"] if "indices" in prim else n
            mode = prim.get("mode", 4)
            per = {4: k // 3, 5: max(k - 2, 0), 6: max(k - 2, 0), 1: k // 2, 0: k}
            counts["vertices"] += n
            counts["faces"] += per.get(mode, max(k - 1, 0))
            counts["meshes"] += 1
    return counts
