"""Every public function of ``xformtree.rotation`` validates its inputs: bad shapes, values
that are not numbers, NaN or infinity, zero quaternions or axes, and shapes that do not
broadcast raise XformtreeError (never a raw numpy error, never a NaN result).

The table below must name every public function (``test_every_public_function_is_listed``),
so a new one cannot slip in unvalidated.
"""

from __future__ import annotations

import importlib
import io
import warnings

import numpy as np
import pytest

from xformtree.errors import XformtreeError
from xformtree.rotation.registry import Conventions

MODULES = [
    "quaternion",
    "matrix",
    "axis_angle",
    "euler",
    "slerp",
    "registry",
    "dialects",
    "stream",
    "spec",
]
C = Conventions()
NAN, INF = np.nan, np.inf


def stream(text: bytes):
    from xformtree.rotation.stream import convert_stream

    return list(convert_stream(io.BytesIO(text), "quat", "matrix", C))


# name -> list of (module, args, kwargs, message substring)
CASES = {
    "check_quat": [("quaternion", ([1, 2, 3],), {},
                    "expected `quat` to have shape (..., 4), got (3,)")],
    "check_finite": [("quaternion", (np.array([[1.0, NAN]]), "x"), {}, "`x` is not finite")],
    "check_shape": [("quaternion", ([1, 2], (3,), "v"), {},
                     "expected `v` to have shape (..., 3), got (2,)"),
                    ("quaternion", (["a", "b", "c"], (3,), "v"), {}, "array of numbers")],
    "quat_normalize": [("quaternion", ([0, 0, 0, 0],), {}, "zero")],
    "quat_multiply": [("quaternion", ([1, 0, 0, INF], [1, 0, 0, 0]), {}, "`p` is not finite"),
                      ("quaternion", (np.ones((2, 4)), np.ones((3, 4))), {}, "do not broadcast"),
                      ("quaternion", ([1e200, 0, 0, 0], [1e200, 0, 0, 0]), {}, "overflows")],
    "quat_conjugate": [("quaternion", ([1, 2, 3],), {}, "got (3,)")],
    "quat_inverse": [("quaternion", ([NAN, 0, 0, 0],), {}, "not finite")],
    "quat_canonical": [("quaternion", ([1, 2, 3],), {},
                        "expected `q` to have shape (..., 4), got (3,)"),
                       ("quaternion", ([1, NAN, 0, 0],), {}, "not finite")],
    "quat_rotate": [("quaternion", ([1, 0, 0, 0], [1, 2]), {}, "shape (..., 3)"),
                    ("quaternion", (np.ones((2, 4)), np.ones((3, 3))), {}, "do not broadcast")],
    "quat_xyzw_from_wxyz": [("quaternion", ([1, 2, 3],), {}, "got (3,)")],
    "quat_wxyz_from_xyzw": [("quaternion", ("abcd",), {}, "array of numbers")],
    "input_tolerance": [("matrix", ("six",), {}, "array of numbers")],
    "matrix_from_quat": [("matrix", (np.zeros(4),), {}, "zero")],
    "quat_from_matrix": [("matrix", (2 * np.eye(3),), {}, "not orthonormal"),
                         ("matrix", (np.full((3, 3), INF),), {}, "not finite")],
    "check_rotation_matrix": [("matrix", (np.ones(3),), {}, "shape (..., 3, 3)"),
                              ("matrix", (1e200 * np.eye(3),), {}, "too large")],
    "orthonormal_error": [("matrix", (np.ones((2, 2)),), {}, "shape (..., 3, 3)"),
                          ("matrix", (np.full((3, 3), NAN),), {}, "not finite")],
    "nearest_rotation": [("matrix", (np.full((3, 3), NAN),), {}, "not finite")],
    "quat_from_axis_angle": [("axis_angle", ([0, 0, 0], 1.0), {}, "zero length"),
                             ("axis_angle", ([1, 0, 0], NAN), {}, "not finite"),
                             ("axis_angle", (np.ones((2, 3)), np.ones(3)), {}, "do not broadcast")],
    "axis_angle_from_quat": [("axis_angle", ([1, 2, 3],), {}, "got (3,)")],
    "quat_from_rotvec": [("axis_angle", ([INF, 0, 0],), {}, "not finite"),
                         ("axis_angle", ([1e308, 1e308, 0],), {}, "overflows")],
    "rotvec_from_quat": [("axis_angle", ([0, 0, 0, 0],), {}, "zero")],
    "matrix_from_axis_angle": [("axis_angle", ([1, 0], 1.0), {}, "shape (..., 3)")],
    "axis_angle_from_matrix": [("axis_angle", (-np.eye(3),), {}, "det")],
    "matrix_from_rotvec": [("axis_angle", ([1, 2],), {}, "shape (..., 3)")],
    "rotvec_from_matrix": [("axis_angle", (np.full((3, 3), NAN),), {}, "not finite")],
    "parse_seq": [("euler", ("xyq",), {}, "")],
    "quat_from_euler": [("euler", ([1, 2], "xyz"), {}, "shape (..., 3)")],
    "matrix_from_euler": [("euler", ([NAN, 0, 0], "xyz"), {}, "not finite")],
    "euler_from_quat": [("euler", ([0, 0, 0, 0], "xyz"), {}, "zero")],
    "euler_from_matrix": [("euler", (2 * np.eye(3), "xyz"), {}, "not orthonormal")],
    "slerp": [("slerp", ([1, 0, 0, 0], [0, 1, 0, 0], NAN), {}, "`t` is not finite"),
              ("slerp", (np.ones((2, 4)), np.ones((3, 4)), 0.5), {}, "do not broadcast"),
              ("slerp", ([1, 0, 0, 0], [0, 0, 0, 0], 0.5), {}, "zero")],
    "slerp_path": [("slerp", ([1, 2, 3], [1, 0, 0, 0], [0.5]), {}, "got (3,)")],
    "convert_rotations": [("registry", ([[1, 2]], "euler", "quat", C), {}, "rows of 3 values"),
                          ("registry", ([[1e308, 1e308, 0]], "rotvec", "quat", C), {}, "overflows"),
                          ("registry", ([[1, 2, 3]], "eular", "quat", C), {}, "unknown")],
    "input_deviation": [("registry", (np.ones((2, 3)), "quat", C), {}, "shape (..., 4)")],
    "explain_rotation": [("dialects", ([1, 2], "quat", C), {}, "expected 4 values")],
    "convert_fields": [("stream", (np.array([1.0, 2.0]), ["1", "2"], "quat", "matrix", C), {},
                        "rows of 4 values")],
    "fields_tolerance": [("stream", ("1 2 3",), {}, "sequence of strings")],
    "convert_stream": [("stream", None, {}, "expected 4 numbers (w x y z), got 2")],
    "matrix_from_euler_or_quat": [("spec", ([1, 2, 3], [1, 0, 0, 0]), {}, "not both"),
                                  ("spec", (None, [0, 0, 0, 0]), {}, "zero")],
}  # fmt: skip


