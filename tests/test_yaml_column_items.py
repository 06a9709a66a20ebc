"""The ``ops`` and ``keyframes`` items of big flat YAML scenes read as columns
(xformtree.io.yaml.column_items) give the same Scene as the YAML loader and the entry
reader alone.

Differential: seeded random documents mixing regular TRS, ops and keyframes items with
items that must be left to the loader (comments, blank lines, odd spacing, quoted names,
other key orders, invert, flow ops, interpolation), each read with the columns and with
the columns switched off (the exact loader's data through the entry reader, which
tests/test_yamlscene.py checks against hand computation). Every frame's name, parent,
local matrix at several times, ops (labels, values, sources), keyframe table and the
findings must be the same; errors the same message at the same place.
"""

from __future__ import annotations

import gc
import random
from pathlib import Path

import numpy as np
import pytest

from test_yaml_columns import (
    _num,
    _regular,
    _tail,
    _vec,
    assert_same_error,
    assert_same_scene,
    exact_scene,
    write,
)
from xformtree.io.yaml import columns
from xformtree.io.yaml.column_items import Items
from xformtree.io.yaml.parser import YamlDoc, read_source
from xformtree.io.yaml.read import _read
from xformtree.scene.check import check_loaded
from xformtree.transform.ops import ROTATE_ORDERS


@pytest.fixture(autouse=True)
def _collect():
    """The scenes of a test collected after it (a scene and its findings refer to each
    other): the process's peak memory stays that of one test, which the memory bounds of
    later tests' child processes inherit."""
    yield
    gc.collect()


N_ITEMS = 1500
TIMES = (None, -1.0, 0.0, 0.5, 1.0, 2.5, 6.0, 12.0, 13.5, 40.0)
ONE_KINDS = ("rotate_x", "rotate_y", "rotate_z")
VEC_KINDS = ("translate", *(f"rotate_{o}" for o in ROTATE_ORDERS))


def _op_value(rng: random.Random, kind: str) -> str:
    if kind in ONE_KINDS:
        return _num(rng)
    if kind == "scale" and rng.random() < 0.5:
        return _num(rng)
    return _vec(rng, 3)


def _kind(rng: random.Random) -> str:
    return rng.choice([*ONE_KINDS, *VEC_KINDS, "scale"])


def _flow_ops(rng: random.Random) -> str:
    items = []
    for _ in range(rng.randint(1, 3)):
        kind = _kind(rng)
        pad = rng.choice(["", " "])
        items.append(f"{{{pad}{kind}: {_op_value(rng, kind)}{pad}}}")
    pad = rng.choice(["", " "])
    return f"[{pad}" + rng.choice([", ", ",", " , "]).join(items) + f"{pad}]"


def _head(rng: random.Random, i: int, refs: list[str] | None) -> list[str]:
    name = f"n{i}"
    q = rng.random()
    shown = f'"{name}"' if q < 0.05 else (f"'{name}'" if q < 0.1 else name)
    lines = [f"  - name: {shown}{_tail(rng)}"]
    if refs and rng.random() < 0.3:
        lines.append(f"    parent: {rng.choice(refs)}{_tail(rng)}")
    return lines


def _end(rng: random.Random, lines: list[str]) -> str:
    if rng.random() < 0.15:
        lines.append(f"    mesh: meshes/part_{rng.randint(0, 9)}.obj{_tail(rng)}")
    if rng.random() < 0.1:
        lines.append(rng.choice(["", "  # between items", "# at column 1", "      # deeper"]))
    return "\n".join(lines) + "\n"


