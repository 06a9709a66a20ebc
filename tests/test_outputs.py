"""outputs.ReadFiles: a read file is recognised through every alias the OS resolves to it,
and nothing else is (the reference: os.path.realpath and os.stat, not our code)."""

from __future__ import annotations

import os

import pytest

from xformtree.io.outputs import ReadFiles


@pytest.fixture
def tree(tmp_path):
    """in/a.glb, in/sub/b.usda; links: lin -> in, in/sub/up -> .., in/alias.glb -> a.glb,
    in/rel -> sub/b.usda (relative), hard link in/hard.glb of a.glb."""
    (tmp_path / "in" / "sub").mkdir(parents=True)
    (tmp_path / "in" / "a.glb").write_bytes(b"a")
    (tmp_path / "in" / "sub" / "b.usda").write_text("#usda 1.0\n")
    os.symlink(tmp_path / "in", tmp_path / "lin")
    os.symlink("..", tmp_path / "in" / "sub" / "up")
    os.symlink("a.glb", tmp_path / "in" / "alias.glb")
    os.symlink("sub/b.usda", tmp_path / "in" / "rel")
    os.link(tmp_path / "in" / "a.glb", tmp_path / "in" / "hard.glb")
    return tmp_path


CANDIDATES = [
    "in/a.glb",
    "lin/a.glb",
    "in/sub/../a.glb",
    "in/sub/up/a.glb",
    "lin/sub/up/sub/b.usda",
    "in/alias.glb",
    "in/hard.glb",
    "in/rel",
    "lin/rel",
    "in/sub/up/new.glb",  # not there: by real path only
    "lin/new.glb",
    "in/sub/b.usda/..",
    "in/sub/",
    "out/a.glb",
]


def test_which_matches_what_the_os_resolves(tree, monkeypatch):
    monkeypatch.chdir(tree)
    read = ["in/a.glb", "in/sub/b.usda", "in/new.glb"]
    files = ReadFiles(read)

    def same(p, q):
        if os.path.exists(p) and os.path.exists(q):
            return os.path.samefile(p, q)
        return os.path.realpath(p) == os.path.realpath(q)

    for cand in CANDIDATES + [str(tree / c) for c in CANDIDATES]:
        expected = next((r for r in read if same(cand, r)), None)
        assert files.which(cand) == expected, cand
