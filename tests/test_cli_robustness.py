"""What a new user trips on, through the installed ``xft`` in real subprocesses.

Expected values come from scipy, pxr or hand computation written here, never from the
code under test: non-finite results refused, the tool's own rounded output accepted back,
non-unit quaternions warned about once, Ctrl-C at any moment, a closed stdout, numpy's
warnings kept off stderr, huge numbers printed short, and headers that say which time the
numbers are for.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

XFT = Path(sys.executable).with_name("xft")
ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data" / "cli"
CHAIN = str(DATA / "chain.yaml")
ROBOT_USD = ROOT / "samples" / "robot_arm.usda"
TIMEOUT = 60


def xft(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        [str(XFT), *args], input=stdin, capture_output=True, text=True, timeout=TIMEOUT
    )
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


def stderr_lines(proc: subprocess.CompletedProcess[str]) -> list[str]:
    lines = proc.stderr.splitlines()
    for line in lines:  # every message is ours: no raw warning, no source path
        assert line.startswith("xformtree: "), proc.stderr
        assert "RuntimeWarning" not in line and ".py:" not in line, proc.stderr
    return lines


def floats(text: str) -> np.ndarray:
    return np.array([[float(x) for x in line.split()] for line in text.splitlines()])


# --- non-finite results -----------------------------------------------------------------


@pytest.mark.parametrize(
    "args",
    [
        ["rot", "rotvec", "quat", "1e308", "1e308", "0"],
        ["rot", "rotvec", "matrix", "1e308", "-1e308", "1e308"],
        ["rot", "matrix", "quat", "1e200", "0", "0", "0", "1e200", "0", "0", "0", "1e200"],
    ],
)
def test_non_finite_results_are_errors_never_printed(args):
    res = xft(*args)
    assert res.returncode == 1 and res.stdout == ""
    (line,) = stderr_lines(res)
    assert line.startswith("xformtree: error: ") and "nan" not in line


def test_non_finite_result_in_a_stream_is_located_after_the_good_rows():
    res = xft("rot", "rotvec", "quat", stdin="0 0 0\n1e308 1e308 0\n0 0 90\n")
    assert res.returncode == 1
    assert res.stdout == "1 0 0 0\n"
    (line,) = stderr_lines(res)
    assert line.startswith("xformtree: error: <stdin>:2: "), line


def test_huge_axis_gives_a_unit_quaternion():
    res = xft("rot", "axis-angle", "quat", "1e308", "1e308", "1e308", "30")
    assert res.returncode == 0, res.stderr
    want = Rotation.from_rotvec(np.full(3, 1 / np.sqrt(3)) * np.deg2rad(30)).as_quat(
        scalar_first=True
    )
    np.testing.assert_allclose(floats(res.stdout)[0], want, atol=1e-6)


# --- the tool's own rounded output goes back in ---------------------------------------------


@pytest.mark.parametrize("angles", [("8", "8", "8"), ("10", "-73", "140"), ("33.3", "89", "1")])
def test_own_matrix_output_converts_back(angles):
    first = xft("rot", "euler", "matrix", *angles)
    assert first.returncode == 0
    back = xft("rot", "matrix", "quat", stdin=first.stdout)
    assert back.returncode == 0, back.stderr
    assert stderr_lines(back) == []
    want = Rotation.from_euler("xyz", [float(a) for a in angles], degrees=True)
    got = Rotation.from_quat(floats(back.stdout)[0], scalar_first=True)
    assert (got.inv() * want).magnitude() < 1e-5


def test_own_output_stream_converts_back_and_6_decimals_is_not_exact():
    rng = np.random.default_rng(7)
    angles = rng.uniform(-180, 180, size=(300, 3))
    text = "".join(f"{a:.6f} {b:.6f} {c:.6f}\n" for a, b, c in angles)
    mats = xft("rot", "euler", "matrix", stdin=text)
    assert mats.returncode == 0
    m = floats(mats.stdout).reshape(-1, 3, 3)
    # The premise: rounded to 6 decimals, some matrices miss 1e-6 orthonormality.
    err = np.abs(np.einsum("nki,nkj->nij", m, m) - np.eye(3)).max(axis=(1, 2))
    assert (err > 1e-6).any() and (err < 3e-6).all()
    back = xft("rot", "matrix", "euler", stdin=mats.stdout)
    assert back.returncode == 0, back.stderr
    want = Rotation.from_euler("xyz", angles, degrees=True)
    got = Rotation.from_euler("xyz", floats(back.stdout), degrees=True)
    assert ((got.inv() * want).magnitude() < 1e-5).all()


def test_a_6_decimal_matrix_off_by_more_than_its_rounding_is_refused():
    m = Rotation.from_euler("xyz", [8, 8, 8], degrees=True).as_matrix().ravel()
    m[0] += 1e-4
    res = xft("rot", "matrix", "quat", *[f"{v:.6f}" for v in m])
    assert res.returncode == 1
    (line,) = stderr_lines(res)
    assert "not orthonormal" in line and "3e-06" in line and "--orthonormalize" in line


# --- quaternions off unit length ------------------------------------------------------------


def test_non_unit_quaternion_warns_and_is_normalized():
    res = xft("rot", "quat", "matrix", "1", "1", "0", "0")
    assert res.returncode == 0
    (line,) = stderr_lines(res)
    assert line.startswith("xformtree: warning: ") and "normalized" in line
    assert "1.414213562" in line and "--strict" in line
    want = Rotation.from_quat([1, 1, 0, 0], scalar_first=True).as_matrix().ravel()
    np.testing.assert_allclose(floats(res.stdout)[0], want, atol=5e-7)


def test_non_unit_quaternions_in_a_stream_warn_once():
    rows = "1 1 0 0\n0.5 0.5 0.5 0.5\n2 0 0 0\n0 0 0 3\n"
    res = xft("rot", "quat", "rotvec", stdin=rows)
    assert res.returncode == 0
    (line,) = stderr_lines(res)
    assert line.startswith("xformtree: warning: <stdin>:1: ") and "once" in line
    assert len(res.stdout.splitlines()) == 4


def test_strict_refuses_a_non_unit_quaternion():
    res = xft("rot", "quat", "matrix", "1", "1", "0", "0", "--strict")
    assert res.returncode == 1 and res.stdout == ""
    (line,) = stderr_lines(res)
    assert line.startswith("xformtree: error: ") and "unit length" in line


@pytest.mark.parametrize(
    "q,warned",
    [
        (("0.5", "0.5", "0.5", "0.500002"), False),  # |q| - 1 = 2e-6 < 3e-6 (6 decimals)
        (("0.5", "0.5", "0.5", "0.50002"), False),  # 2e-5 < 3e-5 (5 decimals)
        (("0.5", "0.5", "0.5", "0.500010"), True),  # 1e-5 > 3e-6 (6 decimals, zero kept)
        (("1", "1", "0", "0"), True),  # integers are exact: 0.41 > 1e-6
        (("1", "0", "0", "0.0015"), False),  # |q| - 1 = 1.1e-6, but 4 decimals: 3e-4
    ],
)
def test_not_normalized_follows_the_decimals_given(q, warned):
    v = np.array([float(x) for x in q])
    dev = abs(np.linalg.norm(v) - 1)
    decimals = max(len(x.split(".")[1]) if "." in x else -1 for x in q)
    tol = max(1e-6, 3 * 10.0**-decimals) if decimals >= 0 else 1e-6
    assert (dev > tol) == warned, (dev, tol)  # the rule, computed here by hand
    res = xft("rot", "quat", "matrix", *q)
    assert res.returncode == 0
    assert any("normalized" in line for line in stderr_lines(res)) == warned


# --- Ctrl-C ---------------------------------------------------------------------------------


def _interrupt_once(args: list[str], delay: float, cwd: str | None) -> tuple[int, bytes, bytes]:
    proc = subprocess.Popen(
        [str(XFT), *args],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=cwd,
    )
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=TIMEOUT)  # closes stdin only after the signal
    return proc.returncode, out, err


def _before_any_package_code(err: bytes) -> bool:
    """The signal came while Python itself was starting (site, .pth files, the launcher's
    first import): before the package's first line runs, nothing of ours can answer."""
    return b"xformtree" not in err and (
        b"init_import_site" in err or b"KeyboardInterrupt" in err or err == b""
    )


