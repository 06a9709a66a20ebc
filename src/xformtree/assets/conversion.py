"""What converting a file to another format (``batch --to``) loses, from what the file holds.

A conversion reads the file's meshes (:func:`xformtree.mesh.formats.read_mesh_file`), bakes
them and writes them with the target's writer: only what both the reader and the writer
carry survives. :func:`input_features` looks at the input itself (OBJ and MTL statements,
the PLY header, STL attribute bytes and solid names, OFF header flags, glTF JSON, the USD
stage) and names what it holds; :func:`carried` says what survives the reader (the meshes
as read) and the writer (what the target keeps of them); a loss is each feature held and
not carried, so an input without UVs never reports lost UVs.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..mesh.model import Asset, merge_meshes
from .losses import Loss, raise_if_strict
from .ply_edit import PlyElement, PlyHeader, read_header

__all__ = ["FEATURES", "carried", "conversion_losses", "conversion_warnings", "input_features"]

#: feature code -> what it is, in a loss message.
FEATURES = {
    "hierarchy": "the node hierarchy (meshes are written flat, in world space)",
    "animations": "animations",
    "skins": "skins",
    "morph-targets": "morph targets",
    "cameras": "cameras",
    "lights": "lights",
    "materials": "materials",
    "pbr-materials": "material properties beyond what .mtl holds",
    "textures": "texture images",
    "uvs": "UVs",
    "uv-sets": "UV sets beyond the first",
    "normals": "normals",
    "tangents": "tangents",
    "vertex-colors": "vertex colours",
    "face-colors": "face colours",
    "polygons": "polygons (written as triangles)",
    "objects": "separate objects (merged into one mesh)",
    "groups": "face groups",
    "smoothing-groups": "smoothing groups",
    "lines": "lines and points",
    "free-form": "free-form curves and surfaces",
    "extra-properties": "extra PLY properties",
    "stl-attributes": "STL facet attribute bytes (colour in some dialects)",
    "solid-names": "STL solid names",
    "extensions": "glTF extensions",
    "extras": "glTF extras",
    "scenes": "scenes other than the one read",
    "variants": "variant sets",
    "payloads": "payloads",
    "references": "references",
    "sublayers": "sublayers (their meshes are written, not the layers)",
    "custom-data": "custom data",
    "instancing": "instancing (instances written as copies)",
    "subdivision": "subdivision schemes",
    "primvars": "primvars other than normals, st and displayColor",
    "stage-metrics": "the stage's upAxis and metersPerUnit",
}

#: What each target's writer keeps of the meshes it is given.
_WRITES = {
    "obj": {"normals", "uvs", "vertex-colors", "objects", "materials", "textures"},
    "ply": {"normals", "uvs", "vertex-colors", "face-colors"},
    "stl": set(),
    "off": set(),
    "glb": {"normals", "uvs", "vertex-colors", "objects", "materials", "textures"},
    "gltf": {"normals", "uvs", "vertex-colors", "objects", "materials", "textures"},
}
for _usd in ("usda", "usdc", "usd"):
    _WRITES[_usd] = {
        "normals", "uvs", "vertex-colors", "face-colors", "objects", "groups", "polygons",
        "hierarchy", "subdivision", "stage-metrics",
    }  # fmt: skip
_TRIMESH_WRITERS = ("obj", "ply", "glb", "gltf")
_ONE_MESH = ("ply", "stl", "off")  # the meshes are merged into one


def carried(asset: Asset, fmt: str) -> set[str]:
    """The features a conversion to ``fmt`` carries: what the reader gave (``asset``, as
    :func:`~xformtree.mesh.formats.read_mesh_file` read it) and the writer keeps."""
    meshes = asset.meshes
    if fmt in _ONE_MESH and len(meshes) > 1:
        meshes = [merge_meshes(meshes, "merged")]
    got: set[str] = set()
    for m in meshes:
        textured = m.uvs is not None or m.material is not None
        if m.normals is not None:
            got.add("normals")
        if m.uvs is not None:
            got.add("uvs")
        if m.colors is not None and not (fmt in _TRIMESH_WRITERS and textured):
            got.add("face-colors" if m.colors_interp == "uniform" else "vertex-colors")
        if m.material is not None:
            got.add("materials")
            if fmt in ("glb", "gltf"):
                got.add("pbr-materials")
            if _has_image(m.material):
                got.add("textures")
        if m.groups:
            got.add("groups")
        if not m.is_triangles:
            got.add("polygons")
        if m.extras.get("subdivisionScheme") not in (None, "none"):
            got.add("subdivision")
    if len(meshes) > 1:
        got.add("objects")
    if any("/" in m.name.strip("/") for m in meshes):
        got.add("hierarchy")  # meshes at their prim paths (a USD stage read)
    if asset.up_axis is not None or asset.meters_per_unit is not None:
        got.add("stage-metrics")
    return got & (_WRITES.get(fmt, set()) | {"pbr-materials"})


def _has_image(material: object) -> bool:
    names = ("image", "baseColorTexture", "normalTexture", "emissiveTexture")
    return any(getattr(material, n, None) is not None for n in names)


def conversion_losses(
    src: str | os.PathLike[str], fmt: str, asset: Asset | None = None
) -> list[Loss]:
    """The losses of converting ``src`` to format ``fmt`` (an extension without the dot):
    one :class:`Loss` per feature ``src`` holds (:func:`input_features`) that the
    conversion does not carry (:func:`carried`). ``asset``: the file as read for the
    conversion (read here when not given)."""
    path = Path(src)
    fmt = fmt.lower().lstrip(".")
    held = input_features(path)
    if not held:
        return []
    if asset is None:
        from ..mesh.formats import read_mesh_file

        asset = read_mesh_file(path)
    kept = carried(asset, fmt)
    name = fmt.upper()
    return [
        Loss(code, f"{FEATURES[code]} lost converting to {name} ({detail})")
        for code, detail in held.items()
        if code not in kept
    ]


def conversion_warnings(
    src: str | os.PathLike[str], fmt: str, strict: bool = False, asset: Asset | None = None
) -> list[str]:
    """:func:`conversion_losses` as report lines naming ``src``; with ``strict``, any loss
    is an XformtreeError."""
    losses = conversion_losses(src, fmt, asset)
    raise_if_strict(losses, strict, os.fspath(src))
    return [f"{os.fspath(src)}: {loss}" for loss in losses]


def input_features(path: Path) -> dict[str, str]:
    """What ``path`` holds beyond positions and triangles: feature code -> a short detail
    (counts, names), in :data:`FEATURES` order."""
    ext = path.suffix.lower()
    if ext == ".obj":
        found = _obj(path)
    elif ext == ".ply":
        found = _ply(path)
    elif ext == ".stl":
        found = _stl(path)
    elif ext == ".off":
        found = _off(path)
    elif ext in (".gltf", ".glb"):
        found = _gltf(path)
    elif ext in (".usd", ".usda", ".usdc", ".usdz"):
        from .conversion_usd import usd_features

        found = usd_features(path)
    else:
        found = {}
    return {k: found[k] for k in FEATURES if k in found}


def _count(n: int, what: str, plural: str | None = None) -> str:
    return f"{n} {what if n == 1 else plural or what + 's'}"


def _obj(path: Path) -> dict[str, str]:
    import numpy as np

    from .obj_edit import TEXTURE_KEYS, obj_lines, obj_material_files

    text, kinds = obj_lines(path.read_bytes())
    lines = text.lines
    none = np.zeros(0, dtype=np.int64)

    def widths(key: bytes) -> np.ndarray:
        rows = lines[kinds.get(key, none)].tolist()
        return np.fromiter((len(r.split()) for r in rows), dtype=np.int64, count=len(rows))

    out: dict[str, str] = {}
    if b"vt" in kinds:
        out["uvs"] = _count(len(kinds[b"vt"]), "texture coordinate")
    if b"vn" in kinds:
        out["normals"] = _count(len(kinds[b"vn"]), "normal")
    coloured = int(np.count_nonzero(widths(b"v") >= 7))
    if coloured:
        out["vertex-colors"] = _count(coloured, "coloured vertex", "coloured vertices")
    polys = int(np.count_nonzero(widths(b"f") > 4))
    if polys:
        out["polygons"] = _count(polys, "face") + " with more than 3 corners"
    names = {lines[i] for k in (b"o", b"g") for i in kinds.get(k, none).tolist()}
    if len(names) > 1:
        out["objects"] = _count(len(names), "object or group", "objects and groups")
    smooth = [
        i for i in kinds.get(b"s", none).tolist() if lines[i].split()[1:2] not in ([b"off"], [b"0"])
    ]
    if smooth:
        out["smoothing-groups"] = _count(len(smooth), "s statement")
    n_lines = len(kinds.get(b"l", none)) + len(kinds.get(b"p", none))
    if n_lines:
        out["lines"] = _count(n_lines, "element")
    if any(k in kinds for k in (b"curv", b"surf", b"curv2", b"cstype")):
        out["free-form"] = "curv/surf statements"
    libs = obj_material_files(path)
    used = {lines[i].split(None, 1)[-1].strip() for i in kinds.get(b"usemtl", none).tolist()}
    if used or libs:
        out["materials"] = _count(len(used), "material") if used else "a material library"
    images = set()
    for lib in libs:
        for line in lib.read_bytes().splitlines():
            t = line.split()
            if len(t) > 1 and t[0].lower() in TEXTURE_KEYS:
                images.add(t[-1])
    if images:
        out["textures"] = _count(len(images), "image")
    return out


_PLY_KNOWN = {
    "x", "y", "z", "nx", "ny", "nz", "red", "green", "blue", "alpha", "r", "g", "b", "a",
    "diffuse_red", "diffuse_green", "diffuse_blue", "s", "t", "u", "v", "texture_u",
    "texture_v", "texture_s", "texture_t", "vertex_indices", "vertex_index", "texcoord",
}  # fmt: skip
_PLY_COLOURS = {"red", "r", "diffuse_red"}
_PLY_UVS = {"s", "u", "texture_u", "texture_s", "texcoord"}


def _ply(path: Path) -> dict[str, str]:
    data = path.read_bytes()
    head = read_header(data, str(path))
    out: dict[str, str] = {}
    extra: list[str] = []
    for el in head.elements:
        names = {p.name for p in el.props}
        if el.name == "vertex":
            if names & _PLY_COLOURS:
                out["vertex-colors"] = _count(el.count, "vertex", "vertices")
            if "nx" in names:
                out["normals"] = _count(el.count, "vertex", "vertices")
            if names & _PLY_UVS:
                out["uvs"] = _count(el.count, "vertex", "vertices")
        elif el.name == "face":
            if names & _PLY_COLOURS:
                out["face-colors"] = _count(el.count, "face")
            if "texcoord" in names:
                out["uvs"] = "per corner"
            if _ply_polygons(data, head, el):
                out["polygons"] = "faces with more than 3 corners"
        else:
            extra.append(f"element {el.name}")
            continue
        extra += [f"{el.name} {n}" for n in sorted(names - _PLY_KNOWN)]
    if extra:
        out["extra-properties"] = ", ".join(extra)
    return out


def _ply_polygons(data: bytes, head: PlyHeader, el: PlyElement) -> bool:
    """Whether a PLY face element has rows of more than 3 corners."""
    import numpy as np

    from .ply_edit import _binary_element

    corners = next(
        (p.name for p in el.props if p.count and p.name in ("vertex_indices", "vertex_index")),
        None,
    )
    if corners is None or el.count == 0:
        return False
    body = data[head.size :]
    if head.encoding == "ascii":
        rows = [r for r in body.split(b"\n") if r.strip()]
        before = sum(e.count for e in head.elements[: head.elements.index(el)])
        return any(int(r.split()[0]) > 3 for r in rows[before : before + el.count])
    order = "<" if head.encoding == "binary_little_endian" else ">"
    pos = 0
    for e in head.elements:
        arr, _, end = _binary_element(e, body, pos, order, "")
        if e is el:
            return arr is None or bool(np.any(arr[f"{corners}#n"] > 3))
        pos = end
    return False


def _stl(path: Path) -> dict[str, str]:
    import numpy as np

    from .stl_off_edit import STL_DTYPE, stl_is_binary

    data = path.read_bytes()
    out: dict[str, str] = {}
    if stl_is_binary(data):
        attrs = np.frombuffer(data, STL_DTYPE, offset=84)["attr"]
        if np.any(attrs) or b"COLOR=" in data[:80]:
            out["stl-attributes"] = _count(int(np.count_nonzero(attrs)), "facet") + " non-zero"
        return out
    solids = [line.split()[1:] for line in data.splitlines() if line.split()[:1] == [b"solid"]]
    named = [b" ".join(s).decode("utf-8", "replace") for s in solids if s]
    if named:
        out["solid-names"] = ", ".join(named)
    if len(solids) > 1:
        out["objects"] = _count(len(solids), "solid")
    return out


def _off(path: Path) -> dict[str, str]:
    from .stl_off_edit import off_layout

    text, flags, _, f_idx = off_layout(path.read_bytes(), str(path))
    nv, nf = flags["counts"]  # type: ignore[misc]
    out: dict[str, str] = {}
    if flags["normals"]:
        out["normals"] = _count(nv, "vertex", "vertices")
    if flags["color"]:
        out["vertex-colors"] = _count(nv, "vertex", "vertices")
    if flags["st"]:
        out["uvs"] = _count(nv, "vertex", "vertices")
    rows = [r.split() for r in text.lines[f_idx].tolist()]
    sizes = [int(r[0]) for r in rows if r and r[0].isdigit()]
    if any(len(r) > 1 + int(r[0]) for r in rows if r and r[0].isdigit()):
        out["face-colors"] = "coloured faces"
    if any(k > 3 for k in sizes):
        out["polygons"] = _count(sum(k > 3 for k in sizes), "face") + " with more than 3 corners"
    return out


_PBR_MORE = ("metallicFactor", "roughnessFactor", "metallicRoughnessTexture")
_MAT_MORE = ("normalTexture", "occlusionTexture", "emissiveTexture", "emissiveFactor", "extensions")


def _gltf(path: Path) -> dict[str, str]:
    from ..io.gltf.document import read_document

    doc = read_document(path).json
    out: dict[str, str] = {}

    def items(key: str) -> list:
        v = doc.get(key)
        return v if isinstance(v, list) else []

    nodes, meshes = items("nodes"), items("meshes")
    if any(isinstance(n, dict) and n.get("children") for n in nodes):
        out["hierarchy"] = _count(len(nodes), "node")
    for key, code in (("animations", "animations"), ("skins", "skins"), ("cameras", "cameras")):
        if items(key):
            out[code] = _count(len(items(key)), key[:-1])
    prims = [p for m in meshes if isinstance(m, dict) for p in m.get("primitives", [])]
    attrs = [p.get("attributes", {}) for p in prims if isinstance(p, dict)]
    for name, code in (
        ("TEXCOORD_0", "uvs"), ("TEXCOORD_1", "uv-sets"), ("NORMAL", "normals"),
        ("TANGENT", "tangents"), ("COLOR_0", "vertex-colors"),
    ):  # fmt: skip
        n = sum(name in a for a in attrs)
        if n:
            out[code] = _count(n, "primitive")
    n = sum(bool(p.get("targets")) for p in prims if isinstance(p, dict))
    if n:
        out["morph-targets"] = _count(n, "primitive")
    n = sum(p.get("mode", 4) != 4 for p in prims if isinstance(p, dict))
    if n:
        out["lines"] = _count(n, "primitive")
    placed = sum(isinstance(x, dict) and "mesh" in x for x in nodes)
    if placed > 1 or len(prims) > 1:
        out["objects"] = _count(max(placed, len(prims)), "mesh", "meshes")
    mats = [m for m in items("materials") if isinstance(m, dict)]
    if mats:
        out["materials"] = _count(len(mats), "material")
        more = [
            str(m.get("name") or f"material {i}")
            for i, m in enumerate(mats)
            if any(k in m.get("pbrMetallicRoughness", {}) for k in _PBR_MORE)
            or any(k in m for k in _MAT_MORE)
        ]
        if more:
            out["pbr-materials"] = ", ".join(more)
    if items("images"):
        out["textures"] = _count(len(items("images")), "image")
    used = [str(x) for x in items("extensionsUsed")]
    if "KHR_lights_punctual" in used:
        out["lights"] = "KHR_lights_punctual"
    if used:
        out["extensions"] = ", ".join(used)
    if _has_extras(doc):
        out["extras"] = "extras"
    if len(items("scenes")) > 1:
        out["scenes"] = _count(len(items("scenes")), "scene")
    return out


def _has_extras(value: object) -> bool:
    if isinstance(value, dict):
        return "extras" in value or any(_has_extras(v) for v in value.values())
    if isinstance(value, list):
        return any(_has_extras(v) for v in value[:10000])
    return False
