"""Full-precision block formatting: every number exactly as Python's repr writes it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from xformtree_cli.render import format as fmt


def _values() -> np.ndarray:
    rng = np.random.default_rng(7)
    n = 60_000
    v = rng.standard_normal(n) * 10.0 ** rng.integers(-30, 30, n)
    edges = [
        *(0.0, -0.0, 1.0, -1.0, 0.5, 1e-4, -1e-4, 9.999999999999999e-05, 1e-5, 1e15, 1e16),
        *(9999999999999998.0, 2.0**53, 2.0**60, 5e-324, 1.7976931348623157e308, 0.1, 1 / 3),
        *(6.123233995736766e-17, float("inf"), float("-inf"), float("nan"), 123456.0),
    ]
    return np.concatenate([v, np.round(v[:5000]), np.array(edges)])


def test_repr_rows_match_python_repr() -> None:
    v = _values()
    v = v[: len(v) // 12 * 12].reshape(-1, 12)
    want = [",".join(repr(float(x) + 0.0) for x in row) for row in v.tolist()]
    assert fmt.repr_rows(v) == want
    spaced = [", ".join(repr(float(x) + 0.0) for x in row) for row in v[:, :4].tolist()]
    assert fmt.repr_rows(v[:, :4], ", ") == spaced


def test_repr_tokens_and_csv_rows() -> None:
    v = _values()
    assert fmt.repr_tokens(v) == [repr(float(x) + 0.0) for x in v.tolist()]
    block = v[:3000].reshape(-1, 3)
    want = "".join(",".join(repr(float(x) + 0.0) for x in row) + "\n" for row in block.tolist())
    assert fmt.csv_rows(block) == want
    assert fmt.csv_rows(np.empty((0, 3))) == ""
    assert fmt.repr_tokens(np.empty(0)) == []


def test_repr_rows_shape() -> None:
    with pytest.raises(ValueError):
        fmt.repr_rows(np.empty((2, 0)))
    assert fmt.repr_rows(np.array([[-0.0, 2.0]])) == ["0.0,2.0"]


def test_csv_block_lines() -> None:
    v = _values()
    v = v[: len(v) // 4 * 4].reshape(-1, 4)
    want = "".join("p," + ",".join(repr(float(x) + 0.0) for x in r) + ",1\n" for r in v.tolist())
    assert fmt.csv_block(v, "p,", ",1") == want  # odd values in the block
    plain = v[(np.abs(v) >= 1e-3).all(axis=1) & (np.abs(v) < 1e15).all(axis=1)]
    assert len(plain) > 100
    want = "".join("p," + ",".join(repr(float(x)) for x in r) + ",1\n" for r in plain.tolist())
    assert fmt.csv_block(plain, "p,", ",1") == want  # none: the replaced-brackets path
    assert fmt.csv_block(np.empty((0, 4))) == ""


@pytest.mark.parametrize("form", ["csv", "json"])
@pytest.mark.parametrize("usd", [False, True], ids=["rows", "usd-layout"])
def test_one_link_stream_numbers_are_shortest_reprs(form, usd):
    from test_urdf_cli import ARM, TOOL, HandChain, xft

    rng = np.random.default_rng(11)
    deg = rng.uniform(-100, 100, (200, 2))
    deg[:20] = 0.0  # axis-aligned poses: exact zeros, tiny values written with exponents
    lines = ["elbow shoulder_pan", *(f"{a!r} {b!r}" for a, b in deg.tolist())]
    args = ["--usd-layout"] if usd else []
    res = xft("world", ARM, "tool0", "--joints-stream", "--format", form, *args,
              stdin="\n".join(lines) + "\n")  # fmt: skip
    assert res.returncode == 0, res.stderr
    out = res.stdout.splitlines()
    if form == "csv":
        rows = [r.split(",") for r in out[1:]]
        assert {r[0] for r in rows} == {TOOL}
        tokens = [t for r in rows for t in r[1:]]
        got = np.array([[float(t) for t in r[1:]] for r in rows])
    else:
        docs = [json.loads(r) for r in out]
        assert [d["row"] for d in docs] == list(range(1, 201))
        tokens = [t for r in out for t in r.split('"matrix": ')[1].strip("[]}").replace("[", "")
                  .replace("]", "").split(", ")]  # fmt: skip
        got = np.array([np.ravel(d["matrix"]) for d in docs])
    assert all(repr(float(t)) == t for t in tokens)  # each number as repr writes it
    assert len(got) == 200
    hand = HandChain(ARM)
    for k in range(0, 200, 13):
        cfg = {"elbow": np.radians(deg[k, 0]), "shoulder_pan": np.radians(deg[k, 1])}
        want = hand.world("tool0", cfg)
        np.testing.assert_allclose(got[k], (want.T if usd else want).ravel(), atol=1e-9)


@pytest.mark.parametrize("usd", [False, True], ids=["rows", "usd-layout"])
@pytest.mark.parametrize("links", [["tool0"], ["tool0", "finger_right"]])
def test_json_lines_are_what_json_dumps_writes(usd, links):
    """Every line re-dumped by json.dumps from its own parse is the same bytes (numbers as
    repr writes them, ", " and ": " separators), with rows holding values written with an
    exponent first, last and in between, and the matrices against the hand chain."""
    from test_urdf_cli import ARM, HandChain, xft

    rng = np.random.default_rng(5)
    deg = rng.uniform(-100, 100, (3000, 2))
    deg[[0, 1, 1500, 2998, 2999]] = 0.0  # axis-aligned: tiny values (exponents) in the pose
    lines = ["elbow shoulder_pan", *(f"{a!r} {b!r}" for a, b in deg.tolist())]
    args = ["--usd-layout"] if usd else []
    res = xft("world", ARM, *links, "--joints-stream", "--format", "json", *args,
              stdin="\n".join(lines) + "\n")  # fmt: skip
    assert res.returncode == 0, res.stderr
    out = res.stdout.splitlines()
    assert len(out) == 3000 * len(links)
    docs = [json.loads(r) for r in out]
    assert [json.dumps(d) for d in docs] == out
    assert [d["row"] for d in docs] == [k // len(links) + 1 for k in range(len(out))]
    order = [d["path"].rsplit("/", 1)[-1] for d in docs[: len(links)]]  # the tree's order
    assert sorted(order) == sorted(links)
    hand = HandChain(ARM)
    for k in [0, 1, 2, 1500, 2999]:
        cfg = {"elbow": np.radians(deg[k, 0]), "shoulder_pan": np.radians(deg[k, 1])}
        for j, link in enumerate(order):
            doc = docs[k * len(links) + j]
            assert doc["path"].endswith("/" + link)
            want = hand.world(link, cfg)
            np.testing.assert_allclose(doc["matrix"], want.T if usd else want, atol=1e-9)


def _fixed(x: float, p: int) -> str:
    """The text style by hand: %.pf, trailing zeros and point trimmed, no -0."""
    s = f"{x:.{p}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return "0" if s == "-0" else s


@pytest.mark.parametrize("p", [0, 2, 6, 9, 13])
def test_text_lines_match_fixed_point_by_hand(p):
    """Rounded rows (ties, whole numbers, values that round to zero, tiny and large ones)
    with a prefix and a suffix, against Python's own fixed-point formatting."""
    rng = np.random.default_rng(p)
    n = 20_000
    v = rng.standard_normal((n, 4)) * 10.0 ** rng.integers(-9, 12, (n, 4))
    for d in range(8):  # whole numbers, short ones
        v[d * 250 : (d + 1) * 250] = np.round(v[d * 250 : (d + 1) * 250], d)
    v[2000:2100] = rng.integers(-9, 9, (100, 4)) * 10.0**-p / 2  # exact ties and tiny values
    v[2100:2200] = rng.integers(-9, 9, (100, 4)) * 10.0 ** -(p + 1)  # rounding to zero: no -0
    v[2200] = [0.125, -2.5, 1e14, 99999.999999999]
    want = "".join(
        "/a.0/b  " + " ".join(_fixed(float(x), p) for x in row) + " 0 0 0 1\n" for row in v.tolist()
    )
    assert fmt.text_lines(v, p, b"/a.0/b  ", b" 0 0 0 1").decode() == want
    assert fmt.text_lines(v[:0], p, b"x ") == b""
