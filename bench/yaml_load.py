"""YAML scene loading: xformtree's parser vs PyYAML's CSafeLoader vs libyaml's bare event parse.

Run: .venv/bin/python bench/yaml_load.py [--frames N] [--repeat K] [--keep FILE]
     .venv/bin/python bench/yaml_load.py --frames 1000000 --load-world

Generates a realistic scene file in the reference's YAML format (a ``frames:`` list mixing nested
``children`` and flat ``parent:`` entries, TRS keys with flow lists, some ``ops`` and
``keyframes``; 100k frames is ~17 MB), then times, each the best of K runs on the same text:

- ``load_yaml``                 xformtree.io.yaml.parser.load_yaml (the path it takes is printed)
- ``… exact loader``            the libyaml-event loader alone (what a declined file costs)
- ``load_yaml + first loc()``   the fast path, then the lazy locations (an error report)
- ``CSafeLoader``               ``yaml.load(text, Loader=yaml.CSafeLoader)`` (PyYAML, libyaml)
- ``libyaml events``            ``yaml._yaml.CParser(text).get_event`` to the end, no data
- ``libyaml parse in C``        ``CParser(text).raw_parse()``: no Python objects at all

with wall and CPU times and the ratios CSafeLoader / each (> 1: faster than CSafeLoader);
the issue's target is load_yaml at least 3x faster than CSafeLoader. Then it breaks one
line in the middle of the file and prints where load_yaml and CSafeLoader report the error.

``--load-world`` measures a whole load instead: a flat scene of N top-level frames (TRS,
ops and keyframes bodies as above, no meshes) written to a temporary file, then
``xft world FILE /n0`` and the library's ``xformtree.load`` + ``world_of("/n0")``, each
in a fresh process: wall and CPU seconds and peak memory (the child's maximum RSS).

Not a test: the machine is shared and noisy (CPU times are the steadier numbers).
"""

from __future__ import annotations

import argparse
import io
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import yaml
import yaml._yaml

from xformtree.errors import XformtreeError
from xformtree.io.yaml import parser as yamlio

MESHES = ["body", "wheel", "door", "seat", "lamp", "bolt", "panel", "gear", "arm", "hinge"]


def _num(rng: random.Random, scale: float = 10.0) -> str:
    """A number as people author them: integers, short decimals, the odd long float."""
    r = rng.random()
    if r < 0.3:
        return "0"
    if r < 0.45:
        return str(rng.randint(-5, 5))
    if r < 0.9:
        return f"{rng.uniform(-scale, scale):.3f}".rstrip("0").rstrip(".") or "0"
    return repr(rng.uniform(-scale, scale))


def _scale(rng: random.Random) -> str:
    r = rng.random()
    if r < 0.5:
        return rng.choice(["1", "2", "0.5", "0.25", "1.5", "-1"])
    return f"{rng.uniform(0.1, 3.0):.3f}".rstrip("0").rstrip(".")


def _vec(rng: random.Random, n: int = 3, scale: float = 10.0) -> str:
    return "[" + ", ".join(_num(rng, scale) for _ in range(n)) + "]"


def _frame_body(
    rng: random.Random, out: io.StringIO, ind: str, *, flat_parent: str | None, meshes: bool = True
) -> None:
    """The keys of one frame after `name:`, at indentation `ind`."""
    if flat_parent is not None:
        out.write(f"{ind}parent: {flat_parent}\n")
    kind = rng.random()
    if kind < 0.78:  # TRS form
        out.write(f"{ind}translate: {_vec(rng)}\n")
        if rng.random() < 0.7:
            out.write(f"{ind}rotate: {_vec(rng, 3, 180.0)}\n")
            if rng.random() < 0.2:
                out.write(f"{ind}rotate_order: {rng.choice(['xyz', 'zyx', 'yxz'])}\n")
        elif rng.random() < 0.5:
            q = [rng.gauss(0, 1) for _ in range(4)]
            s = sum(c * c for c in q) ** 0.5
            out.write(f"{ind}orient: [{', '.join(f'{c / s:.7f}' for c in q)}]\n")
        if rng.random() < 0.5:
            if rng.random() < 0.5:
                out.write(f"{ind}scale: {_scale(rng)}\n")
            else:
                out.write(f"{ind}scale: [{_scale(rng)}, {_scale(rng)}, {_scale(rng)}]\n")
        if rng.random() < 0.2:
            out.write(f"{ind}pivot: {_vec(rng, 3, 1.0)}\n")
    elif kind < 0.93:  # ordered ops
        out.write(f"{ind}ops:\n")
        out.write(f"{ind}  - translate: {_vec(rng)}\n")
        out.write(f"{ind}  - rotate_{rng.choice('xyz')}: {_num(rng, 180.0)}\n")
        if rng.random() < 0.3:
            out.write(f"{ind}  - about: {_vec(rng, 3, 1.0)}\n")
            out.write(f"{ind}    ops: [{{rotate_y: {_num(rng, 90.0)}}}]\n")
    else:  # keyframes
        out.write(f"{ind}keyframes:\n")
        for t in range(rng.randint(2, 4)):
            trs = f"translate: {_vec(rng)}, rotate: {_vec(rng, 3, 90.0)}"
            out.write(f"{ind}  - {{time: {t * 12}, {trs}}}\n")
    if meshes and rng.random() < 0.3:
        out.write(f"{ind}mesh: meshes/{rng.choice(MESHES)}_{rng.randint(0, 99)}.obj\n")


