"""``xft rot`` end to end: the installed console script in a real subprocess.

Expected values come from scipy's Rotation (and a few hand values written out here); the
text-format rule (round to N decimals, trim trailing zeros, no -0) is re-implemented
below in the simplest way, one value at a time, as the independent reference for the
block formatter. A few convention-flag cases run in-process with click's CliRunner.
"""

from __future__ import annotations

import json
import math
import os
import select
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from xformtree_cli.main import main
from xformtree_cli.render import format as _format

XFT = Path(sys.executable).with_name("xft")
TIMEOUT = 60


def xft(*args: str, stdin: str | bytes | None = None) -> subprocess.CompletedProcess[str]:
    """Run the console script; never a traceback on stderr unless --debug was asked for."""
    data = stdin.encode() if isinstance(stdin, str) else stdin
    proc = subprocess.run(
        [str(XFT), *args], input=data, capture_output=True, timeout=TIMEOUT, check=False
    )
    out = subprocess.CompletedProcess(
        proc.args, proc.returncode, proc.stdout.decode(), proc.stderr.decode()
    )
    if "--debug" not in args:
        assert "Traceback" not in out.stderr, out.stderr
    return out


def text_value(v: float, precision: int = 6) -> str:
    """The text rule, one value at a time: fixed decimals, trailing zeros trimmed, no -0."""
    s = f"{v:.{precision}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return "0" if s == "-0" else s


def text_line(values, precision: int = 6) -> str:
    return " ".join(text_value(float(v), precision) for v in values)


def num(v) -> str:
    """A number as an argument or a row field, exactly (repr of the float)."""
    return repr(float(v))


def numbers(line: str) -> np.ndarray:
    return np.array([float(x) for x in line.replace(",", " ").split()])


def wxyz(r: Rotation) -> np.ndarray:
    """scipy's canonical quaternion (x y z w) reordered to w x y z."""
    q = r.as_quat(canonical=True)
    return q[..., [3, 0, 1, 2]]


def scipy_euler(r: Rotation, seq: str) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's own gimbal-lock warning
        return r.as_euler(seq, degrees=True)


def test_console_script_is_installed():
    assert XFT.exists(), f"console script missing: {XFT}"


# --- the reference's rot examples, as written ---------------------------------------------------


def test_spec_euler_quat_90():
    res = xft("rot", "euler", "quat", "90", "0", "0")
    assert (res.returncode, res.stdout, res.stderr) == (0, "0.707107 0.707107 0 0\n", "")


def test_spec_zyx_xyzw():
    res = xft("rot", "euler", "quat", "30", "45", "60", "--order", "ZYX", "--xyzw")
    assert res.returncode == 0, res.stderr
    expected = Rotation.from_euler("ZYX", [30, 45, 60], degrees=True).as_quat(canonical=True)
    assert res.stdout == text_line(expected) + "\n"


def test_spec_stdin_csv():
    res = xft("rot", "euler", "quat", "--format", "csv", stdin="10 20 30\n40 50 60\n")
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0] == "w,x,y,z"
    got = np.array([numbers(line) for line in lines[1:]])
    expected = wxyz(Rotation.from_euler("xyz", [[10, 20, 30], [40, 50, 60]], degrees=True))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)
    # full precision: the shortest repr that round-trips, not 6 decimals
    assert all(len(f) > 8 for f in lines[1].split(",")[:2])


def test_spec_quat_to_euler_at_gimbal_lock():
    # (0.7071068, 0, 0.7071068, 0) is 90° about y: xyz's middle angle is at 90°.
    res = xft("rot", "quat", "euler", "0.7071068", "0", "0.7071068", "0", "--order", "xyz")
    assert res.returncode == 0, res.stderr
    expected = scipy_euler(Rotation.from_quat([0, 0.7071068, 0, 0.7071068]), "xyz")
    np.testing.assert_allclose(expected, [0, 90, 0], atol=1e-5)  # scipy: third angle 0
    assert res.stdout == text_line(expected) + "\n" == "0 90 0\n"
    assert res.stderr.startswith("xformtree: warning: gimbal lock")


def test_spec_euler_to_euler_zyz():
    res = xft("rot", "euler", "euler", "10", "20", "30", "--order", "xyz", "--to-order", "ZYZ")
    assert res.returncode == 0, res.stderr
    expected = scipy_euler(Rotation.from_euler("xyz", [10, 20, 30], degrees=True), "ZYZ")
    assert res.stdout == text_line(expected) + "\n"


