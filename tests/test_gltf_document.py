"""glTF accessors read with numpy: component types, normalized integers (the glTF spec's
formulas, written out here), byteStride, matrix column padding, sparse substitution and
missing bufferViews; buffer errors. Expected values are computed by hand in each test."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np
import pytest

from xformtree.errors import XformtreeError
from xformtree.io.gltf.document import read_document


def write(tmp: Path, blob: bytes, accessors: list, views: list) -> Path:
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [
            {
                "byteLength": len(blob),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode(),
            }
        ],
        "bufferViews": views,
        "accessors": accessors,
    }
    path = tmp / "a.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_normalized_integers_follow_the_spec(tmp_path: Path) -> None:
    i8 = struct.pack("<4b", -128, -127, 0, 127)
    u8 = struct.pack("<4B", 0, 1, 128, 255)
    i16 = struct.pack("<4h", -32768, -32767, 16384, 32767)
    u16 = struct.pack("<4H", 0, 1, 32768, 65535)
    blob = i8 + u8 + i16 + u16
    views = [
        {"buffer": 0, "byteOffset": o, "byteLength": n}
        for o, n in ((0, 4), (4, 4), (8, 8), (16, 8))
    ]
    accs = [
        {"bufferView": k, "componentType": c, "count": 1, "type": "VEC4", "normalized": True}
        for k, c in enumerate((5120, 5121, 5122, 5123))
    ]
    doc = read_document(write(tmp_path, blob, accs, views))
    np.testing.assert_allclose(doc.accessor(0, "t")[0], [-1, -1, 0, 1])  # max(c/127, -1)
    np.testing.assert_allclose(doc.accessor(1, "t")[0], [0, 1 / 255, 128 / 255, 1])
    np.testing.assert_allclose(doc.accessor(2, "t")[0], [-1, -1, 16384 / 32767, 1])
    np.testing.assert_allclose(doc.accessor(3, "t")[0], [0, 1 / 65535, 32768 / 65535, 1])


def test_stride_padding_sparse_and_zeros(tmp_path: Path) -> None:
    # two VEC3 floats interleaved with a pad float each (stride 16)
    inter = struct.pack("<8f", 1, 2, 3, 99, 4, 5, 6, 99)
    # one MAT2 of uint8: each column padded to 4 bytes -> [[1, 3], [2, 4]] column-major
    mat2 = bytes([1, 2, 0, 0, 3, 4, 0, 0])
    idx = struct.pack("<H", 1)
    val = struct.pack("<3f", 7, 8, 9)
    blob = inter + mat2 + idx + b"\0\0" + val
    views = [
        {"buffer": 0, "byteOffset": 0, "byteLength": 32, "byteStride": 16},
        {"buffer": 0, "byteOffset": 32, "byteLength": 8},
        {"buffer": 0, "byteOffset": 40, "byteLength": 2},
        {"buffer": 0, "byteOffset": 44, "byteLength": 12},
    ]
    accs = [
        {"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3"},
        {"bufferView": 1, "componentType": 5121, "count": 1, "type": "MAT2"},
        {
            "bufferView": 0,
            "componentType": 5126,
            "count": 2,
            "type": "VEC3",
            "sparse": {
                "count": 1,
                "indices": {"bufferView": 2, "componentType": 5123},
                "values": {"bufferView": 3},
            },
        },
        {"componentType": 5126, "count": 3, "type": "SCALAR"},
    ]
    doc = read_document(write(tmp_path, blob, accs, views))
    np.testing.assert_array_equal(doc.accessor(0, "t"), [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(doc.accessor(1, "t"), [[1, 2, 3, 4]])
    np.testing.assert_array_equal(doc.accessor(2, "t"), [[1, 2, 3], [7, 8, 9]])
    np.testing.assert_array_equal(doc.accessor(3, "t"), [[0], [0], [0]])


def test_out_of_range_reads_are_located(tmp_path: Path) -> None:
    blob = struct.pack("<3f", 1, 2, 3)
    views = [
        {"buffer": 0, "byteOffset": 0, "byteLength": 12},
        {"buffer": 0, "byteOffset": 8, "byteLength": 8},
    ]
    accs = [
        {"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3"},
        {"bufferView": 1, "componentType": 5126, "count": 1, "type": "SCALAR"},
        {"bufferView": 0, "componentType": 5127, "count": 1, "type": "SCALAR"},
    ]
    doc = read_document(write(tmp_path, blob, accs, views))
    with pytest.raises(XformtreeError) as e:
        doc.accessor(0, "x")
    assert e.value.prim == "accessors[0]" and "need 24 bytes" in e.value.message
    with pytest.raises(XformtreeError) as e:
        doc.accessor(1, "x")
    assert e.value.prim == "bufferViews[1]" and "out of range" in e.value.message
    with pytest.raises(XformtreeError) as e:
        doc.accessor(2, "x")
    assert e.value.prim == "accessors[2].componentType"
    with pytest.raises(XformtreeError) as e:
        doc.accessor(7, "animations[0].samplers[0].input")
    assert e.value.prim == "animations[0].samplers[0].input"