def _ops_item(rng: random.Random, i: int, refs: list[str] | None) -> str:
    """An ops item of the shape the columns read."""
    lines = _head(rng, i, refs)
    lines.append("    ops:" + rng.choice(["", "", "  # the ops"]))
    for _ in range(rng.randint(1, 4)):
        if rng.random() < 0.25:
            lines.append(f"      - about: {_vec(rng, 3)}{_tail(rng)}")
            lines.append(f"        ops: {_flow_ops(rng)}{_tail(rng)}")
        else:
            kind = _kind(rng)
            lines.append(f"      - {kind}: {_op_value(rng, kind)}{_tail(rng)}")
    return _end(rng, lines)


def _key(rng: random.Random, t: str, channels: tuple[str, ...]) -> str:
    parts = [f"time: {t}"]
    for c in channels:
        value = _num(rng) if c == "scale" and rng.random() < 0.3 else _vec(rng, 3)
        parts.append(f"{c}: {value}")
    pad = rng.choice(["", " "])
    return "{" + pad + rng.choice([", ", " , "]).join(parts) + pad + "}"


def _keys_item(rng: random.Random, i: int, refs: list[str] | None) -> str:
    """A keyframes item of the shape the columns read."""
    lines = _head(rng, i, refs)
    lines.append("    keyframes:" + rng.choice(["", "  # keys"]))
    channels = tuple(c for c in ("translate", "rotate", "scale", "pivot") if rng.random() < 0.6)
    if not channels and rng.random() < 0.8:  # keys of no channel: now and then
        channels = ("translate",)
    t = rng.choice([-3, 0, 0, 1])
    for _ in range(rng.randint(1, 4)):
        shown = str(t) if rng.random() < 0.7 else f"{t}.0"
        lines.append(f"      - {_key(rng, shown, channels)}{_tail(rng)}")
        t += rng.choice([1, 2, 12])
    return _end(rng, lines)


def _left(rng: random.Random, i: int) -> str:
    """Ops and keyframes items the columns leave to the YAML loader."""
    n = f"n{i}"
    return rng.choice(
        [
            f"  - name: {n}\n    ops:\n      - {{rotate_y: 30}}\n",
            f"  - name: {n}\n    ops:\n      - scale: 2\n        invert: true\n",
            f"  - name: {n}\n    ops:\n      - orient: [1, 0, 0, 1]\n",
            f"  - name: {n}\n    ops:\n      - translate: [1, 2, 3]\n\n      - rotate_x: 5\n",
            f"  - name: {n}\n    ops:\n      - translate: [1, 2, 3]\n      # c\n"
            "      - rotate_x: 5\n",
            f"  - name: {n}\n    ops:\n    - translate: [1, 2, 3]\n",
            f"  - name: {n}\n    ops: [{{translate: [1, 2, 3]}}]\n",
            f"  - name: {n}\n    ops:\n      - about: [1, 0, 0]\n        ops:\n"
            "          - rotate_z: 90\n",
            f"  - name: {n}\n    ops:\n      - about: [1, 0, 0]\n        ops: [{{rotate_z: 90}}]\n"
            "        invert: true\n",
            f"  - name: {n}\n    ops:\n      - euler: {{angles: [1, 2, 3], seq: XYZ}}\n",
            f"  - name: {n}\n    keyframes:\n      - {{time: 0, rotate: [0, 0, 9]}}\n"
            "    interpolation: squad\n",
            f"  - name: {n}\n    keyframes:\n      - {{translate: [0, 0, 9], time: 0}}\n",
            f"  - name: {n}\n    rotate_order: zyx\n    keyframes:\n"
            "      - {time: 0, rotate: [0, 0, 9]}\n",
            f"  - name: {n}\n    keyframes:\n      - {{time: 0, orient: [1, 0, 0, 0]}}\n",
            f"  - name: {n}\n    keyframes:\n      - time: 0\n        translate: [1, 2, 3]\n",
            f"  - name: {n}\n    mesh: meshes/a.obj\n    ops:\n      - rotate_x: 5\n",
        ]
    )


