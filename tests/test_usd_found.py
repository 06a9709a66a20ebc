"""USD as it is found (docs/reference.md, "OpenUSD stages"): stages that USD composes load,
what USD cannot evaluate is refused or reported per prim, and every world matrix is
UsdGeom.XformCache's (the independent reference), through the installed ``xft``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pxr")
from pxr import Usd, UsdGeom  # noqa: E402

from xformtree.io.usd.read import load_usd_scene  # noqa: E402
from xformtree.scene.check import check_scene  # noqa: E402

XFT = Path(sys.executable).with_name("xft")
HEADER = '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'


def xft(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run([str(XFT), *args], capture_output=True, text=True, timeout=timeout)
    assert "Traceback" not in proc.stderr, proc.stderr
    assert "pxrInternal" not in proc.stderr and "Warning: in" not in proc.stderr, proc.stderr
    return proc


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def cache_worlds(file: Path, paths: list[str], time: float | None = None) -> np.ndarray:
    stage = Usd.Stage.Open(str(file))
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else Usd.TimeCode(time))
    return np.array(
        [np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(p))).T for p in paths]
    )


def json_worlds(res: subprocess.CompletedProcess[str]) -> dict[str, np.ndarray]:
    assert res.returncode == 0, res.stderr
    return {f["path"]: np.array(f["matrix"]) for f in json.loads(res.stdout)["frames"]}


# --- time rates <= 0 ----------------------------------------------------------------------

ANIMATED = (
    'def Xform "A"\n{\n'
    "    double3 xformOp:translate.timeSamples = { 0: (0, 0, 0), 10: (10, 0, 0) }\n"
    '    uniform token[] xformOpOrder = ["xformOp:translate"]\n}\n'
)


@pytest.mark.parametrize("rate", ["timeCodesPerSecond = 0", "timeCodesPerSecond = -24"])
@pytest.mark.parametrize(
    "command",
    [
        ["world"],
        ["world", "--time", "5"],
        ["tree", "--format", "json"],
        ["explain", "{f}", "/A"],
        ["check"],
    ],
)
def test_non_positive_time_rate_is_refused_without_hanging(tmp_path, rate, command):
    file = write(tmp_path / "rate.usda", f"#usda 1.0\n(\n    {rate}\n)\n" + ANIMATED)
    args = [a.format(f=file) for a in command]
    if "{f}" not in command:
        args.insert(1, str(file))
    res = xft(*args, timeout=30)
    assert res.returncode == 1, (res.stdout, res.stderr)
    out = res.stderr if command[0] != "check" else res.stdout
    assert "timeCodesPerSecond" in out and "> 0" in out, out
    if command[0] == "check":
        assert "1 error" in res.stdout and "ok" not in res.stdout.split(":")[-1]


def test_sublayer_with_zero_time_rate_is_refused(tmp_path):
    # pxr's own GetTimeSamples never returns on this stage: refused before any time query
    sub = write(tmp_path / "sub.usda", "#usda 1.0\n(\n    timeCodesPerSecond = 0\n)\n" + ANIMATED)
    root = write(tmp_path / "root.usda", "#usda 1.0\n(\n    subLayers = [@sub.usda@]\n)\n")
    res = xft("world", str(root), "--time", "5", timeout=30)
    assert res.returncode == 1
    assert res.stderr.startswith(f"xformtree: error: {sub}: timeCodesPerSecond = 0"), res.stderr
    [finding] = check_scene(root)
    assert (finding.severity, finding.file) == ("error", str(sub))


# --- layers USD cannot open ---------------------------------------------------------------

MTLX = """<?xml version="1.0"?>
<materialx version="1.38">
  <standard_surface name="SR_red" type="surfaceshader">
    <input name="base_color" type="color3" value="0.8, 0.1, 0.1" />
  </standard_surface>
  <surfacematerial name="M_red" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_red" />
  </surfacematerial>