def test_negative_numbers_are_values():
    res = xft("rot", "euler", "quat", "-30", "0", "0")
    assert res.returncode == 0, res.stderr
    # Rx(-30°): w = cos(-15°), x = sin(-15°)
    assert res.stdout == "0.965926 -0.258819 0 0\n"
    assert text_value(math.cos(math.radians(15))) == "0.965926"


# --- output shapes ----------------------------------------------------------------------


def test_json_document_for_arguments_matrix_as_rows():
    res = xft("rot", "euler", "matrix", "90", "0", "0", "--format", "json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert set(doc) == {"matrix", "convention"}
    expected = Rotation.from_euler("x", 90, degrees=True).as_matrix()
    np.testing.assert_allclose(doc["matrix"], expected, atol=1e-15)
    assert np.array(doc["matrix"]).shape == (3, 3)
    conv = doc["convention"]
    assert conv["vectors"] == "column" and conv["rotation"] == "active"
    assert conv["angles"] == "degrees"


def test_csv_for_arguments_has_header_and_full_precision():
    res = xft("rot", "euler", "axis-angle", "0", "0", "90", "--format", "csv")
    assert res.returncode == 0, res.stderr
    header, row = res.stdout.splitlines()
    assert header == "ax,ay,az,angle"
    np.testing.assert_allclose(numbers(row), [0, 0, 1, 90], atol=1e-12)


def test_stream_mixed_separators_json_lines():
    rng = np.random.default_rng(7)
    angles = rng.uniform(-180, 180, size=(500, 3))
    seps = [" ", ",", ", ", "\t", " , "]
    lines = ["# yaw pitch roll, degrees"]
    for i, row in enumerate(angles):
        lines.append(seps[i % len(seps)].join(num(v) for v in row))
        if i % 97 == 0:
            lines.append("")
    res = xft("rot", "euler", "quat", "--format", "json", stdin="\n".join(lines) + "\n")
    assert res.returncode == 0, res.stderr
    objs = [json.loads(line) for line in res.stdout.splitlines()]
    assert len(objs) == 500
    assert all(set(o) == {"quat_wxyz", "convention"} for o in objs)
    got = np.array([o["quat_wxyz"] for o in objs])
    expected = wxyz(Rotation.from_euler("xyz", angles, degrees=True))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14)


def test_stream_text_matches_scipy_row_by_row():
    rng = np.random.default_rng(3)
    q = rng.normal(size=(2000, 4))  # w x y z, not normalized: inputs are normalized
    res = xft(
        "rot",
        "quat",
        "euler",
        "--order",
        "ZYX",
        stdin="".join(f"{a} {b} {c} {d}\n" for a, b, c, d in q),
    )
    assert res.returncode == 0, res.stderr
    expected = scipy_euler(Rotation.from_quat(q[:, [1, 2, 3, 0]]), "ZYX")
    got = res.stdout.splitlines()
    assert len(got) == 2000
    want = [text_line(row) for row in expected]
    mismatched = [(i, g, w) for i, (g, w) in enumerate(zip(got, want, strict=True)) if g != w]
    # A value within 1e-15 of a rounding tie may legitimately round the other way.
    for i, g, w in mismatched:
        np.testing.assert_allclose(numbers(g), numbers(w), atol=1.01e-6, err_msg=f"row {i}")
    assert len(mismatched) <= 2


def test_empty_stdin():
    assert xft("rot", "euler", "quat", stdin="").stdout == ""
    res = xft("rot", "euler", "rotvec", "--format", "csv", stdin="# nothing\n")
    assert (res.returncode, res.stdout) == (0, "x,y,z\n")


# --- bad input --------------------------------------------------------------------------


def test_bad_row_in_the_middle_of_a_stream():
    rng = np.random.default_rng(11)
    angles = np.round(rng.uniform(-90, 90, size=(3000, 3)), 4)
    rows = [" ".join(num(v) for v in row) for row in angles]
    rows[2499] = "12 oops 7"  # line 2500, beyond the first pipe read (64 KiB)
    res = xft("rot", "euler", "quat", "--format", "csv", stdin="\n".join(rows) + "\n")
    assert res.returncode == 1
    assert res.stderr == "xformtree: error: <stdin>:2500: 'oops' is not a number\n"
    lines = res.stdout.splitlines()
    assert lines[0] == "w,x,y,z" and len(lines) == 1 + 2499
    got = np.array([numbers(line) for line in lines[1:]])
    np.testing.assert_allclose(
        got, wxyz(Rotation.from_euler("xyz", angles[:2499], degrees=True)), atol=1e-15
    )


