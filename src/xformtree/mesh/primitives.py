"""Primitive shapes as meshes: boxes, spheres, cylinders, cones, capsules and planes.

One tessellation for every format that describes shapes by parameters instead of vertices
(USD's Cube, Sphere, Cylinder, Cone, Capsule and Plane gprims, URDF's box, sphere and
cylinder). Each shape is centred at the origin of its frame, as USD and URDF define them;
lengths are in scene units. Faces wind counter-clockwise seen from outside (outward normals
by the right-hand rule), as USD's default ``rightHanded`` orientation.

``axis`` names the spine of a round shape (and the normal of a plane): "X", "Y" or "Z".
Shapes are built about +Z and turned onto X or Y by a cyclic permutation of the
coordinates (a proper rotation, so windings stay outward). Round shapes have ``slices``
segments around the spine (a multiple of 4, so the tessellation reaches the exact extent
on both perpendicular axes) and spheres ``stacks`` (even) from pole to pole.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from .formats import Mesh

__all__ = ["GPRIM_TYPES", "box", "capsule", "cylinder", "gprim_mesh", "plane", "sphere"]

Array = NDArray[np.float64]

SLICES = 32
STACKS = 16

#: USD gprim type name -> the attributes it reads, with USD's fallback values.
GPRIM_TYPES: dict[str, dict[str, Any]] = {
    "Cube": {"size": 2.0},
    "Sphere": {"radius": 1.0},
    "Cylinder": {"radius": 1.0, "height": 2.0, "axis": "Z"},
    "Cylinder_1": {"radiusBottom": 1.0, "radiusTop": 1.0, "height": 2.0, "axis": "Z"},
    "Cone": {"radius": 1.0, "height": 2.0, "axis": "Z"},
    "Capsule": {"radius": 0.5, "height": 1.0, "axis": "Z"},
    "Capsule_1": {"radiusBottom": 0.5, "radiusTop": 0.5, "height": 1.0, "axis": "Z"},
    "Plane": {"width": 2.0, "length": 2.0, "axis": "Z"},
}

# x' = v[_TURN[axis]]: +Z onto the axis, by a cyclic permutation (a proper rotation).
_TURN = {"Z": [0, 1, 2], "X": [2, 0, 1], "Y": [1, 2, 0]}


def _positive(value: Any, what: str, *, zero_ok: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise XformtreeError(f"{what} {value!r}: expected a number") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not zero_ok):
        raise XformtreeError(f"{what} {value!r}: expected a finite number > 0")
    return v


def _axis(axis: str) -> list[int]:
    key = str(axis).upper()
    if key not in _TURN:
        raise XformtreeError(f"axis {axis!r}: expected X, Y or Z")
    return _TURN[key]


def _mesh(name: str, vertices: Array, faces: NDArray[np.int64], axis: str = "Z") -> Mesh:
    v = vertices[:, _axis(axis)] if axis.upper() != "Z" else vertices
    faces = np.asarray(faces, dtype=np.int64)
    counts = np.full(len(faces), faces.shape[1], dtype=np.int64)
    return Mesh(
        name=name,
        vertices=np.ascontiguousarray(v, dtype=np.float64),
        face_counts=counts,
        face_indices=faces.reshape(-1),
    )


def _check_slices(slices: int, stacks: int | None = None) -> None:
    if slices < 4 or slices % 4:
        raise XformtreeError(f"slices {slices}: expected a multiple of 4, at least 4")
    if stacks is not None and (stacks < 2 or stacks % 2):
        raise XformtreeError(f"stacks {stacks}: expected an even number, at least 2")


def box(size: Any = (2.0, 2.0, 2.0), name: str = "box") -> Mesh:
    """An axis-aligned box of edge lengths ``size`` (one number or three), 12 triangles."""
    s = np.broadcast_to(np.asarray(size, dtype=np.float64), (3,))
    for v in s:
        _positive(float(v), "box size")
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    # corner index = 4·[x>0] + 2·[y>0] + [z>0]; each quad counter-clockwise from outside
    quads = np.array(
        [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    )
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    return _mesh(name, corners * s, tris)


def _ring(radius: float, z: float, slices: int) -> Array:
    a = np.arange(slices) * (2 * np.pi / slices)
    return np.stack([radius * np.cos(a), radius * np.sin(a), np.full(slices, z)], axis=1)


def _band(lo: int, hi: int, slices: int) -> NDArray[np.int64]:
    """Triangles joining ring ``lo`` (below) to ring ``hi`` (above), outward."""
    i = np.arange(slices)
    j = (i + 1) % slices
    a, b, c, d = lo + i, lo + j, hi + j, hi + i
    return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def _fan(pole: int, ring: int, slices: int, *, pole_below: bool) -> NDArray[np.int64]:
    """Triangles joining a pole vertex to a ring, outward."""
    i = np.arange(slices)
    j = (i + 1) % slices
    c = np.full(slices, pole)
    return np.stack([c, ring + j, ring + i] if pole_below else [c, ring + i, ring + j], 1)


def _surface_of_revolution(
    profile: list[tuple[float, float]], slices: int
) -> tuple[Array, NDArray[np.int64]]:
    """Vertices and triangles of the profile [(radius, z), …] (bottom to top) turned about
    Z. A radius of 0 is a pole (one vertex); the profile's ends are closed by fans."""
    verts: list[Array] = []
    starts: list[int] = []
    n = 0
    for r, z in profile:
        starts.append(n)
        ring = np.array([[0.0, 0.0, z]]) if r == 0 else _ring(r, z, slices)
        verts.append(ring)
        n += len(ring)
    tris: list[NDArray[np.int64]] = []
    for k in range(len(profile) - 1):
        r0, r1 = profile[k][0], profile[k + 1][0]
        if r0 == 0 and r1 == 0:
            continue
        if r0 == 0:
            tris.append(_fan(starts[k], starts[k + 1], slices, pole_below=True))
        elif r1 == 0:
            tris.append(_fan(starts[k + 1], starts[k], slices, pole_below=False))
        else:
            tris.append(_band(starts[k], starts[k + 1], slices))
    return np.concatenate(verts), np.concatenate(tris)


