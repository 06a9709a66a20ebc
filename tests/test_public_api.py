"""The public API is pinned: ``dir(xformtree)`` is its ``__all__``, and the documented
import paths keep their functions (a rename or a dropped re-export fails here first)."""

from __future__ import annotations

import importlib
import subprocess
import sys

import numpy as np
import pytest

PUBLIC = ["Finding", "Frame", "Scene", "XformtreeError", "XformtreeWarning", "load", "readers"]

#: module -> the public functions (and classes) users import from it.
DOCUMENTED = {
    "xformtree.euler": [
        "parse_seq",
        "quat_from_euler",
        "matrix_from_euler",
        "euler_from_quat",
        "euler_from_matrix",
        "EulerSeq",
        "SEQUENCES",
    ],
    "xformtree.rotation_matrix": [
        "matrix_from_quat",
        "quat_from_matrix",
        "check_rotation_matrix",
        "orthonormal_error",
        "nearest_rotation",
    ],
    "xformtree.quaternion": [
        "check_quat",
        "quat_normalize",
        "quat_multiply",
        "quat_conjugate",
        "quat_inverse",
        "quat_canonical",
        "quat_rotate",
        "quat_xyzw_from_wxyz",
        "quat_wxyz_from_xyzw",
    ],
    "xformtree.axis_angle": [
        "quat_from_axis_angle",
        "axis_angle_from_quat",
        "quat_from_rotvec",
        "rotvec_from_quat",
        "matrix_from_axis_angle",
        "axis_angle_from_matrix",
        "matrix_from_rotvec",
        "rotvec_from_matrix",
    ],
    "xformtree.slerp": ["slerp"],
    "xformtree.affine": ["compose", "invert", "translate", "scale", "rotate_z", "pivot"],
    "xformtree.errors": ["XformtreeError", "XformtreeWarning", "location_text"],
}


def test_dir_is_the_public_api():
    import xformtree

    assert sorted(xformtree.__all__) == sorted(PUBLIC)
    assert dir(xformtree) == sorted(xformtree.__all__)
    for name in PUBLIC:
        assert getattr(xformtree, name) is not None
    with pytest.raises(AttributeError):
        xformtree.rotation_engine_internal  # noqa: B018


def test_importing_the_package_loads_no_third_party_module():
    code = "import sys, xformtree; print(sorted(m for m in ('numpy', 'click') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "[]", out.stderr


@pytest.mark.parametrize("module", sorted(DOCUMENTED))
def test_documented_import_paths(module):
    mod = importlib.import_module(module)
    for name in DOCUMENTED[module]:
        assert hasattr(mod, name), f"{module}.{name}"
    if module != "xformtree.errors":
        exported = set(mod.__all__)
        assert set(DOCUMENTED[module]) <= exported, sorted(set(DOCUMENTED[module]) - exported)


def test_documented_functions_work_through_their_paths():
    """One hand-checked call per path: 90° about x."""
    from xformtree import axis_angle, euler, quaternion, rotation_matrix, slerp

    h = np.sqrt(0.5)
    q = euler.quat_from_euler([90, 0, 0], "xyz", degrees=True)
    np.testing.assert_allclose(q, [h, h, 0, 0], atol=1e-15)
    np.testing.assert_allclose(
        rotation_matrix.matrix_from_quat(q), [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-15
    )
    np.testing.assert_allclose(quaternion.quat_multiply(q, q), [0, 1, 0, 0], atol=1e-15)
    axis, angle = axis_angle.axis_angle_from_quat(q, degrees=True)
    np.testing.assert_allclose(axis, [1, 0, 0], atol=1e-15)
    assert abs(angle - 90) < 1e-12
    np.testing.assert_allclose(slerp.slerp([1, 0, 0, 0], q, 1.0), q, atol=1e-15)
