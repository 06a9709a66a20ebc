"""Primitive shapes: closed, outward, the right size — against trimesh's measurements,
closed-form volumes and USD's own extents (UsdGeom.Boundable.ComputeExtentFromPlugins)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from xformtree.errors import XformtreeError
from xformtree.mesh import primitives as P

pxr = pytest.importorskip("pxr")
from pxr import Usd, UsdGeom  # noqa: E402


def as_trimesh(mesh) -> trimesh.Trimesh:
    return trimesh.Trimesh(mesh.vertices, mesh.triangles(), process=False)


def polygon_area_ratio(n: int) -> float:
    """Area of the regular n-gon inscribed in the unit circle over the circle's (π)."""
    return n / 2 * math.sin(2 * math.pi / n) / math.pi


CLOSED = [
    ("box", P.box((1.0, 2.0, 3.0)), 6.0),
    ("cylinder", P.cylinder(0.5, 0.5, 2.0), math.pi * 0.25 * 2 * polygon_area_ratio(P.SLICES)),
    (
        "cone",
        P.cylinder(1.0, 0.0, 3.0, "X"),
        math.pi * 1.0 * 3.0 / 3 * polygon_area_ratio(P.SLICES),
    ),
    ("sphere", P.sphere(2.0), 4 / 3 * math.pi * 8),
    ("capsule", P.capsule(0.5, 0.5, 1.0, "Y"), math.pi * 0.25 * 1 + 4 / 3 * math.pi * 0.125),
    ("frustum", P.cylinder(1.0, 0.5, 1.0, "Y"), math.pi / 3 * 1.75 * polygon_area_ratio(P.SLICES)),
]


@pytest.mark.parametrize("name, mesh, volume", CLOSED, ids=[c[0] for c in CLOSED])
def test_closed_shapes_are_watertight_outward_and_the_right_size(name, mesh, volume):
    tm = as_trimesh(mesh)
    assert tm.is_watertight, name
    assert tm.is_winding_consistent, name
    assert tm.volume > 0, f"{name}: faces wind inward"
    # tessellation makes polyhedra a little smaller than the smooth shape; boxes are exact
    assert tm.volume == pytest.approx(volume, rel=0.03 if name in ("sphere", "capsule") else 1e-6)
    # convex shapes: every face's normal points away from the centre
    centres = tm.triangles_center
    assert (np.einsum("ij,ij->i", tm.face_normals, centres) > 0).all(), name


def usd_extent(type_name: str, attrs: dict) -> np.ndarray:
    stage = Usd.Stage.CreateInMemory()
    prim = stage.DefinePrim("/shape", type_name)
    schema = getattr(UsdGeom, type_name)(prim)
    for key, value in attrs.items():
        getattr(schema, f"Get{key[0].upper()}{key[1:]}Attr")().Set(value)
    ext = UsdGeom.Boundable.ComputeExtentFromPlugins(
        UsdGeom.Boundable(prim), Usd.TimeCode.Default()
    )
    return np.array([list(ext[0]), list(ext[1])], dtype=float)


GPRIMS = [
    ("Cube", {}),
    ("Cube", {"size": 0.5}),
    ("Sphere", {"radius": 3.0}),
    ("Cylinder", {}),
    ("Cylinder", {"radius": 0.25, "height": 5.0, "axis": "X"}),
    ("Cylinder", {"radius": 2.0, "height": 1.0, "axis": "Y"}),
    ("Cone", {"radius": 0.5, "height": 2.0, "axis": "Y"}),
    ("Capsule", {}),
    ("Capsule", {"radius": 0.25, "height": 2.0, "axis": "X"}),
    ("Plane", {"width": 4.0, "length": 1.0}),
    ("Plane", {"width": 4.0, "length": 1.0, "axis": "X"}),
    ("Plane", {"width": 4.0, "length": 1.0, "axis": "Y"}),
]


@pytest.mark.parametrize("type_name, attrs", GPRIMS, ids=[f"{t}-{a}" for t, a in GPRIMS])
def test_gprim_bounds_equal_usd_extent(type_name, attrs):
    mesh = P.gprim_mesh(type_name, attrs)
    np.testing.assert_allclose(mesh.bounds, usd_extent(type_name, attrs), atol=1e-6)


@pytest.mark.parametrize("axis, normal", [("X", [1, 0, 0]), ("Y", [0, 1, 0]), ("Z", [0, 0, 1])])
def test_plane_faces_its_axis(axis, normal):
    tm = as_trimesh(P.plane(2.0, 3.0, axis))
    np.testing.assert_allclose(tm.face_normals, [normal, normal], atol=1e-12)
    assert tm.area == pytest.approx(6.0)


def test_shapes_follow_their_axis():
    along_x = P.cylinder(0.5, 0.5, 4.0, "X").bounds
    np.testing.assert_allclose(along_x, [[-2, -0.5, -0.5], [2, 0.5, 0.5]], atol=1e-12)
    cone = as_trimesh(P.cylinder(1.0, 0.0, 2.0, "Z"))
    apex = cone.vertices[np.argmax(cone.vertices[:, 2])]
    np.testing.assert_allclose(apex, [0, 0, 1])  # USD: the apex on the positive axis


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: P.sphere(-1.0), "sphere radius -1.0: expected a finite number > 0"),
        (lambda: P.box((1, 0, 1)), "box size 0.0: expected a finite number > 0"),
        (lambda: P.cylinder(1, 1, float("nan")), "cylinder height nan"),
        (lambda: P.cylinder(1, 1, 1, "W"), "axis 'W': expected X, Y or Z"),
        (lambda: P.sphere(1, slices=6), "slices 6: expected a multiple of 4"),
        (lambda: P.gprim_mesh("Torus", {}), "'Torus' is not a primitive shape"),
    ],
)
def test_bad_parameters_are_located_errors(call, message):
    with pytest.raises(XformtreeError, match=message.replace("(", r"\(")):
        call()
