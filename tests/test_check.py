"""``xformtree.scene.check`` and ``xft check``: errors vs warnings, locations, exit codes.

Each fixture states what is wrong with it; the thresholds (0.1° from a gimbal lock) are
SPEC-level numbers written out here, and the expected locations are found in the fixture
text by the test itself.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from xformtree.scene.check import check_scene

XFT = Path(sys.executable).with_name("xft")
ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data" / "cli"
TIMEOUT = 60


def xft(*args: str) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run([str(XFT), *args], capture_output=True, text=True, timeout=TIMEOUT)
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


def frame_lines(path: Path) -> dict[str, range]:
    """name -> the lines (1-based) of that frame's entry, read from the fixture text."""
    lines = path.read_text().splitlines()
    starts = [(i + 1, ln.split("#")[0].split("name:")[1].split(",")[0].strip().rstrip("}"))
              for i, ln in enumerate(lines) if "name:" in ln.split("#")[0]]  # fmt: skip
    out = {}
    for k, (line, name) in enumerate(starts):
        end = starts[k + 1][0] if k + 1 < len(starts) else len(lines) + 1
        out[name] = range(line, end)
    return out


# --- library: the gimbal-lock rule -------------------------------------------------------

GIMBAL_SCENE = """\
frames:
  - {name: tb_near, rotate: [0, 89.95, 0]}
  - {name: tb_far, rotate: [0, 89.8, 0]}
  - {name: tb_negative, rotate: [0, -90.05, 0]}
  - {name: tb_wrapped, rotate: [0, 270, 0]}
  - {name: xzy_middle_is_z, rotate: [0, 0, 90], rotate_order: xzy}
  - {name: xzy_y_is_outer, rotate: [0, 90, 0], rotate_order: xzy}
  - name: op_zyx
    ops: [{rotate_zyx: [0, 90, 0]}]
  - name: proper_zero
    ops: [{euler: {angles: [30, 0.05, 10], seq: ZXZ}}]
  - name: proper_pi
    ops: [{euler: {angles: [30, 179.95, 10], seq: zxz}}]
  - name: proper_ok
    ops: [{euler: {angles: [30, 90, 10], seq: ZXZ}}]
  - name: tait_bryan_euler
    ops: [{euler: {angles: [10, -90, 10], seq: XYZ}}]
  - name: single_axis
    ops: [{rotate_y: 90}]
"""


def test_gimbal_lock_inputs_within_a_tenth_of_a_degree(tmp_path):
    scene = tmp_path / "gimbal.yaml"
    scene.write_text(GIMBAL_SCENE)
    found = check_scene(scene)
    flagged = {f.frame.rsplit("/", 1)[1] for f in found if f.code == "gimbal-lock"}
    assert flagged == {
        "tb_near", "tb_negative", "tb_wrapped", "xzy_middle_is_z", "op_zyx",
        "proper_zero", "proper_pi", "tait_bryan_euler",
    }  # fmt: skip
    assert all(f.severity == "warning" for f in found), found
    lines = frame_lines(scene)
    for f in found:
        assert f.file == str(scene) and f.line in lines[f.frame.rsplit("/", 1)[1]], f


def test_load_error_is_one_error_with_its_location(tmp_path):
    scene = tmp_path / "dup.yaml"
    scene.write_text("frames:\n  - {name: a}\n  - {name: a}\n")
    (f,) = check_scene(scene)
    assert f.severity == "error" and f.file == str(scene) and f.line == 3, f
    (g,) = check_scene(tmp_path / "absent.yaml")
    assert g.severity == "error" and "absent.yaml" in g.location()


# --- xft check ---------------------------------------------------------------------------


def test_clean_scene_exits_0():
    res = xft("check", str(DATA / "check_clean.yaml"))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "ok, no findings" in res.stdout
    assert "degrees" in res.stdout  # the conventions it used


def test_warnings_only_exit_0_each_at_its_frame():
    path = DATA / "check_warn.yaml"
    doc = json.loads(xft("check", str(path), "--format", "json").stdout)
    assert doc["errors"] == 0 and doc["warnings"] == len(doc["findings"])
    codes = {}
    for f in doc["findings"]:
        codes.setdefault(f["frame"].lstrip("/"), set()).add(f["code"])
    assert codes == {
        "sheared": {"shear"},
        "mirror": {"mirror"},
        "near_lock": {"gimbal-lock"},
        "proper_lock": {"gimbal-lock"},
        "unnormalized": {"non-unit-quaternion"},
        "typed": {"non-orthonormal"},
    }
    lines = frame_lines(path)
    for f in doc["findings"]:
        assert f["file"] == str(path) and f["line"] in lines[f["frame"].lstrip("/")], f
    res = xft("check", str(path))
    assert res.returncode == 0
    out = res.stdout.splitlines()
    assert all(": warning: " in line for line in out[:-2])
    assert out[-2].endswith("0 errors, 6 warnings")
    shear = next(line for line in out if "shear" in line)
    assert shear.startswith(f"{path}:{lines['sheared'][0] + 2}:")  # the shear op's line


@pytest.mark.parametrize(
    "name, needle",
    [
        ("cycle.yaml", "cycle"),
        ("missing_mesh.yaml", "no_such_file.obj"),
        ("bad_yaml.yaml", ""),
    ],
)
def test_errors_exit_1_with_location(name, needle):
    path = DATA / name
    res = xft("check", str(path))
    assert res.returncode == 1, res.stdout + res.stderr
    errors = [line for line in res.stdout.splitlines() if ": error: " in line]
    assert len(errors) == 1 and needle in errors[0], res.stdout
    loc = errors[0].split(": error: ")[0]
    file, line, col = loc.rsplit(":", 2)
    assert file == str(path) and int(line) >= 1 and int(col) >= 1
    assert "1 error" in res.stdout.splitlines()[-2]


def test_check_me_sample():
    path = ROOT / "samples" / "check_me.yaml"
    if not path.exists():
        pytest.skip("samples/check_me.yaml")
    res = xft("check", str(path))
    assert res.returncode == 1
    findings = [line for line in res.stdout.splitlines() if ": error: " in line or
                ": warning: " in line]  # fmt: skip
    errors = [f for f in findings if ": error: " in f]
    assert len(errors) == 1 and "missing.obj" in errors[0]
    lines = frame_lines(path)
    for name in ("typed_rotation", "sheared", "mirrored", "gimbal", "unnormalized"):
        hits = [f for f in findings if f"/crate/{name}:" in f and ": warning: " in f]
        assert hits, (name, res.stdout)
        line = int(hits[0].split(":")[1])
        assert line in lines[name], (name, hits[0])