def interrupted(args: list[str], delay: float, cwd: str | None = None) -> tuple[int, bytes, bytes]:
    """SIGINT ``delay`` seconds after the start; retried later (up to 5 times) when it
    landed in Python's own start-up, which takes longer on a loaded machine."""
    for attempt in range(5):
        code, out, err = _interrupt_once(args, delay + 0.1 * attempt, cwd)
        if not (code != 0 and _before_any_package_code(err)):
            break
    return code, out, err


@pytest.mark.parametrize("delay", [0.1, 0.25, 0.5, 0.8, 1.2, 2.0])
def test_ctrl_c_while_pxr_loads_or_stdin_is_read(delay):
    # points loads the USD stage (pxr imports), then waits for rows on stdin.
    args = ["points", str(ROBOT_USD), "--from", "/base/shoulder", "--to", "/base"]
    code, out, err = interrupted(args, delay)
    assert code == 130, err
    assert err == b"xformtree: interrupted\n"  # one line, no traceback, no blank line
    header = b"# points (w = 1: A\xc2\xb7p + t) from /base/shoulder to /base; column vectors; "
    assert out in (b"", header + b"time: USD default time code (time samples not used)\n")


@pytest.mark.parametrize("delay", [0.1, 0.3])
def test_ctrl_c_early_in_rot(delay):
    code, out, err = interrupted(["rot", "euler", "quat"], delay)
    assert (code, out, err) == (130, b"", b"xformtree: interrupted\n")


