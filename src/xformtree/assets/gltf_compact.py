"""Drop the accessors a bake replaced, and their bytes, when nothing else can use them.

A bake appends new accessors; the ones they replace stay in the document until this runs.
It removes only those replaced accessors that no mesh, skin or animation still names, the
bufferViews that only they used, and those views' bytes (buffers are repacked with every
kept view at its old offset modulo 8, so alignment is unchanged). Files that use an
extension this module does not know are left as they are: such an extension may point at
an accessor or a bufferView by index.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

from .gltf_doc import GltfDocument

__all__ = ["compact"]

#: Extensions that name no accessor and no bufferView.
_SAFE = (
    "KHR_materials_",
    "KHR_texture_transform",
    "KHR_lights_punctual",
    "KHR_mesh_quantization",
    "KHR_texture_basisu",
    "KHR_xmp_json_ld",
    "KHR_animation_pointer",
    "EXT_texture_webp",
    "EXT_texture_avif",
)


def _safe(gltf: dict[str, Any]) -> bool:
    return all(str(e).startswith(_SAFE) for e in gltf.get("extensionsUsed", []))


def _accessor_refs(gltf: dict[str, Any]) -> Iterator[tuple[dict[str, Any], str]]:
    """Every (holder, key) whose value is an accessor index, in the core schema."""
    for mesh in gltf.get("meshes", []):
        for prim in mesh.get("primitives", []):
            attrs = prim.get("attributes", {})
            yield from ((attrs, k) for k in attrs)
            if "indices" in prim:
                yield prim, "indices"
            for target in prim.get("targets", []):
                yield from ((target, k) for k in target)
    for skin in gltf.get("skins", []):
        if "inverseBindMatrices" in skin:
            yield skin, "inverseBindMatrices"
    for anim in gltf.get("animations", []):
        for sampler in anim.get("samplers", []):
            yield from ((sampler, k) for k in ("input", "output") if k in sampler)


def _view_refs(gltf: dict[str, Any]) -> Iterator[dict[str, Any]]:
    """Every dict holding a ``bufferView`` index, in the core schema."""
    for acc in gltf.get("accessors", []):
        if "bufferView" in acc:
            yield acc
        sparse = acc.get("sparse")
        if sparse:
            yield from (sparse[k] for k in ("indices", "values") if k in sparse)
    yield from (img for img in gltf.get("images", []) if "bufferView" in img)


def compact(doc: GltfDocument, replaced: Iterable[int]) -> int:
    """Remove the ``replaced`` accessors no longer named, with their views and bytes.
    Returns the number of buffer bytes freed (0 when the file uses unknown extensions)."""
    gltf = doc.gltf
    if not _safe(gltf):
        return 0
    accessors = gltf.get("accessors", [])
    used = {holder[key] for holder, key in _accessor_refs(gltf)}
    dead = {i for i in replaced if i not in used}
    if not dead:
        return 0
    acc_map, kept = {}, []
    for i, acc in enumerate(accessors):
        if i not in dead:
            acc_map[i] = len(kept)
            kept.append(acc)
    for holder, key in list(_accessor_refs(gltf)):
        holder[key] = acc_map[holder[key]]
    gltf["accessors"] = kept

    views = gltf.get("bufferViews", [])
    live_views = {ref["bufferView"] for ref in _view_refs(gltf)}
    was_used = set(live_views)
    for acc in (accessors[i] for i in dead):
        sparse = acc.get("sparse", {})
        for ref in (acc, sparse.get("indices", {}), sparse.get("values", {})):
            if "bufferView" in ref:
                was_used.add(ref["bufferView"])
    # Views no live reference names but that only a dropped accessor used go; views that
    # were unreferenced in the input stay.
    drop = {v for v in was_used if v not in live_views}
    if not drop:
        return 0
    view_map, kept_views = {}, []
    for i, view in enumerate(views):
        if i not in drop:
            view_map[i] = len(kept_views)
            kept_views.append(view)
    for ref in _view_refs(gltf):
        ref["bufferView"] = view_map[ref["bufferView"]]
    gltf["bufferViews"] = kept_views
    return _repack(doc, [views[i] for i in sorted(drop)])


def _repack(doc: GltfDocument, dropped: list[dict[str, Any]]) -> int:
    """Rewrite the buffers that lost views: kept views' byte ranges (merged where they
    overlap) copied in order, each at its old offset modulo 8."""
    freed = 0
    touched = {v["buffer"] for v in dropped}
    for b in sorted(touched):
        data = doc.buffers[b]
        if data is None:
            continue
        views = [v for v in doc.gltf["bufferViews"] if v["buffer"] == b]
        spans: list[list[int]] = []
        for v in sorted(views, key=lambda v: v.get("byteOffset", 0)):
            start = v.get("byteOffset", 0)
            end = start + v["byteLength"]
            if spans and start <= spans[-1][1]:
                spans[-1][1] = max(spans[-1][1], end)
            else:
                spans.append([start, end])
        out = bytearray()
        moved: list[tuple[int, int, int]] = []
        for start, end in spans:
            out.extend(b"\0" * ((start % 8 - len(out) % 8) % 8))
            moved.append((start, end, len(out)))
            out.extend(data[start:end])
        for v in views:
            old = v.get("byteOffset", 0)
            for start, end, new in moved:
                if start <= old < end or (old == start == end):
                    v["byteOffset"] = new + (old - start)
                    break
        freed += len(data) - len(out)
        doc.buffers[b] = out
        doc.gltf["buffers"][b]["byteLength"] = len(out)
        doc.edited.add(b)
    _drop_empty_buffers(doc, touched)
    return freed


def _drop_empty_buffers(doc: GltfDocument, touched: set[int]) -> None:
    """Remove the touched buffers left with no byte (glTF requires byteLength >= 1); a
    GLB's buffer 0, its BIN chunk, stays."""
    buffers = doc.gltf["buffers"]
    empty = {
        b for b in touched if buffers[b].get("byteLength", 0) == 0 and not (doc.glb and b == 0)
    }
    if not empty:
        return
    remap, kept, kept_data = {}, [], []
    for i, (buf, data) in enumerate(zip(buffers, doc.buffers, strict=True)):
        if i not in empty:
            remap[i] = len(kept)
            kept.append(buf)
            kept_data.append(data)
    for view in doc.gltf.get("bufferViews", []):
        view["buffer"] = remap[view["buffer"]]
    doc.gltf["buffers"] = kept
    doc.buffers = kept_data
    doc.edited = {remap[i] for i in doc.edited if i in remap}
