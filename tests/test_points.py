"""``xformtree.jobs.points`` and ``xft points``: points (w = 1), vectors (w = 0) and normals
(inverse transpose, renormalized) between frames, streamed from stdin in chunks.

Expected values are hand computations on tests/data/cli/chain.yaml (its header gives the
world matrices) or properties that do not use the code under test (normals stay
perpendicular to transformed tangents; A -> B -> A returns the input).
"""

from __future__ import annotations

import json
import math
import os
import select
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from xformtree.errors import XformtreeError
from xformtree.jobs.points import RowTransform, iter_transformed_rows

XFT = Path(sys.executable).with_name("xft")
DATA = Path(__file__).resolve().parent / "data" / "cli"
CHAIN = str(DATA / "chain.yaml")
TIMEOUT = 60

# W_a = T(1,2,3)·Rz90 and W_b = W_a·T(1,0,0)·S(2,1,1) (see chain.yaml)
W_A = np.array([[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]], dtype=float)
W_B = np.array([[0, -1, 0, 1], [2, 0, 0, 3], [0, 0, 1, 3], [0, 0, 0, 1]], dtype=float)
# /a/b/c -> /m: W_m⁻¹·W_c
C_TO_M = np.array([[1, 0, 0, -1], [0, -2, 0, 5], [0, 0, 1, -2], [0, 0, 0, 1]], dtype=float)


def xft(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        [str(XFT), *args], input=stdin, capture_output=True, text=True, timeout=TIMEOUT
    )
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


def rows_of(text: str) -> np.ndarray:
    """Data rows of text output (the '#' convention line skipped)."""
    data = [line.split() for line in text.splitlines() if not line.startswith("#")]
    return np.array(data, dtype=float).reshape(-1, 3)


# --- library -----------------------------------------------------------------------------


def test_points_vectors_normals_by_hand():
    p = np.array([[1.0, 0, 0], [0, 1, 0]])
    # W_a·(x, y, z, 1): Rz90 takes (1,0,0) to (0,1,0), then + (1,2,3)
    np.testing.assert_allclose(RowTransform(W_A, "points").apply(p), [[1, 3, 3], [0, 2, 3]])
    np.testing.assert_allclose(RowTransform(W_A, "vectors").apply(p), [[0, 1, 0], [-1, 0, 0]])
    # W_b's linear part A = Rz90·diag(2,1,1), so A⁻ᵀ = Rz90·diag(1/2,1,1):
    # (1,1,0) -> Rz90·(0.5,1,0) = (-1,0.5,0), then normalized
    n = RowTransform(W_B, "normals").apply([[1.0, 1, 0]])
    np.testing.assert_allclose(n, [[-1 / math.sqrt(1.25), 0.5 / math.sqrt(1.25), 0]])
    assert RowTransform(W_B, "normals").apply([[0.0, 0, 0]]).tolist() == [[0, 0, 0]]


def test_normals_of_a_singular_frame_change_are_an_error():
    flat = np.diag([1.0, 0.0, 1.0, 1.0])
    with pytest.raises(XformtreeError, match="singular"):
        RowTransform(flat, "normals")
    RowTransform(flat, "points")  # points and vectors need no inverse


invertible = arrays(np.float64, (3, 3), elements=st.floats(-3, 3)).filter(
    lambda a: abs(np.linalg.det(a)) > 0.1
)
vec3 = arrays(np.float64, (3,), elements=st.floats(-1, 1)).filter(lambda v: np.linalg.norm(v) > 0.1)


@given(invertible, vec3, vec3)
def test_normals_stay_perpendicular_to_transformed_tangents(a, t1, t2):
    n = np.cross(t1, t2)
    if np.linalg.norm(n) < 1e-3:
        return
    m = np.eye(4)
    m[:3, :3] = a
    m[:3, 3] = [4, -5, 6]  # translation never touches directions
    tangents = RowTransform(m, "vectors").apply([t1, t2])
    normal = RowTransform(m, "normals").apply([n])[0]
    assert abs(np.linalg.norm(normal) - 1) < 1e-12
    for t in tangents:
        assert abs(normal @ t) <= 1e-9 * np.linalg.norm(t)


def test_stream_yields_good_rows_then_names_the_bad_line():
    r, w = os.pipe()
    os.write(w, b"1 0 0\n0 1 0\n")
    blocks = iter_transformed_rows(r, W_A, "points")
    first = next(blocks)  # available before the writer is done
    np.testing.assert_allclose(first, [[1, 3, 3], [0, 2, 3]])
    os.write(w, b"# a comment\n0 0 1\n1 2 x\n")
    os.close(w)
    got = []
    with pytest.raises(XformtreeError) as e:
        for b in blocks:
            got.append(b)
    np.testing.assert_allclose(np.concatenate(got), [[1, 2, 4]])
    assert (e.value.file, e.value.line) == ("<stdin>", 5)
    os.close(r)


# --- xft points --------------------------------------------------------------------------