@pytest.mark.parametrize("delay", [0.3, 0.9, 1.5])
def test_ctrl_c_in_a_parallel_batch_leaves_only_complete_files(tmp_path, delay):
    import trimesh

    src = DATA.parent / "meshes" / "real" / "mikedh" / "trimesh" / "models" / "multibody.stl"
    ref = trimesh.load(src, force="mesh")
    (tmp_path / "in").mkdir()
    for i in range(60):
        (tmp_path / "in" / f"m{i}.stl").write_bytes(src.read_bytes())
    args = ["batch", "in/*.stl", "-o", "out", "-j", "2", "--translate", "1,2,3"]
    code, out, err = interrupted(args, delay, cwd=str(tmp_path))
    assert b"Traceback" not in err
    if code == 130:
        assert err.endswith(b"xformtree: interrupted\n"), err
        assert b"\n\n" not in err and not err.startswith(b"\n")
    elif code == -signal.SIGINT:
        # The run had finished and was shutting down: the default action (a shell shows
        # status 130 too), after the complete summary.
        assert err.endswith(b" failed (output folder out)\n"), err
    else:
        assert code == 0, err  # finished before the signal
    time.sleep(0.5)  # workers that were mid-file finish it or go
    written = sorted((tmp_path / "out").glob("*.stl")) if (tmp_path / "out").exists() else []
    for path in written:  # every visible output is complete: the translated input
        mesh = trimesh.load(path, force="mesh")
        np.testing.assert_allclose(mesh.vertices, ref.vertices + [1, 2, 3], atol=1e-4)


# --- closed stdout, numpy warnings, huge numbers ----------------------------------------------


@pytest.mark.parametrize("args", ["rot euler quat 1 2 3", "--help", f"world {CHAIN}"])
def test_closed_stdout_is_one_error_line(args):
    proc = subprocess.run(
        ["bash", "-c", f"'{XFT}' {args} >&-"], capture_output=True, text=True, timeout=TIMEOUT
    )
    assert proc.returncode == 1
    assert proc.stderr == "xformtree: error: standard output is closed: nothing can be printed\n"


HUGE = """frames:
  - name: a
    scale: [1e200, 1e200, 1e200]
    children:
      - name: b
        scale: [1e200, 1e200, 1e200]
      - name: z
        scale: [0, 1, 1]
"""