</materialx>
"""


@pytest.fixture
def mtlx_stage(tmp_path) -> Path:
    write(tmp_path / "red.mtlx", MTLX)
    return write(
        tmp_path / "ball.usda",
        HEADER + 'def Xform "World"\n{\n'
        "    double3 xformOp:translate = (1, 2, 3)\n"
        "    double xformOp:rotateY = 30\n"
        '    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateY"]\n'
        '    def Scope "Looks" (\n        references = @./red.mtlx@</MaterialX>\n    )\n    {\n'
        '        def Xform "Inside"\n        {\n'
        "            double3 xformOp:scale = (2, 2, 2)\n"
        '            uniform token[] xformOpOrder = ["xformOp:scale"]\n        }\n    }\n'
        '    def Xform "Ball"\n    {\n'
        "        double3 xformOp:translate = (0, 5, 0)\n"
        '        uniform token[] xformOpOrder = ["xformOp:translate"]\n    }\n}\n',
    )


def test_reference_to_mtlx_without_plugin_loads_with_a_warning(mtlx_stage):
    paths = ["/World", "/World/Looks", "/World/Looks/Inside", "/World/Ball"]
    got = json_worlds(xft("world", str(mtlx_stage), "--format", "json"))
    assert sorted(got) == sorted(paths)
    np.testing.assert_allclose(
        np.array([got[p] for p in paths]), cache_worlds(mtlx_stage, paths), atol=1e-12
    )
    res = xft("world", str(mtlx_stage))
    warnings = [ln for ln in res.stderr.splitlines() if ln.startswith("xformtree: warning: ")]
    assert len(warnings) == 1 and "red.mtlx" in warnings[0], res.stderr
    [f] = load_usd_scene(mtlx_stage).findings
    assert f.code == "unreadable-layer" and f.frame == "/World/Looks"


def test_check_reports_the_unreadable_layer_as_an_error(mtlx_stage):
    res = xft("check", str(mtlx_stage))
    assert res.returncode == 1
    [line] = [ln for ln in res.stdout.splitlines() if ": error: " in ln]
    assert "red.mtlx" in line and "/World/Looks" in line


# --- projective matrices ------------------------------------------------------------------

REAL = Path(__file__).resolve().parent / "data" / "usd" / "real"
WEIRD = (
    REAL / "usd-wg/assets/test_assets/schemaTests/usdGeom/transforms/weird_matrix_transform.usda"
)

CUBE = (
    '        def Mesh "cube"\n        {\n'
    "            int[] faceVertexCounts = [3]\n"
    "            int[] faceVertexIndices = [0, 1, 2]\n"
    "            point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]\n        }\n"
)


@pytest.fixture
def projective_stage(tmp_path) -> Path:
    """/P: a transform op Gf.Matrix4d(2.0) (a legal homogeneous 2·I), a child below it;
    /Q: an ordinary translate with a mesh."""
    return write(
        tmp_path / "proj.usda",
        HEADER + 'def Xform "P"\n{\n'
        "    matrix4d xformOp:transform = ( (2, 0, 0, 0), (0, 2, 0, 0), (0, 0, 2, 0), "
        "(0, 0, 0, 2) )\n"
        '    uniform token[] xformOpOrder = ["xformOp:transform"]\n'
        '    def Xform "C"\n    {\n'
        "        double3 xformOp:translate = (1, 2, 3)\n"
        '        uniform token[] xformOpOrder = ["xformOp:translate"]\n' + CUBE + "    }\n}\n"
        'def Xform "Q"\n{\n'
        "    double3 xformOp:translate = (0, 0, 7)\n"
        '    uniform token[] xformOpOrder = ["xformOp:translate"]\n'
        '    def Xform "M"\n    {\n' + CUBE + "    }\n}\n",
    )


@pytest.mark.parametrize("which", ["hand", "weird"])
def test_projective_worlds_are_xformcaches_with_a_warning(projective_stage, which):
    file = projective_stage if which == "hand" else WEIRD
    stage = Usd.Stage.Open(str(file))
    paths = [str(p.GetPath()) for p in stage.Traverse() if p.IsA(UsdGeom.Xformable)]
    res = xft("world", str(file), "--format", "json")
    got = json_worlds(res)
    np.testing.assert_allclose(
        np.array([got[p] for p in paths]), cache_worlds(file, paths), rtol=0, atol=1e-12
    )
    proj = "/P" if which == "hand" else "/World/mesh"
    assert f"{proj}: local matrix is projective" in res.stderr, res.stderr
    if which == "weird":  # USD's row (13, 14, 15, 1) is our last column; its column ours row
        np.testing.assert_array_equal(got[proj][3], [4, 8, 12, 1])
    tree = xft("tree", str(file), "--world", "--format", "json")
    assert tree.returncode == 0, tree.stderr


def test_projective_relative_is_the_full_inverse(projective_stage):
    res = xft("relative", str(projective_stage), "/Q", "/P/C", "--format", "json")
    assert res.returncode == 0, res.stderr
    w_c, w_q = cache_worlds(projective_stage, ["/P/C", "/Q"])
    np.testing.assert_allclose(
        json.loads(res.stdout)["matrix"], np.linalg.inv(w_c) @ w_q, atol=1e-12
    )


def test_points_refuse_a_projective_frame_naming_the_prim(projective_stage):
    proc = subprocess.run(
        [str(XFT), "points", str(projective_stage), "--from", "/P/C", "--to", "/Q"],
        input="1 2 3\n",
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 1 and proc.stdout == ""
    assert proc.stderr.splitlines()[-1].startswith(
        f"xformtree: error: {projective_stage}: /P: its local matrix is projective"
    ), proc.stderr
    ok = subprocess.run(
        [str(XFT), "points", str(projective_stage), "--from", "/Q/M", "--to", "/"],
        input="1 2 3\n",
        capture_output=True,
        text=True,
        timeout=60,
    )
    rows = [ln for ln in ok.stdout.splitlines() if not ln.startswith("#")]
    assert ok.returncode == 0 and [float(x) for x in rows[-1].split()] == [1, 2, 10]


def test_apply_refuses_a_projective_frame_naming_the_prim(projective_stage, tmp_path):
    res = xft("apply", str(projective_stage), "-o", str(tmp_path / "out"))
    assert res.returncode == 1
    assert "/P/C/cube" in res.stderr and "projective" in res.stderr and "(from /P" in res.stderr


# --- prims whose local cannot be computed ---------------------------------------------------

SINGULAR = HEADER + (
    'def Xform "Bad"\n{\n'
    "    float3 xformOp:scale.timeSamples = { 0: (1, 1, 1), 1: (0, 1, 1) }\n"
    '    uniform token[] xformOpOrder = ["!invert!xformOp:scale"]\n'
    '    def Xform "Child"\n    {\n'
    "        double3 xformOp:translate = (1, 0, 0)\n"
    '        uniform token[] xformOpOrder = ["xformOp:translate"]\n    }\n}\n'
    'def Xform "Other"\n{\n'
    "    double3 xformOp:translate.timeSamples = { 0: (0, 0, 0), 1: (5, 0, 0) }\n"
    '    uniform token[] xformOpOrder = ["xformOp:translate"]\n}\n'
)


def test_singular_invert_at_a_time_fails_that_prim_only(tmp_path):
    file = write(tmp_path / "singular.usda", SINGULAR)
    res = xft("world", str(file), "/Other", "--time", "1", "--format", "json")
    assert res.returncode == 1
    got = json_worlds(subprocess.CompletedProcess(res.args, 0, res.stdout, ""))
    np.testing.assert_allclose(got["/Other"], cache_worlds(file, ["/Other"], 1.0)[0])
    np.testing.assert_allclose(got["/Other"][:3, 3], [5, 0, 0])  # by hand
    assert "/Bad: !invert!xformOp:scale" in res.stderr and "singular" in res.stderr
    every = xft("world", str(file), "--time", "1", "--format", "json")
    assert every.returncode == 1
    assert [f["path"] for f in json.loads(every.stdout)["frames"]] == ["/Other"]
    # at time 0.5 every prim computes: XformCache's worlds, exit 0
    half = json_worlds(xft("world", str(file), "--time", "0.5", "--format", "json"))
    paths = ["/Bad", "/Bad/Child", "/Other"]
    np.testing.assert_allclose(
        np.array([half[p] for p in paths]), cache_worlds(file, paths, 0.5), atol=1e-12
    )
    assert xft("check", str(file), "--time", "1").returncode == 1


# --- time ---------------------------------------------------------------------------------


def test_tree_json_marks_time_sampled_prims_animated(tmp_path):
    file = write(tmp_path / "singular.usda", SINGULAR)
    res = xft("tree", str(file), "--format", "json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    stage = Usd.Stage.Open(str(file))
    for f in doc["frames"]:
        varying = UsdGeom.Xformable(stage.GetPrimAtPath(f["path"])).TransformMightBeTimeVarying()
        assert f["keyframed"] is varying, f["path"]
    assert [f["path"] for f in doc["frames"] if f["keyframed"]] == ["/Bad", "/Other"]


def test_time_is_in_the_stages_time_codes(tmp_path):
    # 12 time codes per second: --time 6 is time code 6 (half a second), not 6 seconds
    file = write(
        tmp_path / "tc.usda", SINGULAR.replace("(\n", "(\n    timeCodesPerSecond = 12\n", 1)
    )
    res = xft("world", str(file), "/Other", "--time", "0.5")
    assert res.returncode == 0, res.stderr
    assert "time code 0.5 (12 per second)" in res.stdout.splitlines()[0]
    got = json_worlds(xft("world", str(file), "/Other", "--time", "0.5", "--format", "json"))
    np.testing.assert_allclose(got["/Other"], cache_worlds(file, ["/Other"], 0.5)[0])
    np.testing.assert_allclose(got["/Other"][0, 3], 2.5)  # by hand: halfway from 0 to 5


# --- variants -----------------------------------------------------------------------------


@pytest.fixture
def variant_stage(tmp_path) -> Path:
    """/Ball: variant set size (small: scale 1 and a child /Ball/Extra; big: scale 3),
    selected small; /Ball/Tip: variant set place (up: translate y 1; side: x 1), up."""
    from pxr import Gf

    file = tmp_path / "var.usda"
    s = Usd.Stage.CreateNew(str(file))
    ball = UsdGeom.Xform.Define(s, "/Ball")
    vs = ball.GetPrim().GetVariantSets().AddVariantSet("size")
    for name, k in (("small", 1), ("big", 3)):
        vs.AddVariant(name)
        vs.SetVariantSelection(name)
        with vs.GetVariantEditContext():
            ball.AddScaleOp().Set(Gf.Vec3d(k, k, k))
            if name == "small":
                UsdGeom.Xform.Define(s, "/Ball/Extra").AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    vs.SetVariantSelection("small")
    tip = UsdGeom.Xform.Define(s, "/Ball/Tip")
    vt = tip.GetPrim().GetVariantSets().AddVariantSet("place")
    for name, v in (("up", (0, 1, 0)), ("side", (1, 0, 0))):
        vt.AddVariant(name)
        vt.SetVariantSelection(name)
        with vt.GetVariantEditContext():
            tip.AddTranslateOp().Set(Gf.Vec3d(*v))
    vt.SetVariantSelection("up")
    s.Save()
    return file


def selected_worlds(file: Path, selections: dict[str, tuple[str, str]]) -> dict[str, np.ndarray]:
    """XformCache's worlds with variant selections set through pxr on a session layer."""
    stage = Usd.Stage.Open(str(file))
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        for path, (vset, name) in selections.items():
            stage.GetPrimAtPath(path).GetVariantSets().GetVariantSet(vset).SetVariantSelection(name)
    cache = UsdGeom.XformCache()
    return {
        str(p.GetPath()): np.array(cache.GetLocalToWorldTransform(p)).T
        for p in stage.Traverse()
        if p.IsA(UsdGeom.Xformable)
    }


