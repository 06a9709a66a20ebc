"""Scale: deep chains and selected frames cost what the selection needs, not O(depth²)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from xformtree.scene.model import Scene

_XFT = os.path.join(os.path.dirname(sys.executable), "xft")

# The child runs under a 4 GB address-space limit, so a regression that builds every path
# of the chain (~3.5·10^10 characters) fails fast instead of swapping the machine.
_LIMITED = """
import resource, subprocess, sys
resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
sys.exit(subprocess.run(sys.argv[1:]).returncode)
"""


def _run_measured(cmd: list[str]) -> tuple[int, str, str, float]:
    """(exit code, stdout, stderr, peak RSS MB) of ``cmd`` under the address limit (the
    rusage wait4 reports covers the waited-for grandchild)."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        proc = subprocess.Popen([sys.executable, "-c", _LIMITED, *cmd], stdout=out, stderr=err)
        _, status, ru = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return proc.returncode, out.read().decode(), err.read().decode(), ru.ru_maxrss / 1024


def test_world_of_the_deepest_frame_of_a_100000_level_chain(tmp_path):
    n = 100_000
    lines = ["frames:"]
    lines += [f"  - {{name: n{k}, parent: n{k - 1}, translate: [0, 0, 1]}}" for k in
              range(n - 1, 0, -1)]  # fmt: skip
    lines.append("  - {name: n0, translate: [0, 1, 1], scale: [2, 2, 2]}")
    file = tmp_path / "chain.yaml"
    file.write_text("\n".join(lines) + "\n")
    code, out, err, rss = _run_measured(
        [_XFT, "world", str(file), f"/**/n{n - 1}", "--format", "json"]
    )
    assert code == 0, err[-2000:]
    doc = json.loads(out)
    (frame,) = doc["frames"]
    assert frame["path"] == "".join(f"/n{k}" for k in range(n))
    # n0 = T(0, 1, 1)·S(2); every level below adds T(0, 0, 1) in n0's scaled frame
    want = np.diag([2.0, 2.0, 2.0, 1.0])
    want[:3, 3] = [0.0, 1.0, 1.0 + 2.0 * (n - 1)]
    np.testing.assert_allclose(np.array(frame["matrix"]), want, rtol=0, atol=1e-9)
    # measured ~280 MB (the parsed YAML included); generous, far below the O(depth²) paths
    assert rss < 1000, rss


def _hand_worlds(parents: list[int], local: np.ndarray) -> np.ndarray:
    """World matrices by walking each frame's chain to the root (no scene code)."""
    out = np.empty_like(local)
    for i in range(len(parents)):
        m, j = np.eye(4), i
        while j >= 0:
            m = local[j] @ m
            j = parents[j]
        out[i] = m
    return out


def test_worlds_at_composes_only_the_asked_chains():
    rng = np.random.default_rng(3)
    n = 2000
    parents = [-1] + [int(rng.integers(-1, k)) for k in range(1, n)]
    order = rng.permutation(n)  # frames in any order: parents after children too
    inv = np.argsort(order)
    perm_parents = [-1 if parents[o] < 0 else int(inv[parents[o]]) for o in order]
    local = np.tile(np.eye(4), (n, 1, 1))
    local[:, :3, :3] += rng.normal(scale=0.1, size=(n, 3, 3))
    local[:, :3, 3] = rng.normal(size=(n, 3))
    scene = Scene.from_arrays([f"/f{i}" for i in range(n)], perm_parents, local[order])
    want = _hand_worlds(perm_parents, local[order])
    pick = [5, n - 1, 17, 5, -1]
    got = scene.worlds_at(pick)
    assert scene._world_cache == {}  # a few chains: not every frame composed
    np.testing.assert_allclose(got, want[[p % n for p in pick]], rtol=1e-12, atol=1e-12)
    assert not got.flags.writeable
    np.testing.assert_allclose(scene.world_of(scene.path(17)), want[17], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(scene.worlds_at(np.arange(n)), want, rtol=1e-12, atol=1e-12)


def test_yaml_frames_are_made_on_first_use(tmp_path):
    from xformtree import load

    text = """frames:
  - name: a
    translate: [1, 2, 3]
    rotate: [0, 0, 90]
  - name: b
    parent: a
    ops:
      - scale: [2, 2, 2]
  - name: k
    keyframes:
      - {time: 0, translate: [0, 0, 0]}
      - {time: 2, translate: [4, 0, 0]}
"""
    file = tmp_path / "s.yaml"
    file.write_text(text)
    scene = load(file)
    rz = np.array([[0.0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]])
    np.testing.assert_allclose(scene.world_of("/a/b"), rz @ np.diag([2.0, 2, 2, 1]), atol=1e-15)
    np.testing.assert_allclose(scene.world_of("/k", 1.0)[:3, 3], [2.0, 0, 0])
    assert scene._frames is None  # world matrices need no Frame objects
    frames = scene.frames
    assert [f.path for f in frames] == ["/a", "/a/b", "/k"]
    assert [f.parent for f in frames] == [-1, 0, -1]
    assert [op.kind for op in frames[0].ops] == ["translate", "rotate_xyz"]
    assert frames[0].ops[1].value == (0.0, 0.0, 90.0)
    assert frames[0].source[1:] == (2, 5)  # file line, column of the entry
    assert frames[2].track is not None and frames[2].animated
    for f, want in zip(frames[:2], [rz, np.diag([2.0, 2, 2, 1])], strict=True):
        m = np.eye(4)
        for op in f.ops:
            m = m @ op.matrix()
        np.testing.assert_allclose(m, want, atol=1e-15)
    assert scene.frames is frames
