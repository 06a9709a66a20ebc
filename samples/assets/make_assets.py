"""Generate the sample asset folder: small meshes in several formats and nested folders.

Everything is Y-up and in centimetres (a chair seat sits 45 cm above the floor, y = 0),
built from trimesh's primitives, written with xformtree's own writers. Some meshes carry
UVs (a spherical or planar mapping), vertex colours or face colours, normals, several parts
per file (glTF nodes, OBJ objects, USD prims), polygons (USD quads) and face groups (USD
GeomSubsets). `make demo` batch-converts this folder to Z-up metres.

Run from the repository root: ``python samples/assets/make_assets.py`` (deterministic:
the same files every time).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh

from xformtree.mesh.formats import Asset, Mesh, write_mesh_file

HERE = Path(__file__).resolve().parent

# trimesh's cylinders, cones and capsules stand along +Z; these stand along +Y (Y-up).
Z_TO_Y = trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0])


def _mesh(
    tm: trimesh.Trimesh,
    name: str,
    *,
    at: tuple[float, float, float] = (0.0, 0.0, 0.0),
    standing: bool = False,
    normals: bool = True,
    uv: str | None = None,
    color: tuple[int, int, int] | None = None,
    face_colors: bool = False,
) -> Mesh:
    """A Mesh from a trimesh primitive, moved so its base is at y = at[1]."""
    tm = tm.copy()
    if standing:
        tm.apply_transform(Z_TO_Y)
    lo = tm.bounds[0]
    tm.apply_translation([at[0], at[1] - lo[1], at[2]])
    v = np.asarray(tm.vertices, dtype=np.float64)
    mesh = Mesh(
        name,
        v.copy(),
        np.full(len(tm.faces), 3, dtype=np.int64),
        np.asarray(tm.faces, dtype=np.int64).reshape(-1).copy(),
        normals=np.asarray(tm.vertex_normals, dtype=np.float64).copy() if normals else None,
    )
    if uv == "sphere":
        d = v - v.mean(axis=0)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        mesh.uvs = np.stack(
            [0.5 + np.arctan2(d[:, 2], d[:, 0]) / (2 * np.pi), 0.5 + np.arcsin(d[:, 1]) / np.pi],
            axis=1,
        )
    elif uv == "planar":
        lo, hi = v.min(axis=0), v.max(axis=0)
        span = np.where(hi - lo > 0, hi - lo, 1.0)
        mesh.uvs = (v[:, [0, 2]] - lo[[0, 2]]) / span[[0, 2]]
    if color is not None:
        rgb = np.asarray(color, dtype=np.float64) / 255.0
        if face_colors:
            shade = 0.6 + 0.4 * (np.arange(mesh.n_faces) % 5) / 4.0
            mesh.colors = np.concatenate(
                [shade[:, None] * rgb[None, :], np.ones((mesh.n_faces, 1))], axis=1
            )
            mesh.colors = np.round(mesh.colors * 255.0) / 255.0
            mesh.colors_interp = "uniform"
        else:
            height = (v[:, 1] - v[:, 1].min()) / max(np.ptp(v[:, 1]), 1e-9)
            shade = 0.5 + 0.5 * height
            mesh.colors = np.concatenate(
                [shade[:, None] * rgb[None, :], np.ones((len(v), 1))], axis=1
            )
            mesh.colors = np.round(mesh.colors * 255.0) / 255.0
    return mesh


def quad_box(name: str, size: tuple[float, float, float], at: tuple[float, float, float]) -> Mesh:
    """A box of six quads (polygons, as USD keeps them) with two face groups."""
    sx, sy, sz = (s / 2 for s in size)
    v = np.array(
        [[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)], dtype=np.float64
    )
    v += np.array([at[0], at[1] + sy, at[2]])
    # counter-clockwise seen from outside (right-handed, outward normals)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    mesh = Mesh(name, v, np.full(6, 4, dtype=np.int64), np.array(quads).reshape(-1))
    mesh.groups = {"sides": np.array([0, 1, 4, 5]), "caps": np.array([2, 3])}
    mesh.extras["group_families"] = {"sides": "part", "caps": "part"}
    return mesh


def box(size: tuple[float, float, float]) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=size)


def cyl(radius: float, height: float, sections: int = 16) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, height=height, sections=sections)


def table(name: str) -> Asset:
    parts = [_mesh(box((120, 4, 70)), "top", at=(0, 71, 0), uv="planar")]
    for i, (x, z) in enumerate([(-55, -30), (55, -30), (-55, 30), (55, 30)]):
        parts.append(_mesh(cyl(2.5, 71), f"leg_{i + 1}", at=(x, 0, z), standing=True))
    return Asset(parts)


def chair(name: str) -> Asset:
    parts = [
        _mesh(box((45, 4, 45)), "seat", at=(0, 43, 0), uv="planar"),
        _mesh(box((45, 50, 3)), "back", at=(0, 47, -21), uv="planar"),
    ]
    for i, (x, z) in enumerate([(-20, -20), (20, -20), (-20, 20), (20, 20)]):
        parts.append(_mesh(box((3, 43, 3)), f"leg_{i + 1}", at=(x, 0, z)))
    return Asset(parts)


def single(builder: Callable[[], Mesh]) -> Callable[[str], Asset]:
    return lambda name: Asset([builder()])


ASSETS: dict[str, Callable[[str], Asset]] = {
    "furniture/table.glb": table,
    "furniture/chair.obj": chair,
    "furniture/chairs/stool.ply": single(
        lambda: _mesh(cyl(18, 45, 24), "stool", standing=True, color=(150, 90, 40))
    ),
    "furniture/chairs/bench.stl": single(lambda: _mesh(box((140, 45, 35)), "bench")),
    "furniture/chairs/armchair.gltf": chair,
    "furniture/shelves/shelf_low.off": single(
        lambda: _mesh(box((80, 90, 30)), "shelf", normals=False)
    ),
    "furniture/shelves/shelf_tall.usda": single(
        lambda: quad_box("shelf", (80, 200, 30), (0, 0, 0))
    ),
    "furniture/shelves/cabinet.usdc": single(lambda: quad_box("cabinet", (60, 90, 45), (0, 0, 0))),
    "props/ball.obj": single(
        lambda: _mesh(trimesh.creation.icosphere(2, radius=11), "ball", uv="sphere")
    ),
    "props/crate.glb": single(lambda: _mesh(box((50, 50, 50)), "crate", uv="planar")),
    "props/barrel.ply": single(
        lambda: _mesh(cyl(30, 90, 20), "barrel", standing=True, color=(120, 70, 30))
    ),
    "props/bucket.stl": single(
        lambda: _mesh(trimesh.creation.cone(15, 25, sections=20), "bucket", standing=True)
    ),
    "props/vase.usda": single(
        lambda: _mesh(
            trimesh.creation.capsule(height=30, radius=8, count=[12, 12]),
            "vase",
            standing=True,
            uv="sphere",
        )
    ),
    "props/lamp.gltf": single(
        lambda: _mesh(trimesh.creation.cone(20, 30, sections=24), "shade", standing=True)
    ),
    "props/kitchen/cup.off": single(
        lambda: _mesh(cyl(4, 10, 16), "cup", standing=True, normals=False)
    ),
    "props/kitchen/plate.glb": single(
        lambda: _mesh(
            trimesh.creation.annulus(r_min=2, r_max=13, height=1.5, sections=24),
            "plate",
            standing=True,
            color=(230, 230, 220),
        )
    ),
    "props/kitchen/bowl.obj": single(
        lambda: _mesh(trimesh.creation.uv_sphere(9, count=[10, 10]), "bowl", uv="sphere")
    ),
    "props/kitchen/pot.usdc": single(
        lambda: _mesh(cyl(12, 16, 24), "pot", standing=True, color=(90, 90, 95))
    ),
    "props/toys/cube.ply": single(
        lambda: _mesh(box((6, 6, 6)), "cube", color=(200, 30, 30), face_colors=True)
    ),
    "props/toys/ring.stl": single(
        lambda: _mesh(trimesh.creation.torus(8, 2, major_sections=24, minor_sections=8), "ring")
    ),
    "props/toys/top.glb": single(
        lambda: _mesh(trimesh.creation.cone(5, 8, sections=16), "top", standing=True)
    ),
    "architecture/walls/wall_a.usda": single(lambda: quad_box("wall", (400, 270, 12), (0, 0, 0))),
    "architecture/walls/wall_b.obj": single(
        lambda: _mesh(box((300, 270, 12)), "wall", uv="planar")
    ),
    "architecture/walls/wall_c.glb": single(lambda: _mesh(box((250, 270, 12)), "wall")),
    "architecture/floors/floor.ply": single(
        lambda: _mesh(box((500, 2, 400)), "floor", uv="planar")
    ),
    "architecture/floors/rug.off": single(lambda: _mesh(box((200, 1, 140)), "rug", normals=False)),
    "architecture/columns/column.stl": single(
        lambda: _mesh(cyl(20, 300, 24), "column", standing=True)
    ),
    "architecture/columns/pillar.usdc": single(
        lambda: quad_box("pillar", (35, 300, 35), (0, 0, 0))
    ),
    "architecture/door.gltf": single(lambda: _mesh(box((90, 210, 4)), "door", uv="planar")),
    "nature/rocks/rock_1.obj": single(
        lambda: _mesh(trimesh.creation.icosphere(1, radius=30), "rock", uv="sphere")
    ),
    "nature/rocks/rock_2.ply": single(
        lambda: _mesh(trimesh.creation.icosphere(1, radius=18), "rock", color=(110, 110, 100))
    ),
    "nature/rocks/pebble.off": single(
        lambda: _mesh(trimesh.creation.icosphere(1, radius=4), "pebble", normals=False)
    ),
    "nature/trees/trunk.glb": single(lambda: _mesh(cyl(15, 250, 12), "trunk", standing=True)),
    "nature/trees/crown.usda": single(
        lambda: _mesh(trimesh.creation.icosphere(2, radius=120), "crown", at=(0, 200, 0))
    ),
}


def main() -> None:
    for rel, build in ASSETS.items():
        path = HERE / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        asset = build(path.stem)
        asset.up_axis, asset.meters_per_unit = "Y", 0.01
        write_mesh_file(asset, path)
    print(f"wrote {len(ASSETS)} assets under {HERE}")  # noqa: T201


if __name__ == "__main__":
    main()