def public_functions() -> set[str]:
    names = set()
    for mod_name in MODULES:
        mod = importlib.import_module(f"xformtree.rotation.{mod_name}")
        for name in mod.__all__:
            obj = getattr(mod, name)
            if callable(obj) and not isinstance(obj, type):
                names.add(name)
    return names


def test_every_public_function_is_listed():
    assert public_functions() == set(CASES)


@pytest.mark.parametrize(
    "name,case",
    [(n, c) for n, cases in CASES.items() for c in cases],
    ids=[f"{n}-{i}" for n, cases in CASES.items() for i in range(len(cases))],
)
def test_bad_input_raises_xformtree_error(name, case):
    mod_name, args, kwargs, message = case
    func = getattr(importlib.import_module(f"xformtree.rotation.{mod_name}"), name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning escapes while refusing
        with pytest.raises(XformtreeError) as info:
            if name == "convert_stream":
                stream(b"1 2\n")
            else:
                func(*args, **kwargs)
    assert message in info.value.message, info.value.message
    if name == "convert_stream":
        assert str(info.value).startswith("<stdin>:1: ")


def test_huge_but_finite_inputs_still_work():
    """Validation refuses what is broken, not what is merely large: checked by hand."""
    from xformtree.rotation.axis_angle import quat_from_axis_angle
    from xformtree.rotation.quaternion import quat_inverse, quat_normalize

    q = np.array([1e300, 1e300, 0.0, 0.0])
    np.testing.assert_allclose(quat_normalize(q), [2**-0.5, 2**-0.5, 0, 0], rtol=1e-15)
    # q⁻¹ = conj(q)/|q|² = (1e300, -1e300, 0, 0) / 2e600 = (5e-301, -5e-301, 0, 0)
    np.testing.assert_allclose(quat_inverse(q), [5e-301, -5e-301, 0, 0], rtol=1e-15)
    tiny = quat_inverse([1e-300, 0, 0, 0])
    np.testing.assert_allclose(tiny, [1e300, 0, 0, 0], rtol=1e-15)
    # 90° about a huge x axis: (cos 45°, sin 45°, 0, 0)
    np.testing.assert_allclose(
        quat_from_axis_angle([1e308, 0, 0], np.pi / 2), [2**-0.5, 2**-0.5, 0, 0], atol=1e-15
    )