def test_variant_selections_before_reading(variant_stage):
    before = variant_stage.read_bytes()
    res = xft(
        "world",
        str(variant_stage),
        "--variant",
        "size=big",
        "--variant",
        "/Ball/Tip:place=side",
        "--format",
        "json",
    )
    got = json_worlds(res)
    want = selected_worlds(
        variant_stage, {"/Ball": ("size", "big"), "/Ball/Tip": ("place", "side")}
    )
    assert sorted(got) == sorted(want) == ["/Ball", "/Ball/Tip"]  # /Ball/Extra is in "small"
    for p in want:
        np.testing.assert_allclose(got[p], want[p], atol=1e-12)
    np.testing.assert_allclose(got["/Ball/Tip"][:3, 3], [3, 0, 0])  # by hand: 3·(1, 0, 0)
    assert variant_stage.read_bytes() == before  # the file is not changed
    plain = json_worlds(xft("world", str(variant_stage), "--format", "json"))
    assert sorted(plain) == ["/Ball", "/Ball/Extra", "/Ball/Tip"]


@pytest.mark.parametrize("command", [["tree"], ["check"], ["explain", "/Ball/Tip"]])
def test_every_scene_command_takes_variants(variant_stage, command):
    res = xft(command[0], str(variant_stage), *command[1:], "--variant", "size=big")
    assert res.returncode == 0, res.stderr
    assert "Extra" not in res.stdout