def scene_text(seed: int, *, refs: bool = False, n: int = N_ITEMS) -> str:
    rng = random.Random(seed)
    out = [
        "# generated\nxformtree: 1\nup_axis: Z\n",
        rng.choice(["", "interpolation: squad\n"]),
        "prototypes:\n  wheel:\n    children:\n      - {name: hub, translate: [0, 0, 1]}\n",
        "frames:\n",
    ]
    targets: list[str] = []
    for i in range(n):
        r = rng.random()
        if r < 0.5:
            item = _regular(rng, i, refs=targets if refs else None)
        elif r < 0.7:
            item = _ops_item(rng, i, targets if refs else None)
        elif r < 0.9:
            item = _keys_item(rng, i, targets if refs else None)
        else:
            item = _left(rng, i)
        out.append(item)
        if refs and "parent:" not in item and rng.random() < 0.05:
            targets.append(f"n{i}" if rng.random() < 0.5 else f"/n{i}")
    return "".join(out)


def assert_same(a, b) -> None:
    """assert_same_scene, plus locals at key times and every keyframe table."""
    assert_same_scene(a, b)
    for t in TIMES:
        la, lb = a.local(t), b.local(t)
        assert np.array_equal(la, lb) and np.array_equal(np.signbit(la), np.signbit(lb)), t
    for fa, fb in zip(a.frames, b.frames, strict=True):
        assert _all_ops(fa.ops) == _all_ops(fb.ops)
        assert fa.animated == fb.animated
        if fa.track is None:
            continue
        ta, tb = fa.track, fb.track
        assert ta.interpolation == tb.interpolation
        for name in ("times", "translate", "rotation", "scale", "pivot"):
            va, vb = getattr(ta, name), getattr(tb, name)
            assert (va is None) == (vb is None), name
            if va is not None:
                assert np.array_equal(va, vb), name


def _all_ops(ops) -> list[tuple]:
    """Every op, nested ones too (depth-first): kind, value, invert, source, nesting."""
    out = []
    stack = [(op, 0) for op in reversed(ops)]
    while stack:
        op, depth = stack.pop()
        out.append((op.kind, repr(op.value), op.invert, tuple(op.source or ()), depth))
        stack.extend((o, depth + 1) for o in reversed(op.ops))
    return out


def _taken(p: Path) -> Items:
    rows = columns.scan(p.read_bytes(), str(p))
    assert rows is not None and rows.items is not None
    return rows.items


def column_scene(p: Path):
    """The scene read through the columns, never falling back to the whole text."""
    src = read_source(p)
    rows = columns.scan(src, str(p))
    assert rows is not None
    data, rows.data = rows.data, None
    return _read(
        YamlDoc(data, str(p), loader="columns", src=src), p.parent, drop_data=True, rows=rows
    )


@pytest.mark.parametrize("seed", range(6))
def test_ops_and_keyframes_items_read_as_the_loader_reads_them(tmp_path, seed):
    p = write(tmp_path, scene_text(seed))
    items = _taken(p)
    assert items.ops.n > N_ITEMS // 8 and items.keys.n > N_ITEMS // 8  # the columns read them
    assert_same(column_scene(p), exact_scene(p))


@pytest.mark.parametrize("seed", [20, 21])
def test_check_finds_the_same(tmp_path, seed):
    """check's screening (the op table: column ops made into Op objects when asked for)
    reports what it reports on the loader's scene."""
    p = write(tmp_path, scene_text(seed))
    a, b = column_scene(p), exact_scene(p)
    for t in (None, 0.5, 12.0):
        found = check_loaded(a, t)
        assert found and found == check_loaded(b, t)


@pytest.mark.parametrize("seed", [10, 11])
def test_items_with_parent_references(tmp_path, seed):
    p = write(tmp_path, scene_text(seed, refs=True))
    items = _taken(p)
    assert items.ops.refs and items.keys.refs
    assert_same(column_scene(p), exact_scene(p))


