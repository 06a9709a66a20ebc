"""glTF 2.0 files as a JSON document plus binary buffers, and accessors as numpy arrays.

- ``.gltf``: UTF-8 JSON; buffers are external files (relative URIs, percent-decoded) or
  ``data:`` URIs (base64). ``.glb``: the 12-byte header (magic ``glTF``, version 2, total
  length), a JSON chunk, then an optional BIN chunk that buffer 0 without a URI refers to.
- The JSON is kept as parsed (``GltfDocument.json``): reading frames walks it directly,
  with numpy for the accessors. :meth:`GltfDocument.gltf2` gives the same document as a
  pygltflib ``GLTF2`` (extensions and extras included) for code that edits or writes it.
- Accessors (:meth:`GltfDocument.accessor`): little-endian, any ``byteStride``, matrix
  column padding, ``normalized`` integer types mapped to [0, 1] / [-1, 1] as the glTF
  spec says (signed: max(c / (2^(b-1) - 1), -1)), sparse substitution, an accessor
  without a bufferView read as zeros; integer types without ``normalized`` are read as
  their numbers (KHR_mesh_quantization). Results are float64 (N, components).

Errors are :class:`~xformtree.errors.XformtreeError`: JSON syntax at FILE:LINE:COL (for a
.glb, the line and column inside its JSON chunk), everything else at FILE plus a JSON path
such as ``accessors[3].bufferView`` (in ``prim``, so the CLI prints ``FILE: PATH: …``).
"""

from __future__ import annotations

import base64
import json
import os
import struct
import urllib.parse
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError

__all__ = ["GltfDocument", "read_document", "COMPONENTS", "COMPONENT_TYPES"]

Array = NDArray[np.float64]

GLB_MAGIC = 0x46546C67  # b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942

#: componentType -> numpy dtype (little-endian)
COMPONENT_TYPES: dict[int, np.dtype[Any]] = {
    5120: np.dtype("<i1"),
    5121: np.dtype("<u1"),
    5122: np.dtype("<i2"),
    5123: np.dtype("<u2"),
    5125: np.dtype("<u4"),
    5126: np.dtype("<f4"),
}
#: accessor type -> (rows, columns) of one element
COMPONENTS: dict[str, tuple[int, int]] = {
    "SCALAR": (1, 1),
    "VEC2": (2, 1),
    "VEC3": (3, 1),
    "VEC4": (4, 1),
    "MAT2": (2, 2),
    "MAT3": (3, 3),
    "MAT4": (4, 4),
}


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


