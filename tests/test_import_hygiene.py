"""Start-up hygiene: ``xft rot``, ``xft --help``, ``xft batch --help`` and ``xft world/tree``
on a YAML scene must not import heavy modules (pxr, trimesh, scipy, matplotlib); a batch of
glTF files in root mode imports none of them either (nor pygltflib), and one of USD files
only pxr.

The console script's entry point (``xformtree_cli.entry``) runs in a fresh interpreter;
afterwards the wrapper prints ``sorted(sys.modules)`` to a side file, so stdout stays the
command's own output.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("pxr", "trimesh", "scipy", "matplotlib", "pygltflib")

WRAPPER = """
import json, sys
out_path, sys.argv = sys.argv[1], ["xft", *sys.argv[2:]]
from xformtree_cli.entry import main
try:
    main()
except SystemExit as e:
    code = e.code
with open(out_path, "w") as f:
    json.dump({"code": code, "modules": sorted(sys.modules)}, f)
"""


def run_entry_point(tmp_path, *args: str) -> tuple[subprocess.CompletedProcess[str], dict]:
    side = tmp_path / "modules.json"
    proc = subprocess.run(
        [sys.executable, "-c", WRAPPER, str(side), *args],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert side.exists(), proc.stderr
    return proc, json.loads(side.read_text())


def heavy_in(modules: list[str]) -> list[str]:
    return [m for m in modules if m.split(".")[0] in HEAVY]


def test_rot_imports_no_heavy_module(tmp_path):
    proc, report = run_entry_point(tmp_path, "rot", "euler", "quat", "90", "0", "0")
    assert proc.stdout == "0.707107 0.707107 0 0\n", proc.stderr
    assert report["code"] == 0
    assert "xformtree.rotation.registry" in report["modules"]  # the hook really saw the run
    assert heavy_in(report["modules"]) == []


@pytest.mark.parametrize("args", [["--help"], ["rot", "--help"], ["batch", "--help"]])
def test_help_imports_no_heavy_module(tmp_path, args):
    proc, report = run_entry_point(tmp_path, *args)
    assert report["code"] == 0 and "Usage:" in proc.stdout
    assert heavy_in(report["modules"]) == []
    if args == ["--help"]:
        assert "numpy" not in report["modules"]  # no command module is loaded for --help


SCENE = str(Path(__file__).resolve().parent / "data" / "cli" / "chain.yaml")


@pytest.mark.parametrize("command", ["world", "tree"])
def test_scene_inspection_imports_no_heavy_module(tmp_path, command):
    proc, report = run_entry_point(tmp_path, command, SCENE)
    assert report["code"] == 0, proc.stderr
    assert "/a/b" in proc.stdout or "└── b" in proc.stdout, proc.stdout
    assert "xformtree.scene.model" in report["modules"]  # the hook really saw a scene load
    assert heavy_in(report["modules"]) == []


def test_the_interrupt_handler_comes_before_any_third_party_import():
    """The console script's first import (the package) already handles Ctrl-C, and the
    entry module itself loads nothing but the standard library."""
    code = (
        "import sys; sys.argv = ['xft']; import signal, xformtree_cli.entry as e; "
        "print(signal.getsignal(signal.SIGINT).__module__, "
        "sorted(m for m in ('click', 'numpy', 'xformtree') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.split(" ", 1) == ["xformtree_cli", "[]\n"], out.stderr


ASSETS = Path(__file__).resolve().parent / "data" / "assets"
CUBE = """#usda 1.0
(
    defaultPrim = "Cube"
)

def Xform "Cube"
{
    def Mesh "geo"
    {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    }
}
"""


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_gltf_root_batch_imports_no_heavy_module(tmp_path, jobs):
    """The glTF root edit reads and writes the files itself: no trimesh, scipy, pxr or
    pygltflib, neither in this process (-j 1) nor before the workers fork (-j 2)."""
    src = tmp_path / "in"
    src.mkdir()
    for name in ("BoxTextured.glb", "BoxInterleaved.glb", "Cameras.gltf"):
        (src / name).write_bytes((ASSETS / name).read_bytes())
    out = tmp_path / "out"
    proc, report = run_entry_point(tmp_path, "batch", str(src), "-o", str(out), "-j", jobs,
                                   "--up-from", "Y", "--up-to", "Z", "--units-from", "cm",
                                   "--units-to", "m", "--mode", "root")  # fmt: skip
    assert report["code"] == 0, proc.stderr
    assert "3 written, 0 skipped, 0 failed" in proc.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in src.iterdir())
    assert "xformtree.assets.gltf_root" in report["modules"]  # the hook saw the edit
    assert heavy_in(report["modules"]) == []


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_usd_root_batch_imports_pxr_only(tmp_path, jobs):
    src = tmp_path / "in"
    src.mkdir()
    (src / "cube.usda").write_text(CUBE)
    proc, report = run_entry_point(tmp_path, "batch", str(src), "-o", str(tmp_path / "out"),
                                   "-j", jobs, "--up-from", "Y", "--up-to", "Z")  # fmt: skip
    assert report["code"] == 0, proc.stderr
    assert "1 written" in proc.stderr
    assert sorted({m.split(".")[0] for m in heavy_in(report["modules"])}) == ["pxr"]
