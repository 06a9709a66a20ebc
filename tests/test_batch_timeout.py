"""``xft batch --timeout S``: a file that takes too long fails alone, its worker is
replaced, nothing of it is left, the batch goes on (real processes, no mocks).

The slow input is a real USD file that takes seconds to open: a root layer of 1,200,000
Xform prims (~43 MB of text; pxr parses and composes every one). The quick inputs are
small glTF files and a small USD stage; their outputs are checked against the inputs
read by trimesh and pxr directly, with the edit's matrix written out here.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

from xformtree.io.atomic import TEMP_MARK

XFT = str(Path(sys.executable).with_name("xft"))
DATA = Path(__file__).resolve().parent / "data" / "assets"
TIMEOUT = 1.5
SLOW_PRIMS = 1_200_000
#: --translate 1,2,3 --scale 2 as a matrix (column vectors).
M = np.array([[2.0, 0, 0, 1], [0, 2, 0, 2], [0, 0, 2, 3], [0, 0, 0, 1]])

CUBE = """#usda 1.0
(
    defaultPrim = "Cube"
)

def Xform "Cube"
{
    double3 xformOp:translate = (5, 0, 0)
    uniform token[] xformOpOrder = ["xformOp:translate"]

    def Mesh "geo"
    {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    }
}
"""


@pytest.fixture(scope="module")
def slow_usda(tmp_path_factory) -> Path:
    """A USD file pxr takes seconds to open (written once for the module, a block of
    prims at a time)."""
    path = tmp_path_factory.mktemp("slow") / "m_slow.usda"
    with path.open("w") as fh:
        fh.write('#usda 1.0\n(\n    defaultPrim = "Root"\n)\n\ndef Xform "Root"\n{\n')
        for start in range(0, SLOW_PRIMS, 100_000):
            stop = min(start + 100_000, SLOW_PRIMS)
            fh.write("".join(f'    def Xform "p{i}"\n    {{\n    }}\n' for i in range(start, stop)))
        fh.write("}\n")
    return path


@pytest.fixture
def inputs(tmp_path, slow_usda) -> Path:
    """Quick files sorted before and after the slow one (names a_… to z_…)."""
    src = tmp_path / "in"
    src.mkdir()
    shutil.copy(DATA / "BoxTextured.glb", src / "a_box.glb")
    shutil.copy(DATA / "BoxInterleaved.glb", src / "b_interleaved.glb")
    shutil.copy(slow_usda, src / "m_slow.usda")
    shutil.copy(DATA / "BoxTextured.glb", src / "x_box.glb")
    (src / "y_cube.usda").write_text(CUBE)
    shutil.copy(DATA / "BoxInterleaved.glb", src / "z_interleaved.glb")
    return src


def points(path: Path) -> np.ndarray:
    """World-space vertices, read by trimesh (glTF) or pxr with UsdGeom.XformCache."""
    if path.suffix == ".usda":
        from pxr import Usd, UsdGeom

        stage = Usd.Stage.Open(str(path))
        out = []
        for prim in stage.Traverse():
            if prim.IsA(UsdGeom.Mesh):
                pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64)
                world = np.array(UsdGeom.XformCache().GetLocalToWorldTransform(prim)).T
                out.append(pts @ world[:3, :3].T + world[:3, 3])
        return np.concatenate(out)
    scene = trimesh.load(str(path), force="scene", process=False)
    out = []
    for node in scene.graph.nodes_geometry:
        world, name = scene.graph[node]
        out.append(np.asarray(scene.geometry[name].vertices) @ world[:3, :3].T + world[:3, 3])
    return np.concatenate(out)


def run(
    src: Path, out: Path, report: Path, *extra: str
) -> tuple[subprocess.CompletedProcess, float]:
    cmd = [XFT, "batch", str(src), "-o", str(out), "--translate", "1,2,3", "--scale", "2",
           "--report", str(report), *extra]  # fmt: skip
    start = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    return proc, time.monotonic() - start


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_file_past_the_timeout_fails_alone_and_the_batch_goes_on(inputs, tmp_path, jobs):
    out, report = tmp_path / "out", tmp_path / "report.json"
    proc, seconds = run(inputs, out, report, "--timeout", f"{TIMEOUT:g}", "-j", jobs)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    files = {Path(f["input"]).name: f for f in json.loads(report.read_text())["files"]}
    slow = files.pop("m_slow.usda")
    assert slow["status"] == "failed"
    assert slow["error"] == f"{inputs / 'm_slow.usda'}: timed out after {TIMEOUT:g} s"
    assert f"m_slow.usda: timed out after {TIMEOUT:g} s" in proc.stderr
    assert {n: f["status"] for n, f in files.items()} == dict.fromkeys(files, "ok")
    assert "5 written, 0 skipped, 1 failed" in proc.stderr
    # the files after the slow one ran in the worker that replaced the killed one
    for name in files:
        got, want = points(out / name), points(inputs / name)
        np.testing.assert_allclose(got, want @ M[:3, :3].T + M[:3, 3], atol=1e-5, err_msg=name)
    left = sorted(p.name for p in out.rglob("*"))
    assert [n for n in left if TEMP_MARK in n or "slow" in n] == []  # nothing partial
    assert seconds < 120  # the slow file was stopped, not waited for


def test_the_slow_input_takes_longer_than_the_timeout_to_parse(slow_usda):
    """What stops the slow file above is the timeout: pxr alone needs longer than it just
    to parse the file (the batch does that and more: compose, edit, write). Parsed in a
    child process, so this one's memory stays small."""
    code = (
        "import sys, time\nfrom pxr import Sdf\nstart = time.monotonic()\n"
        "layer = Sdf.Layer.OpenAsAnonymous(sys.argv[1])\nseconds = time.monotonic() - start\n"
        "print(seconds, len(layer.GetPrimAtPath('/Root').nameChildren))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(slow_usda)],
                          capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    seconds, prims = proc.stdout.split()
    assert int(prims) == SLOW_PRIMS
    assert float(seconds) > TIMEOUT


def test_timeout_is_refused_with_dask_and_must_be_positive(inputs, tmp_path):
    out = tmp_path / "out"
    for extra, words in (
        (["--timeout", "0"], "--timeout"),
        (["--timeout", "-1"], "--timeout"),
        (["--timeout", "5", "--executor", "dask", "--scheduler", "tcp://x:1"], "local executor"),
    ):
        proc = subprocess.run([XFT, "batch", str(inputs), "-o", str(out), *extra],
                              capture_output=True, text=True, timeout=60, check=False)  # fmt: skip
        assert proc.returncode == 2, (extra, proc.stderr)
        assert words in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()