def sphere(
    radius: float = 1.0, *, slices: int = SLICES, stacks: int = STACKS, name: str = "sphere"
) -> Mesh:
    """A UV sphere of ``radius``: poles on ±Z, ``stacks`` bands, ``slices`` segments."""
    r = _positive(radius, "sphere radius")
    _check_slices(slices, stacks)
    polar = np.linspace(np.pi, 0.0, stacks + 1)
    profile = [
        (0.0 if k in (0, stacks) else r * np.sin(t), r * np.cos(t)) for k, t in enumerate(polar)
    ]
    v, f = _surface_of_revolution(profile, slices)
    return _mesh(name, v, f)


def cylinder(
    radius_bottom: float = 1.0,
    radius_top: float | None = None,
    height: float = 2.0,
    axis: str = "Z",
    *,
    slices: int = SLICES,
    name: str = "cylinder",
) -> Mesh:
    """A closed cylinder (or cone, or frustum) along ``axis`` from -height/2 to
    +height/2; a cone is ``radius_top=0`` (its apex on the positive axis, as USD's Cone)."""
    rb = _positive(radius_bottom, "cylinder radius", zero_ok=True)
    rt = rb if radius_top is None else _positive(radius_top, "cylinder radius", zero_ok=True)
    h = _positive(height, "cylinder height")
    if rb == 0 and rt == 0:
        raise XformtreeError("cylinder radius 0: expected a finite number > 0")
    _check_slices(slices)
    profile = [(0.0, -h / 2), (rb, -h / 2), (rt, h / 2), (0.0, h / 2)]
    profile = [p for k, p in enumerate(profile) if not (k in (1, 2) and p[0] == 0)]
    v, f = _surface_of_revolution(profile, slices)
    return _mesh(name, v, f, axis)


