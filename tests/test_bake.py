"""Baking a 4x4 into a mesh (xformtree.mesh.bake).

Expected values are computed here independently: homogeneous ``M @ [v, 1]`` with plain
numpy, normals checked by geometry (perpendicular to the transformed edges of flat faces),
signed volume by the divergence theorem written out below, and cross-checks against
trimesh's own ``apply_transform``.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from xformtree.errors import XformtreeError
from xformtree.mesh.bake import (
    bake,
    reverse_winding,
    reversed_corner_order,
    transform_normals_fast,
    transform_points_fast,
)
from xformtree.mesh.formats import Mesh


def homogeneous(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The reference: M · [v, 1] for each row, plain numpy."""
    h = np.concatenate([v, np.ones((len(v), 1))], axis=1)
    return (m @ h.T).T[:, :3]


def random_affine(rng: np.random.Generator, mirror: bool = False) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rng.normal(size=(3, 3)) + 2 * np.eye(3)
    if mirror != (np.linalg.det(m[:3, :3]) < 0):
        m[0, :3] *= -1
    m[:3, 3] = rng.normal(size=3) * 10
    return m


def signed_volume(vertices: np.ndarray, triangles: np.ndarray) -> float:
    """Divergence theorem: V = Σ v0 · (v1 × v2) / 6 over counter-clockwise triangles."""
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->", a, np.cross(b, c)) / 6.0)


def tri_mesh(tm: trimesh.Trimesh, normals: bool = True) -> Mesh:
    return Mesh(
        "m",
        np.array(tm.vertices, dtype=np.float64),
        np.full(len(tm.faces), 3, dtype=np.int64),
        np.array(tm.faces, dtype=np.int64).reshape(-1),
        normals=np.array(tm.vertex_normals, dtype=np.float64) if normals else None,
    )


def flat_faces(tm: trimesh.Trimesh) -> Mesh:
    """Every triangle its own three vertices, each with the face's normal."""
    v = tm.vertices[tm.faces].reshape(-1, 3)
    n = np.repeat(tm.face_normals, 3, axis=0)
    return Mesh("flat", v, np.full(len(tm.faces), 3), np.arange(len(v)), normals=n)


@pytest.mark.parametrize("n", [0, 1, 3, 4, 5, 8191, 8192, 8193, 20003])
def test_points_equal_homogeneous_product(n):
    rng = np.random.default_rng(n)
    m = random_affine(rng)
    v = rng.normal(size=(n, 3)) * 100
    np.testing.assert_allclose(
        transform_points_fast(v, m), homogeneous(m, v), rtol=1e-12, atol=1e-9
    )


@pytest.mark.parametrize("n", [1, 4, 7, 8192 * 2 + 3])
def test_normals_are_inverse_transpose_renormalized(n):
    rng = np.random.default_rng(100 + n)
    m = random_affine(rng)
    nrm = rng.normal(size=(n, 3))
    a_inv_t = np.linalg.inv(m[:3, :3]).T
    want = (a_inv_t @ nrm.T).T
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    got = transform_normals_fast(nrm, m)
    np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=1e-12)


def test_zero_normal_stays_zero():
    nrm = np.zeros((9, 3))
    nrm[3] = [0, 0, 2]
    got = transform_normals_fast(nrm, np.diag([2.0, 3.0, 4.0, 1.0]))
    assert np.all(got[[0, 1, 2, 4, 5, 6, 7, 8]] == 0)
    np.testing.assert_allclose(got[3], [0, 0, 1])


def test_normals_stay_perpendicular_to_faces_under_non_uniform_scale():
    tm = trimesh.creation.icosphere(2)
    mesh = flat_faces(tm)
    # non-uniform scale under a rotation, with shear: the case where A·n would be wrong
    m = np.eye(4)
    m[:3, :3] = np.array([[3.0, 0.4, 0.0], [0.0, 0.5, 0.0], [0.2, 0.0, 1.5]])
    m[:3, 3] = [1, 2, 3]
    out = bake(mesh, m)
    v = out.vertices.reshape(-1, 3, 3)
    n = out.normals.reshape(-1, 3, 3)
    e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    for k in range(3):
        assert np.abs(np.einsum("ij,ij->i", n[:, k], e1)).max() < 1e-12 * np.abs(e1).max() * 10
        assert np.abs(np.einsum("ij,ij->i", n[:, k], e2)).max() < 1e-12 * np.abs(e2).max() * 10
    # and still outward: the same side as the face normal from the winding
    assert (np.einsum("ij,ij->i", n[:, 0], np.cross(e1, e2)) > 0).all()
    # the naive A·n is not perpendicular here (so the check above can fail)
    naive = (m[:3, :3] @ mesh.normals.reshape(-1, 3, 3)[:, 0].T).T
    assert np.abs(np.einsum("ij,ij->i", naive, e1)).max() > 1e-3