@pytest.mark.parametrize(
    ("src", "rows", "bad_line", "message"),
    [
        ("quat", "1 0 0 0\n# c\n0 0 0 0\n1 0 0 0\n", 3, "zero"),
        ("euler", "1 2 3\n4 nan 6\n", 2, "nan"),
        ("matrix", "1 0 0 0 1 0 0 0 1\n\n1 0 0 0 1 0 0 0 -1\n", 3, "det"),
    ],
)
def test_data_errors_in_a_stream_name_the_line(src, rows, bad_line, message):
    res = xft("rot", src, "rotvec", stdin=rows)
    assert res.returncode == 1
    assert res.stderr.startswith(f"xformtree: error: <stdin>:{bad_line}: "), res.stderr
    assert message in res.stderr
    assert len(res.stdout.splitlines()) == 1  # the good row before it


def test_gimbal_lock_in_a_stream_warns_once_per_block_and_strict_fails():
    rows = "10 20 30\n0 90 0\n5 90 5\n1 2 3\n"
    res = xft("rot", "euler", "euler", "--to-order", "ZYX", stdin=rows)
    assert res.returncode == 0
    warnings_ = res.stderr.splitlines()
    assert len(warnings_) == 1, res.stderr
    assert warnings_[0].startswith("xformtree: warning: <stdin>:2: gimbal lock")
    assert "2 such rows" in warnings_[0]
    assert len(res.stdout.splitlines()) == 4
    res = xft("rot", "euler", "euler", "--to-order", "ZYX", "--strict", stdin=rows)
    assert res.returncode == 1
    assert res.stderr.startswith("xformtree: error: <stdin>:2: gimbal lock")
    assert len(res.stdout.splitlines()) == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["rot", "euler", "quat", "90", "0"], "takes 3 numbers"),
        (["rot", "quat", "euler", "1", "0", "0", "zero"], "'zero' is not a number"),
        (["rot", "euler", "quat", "90", "0", "0", "--order", "xyq"], "unknown Euler sequence"),
        (["rot", "euler", "quat", "90", "0", "0", "--frmat", "csv"], "No such option"),
        (["rot", "eulr", "quat", "90", "0", "0"], "'eulr' is not one of"),
    ],
)
def test_usage_errors_exit_2(args, message):
    res = xft(*args)
    assert res.returncode == 2, res.stderr
    assert res.stdout == ""
    assert message in res.stderr
    assert res.stderr.splitlines()[-1].startswith("xformtree: error: ")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["rot", "euler", "quat", "nan", "0", "0"], "nan"),
        (["rot", "quat", "euler", "0", "0", "0", "0"], "zero"),
        (["rot", "matrix", "quat", "1", "0", "0", "0", "1", "0", "0", "0", "-1"], "det"),
        (["rot", "matrix", "quat", "1", "0", "0", "0", "1", "0", "0", "0", "1.5"], "orthonormal"),
    ],
)
def test_data_errors_exit_1(args, message):
    res = xft(*args)
    assert res.returncode == 1
    assert res.stdout == ""
    assert res.stderr.startswith("xformtree: error: ") and message in res.stderr
    assert len(res.stderr.splitlines()) == 1


def test_orthonormalize_warns_and_uses_the_nearest_rotation():
    m = np.array([[1.0, 0.02, 0.0], [0.0, 1.0, 0.0], [0.01, 0.0, 0.98]])
    res = xft("rot", "matrix", "quat", *map(num, m.ravel()), "--orthonormalize", "--format", "csv")
    assert res.returncode == 0, res.stderr
    assert res.stderr.startswith("xformtree: warning: ") and "nearest rotation" in res.stderr
    u, _, vt = np.linalg.svd(m)  # nearest rotation, by hand: U·Vᵀ (det is +1 here)
    nearest = u @ vt
    assert np.linalg.det(nearest) > 0
    got = numbers(res.stdout.splitlines()[1])
    np.testing.assert_allclose(got, wxyz(Rotation.from_matrix(nearest)), atol=1e-12)


def test_debug_shows_the_traceback():
    res = xft("rot", "euler", "quat", "nan", "0", "0", "--debug")
    assert res.returncode == 1
    assert "Traceback" in res.stderr and "XformtreeError" in res.stderr


# --- pipes ------------------------------------------------------------------------------


