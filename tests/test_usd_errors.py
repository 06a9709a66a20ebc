"""Bad USD input (docs/reference.md, "Running it" and "OpenUSD stages") and ``check`` on USD.

- A file that is not a stage, a layer that fails to parse, an invalid or non-invertible
  op: XformtreeError ``FILE: /prim: …`` (or USD's FILE:LINE:COL for a parse error), exit 1
  on the command line, no traceback, none of USD's own diagnostics on stderr.
- What USD only warns about and composes around (a missing sublayer, reference or payload,
  an xformOpOrder entry without an attribute): Scene.findings, the command succeeds with
  exactly USD's result (UsdGeom.XformCache is the oracle), ``check`` reports an error.
- ``check``'s USD warnings, each on a stage made for it, and on the real stages whose
  SOURCES.md row names the case.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pxr")
from pxr import Gf, Usd, UsdGeom  # noqa: E402

from xformtree.errors import XformtreeError  # noqa: E402
from xformtree.io.usd.read import load_usd_scene  # noqa: E402
from xformtree.scene.check import check_scene  # noqa: E402

REAL = Path(__file__).resolve().parent / "data" / "usd" / "real"
XFT = Path(sys.executable).with_name("xft")
USD_NOISE = ("Warning: in", "Error in", "Coding Error", "pxrInternal", "Runtime Error")


def xft(*args: str) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run([str(XFT), *args], capture_output=True, text=True, timeout=120)
    assert "Traceback" not in proc.stderr, proc.stderr
    for noise in USD_NOISE:  # USD's diagnostics are captured, never dumped
        assert noise not in proc.stderr, proc.stderr
    return proc


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def usd_worlds(file: Path, paths: list[str], time: float | None = None) -> np.ndarray:
    stage = Usd.Stage.Open(str(file))
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else Usd.TimeCode(time))
    return np.array(
        [np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(p))).T for p in paths]
    )


HEADER = '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'


# --- files that are not stages, layers that do not parse ---------------------------------------


@pytest.mark.parametrize(
    ("name", "content"),
    [
        ("text.usda", b"hello, not a layer\n"),
        ("garbage.usdc", b"PXR-USDC\x00\x01 not a crate"),
        ("yaml.usd", b"frames:\n  - name: a\n"),
        ("empty.usda", b""),
        ("zip.usdz", b"PK\x03\x04 not a zip"),
    ],
)
def test_not_a_stage(tmp_path, name, content):
    file = tmp_path / name
    file.write_bytes(content)
    with pytest.raises(XformtreeError) as info:
        load_usd_scene(file)
    assert info.value.file == str(file)
    res = xft("world", str(file))
    assert res.returncode == 1
    assert res.stderr.startswith(f"xformtree: error: {file}: "), res.stderr
    assert res.stdout == ""


def test_parse_error_names_usds_file_line_col(tmp_path):
    file = write(
        tmp_path / "broken.usda",
        HEADER + 'def Xform "A"\n{\n    double3 xformOp:translate = (1, 2, 3\n}\n',
    )
    with pytest.raises(XformtreeError) as info:
        load_usd_scene(file)
    # USD's parser stops at the "}" on line 9, column 1 (the tuple is not closed)
    assert (info.value.file, info.value.line, info.value.col) == (str(file), 9, 1)
    assert "parse error" in info.value.message and "pxrInternal" not in info.value.message
    res = xft("tree", str(file))
    assert res.returncode == 1
    assert res.stderr.startswith(f"xformtree: error: {file}:9:1: parse error"), res.stderr


def test_sublayer_that_fails_to_parse_is_a_finding_at_its_line(tmp_path):
    bad = write(tmp_path / "bad.usda", '#usda 1.0\ndef Xform "B" {\n    double x = \n}\n')
    root = write(tmp_path / "root.usda", "#usda 1.0\n(\n    subLayers = [@bad.usda@]\n)\n")
    scene = load_usd_scene(root)  # USD composes the stage without it, and so do we
    assert len(scene) == len(list(Usd.Stage.Open(str(root)).Traverse())) == 0
    # USD's parser reports line 3, where the value after `double x =` is missing
    [f] = [f for f in scene.findings if f.code == "unreadable-layer"]
    assert (f.file, f.line) == (str(bad), 3)
    result = check_scene(root)
    assert ("error", "unreadable-layer", str(bad), 3) in [
        (f.severity, f.code, f.file, f.line) for f in result
    ]


def test_missing_file_is_an_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_usd_scene(tmp_path / "nope.usda")
    res = xft("world", str(tmp_path / "nope.usda"))
    assert res.returncode == 1 and "xformtree: error:" in res.stderr


# --- ops USD cannot compute ------------------------------------------------------------------


def test_non_invertible_invert_op_is_an_error_for_that_prim(tmp_path):
    file = write(
        tmp_path / "inv.usda",
        HEADER + 'def Xform "A"\n{\n    def Xform "B"\n    {\n'
        "        float3 xformOp:scale = (0, 1, 1)\n"
        '        uniform token[] xformOpOrder = ["!invert!xformOp:scale"]\n    }\n}\n',
    )
    scene = load_usd_scene(file)  # the other prims are read
    [(i, message)] = scene.frame_errors().items()
    assert scene.path(i) == "/A/B"
    assert "!invert!xformOp:scale" in message and "singular" in message
    res = xft("world", str(file), "--format", "json")
    assert res.returncode == 1
    assert [f["path"] for f in json.loads(res.stdout)["frames"]] == ["/A"]
    assert res.stderr.startswith(f"xformtree: error: {file}: 1 prim whose local"), res.stderr
    assert "/A/B: !invert!xformOp:scale" in res.stderr
    assert any(f.severity == "error" and f.frame == "/A/B" for f in check_scene(file))


def test_non_invertible_transform_op(tmp_path):
    file = write(
        tmp_path / "inv_m.usda",
        HEADER + 'def Xform "M"\n{\n'
        "    matrix4d xformOp:transform = ( (1, 0, 0, 0), (0, 0, 0, 0), (0, 0, 1, 0), "
        "(0, 0, 0, 1) )\n"
        '    uniform token[] xformOpOrder = ["!invert!xformOp:transform"]\n}\n',
    )
    [(i, message)] = load_usd_scene(file).frame_errors().items()
    assert i == 0 and "invert" in message.lower()


def test_invert_singular_only_at_some_time(tmp_path):
    file = tmp_path / "anim_inv.usda"
    stage = Usd.Stage.CreateNew(str(file))
    x = UsdGeom.Xform.Define(stage, "/A")
    s = x.AddScaleOp(isInverseOp=True)
    s.GetAttr().Set(Gf.Vec3f(1, 1, 1))
    s.GetAttr().Set(Gf.Vec3f(1, 1, 1), 0.0)
    s.GetAttr().Set(Gf.Vec3f(0, 1, 1), 10.0)
    stage.Save()
    scene = load_usd_scene(file)
    np.testing.assert_allclose(scene.world(), usd_worlds(file, ["/A"]))
    np.testing.assert_allclose(scene.world(5.0), usd_worlds(file, ["/A"], 5.0))
    assert scene.frame_errors() == scene.frame_errors(5.0) == {}
    [message] = scene.frame_errors(10.0).values()
    assert "singular" in message and "(0, 1, 1)" in message


def test_invalid_op_type_names_the_prim(tmp_path):
    file = write(
        tmp_path / "badop.usda",
        HEADER + 'def Xform "A"\n{\n    double3 xformOp:wobble = (1, 2, 3)\n'
        '    uniform token[] xformOpOrder = ["xformOp:wobble"]\n}\n',
    )
    with pytest.raises(XformtreeError) as info:
        load_usd_scene(file)
    assert (info.value.file, info.value.prim) == (str(file), "/A")
    assert "wobble" in info.value.message


# --- what USD only warns about ------------------------------------------------------------------


@pytest.fixture
def dangling(tmp_path) -> Path:
    """A missing sublayer, reference and payload, and an xformOpOrder entry without an
    attribute: USD composes around all four."""
    return write(
        tmp_path / "dangling.usda",
        '#usda 1.0\n(\n    upAxis = "Z"\n    metersPerUnit = 0.01\n'
        "    subLayers = [@missing_sub.usda@]\n)\n"
        'def Xform "A" (\n    references = @missing_ref.usda@</X>\n)\n{\n'
        "    double3 xformOp:translate = (1, 2, 3)\n"
        '    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX:gone"]\n'
        '    def Xform "P" (\n        payload = @missing_payload.usda@</Y>\n    )\n    {\n'
        "        double xformOp:rotateZ = 90\n"
        '        uniform token[] xformOpOrder = ["xformOp:rotateZ"]\n    }\n}\n',
    )


def test_dangling_references_are_findings_with_usds_result(dangling):
    scene = load_usd_scene(dangling)
    codes = sorted(f.code for f in scene.findings)
    assert codes == [
        "missing-op-attribute",
        "missing-payload",
        "missing-reference",
        "missing-sublayer",
    ]
    for f in scene.findings:
        assert f.file == str(dangling) and "pxrInternal" not in f.message
    by_code = {f.code: f for f in scene.findings}
    assert by_code["missing-op-attribute"].frame == "/A"
    assert "xformOp:rotateX:gone" in by_code["missing-op-attribute"].message
    # exactly USD's result: the missing op is skipped
    np.testing.assert_allclose(scene.world(), usd_worlds(dangling, ["/A", "/A/P"]), atol=1e-12)
    np.testing.assert_allclose(scene.world_of("/A")[:3, 3], [1, 2, 3])  # by hand
    assert [op.status for op in scene.frames[0].ops] == ["ok", "missing"]


def test_dangling_references_command_succeeds_quietly_about_usd(dangling):
    res = xft("world", str(dangling), "--format", "json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    got = np.array([f["matrix"] for f in doc["frames"]])
    np.testing.assert_allclose(got, usd_worlds(dangling, ["/A", "/A/P"]), atol=1e-12)


def test_dangling_references_are_printed_as_warnings(dangling):
    res = xft("world", str(dangling))
    assert res.returncode == 0
    warnings = [ln for ln in res.stderr.splitlines() if ln.startswith("xformtree: warning: ")]
    assert len(warnings) == 4, res.stderr
    assert any("missing_sub.usda" in w for w in warnings)


def test_check_reports_dangling_references_as_errors(dangling):
    res = xft("check", str(dangling))
    assert res.returncode == 1, res.stdout
    errors = [ln for ln in res.stdout.splitlines() if ": error: " in ln]
    assert len(errors) == 4, res.stdout
    assert f"{dangling}: error: /A: USD: Unable to get attribute" in res.stdout


# --- check's USD warnings ---------------------------------------------------------------------


def check_codes(file: Path | str, time: float | None = None) -> list[tuple[str, str, str | None]]:
    return [(f.severity, f.code, f.frame) for f in check_scene(file, time)]


def test_check_clean_stage(tmp_path):
    file = tmp_path / "clean.usdc"
    stage = Usd.Stage.CreateNew(str(file))
    UsdGeom.SetStageUpAxis(stage, "Z")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    x = UsdGeom.Xform.Define(stage, "/A")
    UsdGeom.XformCommonAPI(x).SetXformVectors(
        (1, 2, 3),
        (10, 20, 30),
        (1, 1, 1),
        (0, 1, 0),
        UsdGeom.XformCommonAPI.RotationOrderXYZ,
        Usd.TimeCode.Default(),
    )
    stage.Save()
    assert check_codes(file) == []
    res = xft("check", str(file), "--format", "json")
    assert res.returncode == 0 and json.loads(res.stdout)["findings"] == []


def test_check_usd_warnings(tmp_path):
    file = tmp_path / "suspicious.usda"
    stage = Usd.Stage.CreateNew(str(file))  # no upAxis, no metersPerUnit
    a = UsdGeom.Xform.Define(stage, "/reset_late")
    a.AddTranslateOp(opSuffix="a").Set(Gf.Vec3d(1, 0, 0))
    a.AddTranslateOp(opSuffix="b").Set(Gf.Vec3d(0, 1, 0))
    a.GetXformOpOrderAttr().Set(["xformOp:translate:a", "!resetXformStack!", "xformOp:translate:b"])
    b = UsdGeom.Xform.Define(stage, "/lone_invert")
    b.AddTranslateOp(opSuffix="pivot").GetAttr().Set(Gf.Vec3d(1, 2, 3))
    b.GetXformOpOrderAttr().Set(["!invert!xformOp:translate:pivot"])
    c = UsdGeom.Xform.Define(stage, "/lone_pivot")
    c.AddTranslateOp(opSuffix="pivot").Set(Gf.Vec3d(1, 2, 3))
    c.AddRotateYOp().Set(30.0)
    d = UsdGeom.Xform.Define(stage, "/animated_matrix")
    m = d.AddTransformOp()
    m.Set(Gf.Matrix4d(1), 0.0)
    m.Set(Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(0, 0, 1), 90)), 10.0)
    e = UsdGeom.Xform.Define(stage, "/only_samples")
    r = e.AddRotateXOp()
    r.Set(0.0, 0.0)
    r.Set(45.0, 1.0)
    f = UsdGeom.Xform.Define(stage, "/non_unit")
    f.AddOrientOp().Set(Gf.Quatf(0.5, 0.5, 0, 0))
    stage.Save()
    found = check_codes(file)
    assert ("warning", "missing-up-axis", None) in found
    assert ("warning", "missing-meters-per-unit", None) in found
    assert ("warning", "reset-not-first", "/reset_late") in found
    assert ("warning", "unmatched-invert", "/lone_invert") in found
    assert ("warning", "unmatched-pivot", "/lone_pivot") in found
    assert ("warning", "time-sampled-transform", "/animated_matrix") in found
    assert ("warning", "no-default-value", "/animated_matrix") in found
    assert ("warning", "no-default-value", "/only_samples") in found
    assert ("warning", "non-unit-quaternion", "/non_unit") in found
    assert len(found) == 9, found
    # at a time the same authored facts are reported, and the ops are checked at that time:
    # halfway between identity and Rz(90°), the entry-by-entry interpolated matrix is not
    # a rotation (USD's quirk the time-sampled-transform warning is about)
    at_5 = check_codes(file, 5.0)
    assert sorted(set(at_5) - set(found)) == [("warning", "non-orthonormal", "/animated_matrix")]
    assert len(at_5) == 10
    res = xft("check", str(file))
    assert res.returncode == 0, res.stdout  # warnings only
    assert f"{file}: warning: /reset_late: !resetXformStack! is entry 2" in res.stdout


REAL_CHECKS = {
    "lighttransport/tinyusdz/tests/usda/fail-case/resetxformstack-invalid-order.usda": (
        "reset-not-first"
    ),
    "lighttransport/tinyusdz/tests/usdc/xform-002.usdc": "unmatched-pivot",
    "PixarAnimationStudios/OpenUSD/pxr/usdImaging/bin/testusdview/testenv/"
    "testUsdviewAnimatedBounds/test.usda": "no-default-value",
    "PixarAnimationStudios/OpenUSD/pxr/usd/usdGeom/testenv/testUsdGeomBBoxCache/"
    "cubeSbdv_instanced.usda": "missing-up-axis",
}


@pytest.mark.parametrize("root", sorted(REAL_CHECKS))
def test_check_real_stages(root):
    codes = {code for _, code, _ in check_codes(REAL / root)}
    assert REAL_CHECKS[root] in codes
    assert not any(sev == "error" for sev, _, _ in check_codes(REAL / root))