@pytest.mark.parametrize(
    "m",
    [
        np.diag([-1.0, 1.0, 1.0, 1.0]),
        np.diag([1.0, -2.0, 0.5, 1.0]),
        np.diag([-1.0, -1.0, -1.0, 1.0]),
        random_affine(np.random.default_rng(7), mirror=True),
    ],
    ids=["mirror-x", "mirror-y-scaled", "point-reflection", "random-mirror"],
)
def test_mirror_keeps_positive_volume_and_outward_normals(m):
    tm = trimesh.creation.icosphere(2, radius=2.0)
    mesh = tri_mesh(tm)
    assert signed_volume(mesh.vertices, mesh.triangles()) > 0
    out = bake(mesh, m)
    vol = signed_volume(out.vertices, out.triangles())
    want = abs(np.linalg.det(m[:3, :3])) * signed_volume(mesh.vertices, mesh.triangles())
    assert vol > 0
    np.testing.assert_allclose(vol, want, rtol=1e-12)
    centre = homogeneous(m, np.zeros((1, 3)))[0]
    # vertex normals point away from the centre (the sphere stays convex under affine maps)
    assert (np.einsum("ij,ij->i", out.normals, out.vertices - centre) > 0).all()
    # face normals from the new winding point outward too
    tri = out.vertices[out.triangles()]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.einsum("ij,ij->i", fn, tri.mean(axis=1) - centre) > 0).all()
    # trimesh agrees on the volume of what we wrote
    assert trimesh.Trimesh(out.vertices, out.triangles(), process=False).volume > 0


def test_no_flip_without_mirror():
    mesh = tri_mesh(trimesh.creation.box())
    out = bake(mesh, np.diag([2.0, 3.0, 4.0, 1.0]))
    assert out.face_indices is mesh.face_indices  # shared, untouched


def test_matches_trimesh_apply_transform():
    rng = np.random.default_rng(3)
    for mirror in (False, True):
        m = random_affine(rng, mirror=mirror)
        tm = trimesh.creation.icosphere(1)
        mesh = tri_mesh(tm)
        ref = tm.copy()
        assert ref.vertex_normals.shape == (len(ref.vertices), 3)  # cached: trimesh moves them
        ref.apply_transform(m)
        out = bake(mesh, m)
        np.testing.assert_allclose(out.vertices, ref.vertices, atol=1e-10)
        ours = trimesh.Trimesh(out.vertices, out.triangles(), process=False)
        np.testing.assert_allclose(ours.face_normals, ref.face_normals, atol=1e-10)
        np.testing.assert_allclose(out.normals, ref.vertex_normals, atol=1e-12)


def test_bounds_follow_the_vertices():
    mesh = tri_mesh(trimesh.creation.box(extents=(2, 4, 6)))
    m = np.eye(4)
    m[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # 90° about z
    m[:3, 3] = [10, 0, 0]
    out = bake(mesh, m)
    # box [-1,1]x[-2,2]x[-3,3] -> x' = -y + 10 in [8, 12], y' = x in [-1, 1], z' = z
    np.testing.assert_allclose(out.bounds, [[8, -1, -3], [12, 1, 3]], atol=1e-12)


def test_uvs_and_colors_unchanged_and_input_untouched():
    tm = trimesh.creation.box()
    mesh = tri_mesh(tm)
    mesh.uvs = np.random.default_rng(0).random((mesh.n_vertices, 2))
    mesh.colors = np.random.default_rng(1).random((mesh.n_vertices, 4))
    before = mesh.vertices.copy(), mesh.normals.copy(), mesh.face_indices.copy()
    out = bake(mesh, np.diag([-1.0, 2.0, 3.0, 1.0]))
    np.testing.assert_array_equal(out.uvs, mesh.uvs)
    np.testing.assert_array_equal(out.colors, mesh.colors)
    for a, b in zip(before, (mesh.vertices, mesh.normals, mesh.face_indices), strict=True):
        np.testing.assert_array_equal(a, b)


def test_polygon_winding_reversal_keeps_first_corner_and_face_varying_data():
    # a quad and a pentagon and a triangle, face-varying UVs tagged by corner
    counts = np.array([4, 5, 3])
    idx = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11])
    v = np.random.default_rng(0).random((12, 3))
    uv = np.stack([np.arange(12.0), -np.arange(12.0)], axis=1)
    mesh = Mesh("p", v, counts, idx, uvs=uv, uvs_interp="faceVarying")
    out = reverse_winding(mesh)
    np.testing.assert_array_equal(out.face_indices, [0, 3, 2, 1, 4, 8, 7, 6, 5, 9, 11, 10])
    # each corner's UV travels with its vertex
    np.testing.assert_array_equal(out.uvs[:, 0], out.face_indices)
    np.testing.assert_array_equal(reversed_corner_order([3, 3]), [0, 2, 1, 3, 5, 4])
    np.testing.assert_array_equal(reversed_corner_order([2]), [0, 1])