@pytest.mark.parametrize(
    ("variant", "code", "says"),
    [
        ("size=huge", 1, "the set 'size' has big, small"),
        ("nope=x", 1, "no root prim has a variant set 'nope'"),
        ("/Nope:a=b", 1, "/Nope: variant selection '/Nope:a=b': no such prim"),
        ("size", 2, "expected SET=NAME"),
    ],
)
def test_bad_variant_selections(variant_stage, variant, code, says):
    res = xft("world", str(variant_stage), "--variant", variant)
    assert res.returncode == code and says in res.stderr, res.stderr


def test_variants_on_a_yaml_scene_are_refused(tmp_path):
    yml = write(tmp_path / "a.yaml", "frames:\n  a: {}\n")
    res = xft("world", str(yml), "--variant", "size=big")
    assert res.returncode == 1 and "variants: not an option of yaml scenes" in res.stderr


# --- metrics of referenced layers ---------------------------------------------------------


def test_check_reports_referenced_layers_with_other_metrics(tmp_path):
    ref = write(
        tmp_path / "ref_cm.usda",
        '#usda 1.0\n(\n    upAxis = "Z"\n    metersPerUnit = 0.01\n    defaultPrim = "R"\n)\n'
        'def Xform "R"\n{\n    double3 xformOp:translate = (0, 0, 100)\n'
        '    uniform token[] xformOpOrder = ["xformOp:translate"]\n}\n',
    )
    same = write(tmp_path / "ref_m.usda", HEADER + 'def Xform "S"\n{\n}\n')
    root = write(
        tmp_path / "root.usda",
        HEADER + 'def Xform "A" (\n    references = @./ref_cm.usda@\n)\n{\n}\n'
        'def Xform "B" (\n    references = @./ref_m.usda@</S>\n)\n{\n}\n',
    )
    # what USD itself says each layer authors
    metrics = {
        f: (UsdGeom.GetStageUpAxis(s), UsdGeom.GetStageMetersPerUnit(s))
        for f in (ref, same, root)
        for s in [Usd.Stage.Open(str(f))]
    }
    assert metrics[ref] == ("Z", 0.01) and metrics[same] == metrics[root] == ("Y", 1.0)
    res = xft("check", str(root))
    lines = [ln for ln in res.stdout.splitlines() if str(ref) in ln]
    assert len(lines) == 2, res.stdout
    assert any("upAxis Z" in ln and f"root layer {root} Y" in ln for ln in lines)
    assert any("metersPerUnit 0.01" in ln and f"root layer {root} 1" in ln for ln in lines)
    assert str(same) not in res.stdout
    # USD does not convert them: the world is XformCache's, the reference's 100 unscaled
    got = json_worlds(xft("world", str(root), "/A", "--format", "json"))
    np.testing.assert_allclose(got["/A"], cache_worlds(root, ["/A"])[0])
    np.testing.assert_allclose(got["/A"][:3, 3], [0, 0, 100])