def generate_scene(n_frames: int = 100_000, seed: int = 0) -> str:
    """A YAML scene with exactly `n_frames` frames: groups of nested children (up to 5
    levels) plus flat `parent:` entries that point into them, in the reference's format."""
    rng = random.Random(seed)
    out = io.StringIO()
    out.write(
        "# generated by bench/yaml_load.py\nxformtree: 1\nup_axis: Y\nmeters_per_unit: 0.01\n"
    )
    out.write("prototypes:\n  wheel:\n    mesh: meshes/wheel.obj\n")
    out.write("    children:\n      - {name: hub, translate: [0, 0, 0.05]}\n")
    out.write("frames:\n")
    made = 0
    paths: list[str] = []
    group = 0
    while made < n_frames:
        if paths and rng.random() < 0.2:  # a flat entry
            name = f"flat_{made}"
            out.write(f"  - name: {name}\n")
            _frame_body(rng, out, "    ", flat_parent=rng.choice(paths))
            made += 1
            continue
        # a nested group: iterative depth-first writing with an explicit stack
        name = f"group_{group}"
        group += 1
        stack = [(name, f"/{name}", "  ", rng.randint(0, 4))]
        while stack:
            nm, path, ind, n_children = stack.pop()
            out.write(f"{ind}- name: {nm}\n")
            _frame_body(rng, out, ind + "  ", flat_parent=None)
            made += 1
            if rng.random() < 0.05:
                paths.append(path)
            depth = path.count("/")
            if n_children and depth < 5 and made + len(stack) + n_children <= n_frames:
                out.write(f"{ind}  children:\n")
                for c in reversed(range(n_children)):
                    cn = f"n{made}_{c}"
                    stack.append((cn, f"{path}/{cn}", ind + "    ", rng.randint(0, 3)))
                # children are written after this frame's other keys; the stack order keeps
                # each child's block under its parent's `children:` (depth-first).
    return out.getvalue()


def generate_flat(n_frames: int, seed: int = 0) -> str:
    """A scene of `n_frames` top-level frames n0, n1, … (no meshes: a missing mesh is a
    warning whose location costs a second, exact parse)."""
    rng = random.Random(seed)
    out = io.StringIO()
    out.write("# generated by bench/yaml_load.py\nxformtree: 1\nframes:\n")
    for i in range(n_frames):
        out.write(f"  - name: n{i}\n")
        _frame_body(rng, out, "    ", flat_parent=None, meshes=False)
    return out.getvalue()


_LIBRARY_CHILD = """
import json, sys, time
t0 = time.perf_counter()
import xformtree
scene = xformtree.load(sys.argv[1])
t1 = time.perf_counter()
w = scene.world_of("/n0")
t2 = time.perf_counter()
print(json.dumps({"load": t1 - t0, "world": t2 - t1, "frames": len(scene)}))
"""


def _child(cmd: list[str]) -> tuple[float, float, float, str]:
    """(wall s, CPU s, peak RSS MB, stdout) of one child process (its own rusage)."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err)
        _, status, ru = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        if proc.returncode:
            raise RuntimeError(err.read().decode()[-2000:])
        return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024, out.read().decode()


def load_world(frames: int) -> None:
    """Time and peak memory of a whole load of a big flat scene, plus one world matrix."""
    text = generate_flat(frames)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "big.yaml")
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        size_mb = len(text.encode()) / 1e6
        del text
        print(f"Load + world: {frames:,} flat frames, {size_mb:.0f} MB")
        xft = os.path.join(os.path.dirname(sys.executable), "xft")
        wall, cpu, rss, out = _child([xft, "world", path, "/n0"])
        print(f"  xft world FILE /n0       {wall:7.2f} s wall {cpu:7.2f} s CPU {rss:7.0f} MB peak")
        wall, cpu, rss, out = _child([sys.executable, "-c", _LIBRARY_CHILD, path])
        got = json.loads(out)
        print(
            f"  xformtree.load + world_of {wall:6.2f} s wall {cpu:7.2f} s CPU {rss:7.0f} MB peak "
            f"(load {got['load']:.2f} s, world_of {got['world']:.3f} s, {got['frames']:,} frames)"
        )


def bare_events(text: str) -> None:
    """libyaml's event stream as PyYAML hands it to Python, building nothing."""
    parser = yaml._yaml.CParser(text)
    get = parser.get_event
    end = yaml.StreamEndEvent
    while get().__class__ is not end:
        pass