def test_head_on_a_long_stream_is_quiet(tmp_path):
    rows = tmp_path / "rows.txt"
    rows.write_text("10 20 30\n" * 300_000)
    with rows.open("rb") as f:
        proc = subprocess.Popen(
            [str(XFT), "rot", "euler", "quat"], stdin=f, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )  # fmt: skip
        first = proc.stdout.readline()
        proc.stdout.close()  # what `| head -1` does
        _, err = proc.communicate(timeout=TIMEOUT)
    assert first == b"0.951549 0.038135 0.189308 0.239298\n"
    assert err == b""
    assert proc.returncode in (0, -signal.SIGPIPE)


def test_output_starts_before_input_ends():
    proc = subprocess.Popen(
        [str(XFT), "rot", "euler", "quat"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        proc.stdin.write(b"90 0 0\n")
        proc.stdin.flush()
        ready, _, _ = select.select([proc.stdout], [], [], 20)
        assert ready, "no output while stdin is still open"
        assert proc.stdout.readline() == b"0.707107 0.707107 0 0\n"
        proc.stdin.write(b"0 0 -90\n")
        proc.stdin.flush()
        assert proc.stdout.readline() == b"0.707107 0 0 -0.707107\n"
    finally:
        proc.stdin.close()
        proc.wait(timeout=TIMEOUT)
    assert proc.returncode == 0
    assert proc.stderr.read() == b""


def test_ctrl_c_exits_130_without_traceback():
    proc = subprocess.Popen(
        [str(XFT), "rot", "euler", "quat"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdin.write(b"90 0 0\n")
    proc.stdin.flush()
    assert proc.stdout.readline() == b"0.707107 0.707107 0 0\n"  # it is reading now
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130
    assert b"Traceback" not in err


# --- slerp ------------------------------------------------------------------------------


def test_slerp_steps_text():
    res = xft("rot", "slerp", "1", "0", "0", "0", "0", "0", "0", "1", "--steps", "4")
    assert res.returncode == 0, res.stderr
    # identity -> 180° about z: at t the rotation is t·180° about z (w = cos, z = sin of t·90°)
    want = [
        text_line([t, math.cos(t * math.pi / 2), 0, 0, math.sin(t * math.pi / 2)])
        for t in (0, 0.25, 0.5, 0.75, 1)
    ]
    assert res.stdout.splitlines() == want


def test_slerp_t_values_csv_xyzw_shortest_arc():
    # Q2 = -(90° about x): the shortest arc goes to +90° about x, not the long way round.
    q1 = Rotation.from_euler("z", 40, degrees=True)
    q2 = Rotation.from_euler("x", 90, degrees=True)
    q2_xyzw = -q2.as_quat()
    args = [*map(num, q1.as_quat()), *map(num, q2_xyzw)]
    res = xft("rot", "slerp", *args, "--xyzw", "--t", "0,0.25,0.6,1", "--format", "csv")
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0] == "t,x,y,z,w"
    got = np.array([numbers(line) for line in lines[1:]])
    from scipy.spatial.transform import Slerp

    ts = [0, 0.25, 0.6, 1]
    expected = Slerp([0, 1], Rotation.concatenate([q1, q2]))(ts).as_quat(canonical=True)
    np.testing.assert_allclose(got[:, 0], ts)
    np.testing.assert_allclose(got[:, 1:], expected, atol=1e-12)


def test_slerp_json_and_errors():
    res = xft(
        "rot", "slerp", "1", "0", "0", "0", "0", "1", "0", "0", "--steps", "2", "--format", "json"
    )
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["t"] == [0.0, 0.5, 1.0]
    s = math.sqrt(0.5)
    np.testing.assert_allclose(
        doc["quat_wxyz"], [[1, 0, 0, 0], [s, s, 0, 0], [0, 1, 0, 0]], atol=1e-15
    )
    assert xft("rot", "slerp", "1", "0", "0", "0", "0", "0", "0", "0").returncode == 1
    assert xft("rot", "slerp", "1", "0", "0", "0", "0", "0", "1").returncode == 2


# --- explain is wired to the library and its formatter ------------------------------------


def test_explain_json():
    res = xft("rot", "explain", "euler", "0", "0", "90", "--format", "json")
    assert res.returncode == 0, res.stderr
    assert isinstance(json.loads(res.stdout), dict)


# --- convention flags (in-process: the wiring of flags to Conventions) ---------------------


def run_in_process(*args: str, stdin: str | None = None):
    result = CliRunner().invoke(main, list(args), input=stdin)
    assert "Traceback" not in result.stderr
    return result


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        # passive matrix = transpose of the active one
        (
            ["euler", "matrix", "0", "0", "30", "--passive"],
            Rotation.from_euler("z", 30, degrees=True).as_matrix().T.ravel(),
        ),
        (
            ["euler", "quat", "0.5", "0", "0", "--radians"],
            wxyz(Rotation.from_euler("x", 0.5)),
        ),
        # Rz(270°) as the product of axis quaternions is (cos 135°, 0, 0, sin 135°)
        (
            ["euler", "quat", "0", "0", "270", "--no-canonical"],
            [math.cos(math.radians(135)), 0, 0, math.sin(math.radians(135))],
        ),
        (
            ["euler", "quat", "0", "0", "270"],
            [-math.cos(math.radians(135)), 0, 0, -math.sin(math.radians(135))],
        ),
        (
            ["euler", "quat", "10", "20", "30", "--order", "xyz", "--intrinsic"],
            wxyz(Rotation.from_euler("XYZ", [10, 20, 30], degrees=True)),
        ),
        (
            ["euler", "quat", "10", "20", "30", "--order", "rzyx"],
            wxyz(Rotation.from_euler("ZYX", [10, 20, 30], degrees=True)),
        ),
        (
            ["rotvec", "axis-angle", "0", "0", "-90"],
            [0, 0, -1, 90],
        ),
        (
            ["axis-angle", "euler", "0", "0", "2", "45", "--to-order", "zyz"],
            scipy_euler(Rotation.from_rotvec([0, 0, 45], degrees=True), "zyz"),
        ),
    ],
)
def test_convention_flags(args, expected):
    result = run_in_process("rot", *args, "--format", "csv")
    assert result.exit_code == 0, result.stderr
    got = numbers(result.stdout.splitlines()[1])
    np.testing.assert_allclose(got, expected, atol=1e-12, err_msg=" ".join(args))


def test_in_process_stream_and_error_handler():
    result = run_in_process("rot", "euler", "quat", stdin="90 0 0\n0,0,0\nbad\n")
    assert result.exit_code == 1
    assert result.stdout == "0.707107 0.707107 0 0\n1 0 0 0\n"
    assert result.stderr == "xformtree: error: <stdin>:3: expected 3 numbers (a1 a2 a3), got 1\n"


def test_help_mentions_the_conversion_and_subcommands():
    result = run_in_process("rot", "--help")
    assert result.exit_code == 0
    assert "SRC DST [VALUES]" in result.stdout
    assert "slerp" in result.stdout and "explain" in result.stdout and "--order" in result.stdout


# --- the text formatter against the one-value-at-a-time rule -------------------------------


special = st.sampled_from([0.5, -0.5, 2.5e-7, -5e-7, 0.15, 1.0000005, -0.0, -1e-300])
anyfloat = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e9, max_value=1e9)