# --- PointInstancer instances -------------------------------------------------------------


@pytest.fixture
def instancer_stage(tmp_path) -> Path:
    """/W (translate) / PI (rotateZ 30) with prototypes A (scale 2) and B (translate z 1),
    7 instances: time-sampled positions (0, 10, and a default), non-unit quath
    orientations, scales, protoIndices; /W/After after it."""
    from pxr import Gf, Vt

    file = tmp_path / "pi.usda"
    s = Usd.Stage.CreateNew(str(file))
    UsdGeom.Xform.Define(s, "/W").AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    pi = UsdGeom.PointInstancer.Define(s, "/W/PI")
    pi.AddRotateZOp().Set(30.0)
    a = UsdGeom.Xform.Define(s, "/W/PI/Protos/A")
    a.AddScaleOp().Set(Gf.Vec3f(2, 2, 2))
    b = UsdGeom.Xform.Define(s, "/W/PI/Protos/B")
    b.AddTranslateOp().Set(Gf.Vec3d(0, 0, 1))
    pi.CreatePrototypesRel().SetTargets([a.GetPath(), b.GetPath()])
    UsdGeom.Xform.Define(s, "/W/After").AddTranslateOp().Set(Gf.Vec3d(0, 9, 0))
    rng = np.random.default_rng(7)
    n = 7

    def vec3(rows: np.ndarray) -> Vt.Vec3fArray:
        return Vt.Vec3fArray([Gf.Vec3f(*map(float, v)) for v in rows])

    positions = pi.CreatePositionsAttr()
    positions.Set(vec3(rng.normal(size=(n, 3))))
    for t in (0.0, 10.0):
        positions.Set(vec3(rng.normal(size=(n, 3))), t)
    q = rng.normal(size=(n, 4))
    pi.CreateOrientationsAttr(
        Vt.QuathArray([Gf.Quath(float(r[0]), Gf.Vec3h(*map(float, r[1:]))) for r in q])
    )
    pi.CreateScalesAttr(vec3(rng.uniform(0.5, 2, size=(n, 3))))
    pi.CreateProtoIndicesAttr(Vt.IntArray([int(i) for i in rng.integers(0, 2, n)]))
    s.Save()
    return file