def test_overflowing_scene_says_non_finite_and_singular_apart(tmp_path):
    scene = tmp_path / "huge.yaml"
    scene.write_text(HUGE)
    res = xft("world", str(scene), "--decompose")
    assert res.returncode == 0
    lines = stderr_lines(res)
    assert "xformtree: warning: /a/b: the matrix is not finite, no decomposition" in lines
    assert "xformtree: warning: /a/z: the matrix is singular, no decomposition" in lines
    assert not any("/a/b" in line and "singular" in line for line in lines)
    blocks = res.stdout.split("\n\n")
    assert "decomposition undefined: the matrix is not finite" in blocks[1]
    assert "decomposition undefined: the matrix is singular" in blocks[2]
    assert len([line for line in lines if "numerical trouble" in line]) <= 1


def test_rot_explain_of_a_huge_matrix_says_nothing_raw():
    res = xft("rot", "explain", "matrix", "1e200", "0", "0", "0", "1e200", "0", "0", "0", "1e200")
    assert res.returncode == 0
    assert any("not orthonormal" in line for line in stderr_lines(res))


def test_huge_values_print_short():
    # W_a⁻¹·W_a with W_a = T(1,2,3)·Rz90 (integer entries): exactly the identity.
    res = xft("points", CHAIN, "--from", "/a", "--to", "/a", stdin="1e308 -2.5e20 0.5\n")
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines()[1] == "1e+308 -2.5e+20 0.5"


# --- which time the numbers are for ---------------------------------------------------------

STAGE = """#usda 1.0
(
    timeCodesPerSecond = 30
    startTimeCode = 0
    endTimeCode = 10
)
def Xform "a"
{
    double3 xformOp:translate.timeSamples = { 0: (0, 0, 0), 10: (10, 0, 0) }
    double3 xformOp:translate = (5, 5, 5)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
"""


def test_usd_headers_name_time_codes(tmp_path):
    from pxr import Usd, UsdGeom

    path = tmp_path / "stage.usda"
    path.write_text(STAGE)
    stage = Usd.Stage.Open(str(path))
    tps = stage.GetTimeCodesPerSecond()
    assert tps == 30
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    at_default = np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath("/a"))).T

    res = xft("world", str(path))
    assert res.returncode == 0, res.stderr
    head, name, *rows = res.stdout.splitlines()
    assert head.endswith("; time: USD default time code (time samples not used)")
    np.testing.assert_allclose(floats("\n".join(rows)), at_default)  # (5, 5, 5): no samples

    res = xft("world", str(path), "--time", "4")
    assert res.stdout.splitlines()[0].endswith("; time: time code 4 (30 per second)")
    doc = json.loads(xft("world", str(path), "--time", "4", "--format", "json").stdout)
    assert doc["time"] == 4 and doc["time_codes_per_second"] == 30
    assert doc["time_description"] == "time code 4 (30 per second)"
    for command in (["tree", str(path)], ["explain", str(path), "/a"]):
        text = xft(*command).stdout
        assert "time: USD default time code (time samples not used)" in text, command


def test_yaml_headers_name_first_keys():
    res = xft("world", CHAIN)
    assert res.stdout.splitlines()[0].endswith("; time: default (keyed frames at their first key)")
    res = xft("relative", CHAIN, "/a/b", "/a", "--time", "2")
    assert "time: 2 (keyed frames sampled there, clamped to their keys)" in res.stdout


def test_slerp_says_which_input_it_normalized():
    res = xft("rot", "slerp", "1", "0", "0", "0", "0", "0", "0", "2", "--t", "0.5")
    assert res.returncode == 0
    (line,) = stderr_lines(res)
    assert line == "xformtree: warning: Q2: quaternion norm 2 is not 1: normalized"
    want = Rotation.from_euler("z", 90, degrees=True).as_quat(scalar_first=True)  # half of 180°
    np.testing.assert_allclose(floats(res.stdout)[0], [0.5, *want], atol=5e-7)