@given(
    rows=st.lists(st.lists(anyfloat | special, min_size=3, max_size=3), min_size=1, max_size=8),
    precision=st.integers(0, 17),
)
def test_text_rows_matches_the_rule(rows, precision):
    want = "".join(text_line(row, precision) + "\n" for row in rows)
    assert _format.text_rows(np.array(rows), precision) == want


def test_csv_and_json_lines_are_full_precision():
    v = np.array([[0.1, -0.0, 1e-300, 2.0 / 3.0]])
    assert _format.csv_rows(v) == "0.1,0.0,1e-300,0.6666666666666666\n"
    line = _format.json_lines(v.reshape(1, 2, 2), "m", {"convention": {"k": "100%"}})
    assert json.loads(line) == {"m": [[0.1, 0.0], [1e-300, 2.0 / 3.0]], "convention": {"k": "100%"}}


def test_openblas_threads_default_is_set_before_numpy():
    code = "import xformtree_cli, os; print(os.environ['OPENBLAS_NUM_THREADS'])"
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=TIMEOUT
    )
    assert out.stdout.strip() == "1"


def test_startup_is_reasonable():
    # Loose bound (shared CI machines): a cold `xft rot` must not pull in heavy modules;
    # test_import_hygiene checks which modules, this only catches gross regressions.
    t0 = time.perf_counter()
    res = xft("rot", "euler", "quat", "0", "0", "0")
    assert res.returncode == 0 and res.stdout == "1 0 0 0\n"
    assert time.perf_counter() - t0 < 5.0


def test_text_rows_huge_values_warn_nothing():
    """1e308·10^6 overflows: the exact formatter takes over, without a numpy warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = _format.text_rows(np.array([[1e308, 0.5, -1e-9]]), 6)
    assert out == "1e+308 0.5 0\n"
