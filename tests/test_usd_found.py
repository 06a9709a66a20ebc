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