def raw_parse(text: str) -> None:
    """libyaml's parser in C alone (no Python event objects)."""
    yaml._yaml.CParser(text).raw_parse()


def best(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """(wall, CPU) seconds, each the best of `repeat` runs. On a shared machine the CPU
    time of this process is the steadier of the two."""
    walls, cpus = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return min(walls), min(cpus)


def _first_error(fn: Callable[[], object]) -> tuple[tuple[int, int], float]:
    t0 = time.perf_counter()
    try:
        fn()
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark
        return (mark.line + 1, mark.column + 1), time.perf_counter() - t0
    except XformtreeError as e:
        return (e.line or 0, e.col or 0), time.perf_counter() - t0
    raise AssertionError("no error raised")


def run(rows: list[dict] | None = None, *, frames: int = 100_000, repeat: int = 3) -> None:
    """Print the comparison; append one dict per measurement to `rows` when given (for
    bench/compose.py): {"bench": "yaml_load", "what", "seconds", "cpu_seconds", "ratio"},
    ratio = CSafeLoader time / this time (> 1: faster than CSafeLoader)."""
    text = generate_scene(frames)
    size_mb = len(text.encode()) / 1e6
    doc = yamlio.load_yaml(text, "bench.yaml")
    why = f" (declined: {doc.declined})" if doc.declined else ""
    print(
        f"YAML load: {frames:,} frames, {size_mb:.1f} MB, best of {repeat}; load_yaml takes "
        f"the {doc.loader} path{why}"
    )

    def fast_then_loc() -> None:
        d = yamlio.load_yaml(text, "bench.yaml")
        d.loc(("frames", 0))  # the first location: runs the exact loader (lazily)

    measured = [
        ("load_yaml", lambda: yamlio.load_yaml(text, "bench.yaml")),
        (
            "load_yaml, exact loader (declined file)",
            lambda: yamlio.load_yaml(text, "bench.yaml", fast=False),
        ),
        ("load_yaml + first loc()", fast_then_loc),
        ("CSafeLoader (PyYAML + libyaml)", lambda: yaml.load(text, Loader=yaml.CSafeLoader)),
        ("libyaml events, nothing built", lambda: bare_events(text)),
        ("libyaml parse in C, no Python events", lambda: raw_parse(text)),
    ]
    times = {what: best(fn, repeat) for what, fn in measured}
    csafe_wall, csafe_cpu = times["CSafeLoader (PyYAML + libyaml)"]
    print(f"  {'':<40} {'wall s':>8} {'CPU s':>8} {'MB/s':>7}  CSafeLoader / this (wall, CPU)")
    for what, (wall, cpu) in times.items():
        print(
            f"  {what:<40} {wall:8.2f} {cpu:8.2f} {size_mb / wall:7.1f}  "
            f"{csafe_wall / wall:5.1f}x {csafe_cpu / cpu:5.1f}x"
        )
        if rows is not None:
            rows.append({"bench": "yaml_load", "what": what, "seconds": wall,
                         "cpu_seconds": cpu, "ratio": csafe_wall / wall})  # fmt: skip
    wall, cpu = times["load_yaml"]
    print(
        f"  target: load_yaml >= 3x faster than CSafeLoader: {csafe_wall / wall:.1f}x wall, "
        f"{csafe_cpu / cpu:.1f}x CPU"
    )

    # The same line:column errors: break one line in the middle of the file.
    lines = text.split("\n")
    k = len(lines) // 2
    while ": [" not in lines[k]:
        k += 1
    lines[k] = lines[k].replace(": [", ": [[", 1).replace("]", "]]]", 1)
    bad = "\n".join(lines)
    ours, t_ours = _first_error(lambda: yamlio.load_yaml(bad, "bench.yaml"))
    theirs, t_theirs = _first_error(lambda: yaml.load(bad, Loader=yaml.CSafeLoader))
    print(
        f"  malformed at line {k + 1}: load_yaml reports {ours[0]}:{ours[1]} in {t_ours:.2f} s, "
        f"CSafeLoader {theirs[0]}:{theirs[1]} in {t_theirs:.2f} s"
        + ("" if ours == theirs else "   <-- DIFFERENT")
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", help="also write the generated scene to this file")
    ap.add_argument(
        "--load-world", action="store_true", help="time and peak memory of a whole load instead"
    )
    args = ap.parse_args()
    if args.load_world:
        load_world(args.frames)
        return
    if args.keep:
        with open(args.keep, "w", encoding="utf-8") as f:
            f.write(generate_scene(args.frames))
    run(frames=args.frames, repeat=args.repeat)


if __name__ == "__main__":
    main()