def capsule(
    radius_bottom: float = 0.5,
    radius_top: float | None = None,
    height: float = 1.0,
    axis: str = "Z",
    *,
    slices: int = SLICES,
    stacks: int = STACKS,
    name: str = "capsule",
) -> Mesh:
    """A capsule along ``axis``: a cylinder of ``height`` (the spine without the caps,
    as USD's Capsule) closed by hemispheres of its end radii."""
    rb = _positive(radius_bottom, "capsule radius")
    rt = rb if radius_top is None else _positive(radius_top, "capsule radius")
    h = _positive(height, "capsule height", zero_ok=True)
    _check_slices(slices, stacks)
    half = stacks // 2
    low = np.linspace(np.pi, np.pi / 2, half + 1)
    high = np.linspace(np.pi / 2, 0.0, half + 1)
    profile = [
        (0.0 if k == 0 else rb * np.sin(t), -h / 2 + rb * np.cos(t)) for k, t in enumerate(low)
    ]
    profile += [
        (0.0 if k == half else rt * np.sin(t), h / 2 + rt * np.cos(t)) for k, t in enumerate(high)
    ]
    v, f = _surface_of_revolution(profile, slices)
    return _mesh(name, v, f, axis)


def plane(width: float = 2.0, length: float = 2.0, axis: str = "Z", name: str = "plane") -> Mesh:
    """A rectangle through the origin facing +``axis``: width and length along x and y
    for axis Z, x and z for Y, z and y for X (USD's Plane)."""
    w = _positive(width, "plane width", zero_ok=True)
    ln = _positive(length, "plane length", zero_ok=True)
    key = str(axis).upper()
    # (width axis, length axis), normal = +axis; order the corners counter-clockwise
    dirs = {"Z": (0, 1), "Y": (0, 2), "X": (2, 1)}
    if key not in dirs:
        raise XformtreeError(f"axis {axis!r}: expected X, Y or Z")
    wu, lu = dirs[key]
    normal = np.zeros(3)
    normal["XYZ".index(key)] = 1.0
    u, v = np.zeros(3), np.zeros(3)
    u[wu], v[lu] = w / 2, ln / 2
    corners = np.array([-u - v, u - v, u + v, -u + v])
    if np.dot(np.cross(u, v), normal) < 0:
        corners = corners[::-1]
    return _mesh(name, corners, np.array([[0, 1, 2], [0, 2, 3]]))


def gprim_mesh(type_name: str, attrs: Mapping[str, Any], name: str | None = None) -> Mesh:
    """The mesh of a USD gprim ``type_name`` (a key of :data:`GPRIM_TYPES`) from its
    attribute values at some time (missing ones take USD's fallbacks)."""
    if type_name not in GPRIM_TYPES:
        raise XformtreeError(f"{type_name!r} is not a primitive shape")
    a = {**GPRIM_TYPES[type_name], **{k: v for k, v in attrs.items() if v is not None}}
    name = name or type_name.lower()
    if type_name == "Cube":
        return box(_positive(a["size"], "Cube size"), name=name)
    if type_name == "Sphere":
        return sphere(a["radius"], name=name)
    if type_name == "Cylinder":
        return cylinder(a["radius"], a["radius"], a["height"], a["axis"], name=name)
    if type_name == "Cylinder_1":
        return cylinder(a["radiusBottom"], a["radiusTop"], a["height"], a["axis"], name=name)
    if type_name == "Cone":
        return cylinder(a["radius"], 0.0, a["height"], a["axis"], name=name)
    if type_name == "Capsule":
        return capsule(a["radius"], a["radius"], a["height"], a["axis"], name=name)
    if type_name == "Capsule_1":
        return capsule(a["radiusBottom"], a["radiusTop"], a["height"], a["axis"], name=name)
    return plane(a["width"], a["length"], a["axis"], name=name)