def test_the_bench_scene(tmp_path):
    import sys

    sys.path.insert(0, str(Path(__file__).parent.parent / "bench"))
    from yaml_load import generate_flat

    p = write(tmp_path, generate_flat(20_000, seed=4))
    items = _taken(p)
    assert items.ops.n > 2000 and items.keys.n > 1000
    assert_same(column_scene(p), exact_scene(p))


def test_ops_locals_by_hand(tmp_path):
    """One ops item and one keyed item among many rows, against matrices written here."""
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    body = "".join(f"  - name: r{i}\n    translate: [1, 2, 3]\n" for i in range(4000))
    text = (
        "xformtree: 1\nframes:\n" + body + "  - name: a\n    ops:\n      - translate: [1, 0, 0]\n"
        "      - about: [0, 1, 0]\n        ops: [{rotate_z: 30}, {scale: 2}]\n"
        "  - name: k\n    keyframes:\n      - {time: 0, translate: [0, 0, 0]}\n"
        "      - {time: 10, translate: [10, 0, 0], scale: 2}\n"
    )
    text = text.replace("scale: 2}\n", "scale: [2, 2, 2]}\n", 1).replace(
        "[10, 0, 0], scale: [2, 2, 2]}", "[10, 0, 0]}"
    )
    p = write(tmp_path, text)
    assert _taken(p).ops.n == 1
    scene = column_scene(p)
    # T(1,0,0) · T(0,1,0) · Rz(30) · S(2) · T(0,-1,0)
    rz = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    t = np.eye(4)
    t[:3, 3] = [1, 1, 0]
    back = np.eye(4)
    back[1, 3] = -1
    want = t @ rz @ np.diag([2.0, 2, 2, 1]) @ back
    assert np.allclose(scene.local()[scene.index("/a")], want)
    k = scene.index("/k")
    assert np.allclose(scene.local(5.0)[k][:3, 3], [5, 0, 0])


ERRORS = [
    ("      - rotate_x: ", "      - rotate_x: [1, 2, 3]  # "),  # a vector for a number
    ("      - translate: [", "      - translate: 5  # ["),  # a number for a vector
    ("      - translate: [", "      - translate: [1, 2, "),  # four numbers
    ("      - translate: [", "      - translate: [1e999, "),  # not finite
    ("      - {time: ", "      - {time: -100, translate: [0, 0, 0], time2: "),
    ("      - {time: ", "      - {time: 1e999, "),
    ("    ops:\n", "    ops:\n      - rotate_q: 3\n"),  # an unknown kind
    # an empty list is the reader's error, not an absent value
    ("      - translate: [", "      - translate: []  # ["),
    ("      - {time: 0, translate: [", "      - {time: 0, translate: [], rotate: ["),
    ("ops: [{", "ops: [{translate: []}, {"),
    ("    translate: [", "    translate: []  # ["),
]


@pytest.mark.parametrize("old,new", ERRORS)
def test_errors_are_the_loaders(tmp_path, old, new):
    assert_same_error(tmp_path, scene_text(2), old, new)


@pytest.mark.parametrize(
    "item",
    [
        # times not increasing, unlike channels, an overflowing product
        "  - name: bad\n    keyframes:\n      - {time: 2, translate: [0, 0, 0]}\n"
        "      - {time: 1, translate: [0, 0, 0]}\n",
        "  - name: bad\n    keyframes:\n      - {time: 0, translate: [0, 0, 0]}\n"
        "      - {time: 1, rotate: [0, 0, 0]}\n",
        "  - name: bad\n    ops:\n      - scale: 1e300\n      - scale: 1e300\n",
        "  - name: n7\n    ops:\n      - rotate_x: 1\n",  # a duplicate name
    ],
)
@pytest.mark.filterwarnings("ignore:overflow encountered in matmul")  # the loader's product
def test_refused_items_are_the_loaders_errors(tmp_path, item):
    assert_same_error(tmp_path, scene_text(3), "  - name: ", item + "  - name: ")