def instancer_worlds(file: Path, time: float | None) -> np.ndarray:
    """pxr's ComputeInstanceTransformsAtTime times the instancer's world (column vectors)."""
    stage = Usd.Stage.Open(str(file))
    tc = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    pi = UsdGeom.PointInstancer(stage.GetPrimAtPath("/W/PI"))
    world = np.array(UsdGeom.XformCache(tc).GetLocalToWorldTransform(pi.GetPrim())).T
    rel = pi.ComputeInstanceTransformsAtTime(tc, tc)
    return np.array([world @ np.array(m).T for m in rel])


@pytest.mark.parametrize("time", [None, 0.0, 2.5, 10.0])
def test_point_instancer_instances_are_frames(instancer_stage, time):
    args = ["world", str(instancer_stage), "--format", "json"]
    if time is not None:
        args += ["--time", str(time)]
    res = xft(*args)
    got = json_worlds(res)
    order = [f["path"] for f in json.loads(res.stdout)["frames"]]
    names = [f"/W/PI/instance_{i}" for i in range(7)]
    # depth-first: the instances after the instancer's own children, before /W/After
    head = ["/W", "/W/PI", "/W/PI/Protos", "/W/PI/Protos/A", "/W/PI/Protos/B"]
    assert order == [*head, *names, "/W/After"]
    want = instancer_worlds(instancer_stage, time)
    np.testing.assert_allclose(np.array([got[p] for p in names]), want, rtol=1e-12, atol=1e-12)
    paths = ["/W", "/W/PI", "/W/PI/Protos/A", "/W/After"]
    np.testing.assert_allclose(
        np.array([got[p] for p in paths]), cache_worlds(instancer_stage, paths, time), atol=1e-12
    )


def test_point_instancer_instance_explains_and_points(instancer_stage):
    res = xft("explain", str(instancer_stage), "/W/PI/instance_3")
    assert res.returncode == 0 and "PointInstancer instance of /W/PI/Protos/" in res.stdout
    want = instancer_worlds(instancer_stage, None)[3]
    proc = subprocess.run(
        [str(XFT), "points", str(instancer_stage), "--from", "/W/PI/instance_3", "--format", "csv"],
        input="1 2 3\n",
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    got = [float(x) for x in proc.stdout.splitlines()[-1].split(",")]
    np.testing.assert_allclose(got, (want @ [1, 2, 3, 1])[:3], rtol=1e-12)