def test_cli_points_and_vectors():
    res = xft("points", CHAIN, "--from", "/a", stdin="1 0 0\n0,1,0\n")
    assert res.returncode == 0, res.stderr
    head = res.stdout.splitlines()[0]
    assert head.startswith("# points (w = 1") and "from /a to /" in head
    np.testing.assert_allclose(rows_of(res.stdout), [[1, 3, 3], [0, 2, 3]])
    res = xft("points", CHAIN, "--from", "/a", "--to", "/", "--vectors", stdin="1 0 0\n0 1 0\n")
    assert res.returncode == 0, res.stderr
    np.testing.assert_allclose(rows_of(res.stdout), [[0, 1, 0], [-1, 0, 0]])


def test_cli_round_trip_a_to_b_to_a():
    rng = np.random.default_rng(7)
    pts = rng.uniform(-10, 10, (200, 3))
    text = "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in pts.tolist())
    fwd = xft("points", CHAIN, "--from", "/a/b/c", "--to", "/m", "--precision", "17", stdin=text)
    assert fwd.returncode == 0, fwd.stderr
    want = pts @ C_TO_M[:3, :3].T + C_TO_M[:3, 3]
    np.testing.assert_allclose(rows_of(fwd.stdout), want, atol=1e-12)
    # the text output (with its '#' line) goes straight back in
    back = xft("points", CHAIN, "--from", "/m", "--to", "/a/b/c", "--format", "csv",
               stdin=fwd.stdout)  # fmt: skip
    assert back.returncode == 0, back.stderr
    header, *body = back.stdout.splitlines()
    assert header == "x,y,z"
    np.testing.assert_allclose(np.array([r.split(",") for r in body], dtype=float), pts,
                               atol=1e-12)  # fmt: skip


def test_cli_normals_under_non_uniform_scale(tmp_path):
    # a plane spanned by (1,-1,0) and (0,0,1) in /a/b; its normal (1,1,0)
    rows = tmp_path / "n.txt"
    rows.write_text("1 1 0\n")
    nres = xft("points", CHAIN, "--from", "/a/b", "--normals", "--input", str(rows),
               "--format", "json")  # fmt: skip
    assert nres.returncode == 0, nres.stderr
    (obj,) = [json.loads(line) for line in nres.stdout.splitlines()]
    assert obj["convention"]["kind"] == "normals"
    normal = np.array(obj["normal"])
    np.testing.assert_allclose(normal, [-1 / math.sqrt(1.25), 0.5 / math.sqrt(1.25), 0])
    tres = xft("points", CHAIN, "--from", "/a/b", "--vectors", "--format", "csv",
               stdin="1 -1 0\n0 0 1\n")  # fmt: skip
    tangents = np.array([r.split(",") for r in tres.stdout.splitlines()[1:]], dtype=float)
    np.testing.assert_allclose(tangents, [[1, 2, 0], [0, 0, 1]])  # A·t = Rz90·(2t_x, t_y, t_z)
    np.testing.assert_allclose(tangents @ normal, [0, 0], atol=1e-15)


def test_cli_output_starts_before_input_ends():
    proc = subprocess.Popen(
        [str(XFT), "points", CHAIN, "--from", "/a"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        assert proc.stdout.readline().startswith(b"# points")
        proc.stdin.write(b"1 0 0\n")
        proc.stdin.flush()
        ready, _, _ = select.select([proc.stdout], [], [], 20)
        assert ready, "no output while stdin is still open"
        assert proc.stdout.readline() == b"1 3 3\n"
        proc.stdin.write(b"0 1 0\n")
        proc.stdin.flush()
        assert proc.stdout.readline() == b"0 2 3\n"
    finally:
        proc.stdin.close()
        proc.wait(timeout=TIMEOUT)
    assert proc.returncode == 0
    assert proc.stderr.read() == b""


def test_cli_bad_row_after_all_good_rows():
    res = xft("points", CHAIN, "--from", "/a", stdin="1 0 0\n0 1 0\n\n1 2\n0 0 1\n")
    assert res.returncode == 1
    np.testing.assert_allclose(rows_of(res.stdout), [[1, 3, 3], [0, 2, 3]])
    assert res.stderr.splitlines() == [
        "xformtree: error: <stdin>:4: expected 3 numbers (x y z), got 2"
    ]


@pytest.mark.parametrize(
    "args, code, needle",
    [
        (["--from", "/a", "--vectors", "--normals"], 2, "not both"),
        (["--from", "/nope"], 1, "/nope"),
        (["--from", "/flat", "--normals"], 1, "singular"),  # points can go into /flat ...
        (["--to", "/flat"], 1, "singular"),  # ... but nothing can be expressed in it
        (["--input", "/no/such/rows.txt"], 1, "rows.txt"),
    ],
)
def test_cli_points_errors(args, code, needle):
    res = xft("points", str(DATA / "singular.yaml"), *args, stdin="1 2 3\n")
    assert res.returncode == code, res.stderr
    errors = [line for line in res.stderr.splitlines() if line.startswith("xformtree: error:")]
    assert len(errors) == 1 and needle in errors[0], res.stderr
    assert not rows_of(res.stdout).size
