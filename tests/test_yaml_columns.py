"""Big flat YAML scenes read as columns (xformtree.io.yaml.columns) give the same Scene,
findings and errors as the exact loader's reading of the whole text.

The reference is the exact path: libyaml's events (``load_yaml(..., fast=False)``) read by
the scene reader entry by entry, which tests/test_yamlscene.py and test_yamlio.py check
against hand computation and PyYAML. The numbers of the columns are also checked against
PyYAML's CSafeLoader directly.
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest
import yaml

from xformtree.errors import XformtreeError
from xformtree.io.yaml import columns
from xformtree.io.yaml.parser import load_yaml, read_source
from xformtree.io.yaml.read import _read, load_yaml_scene
from xformtree.transform.ops import ROTATE_ORDERS

N_ITEMS = 1500  # > 2 * FAST_MIN_BYTES of text: the columns are tried


def _num(rng: random.Random) -> str:
    """Every spelling of a YAML 1.2 core decimal number the columns accept."""
    r = rng.random()
    x = rng.uniform(-50, 50)
    if r < 0.15:
        return rng.choice(["0", "-0", "+0", "00", "-00", "+3", "-7", "012", "1.", "-2.", ".5"])
    if r < 0.3:
        return rng.choice(["1e3", "-2E-2", "+1.5e+2", "1.e5", ".5e-1", "-0.0", "-0e5", "7e-0"])
    if r < 0.4:
        return str(rng.randint(-(10**20), 10**20))  # big ints: rounded as float() does
    if r < 0.6:
        return repr(x)  # 17 significant digits
    return f"{x:.3f}"


def _vec(rng: random.Random, n: int) -> str:
    seps = [", ", ",", " , ", ",  "]
    inner = rng.choice(seps).join(_num(rng) for _ in range(n))
    return "[" + rng.choice(["", " "]) + inner + rng.choice(["", " "]) + "]"


def _tail(rng: random.Random) -> str:
    r = rng.random()
    if r < 0.1:
        return "  # a comment: with [brackets], 'quotes' & *stars*"
    if r < 0.15:
        return "   "
    return ""


def _regular(rng: random.Random, i: int, *, refs: list[str] | None) -> str:
    """One regular item: every key the columns accept, in their order, each optional."""
    name = f"n{i}"
    q = rng.random()
    shown = f'"{name}"' if q < 0.05 else (f"'{name}'" if q < 0.1 else name)
    lines = [f"  - name: {shown}{_tail(rng)}"]
    if refs and rng.random() < 0.3:
        lines.append(f"    parent: {rng.choice(refs)}{_tail(rng)}")
    if rng.random() < 0.8:
        lines.append(f"    translate: {_vec(rng, 3)}{_tail(rng)}")
    r = rng.random()
    if r < 0.5:
        lines.append(f"    rotate: {_vec(rng, 3)}{_tail(rng)}")
        if rng.random() < 0.4:
            lines.append(f"    rotate_order: {rng.choice(ROTATE_ORDERS)}{_tail(rng)}")
    elif r < 0.75:
        if rng.random() < 0.5:  # unit
            q4 = np.array([rng.gauss(0, 1) for _ in range(4)])
            q4 /= np.linalg.norm(q4)
            lines.append(f"    orient: [{', '.join(repr(float(c)) for c in q4)}]")
        else:  # not unit: a finding
            lines.append(f"    orient: [2, {_vec(rng, 3)[1:]}{_tail(rng)}")
    s = rng.random()
    if s < 0.3:
        lines.append(f"    scale: {rng.choice(['2', '0.5', '-1', '1e1', '3.'])}{_tail(rng)}")
    elif s < 0.5:
        lines.append(f"    scale: {_vec(rng, 3)}{_tail(rng)}")
    if rng.random() < 0.2:
        lines.append(f"    pivot: {_vec(rng, 3)}{_tail(rng)}")
    if rng.random() < 0.1:
        lines.append(f"    mesh: meshes/part_{rng.randint(0, 9)}.obj{_tail(rng)}")
    if rng.random() < 0.1:
        lines.append(rng.choice(["", "  # between items", "# at column 1", "      # deeper"]))
    return "\n".join(lines) + "\n"


def _other(rng: random.Random, i: int) -> str:
    """An item the columns leave to the YAML loader."""
    name = f"n{i}"
    return rng.choice(
        [
            f"  - name: {name}\n    ops:\n      - translate: [1, 2, 3]\n      - rotate_y: 30\n",
            f"  - name: {name}\n    keyframes:\n      - {{time: 0, translate: [0, 0, 0]}}\n"
            "      - {time: 2, translate: [4, 0, 0]}\n",
            f"  - name: {name}\n    translate: [1, 2, 3]\n    children:\n"
            f"      - {{name: c{i}, rotate: [0, 90, 0]}}\n",
            f"  - {{name: {name}, translate: [1, 2, 3]}}\n",
            f'  - name: "{name}"  # quoted, with an escape\n    mesh: "a\\tb.obj"\n',
            f"  - name: {name}\n    translate: &t{i} [1, 2, 3]\n    pivot: *t{i}\n",
            f"  - name: {name}\n    rotate: [0, 0, 90]\n    # a comment inside\n    scale: 2\n",
            f"  - name: {name}\n    scale: 2\n    translate: [1, 2, 3]\n",  # key order
            f"  - name: {name}\n    instance: wheel\n",
            f"  - name: {name}\n    axis_angle: {{axis: [0, 0, 2], angle: 45}}\n",
        ]
    )


def scene_text(seed: int, *, refs: bool = False, n: int = N_ITEMS) -> str:
    rng = random.Random(seed)
    out = [
        "# generated\nxformtree: 1\nup_axis: Z\nmeters_per_unit: 0.01\n",
        "prototypes:\n  wheel:\n    children:\n      - {name: hub, translate: [0, 0, 1]}\n",
        "frames:\n",
    ]
    targets: list[str] = []
    for i in range(n):
        if rng.random() < 0.2:
            out.append(_other(rng, i))
        else:
            item = _regular(rng, i, refs=targets if refs else None)
            out.append(item)
            if refs and "parent:" not in item and rng.random() < 0.05:  # a root
                targets.append(f"n{i}" if rng.random() < 0.5 else f"/n{i}")
    if rng.random() < 0.5:
        out.append("interpolation: squad\n")  # a root key after the frames
    return "".join(out)


def exact_scene(path: Path):
    """The reference: the whole text through the exact loader, read entry by entry."""
    return _read(load_yaml(read_source(path), str(path), fast=False), path.parent, drop_data=True)


def assert_same_scene(a, b) -> None:
    assert len(a) == len(b)
    assert [a.path(i) for i in range(len(a))] == [b.path(i) for i in range(len(b))]
    assert np.array_equal(a.parents, b.parents)
    for t in (None, 0.0, 1.0, 2.5):
        la, lb = a.local(t), b.local(t)
        assert np.array_equal(la, lb) and np.array_equal(np.signbit(la), np.signbit(lb))
    assert (a.up_axis, a.meters_per_unit) == (b.up_axis, b.meters_per_unit)
    assert a.findings == b.findings
    for fa, fb in zip(a.frames, b.frames, strict=True):
        assert (fa.path, fa.name, fa.parent, fa.instance_of) == (
            fb.path, fb.name, fb.parent, fb.instance_of
        )  # fmt: skip
        assert tuple(fa.source) == tuple(fb.source)
        assert [(o.label(), repr(o.value), tuple(o.source or ())) for o in fa.ops] == [
            (o.label(), repr(o.value), tuple(o.source or ())) for o in fb.ops
        ]
        assert (fa.mesh is None) == (fb.mesh is None)
        if fa.mesh is not None:
            assert fa.mesh.label == fb.mesh.label
        assert (fa.track is None) == (fb.track is None)


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "big.yaml"
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_columns_give_the_exact_scene(tmp_path, seed):
    p = write(tmp_path, scene_text(seed))
    rows = columns.scan(p.read_bytes(), str(p))
    assert rows is not None and rows.n > N_ITEMS // 2  # the columns are taken
    assert_same_scene(load_yaml_scene(p), exact_scene(p))


def test_columns_with_parent_references(tmp_path):
    p = write(tmp_path, scene_text(5, refs=True))
    rows = columns.scan(p.read_bytes(), str(p))
    assert rows is not None and rows.refs
    assert_same_scene(load_yaml_scene(p), exact_scene(p))


def test_column_numbers_are_pyyaml_numbers(tmp_path):
    """Numbers with a dot read the same in YAML 1.1 (PyYAML) and 1.2."""
    rng = random.Random(3)
    vals = [[rng.uniform(-1e3, 1e3) for _ in range(3)] for _ in range(4000)]
    text = "xformtree: 1\nframes:\n" + "".join(
        f"  - name: n{i}\n    translate: [{', '.join(repr(x) for x in v)}]\n"
        for i, v in enumerate(vals)
    )
    rows = columns.scan(text.encode(), "t.yaml")
    assert rows is not None and rows.n == len(vals)
    want = yaml.load(text, Loader=yaml.CSafeLoader)["frames"]
    assert rows.names == [f["name"] for f in want]
    assert np.array_equal(rows.translate[1], np.array([f["translate"] for f in want]))


def _error(fn) -> tuple[str, int | None, int | None]:
    with pytest.raises(XformtreeError) as e:
        fn()
    return (e.value.message, e.value.line, e.value.col)


def assert_same_error(tmp_path: Path, text: str, old: str, new: str) -> None:
    """``old`` replaced by ``new`` once, in the second half of ``text``: the reader's error
    (message, line, column) is the exact reader's."""
    at = text.index(old, len(text) // 2)
    p = write(tmp_path, text[:at] + new + text[at + len(old) :])
    assert _error(lambda: load_yaml_scene(p)) == _error(lambda: exact_scene(p))


MUTATIONS = [
    ("    translate: [", "    translate: [1e999, "),  # not finite
    ("    translate: [", "    translate: [" + "9" * 400 + ", "),  # an int too large
    ("    orient: [", "    orient: [0, 0, 0, 0, "),  # four zeros and more: wrong length
    ("  - name: n7", "  - name: n6"),  # a duplicate top-level name
    ("    rotate: [", "    rotate: [[, "),  # malformed YAML
    ("    scale: ", "    scale: [1, 2]  # "),
    ("    translate: [", "    translate: [.inf, "),
    ("  - name: n", "  - name: null  # n"),
    ("    mesh: ", "    mesh: 12  # "),
    ("    rotate_order: ", "    rotate_order: abc  # "),
]


@pytest.mark.parametrize("old,new", MUTATIONS)
def test_errors_are_the_exact_readers(tmp_path, old, new):
    assert_same_error(tmp_path, scene_text(1), old, new)


def test_zero_quaternion_in_a_row(tmp_path):
    text = "xformtree: 1\nframes:\n" + "".join(
        f"  - name: n{i}\n    orient: [{'0, 0, 0, 0' if i == 2900 else '1, 0, 0, 0'}]\n"
        for i in range(4000)
    )
    p = write(tmp_path, text)
    assert columns.scan(text.encode(), "t.yaml") is not None
    got = _error(lambda: load_yaml_scene(p))
    assert got == _error(lambda: exact_scene(p))
    assert got[1:] == (2 + 2 * 2900 + 2, 13)  # the orient value of n2900, by hand


def test_a_run_inside_a_quoted_scalar_is_not_rows(tmp_path):
    """A double-quoted scalar spanning lines swallows what looks like regular items: the
    placeholder's frames list differs and the whole text is read instead."""
    body = "".join(f"  - name: n{i}\n    translate: [1, 2, 3]\n" for i in range(3000))
    text = (
        'xformtree: 1\nframes:\n  - name: a\n    mesh: "x\n'
        "  - name: b\n    translate: [1, 2, 3]\n"
        '  - name: c"\n' + body
    )
    p = write(tmp_path, text)
    assert columns.scan(text.encode(), "t.yaml") is None
    assert_same_scene(load_yaml_scene(p), exact_scene(p))


def test_items_after_the_frames_key_elsewhere_are_not_rows(tmp_path):
    body = "".join(f"  - name: n{i}\n    translate: [1, 2, 3]\n" for i in range(3000))
    text = "xformtree: 1\nframes:\n" + body + "prototypes:\n  - name: x\n"
    p = write(tmp_path, text)
    assert _error(lambda: load_yaml_scene(p)) == _error(lambda: exact_scene(p))