def test_face_varying_normals_flip_with_triangles():
    tm = trimesh.creation.box()
    flat = flat_faces(tm)
    fv = Mesh(
        "fv",
        np.array(tm.vertices),
        np.full(len(tm.faces), 3),
        np.array(tm.faces).reshape(-1),
        normals=flat.normals,
        normals_interp="faceVarying",
    )
    out = bake(fv, np.diag([-1.0, 1.0, 1.0, 1.0]))
    tri = out.vertices[out.triangles()]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    np.testing.assert_allclose(out.normals.reshape(-1, 3, 3)[:, 0], fn, atol=1e-12)
    np.testing.assert_allclose(out.normals.reshape(-1, 3, 3)[:, 2], fn, atol=1e-12)


@pytest.mark.parametrize(
    "m, what",
    [
        (np.diag([1.0, 0.0, 1.0, 1.0]), "singular"),
        (np.zeros((4, 4)), "affine"),
        (np.full((4, 4), np.nan), "not finite"),
        (np.eye(3), "shape"),
    ],
)
def test_bad_matrices_are_errors(m, what):
    mesh = tri_mesh(trimesh.creation.box())
    with pytest.raises(XformtreeError, match=what):
        bake(mesh, m)


finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)


@given(
    lin=arrays(np.float64, (3, 3), elements=finite),
    t=arrays(np.float64, (3,), elements=finite),
    pts=arrays(np.float64, st.tuples(st.integers(1, 40), st.just(3)), elements=finite),
)
def test_property_points_and_tangents(lin, t, pts):
    sv = np.linalg.svd(lin, compute_uv=False)
    if sv[-1] < 1e-3 * sv[0] or sv[-1] < 1e-6:
        return  # (nearly) singular or tiny: covered by the error test
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = lin, t
    np.testing.assert_allclose(transform_points_fast(pts, m), homogeneous(m, pts), atol=1e-9)
    # a normal stays perpendicular to any tangent perpendicular to it before
    rng = np.random.default_rng(0)
    n = rng.normal(size=(len(pts), 3))
    tan = np.cross(n, rng.normal(size=(len(pts), 3)))
    n2 = transform_normals_fast(n, m)
    tan2 = (lin @ tan.T).T
    scale = np.linalg.norm(tan2, axis=1) + 1e-300
    assert np.abs(np.einsum("ij,ij->i", n2, tan2) / scale).max() < 1e-8


def test_one_singular_rule_matches_numpy_matrix_rank():
    """affine.singular is numpy's matrix_rank rule (rank < 3 at its default tolerance);
    non-finite parts count as singular; bake and invert refuse exactly those."""
    from xformtree.transform.affine import invert, singular

    rng = np.random.default_rng(7)
    good = rng.normal(size=(50, 3, 3))
    flat = good.copy()
    flat[:, 2] = flat[:, 0] * 2.0 + flat[:, 1]  # rank 2
    tiny = np.diag([1.0, 1.0, 1e-17])[None]  # below 3·eps·1
    stack = np.concatenate([good, flat, tiny, np.zeros((1, 3, 3))])
    expected = np.linalg.matrix_rank(stack) < 3
    assert singular(stack).tolist() == expected.tolist()
    nan = np.eye(3)
    nan[1, 1] = np.nan
    assert bool(singular(nan))
    for lin, bad in ((good[0], False), (flat[0], True), (tiny[0], True)):
        m = np.eye(4)
        m[:3, :3] = lin
        if bad:
            with pytest.raises(XformtreeError, match="singular"):
                bake(Mesh("t", np.eye(3), np.array([3]), np.arange(3)), m)
            with pytest.raises(XformtreeError, match="singular"):
                invert(m)
        else:
            np.testing.assert_allclose(invert(m)[:3, :3], np.linalg.inv(lin), rtol=1e-9)


def test_float32_result_check_boundaries():
    """Limits written out here: float32's largest finite value is (2 - 2**-23) * 2**127."""
    from xformtree.mesh.bake import check_float32_result

    f32_max = (2 - 2.0**-23) * 2.0**127
    tri = Mesh("t", np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([3]), np.arange(3))
    ok = tri.replace(vertices=tri.vertices * f32_max)
    check_float32_result([tri], [ok])  # the largest float32 itself is fine
    over = tri.replace(vertices=tri.vertices * f32_max * 1.0001)
    with pytest.raises(XformtreeError, match="overflow 32-bit floats"):
        check_float32_result([tri], [over])
    nan = tri.replace(vertices=np.where(np.eye(3, dtype=bool), np.nan, tri.vertices))
    with pytest.raises(XformtreeError, match="overflow 32-bit floats"):
        check_float32_result([tri], [nan])
    tiny = tri.replace(vertices=tri.vertices * 1e-39)  # below 2**-126: float32 subnormals
    with pytest.raises(XformtreeError, match="collapses the geometry"):
        check_float32_result([tri], [tiny])
    far = tri.replace(vertices=tri.vertices * 1e-9 + 1e6)  # below float32's step at 1e6
    with pytest.raises(XformtreeError, match="collapses the geometry"):
        check_float32_result([tri], [far])
    flat = tri.replace(vertices=tri.vertices * [1e-3, 0.0, 0.0])  # one extent left: a shape
    check_float32_result([tri], [flat])
    point = tri.replace(vertices=np.zeros((3, 3)))  # no extent in, none out: nothing lost
    check_float32_result([point], [point])