class GltfDocument:
    """One glTF file: ``json`` (the parsed document), ``file`` (its path) and the buffers,
    loaded on first use (:meth:`buffer`)."""

    def __init__(
        self, file: str, doc: dict[str, Any], glb_bin: bytes | None, has_bools: bool = True
    ) -> None:
        self.file = file
        self.json = doc
        self.glb_bin = glb_bin
        #: False when the JSON text has no ``true``/``false``: no value can be a boolean
        self.has_bools = has_bools
        self._buffers: dict[int, bytes] = {}
        self._items: dict[str, list[Any]] = {}

    # ---- located errors ---------------------------------------------------------------------

    def error(self, where: str, message: str) -> XformtreeError:
        """An XformtreeError at ``FILE: where`` (a JSON path such as ``nodes[3].matrix``)."""
        return XformtreeError(message, file=self.file, prim=where or None)

    def items(self, key: str) -> list[Any]:
        """The top-level array ``key`` (``nodes``, ``accessors``…), [] when absent."""
        got = self._items.get(key)
        if got is None:
            got = self.json.get(key, [])
            if not isinstance(got, list):
                raise self.error(key, f"expected an array, got {type(got).__name__}")
            self._items[key] = got
        return got

    def item(self, key: str, index: Any, where: str) -> dict[str, Any]:
        """``json[key][index]`` as an object; ``where`` names the reference."""
        arr = self.items(key)
        if isinstance(index, bool) or not isinstance(index, int):
            raise self.error(where, f"expected an index into {key}, got {index!r}")
        if not 0 <= index < len(arr):
            raise self.error(where, f"no {key}[{index}] (the file has {len(arr)})")
        got = arr[index]
        if not isinstance(got, dict):
            raise self.error(f"{key}[{index}]", f"expected an object, got {type(got).__name__}")
        return got

    # ---- buffers ----------------------------------------------------------------------------

    def buffer(self, index: int, where: str) -> bytes:
        """The bytes of ``buffers[index]`` (GLB BIN chunk, data URI or external file)."""
        buf = self.item("buffers", index, where)
        got = self._buffers.get(index)
        if got is not None:
            return got
        here = f"buffers[{index}]"
        length = buf.get("byteLength")
        if isinstance(length, bool) or not isinstance(length, int) or length < 0:
            raise self.error(f"{here}.byteLength", f"expected an integer >= 0, got {length!r}")
        uri = buf.get("uri")
        if uri is None:
            if index != 0 or self.glb_bin is None:
                raise self.error(here, "no uri, and the file has no GLB BIN chunk for it")
            data = self.glb_bin
        elif not isinstance(uri, str):
            raise self.error(f"{here}.uri", f"expected a string, got {uri!r}")
        elif uri.startswith("data:"):
            head, sep, body = uri.partition(",")
            if not sep or not head.endswith(";base64"):
                raise self.error(f"{here}.uri", "expected a base64 data URI")
            try:
                data = base64.b64decode(body, validate=True)
            except ValueError as e:
                raise self.error(f"{here}.uri", f"bad base64 data: {e}") from None
        else:
            path = os.path.join(os.path.dirname(self.file), urllib.parse.unquote(uri))
            try:
                with open(path, "rb") as fh:
                    data = fh.read()
            except OSError as e:
                raise self.error(
                    f"{here}.uri", f"cannot read external buffer {uri!r}: {e.strerror or e}"
                ) from None
        if len(data) < length:
            raise self.error(
                here, f"byteLength is {length} but the buffer holds only {len(data)} bytes"
            )
        self._buffers[index] = data
        return data

    def buffer_exists(self, index: int) -> bool:
        """Whether ``buffers[index]`` can be read (without raising)."""
        try:
            self.buffer(index, f"buffers[{index}]")
        except XformtreeError:
            return False
        return True

    # ---- accessors --------------------------------------------------------------------------

    def accessor(self, index: Any, where: str) -> Array:
        """``accessors[index]`` as float64 (count, components) (see the module docstring);
        ``where`` names the reference (``animations[0].samplers[1].input``)."""
        acc = self.item("accessors", index, where)
        here = f"accessors[{index}]"
        ctype = acc.get("componentType")
        dtype = COMPONENT_TYPES.get(ctype) if type(ctype) is int else None
        if dtype is None:
            raise self.error(f"{here}.componentType", f"unknown componentType {ctype!r}")
        kind = acc.get("type")
        shape = COMPONENTS.get(kind) if isinstance(kind, str) else None
        if shape is None:
            raise self.error(f"{here}.type", f"unknown accessor type {acc.get('type')!r}")
        count = acc.get("count")
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise self.error(f"{here}.count", f"expected an integer >= 0, got {count!r}")
        n_comp = shape[0] * shape[1]
        if "bufferView" in acc:
            raw = self._strided(acc, here, dtype, shape, count)
        else:
            raw = np.zeros((count, n_comp), dtype=dtype)
        out = self._normalized(raw, acc, here)
        sparse = acc.get("sparse")
        if sparse is not None:
            out = self._sparse(out, sparse, f"{here}.sparse", dtype, acc)
        return out

    def _view(self, view_index: Any, where: str) -> tuple[bytes, int, int, int | None]:
        """(buffer bytes, view start, view length, byteStride or None) of a bufferView."""
        view = self.item("bufferViews", view_index, where)
        here = f"bufferViews[{view_index}]"
        start = view.get("byteOffset", 0)
        length = view.get("byteLength")
        for key, v in (("byteOffset", start), ("byteLength", length)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise self.error(f"{here}.{key}", f"expected an integer >= 0, got {v!r}")
        stride = view.get("byteStride")
        if stride is not None and (
            isinstance(stride, bool) or not isinstance(stride, int) or not 4 <= stride <= 252
        ):
            raise self.error(f"{here}.byteStride", f"expected 4..252, got {stride!r}")
        data = self.buffer(view.get("buffer"), f"{here}.buffer")  # type: ignore[arg-type]
        if start + length > len(data):
            raise self.error(
                here,
                f"bytes {start}..{start + length} are out of range of buffer "
                f"{view.get('buffer')} ({len(data)} bytes)",
            )
        return data, start, length, stride

    def _strided(
        self, acc: dict[str, Any], here: str, dtype: np.dtype[Any], shape: tuple[int, int], n: int
    ) -> NDArray[Any]:
        data, start, length, stride = self._view(acc["bufferView"], f"{here}.bufferView")
        offset = acc.get("byteOffset", 0)
        if isinstance(offset, bool) or not isinstance(offset, int) or offset < 0:
            raise self.error(f"{here}.byteOffset", f"expected an integer >= 0, got {offset!r}")
        size = dtype.itemsize
        rows, cols = shape
        # Matrix columns start on 4-byte boundaries (MAT2/MAT3 of 1- or 2-byte components).
        col_bytes = rows * size if cols == 1 else -(-rows * size // 4) * 4
        elem = col_bytes * cols
        step = stride or elem
        end = offset + (step * (n - 1) + elem if n else 0)
        if end > length:
            raise self.error(
                here,
                f"{n} elements of {elem} bytes (stride {step}) from byte {offset} need "
                f"{end} bytes, but bufferView {acc['bufferView']} has {length}",
            )
        if n == 0:
            return np.zeros((0, rows * cols), dtype=dtype)
        base = np.frombuffer(data, dtype=np.uint8, count=end - offset, offset=start + offset)
        if cols == 1 or col_bytes == rows * size:
            return np.ndarray(
                (n, rows * cols), dtype=dtype, buffer=base, offset=0, strides=(step, size)
            )
        parts = [
            np.ndarray(
                (n, rows), dtype=dtype, buffer=base, offset=c * col_bytes, strides=(step, size)
            )
            for c in range(cols)
        ]
        return np.concatenate(parts, axis=1)

    def _normalized(self, raw: NDArray[Any], acc: dict[str, Any], here: str) -> Array:
        if not acc.get("normalized", False) or raw.dtype.kind == "f":
            return raw.astype(np.float64)
        if raw.dtype.itemsize == 4:
            raise self.error(f"{here}.normalized", "32-bit integers cannot be normalized")
        info = np.iinfo(raw.dtype)
        out = raw.astype(np.float64) / float(info.max)
        return np.maximum(out, -1.0) if info.min < 0 else out

    def _sparse(
        self,
        out: Array,
        sparse: Any,
        here: str,
        dtype: np.dtype[Any],
        acc: dict[str, Any],
    ) -> Array:
        if not isinstance(sparse, dict):
            raise self.error(here, "expected an object")
        count = sparse.get("count")
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise self.error(f"{here}.count", f"expected an integer >= 1, got {count!r}")
        ind, val = sparse.get("indices"), sparse.get("values")
        if not isinstance(ind, dict) or not isinstance(val, dict):
            raise self.error(here, "expected `indices` and `values` objects")
        ictype = ind.get("componentType")
        itype = COMPONENT_TYPES.get(ictype) if type(ictype) is int else None
        if itype is None or itype.kind != "u":
            raise self.error(f"{here}.indices.componentType", "expected 5121, 5123 or 5125")
        fake = {"bufferView": ind.get("bufferView"), "byteOffset": ind.get("byteOffset", 0)}
        idx = self._strided(fake, f"{here}.indices", itype, (1, 1), count)[:, 0].astype(np.int64)
        rows, cols = COMPONENTS[acc["type"]]
        fake = {"bufferView": val.get("bufferView"), "byteOffset": val.get("byteOffset", 0)}
        values = self._strided(fake, f"{here}.values", dtype, (rows, cols), count)
        if len(idx) and (idx.max() >= len(out) or (np.diff(idx) <= 0).any()):
            raise self.error(
                f"{here}.indices", f"expected strictly increasing indices below {len(out)}"
            )
        out = out.copy()
        out[idx] = self._normalized(values, acc, here)
        return out

    # ---- the pygltflib view -----------------------------------------------------------------

    def gltf2(self) -> Any:
        """The document as a pygltflib ``GLTF2`` (the whole document: extensions, extras,
        materials…), with the GLB BIN chunk attached as its binary blob."""
        import pygltflib

        gltf = pygltflib.GLTF2().from_dict(self.json)
        if self.glb_bin is not None:
            gltf.set_binary_blob(self.glb_bin)
        return gltf


# --------------------------------------------------------------------------------------------
# reading files


def _parse_json(text: bytes, file: str, what: str) -> dict[str, Any]:
    try:
        doc = json.loads(text.decode("utf-8"), parse_constant=_reject_constant)
    except UnicodeDecodeError as e:
        raise XformtreeError(
            f"{what}is not UTF-8 ({e.reason} at byte {e.start})", file=file
        ) from None
    except json.JSONDecodeError as e:
        raise XformtreeError(f"{what}{e.msg}", file=file, line=e.lineno, col=e.colno) from None
    except ValueError as e:
        raise XformtreeError(f"{what}{e}", file=file) from None
    if not isinstance(doc, dict):
        raise XformtreeError(f"{what}expected a JSON object, got {type(doc).__name__}", file=file)
    return doc


def _parse_glb(data: bytes, file: str) -> tuple[dict[str, Any], bytes | None]:
    if len(data) < 12:
        raise XformtreeError(f"truncated GLB: {len(data)} bytes, the header needs 12", file=file)
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != GLB_MAGIC:
        raise XformtreeError(f"not a GLB file (magic {data[:4]!r}, expected b'glTF')", file=file)
    if version != 2:
        raise XformtreeError(f"GLB version {version}: only glTF 2.0 is read", file=file)
    if length != len(data):
        raise XformtreeError(
            f"the GLB header says {length} bytes but the file has {len(data)}"
            + (" (truncated)" if length > len(data) else ""),
            file=file,
        )
    chunks: list[tuple[int, bytes]] = []
    pos = 12
    while pos < length:
        if pos + 8 > length:
            raise XformtreeError(f"truncated GLB: chunk header at byte {pos}", file=file)
        size, kind = struct.unpack_from("<II", data, pos)
        if pos + 8 + size > length:
            raise XformtreeError(
                f"truncated GLB: the chunk at byte {pos} says {size} bytes, "
                f"{length - pos - 8} remain",
                file=file,
            )
        chunks.append((kind, data[pos + 8 : pos + 8 + size]))
        pos += 8 + size
    if not chunks or chunks[0][0] != CHUNK_JSON:
        raise XformtreeError("GLB: the first chunk is not the JSON chunk", file=file)
    text = chunks[0][1]
    if text.endswith(b"\x00"):  # padding is spaces; tolerate writers that pad with zeros
        text = text.rstrip(b" \x00")
    doc = _parse_json(text, file, "GLB JSON chunk: ")
    binary = chunks[1][1] if len(chunks) > 1 and chunks[1][0] == CHUNK_BIN else None
    return doc, binary


def read_document(path: str | os.PathLike[str]) -> GltfDocument:
    """Read a ``.gltf`` or ``.glb`` file (a GLB is recognized by its magic, whatever its
    extension). Buffers are read when first used. Raises XformtreeError (see the module
    docstring); a missing file is an OSError."""
    file = os.fspath(path)
    with open(file, "rb") as fh:
        data = fh.read()
    if data[:4] == b"glTF" or file.lower().endswith(".glb"):
        doc, binary = _parse_glb(data, file)
        start, end = 20, 20 + struct.unpack_from("<I", data, 12)[0]
    else:
        doc, binary = _parse_json(data, file, ""), None
        start, end = 0, len(data)
    has_bools = data.find(b"true", start, end) >= 0 or data.find(b"false", start, end) >= 0
    asset = doc.get("asset")
    version = asset.get("version") if isinstance(asset, dict) else None
    if isinstance(version, str) and not version.startswith("2"):
        raise XformtreeError(f"glTF version {version}: only 2.x is read", file=file, prim="asset")
    return GltfDocument(file, doc, binary, has_bools)
