"""Streams on ``xft rot``: --header, --columns, --keep, --continuous.

References: scipy's Rotation for every rotation (matrices compared row by row), and the
column bookkeeping written out by hand in each test.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from xformtree.rotation.continuity import Continuity, euler_continuous, quat_continuous

XFT = Path(sys.executable).with_name("xft")


def xft(*args: str, stdin: str) -> subprocess.CompletedProcess[str]:
    out = subprocess.run(
        [str(XFT), "rot", *args], input=stdin, capture_output=True, text=True, timeout=120
    )
    assert "Traceback" not in out.stderr, out.stderr
    return out


def table(text: str, skip: int = 0, sep: str | None = None) -> np.ndarray:
    lines = text.splitlines()[skip:]
    return np.array([[float(x) for x in ln.split(sep)] for ln in lines])


def rows_text(a: np.ndarray, sep: str = " ") -> str:
    return "".join(sep.join(repr(float(x)) for x in r) + "\n" for r in a)


def random_walk(n: int, step_deg: float, seed: int) -> Rotation:
    """A smooth tumbling motion: the rotation vector does a random walk (so consecutive
    rotations are a few degrees apart and every attitude is visited)."""
    rng = np.random.default_rng(seed)
    rotvec = np.cumsum(np.radians(step_deg) * rng.normal(size=(n, 3)), axis=0)
    return Rotation.from_rotvec(rotvec)


@pytest.fixture(scope="module")
def walk() -> Rotation:
    return random_walk(100_000, 2.0, seed=5)


# --- --continuous on 100k rows ---------------------------------------------------------


@pytest.mark.parametrize("order", ["xyz", "ZYX", "zxz"])
def test_continuous_euler_100k(walk, order):
    q = walk.as_quat()  # x y z w, random signs as scipy returns them
    q[::7] *= -1
    stdin = rows_text(q)
    out = xft("quat", "euler", "--xyzw", "--order", order, "--continuous", "--format", "csv",
              stdin=stdin)  # fmt: skip
    assert out.returncode == 0, out.stderr
    got = table(out.stdout, skip=1, sep=",")
    assert got.shape == (100_000, 3)
    jumps = np.abs(np.diff(got, axis=0))
    assert jumps.max() <= 180.0, f"max jump {jumps.max()}"
    # The same rotations, row by row.
    seq = order if order.islower() else order  # scipy spells intrinsic in uppercase too
    back = Rotation.from_euler(seq, got, degrees=True).as_matrix()
    np.testing.assert_allclose(back, walk.as_matrix(), atol=1e-9)
    # Without --continuous the same stream does jump (the test can fail).
    plain = table(
        xft("quat", "euler", "--xyzw", "--order", order, "--format", "csv", stdin=stdin).stdout,
        skip=1,
        sep=",",
    )
    assert np.abs(np.diff(plain, axis=0)).max() > 180.0


def test_continuous_quat_100k(walk):
    q = walk.as_quat()
    flips = np.where(np.random.default_rng(1).random(len(q)) < 0.3, -1.0, 1.0)
    stdin = rows_text(q * flips[:, None])
    out = xft("quat", "quat", "--xyzw", "--continuous", "--format", "csv", stdin=stdin)
    assert out.returncode == 0, out.stderr
    got = table(out.stdout, skip=1, sep=",")
    assert (np.einsum("ij,ij->i", got[1:], got[:-1]) >= 0).all()
    np.testing.assert_allclose(
        Rotation.from_quat(got).as_matrix(), walk.as_matrix(), atol=1e-12
    )  # fmt: skip
    # Canonical output (the default) does flip somewhere on a tumbling motion.
    canon = table(xft("quat", "quat", "--xyzw", "--format", "csv", stdin=stdin).stdout, 1, ",")
    assert (np.einsum("ij,ij->i", canon[1:], canon[:-1]) < 0).any()


def test_continuity_library_across_chunks():
    rots = random_walk(5000, 5.0, seed=2)
    angles = rots.as_euler("xyz", degrees=True)
    whole = euler_continuous(angles, "xyz", degrees=True)
    c = Continuity("euler", "xyz", degrees=True)
    parts = np.vstack([c(angles[i : i + 333]) for i in range(0, 5000, 333)])
    np.testing.assert_allclose(parts, whole, atol=1e-9)
    assert np.abs(np.diff(whole, axis=0)).max() <= 180
    np.testing.assert_allclose(
        Rotation.from_euler("xyz", whole, degrees=True).as_matrix(), rots.as_matrix(), atol=1e-9
    )
    # The nearest triple: a hand case crossing ±180° on the first angle.
    got = euler_continuous(np.radians([[170.0, 10, 0], [-170.0, 10, 0]]), "xyz")
    np.testing.assert_allclose(np.degrees(got), [[170, 10, 0], [190, 10, 0]], atol=1e-12)
    # The other family: (a, b, c) ~ (a + 180, 180 - b, c + 180) for Tait-Bryan.
    got = euler_continuous(np.radians([[0.0, 89.0, 0], [180.0, 89.0, 180.0]]), "xyz")
    np.testing.assert_allclose(np.degrees(got), [[0, 89, 0], [0, 91, 0]], atol=1e-12)
    q = quat_continuous([[1.0, 0, 0, 0], [-0.9, -0.1, 0, 0], [0.8, 0.2, 0, 0]])
    np.testing.assert_allclose(q[:, 0], [1, 0.9, 0.8])


# --- --header, --columns, --keep ---------------------------------------------------------

CSV = "t,rx,ry,rz,id\n0,10,20,30,7\n1.5,40,50,60,8\n"


def scipy_quat_wxyz(angles, seq="xyz") -> np.ndarray:
    q = Rotation.from_euler(seq, angles, degrees=True).as_quat()
    q = q[:, [3, 0, 1, 2]]
    return q * np.where(q[:, :1] < 0, -1, 1)


def test_header_columns_keep_csv():
    out = xft("euler", "quat", "--header", "--columns", "rx,ry,rz", "--keep", "--format", "csv",
              stdin=CSV)  # fmt: skip
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "t,w,x,y,z,id"
    got = table(out.stdout, skip=1, sep=",")
    np.testing.assert_array_equal(got[:, 0], [0, 1.5])
    np.testing.assert_array_equal(got[:, 5], [7, 8])
    np.testing.assert_allclose(got[:, 1:5], scipy_quat_wxyz([[10, 20, 30], [40, 50, 60]]))


def test_columns_by_index_and_order():
    # Picked out of order: the values are read in pick order (rz, ry, rx) for seq zyx.
    out = xft("euler", "quat", "--header", "--columns", "4,3,2", "--order", "zyx",
              "--format", "csv", stdin=CSV)  # fmt: skip
    got = table(out.stdout, skip=1, sep=",")
    np.testing.assert_allclose(got, scipy_quat_wxyz([[30, 20, 10], [60, 50, 40]], "zyx"))
    assert out.stdout.splitlines()[0] == "w,x,y,z"  # without --keep: only the result


def test_keep_without_header_and_text_json():
    body = "# comment\n0 10 20 30 7\n\n1.5 40 50 60 8\n"
    text = xft("euler", "quat", "--columns", "2,3,4", "--keep", stdin=body)
    assert text.returncode == 0, text.stderr
    got = table(text.stdout)
    assert got.shape == (2, 6)
    np.testing.assert_array_equal(got[:, [0, 5]], [[0, 7], [1.5, 8]])
    csv = xft("euler", "quat", "--columns", "2,3,4", "--keep", "--format", "csv", stdin=body)
    assert csv.stdout.splitlines()[0] == "c1,w,x,y,z,c5"
    js = xft("euler", "matrix", "--header", "--columns", "rx,ry,rz", "--keep", "--format",
             "json", stdin=CSV)  # fmt: skip
    docs = [json.loads(ln) for ln in js.stdout.splitlines()]
    assert [d["kept"] for d in docs] == [{"t": 0.0, "id": 7.0}, {"t": 1.5, "id": 8.0}]
    ref = Rotation.from_euler("xyz", [[10, 20, 30], [40, 50, 60]], degrees=True).as_matrix()
    np.testing.assert_allclose([d["matrix"] for d in docs], ref, atol=1e-15)
    assert docs[0]["convention"]["angles"] == "degrees"


def test_header_only_skips_one_line():
    out = xft("euler", "quat", "--header", stdin="a1 a2 a3\n90 0 0\n")
    assert out.stdout == "0.707107 0.707107 0 0\n"
    assert xft("euler", "quat", stdin="a1 a2 a3\n90 0 0\n").returncode == 1


def test_errors_name_the_true_line():
    bad = xft("euler", "quat", "--header", "--columns", "rx,ry,rz", "--keep",
              stdin=CSV + "2,1,2,nan,9\n")  # fmt: skip
    assert bad.returncode == 1
    assert bad.stderr.startswith("xformtree: error: <stdin>:4:"), bad.stderr
    assert len(bad.stdout.splitlines()) == 2  # the good rows are out
    short = xft("euler", "quat", "--header", "--columns", "2,3,4", stdin=CSV + "1,2,3\n")
    assert short.returncode == 1 and "<stdin>:4" in short.stderr and "t rx ry rz id" in short.stderr


@pytest.mark.parametrize(
    ("args", "stdin", "words"),
    [
        (["--header", "--columns", "rx,ry,foo"], CSV, "'foo'"),
        (["--header", "--columns", "rx,ry"], CSV, "expected 3"),
        (["--header", "--columns", "2,3,9"], CSV, "from 1 to 5"),
        (["--header", "--columns", "2,3,2"], CSV, "picked twice"),
        (["--columns", "rx,ry,rz"], CSV, "no header"),
    ],
)
def test_column_errors(args, stdin, words):
    out = xft("euler", "quat", *args, stdin=stdin)
    assert out.returncode == 1 and words in out.stderr, out.stderr
    assert out.stderr.startswith("xformtree: error: <stdin>:1:")


def test_usage_errors():
    assert xft("euler", "quat", "10", "20", "30", "--continuous", stdin="").returncode == 2
    assert xft("euler", "quat", "10", "20", "30", "--header", stdin="").returncode == 2
    assert xft("euler", "matrix", "--continuous", stdin="1 2 3\n").returncode == 2
