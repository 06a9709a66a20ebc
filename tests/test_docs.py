"""Every example in the user pages of docs/ runs and prints what the page says.

The approach of tests/test_readme.py, with a fence parser that tracks opening and closing
fences line by line:

- a fenced block with no language holds shell examples: each ``$ `` line is a command, the
  lines up to the next ``$ `` line its exact stdout; it runs through bash from the
  repository root with the installed console scripts (the venv's ``bin``) first on PATH.
  Such a block must start with a ``$ `` line, so no unchecked output can hide in one
  (diagrams and formulas use ```` ```text ````).
- a ``python`` block runs in a fresh interpreter from the repository root and must exit 0
  (its ``assert`` statements are the checks).
- relative links between the pages point at files that exist.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ALL_DOCS = sorted((ROOT / "docs").glob("*.md"))
#: Developer pages whose code blocks are interface sketches, not runnable examples.
SKETCHES = {"architecture.md"}
DOCS = [d for d in ALL_DOCS if d.name not in SKETCHES]
BIN = str(Path(sys.executable).parent)


def fenced_blocks(text: str) -> list[tuple[str, list[str], int]]:
    """(language, lines, line number of the opening fence) of every fenced block."""
    out: list[tuple[str, list[str], int]] = []
    lang: str | None = None
    body: list[str] = []
    start = 0
    for n, line in enumerate(text.splitlines(), start=1):
        if lang is None:
            m = re.match(r"^```(\S*)\s*$", line)
            if m:
                lang, body, start = m[1], [], n
        elif line.rstrip() == "```":
            out.append((lang, body, start))
            lang = None
        else:
            body.append(line)
    assert lang is None, f"unclosed fence opened at line {start}"
    return out


def shell_examples(text: str, name: str) -> list[tuple[str, str, str]]:
    """(id, command, expected stdout) of every ``$ `` line in the plain blocks."""
    out: list[tuple[str, str, str]] = []
    for lang, lines, start in fenced_blocks(text):
        if lang:
            continue
        assert lines and lines[0].startswith("$ "), (
            f"{name}:{start}: a plain block must start with a `$ ` command"
        )
        current: list[str] = []
        for line in lines:
            if line.startswith("$ "):
                current = []
                out.append((f"{name}:{start}", line[2:], current))  # type: ignore[arg-type]
            else:
                current.append(line)
    return [(i, cmd, "".join(f"{x}\n" for x in lines)) for i, cmd, lines in out]


def python_blocks(text: str, name: str) -> list[tuple[str, str]]:
    return [
        (f"{name}:{start}", "\n".join(lines) + "\n")
        for lang, lines, start in fenced_blocks(text)
        if lang == "python"
    ]


SHELL = [ex for doc in DOCS for ex in shell_examples(doc.read_text(), doc.name)]
PYTHON = [ex for doc in DOCS for ex in python_blocks(doc.read_text(), doc.name)]


def test_fence_parser_keeps_prose_out_of_blocks():
    text = (
        "```python\nx = 1\n```\nprose $ not a command\n```\n$ echo hi\nhi\n```\n```text\na\n```\n"
    )
    assert fenced_blocks(text) == [
        ("python", ["x = 1"], 1),
        ("", ["$ echo hi", "hi"], 5),
        ("text", ["a"], 9),
    ]
    assert shell_examples(text, "t") == [("t:5", "echo hi", "hi\n")]


def test_conventions_page_has_its_examples():
    conv = (ROOT / "docs" / "conventions.md").read_text()
    assert len(shell_examples(conv, "conventions.md")) >= 20
    assert len(python_blocks(conv, "conventions.md")) >= 7
    for section in (
        "Column vectors, and USD's row-vector layout",
        "Active and passive rotations",
        "Intrinsic and extrinsic Euler angles",
        "Quaternion orders",
        "Gimbal lock, with numbers",
        "Pivots: T(p)·R·T(-p)",
        "Change of frame: W_B⁻¹·W_A",
        "Coming from another tool",
    ):
        assert f"## {section}\n" in conv, section


@pytest.mark.parametrize(
    ("where", "command", "expected"), SHELL, ids=[f"{w} {c}" for w, c, _ in SHELL]
)
def test_shell_example(where, command, expected):
    env = dict(os.environ, PATH=BIN + os.pathsep + os.environ.get("PATH", ""))
    proc = subprocess.run(
        ["bash", "-c", command], capture_output=True, text=True, env=env, timeout=60, cwd=ROOT
    )
    assert "Traceback" not in proc.stdout + proc.stderr
    assert proc.stdout == expected, f"{where}: {command}\n{proc.stderr}"


@pytest.mark.parametrize(("where", "code"), PYTHON, ids=[w for w, _ in PYTHON])
def test_python_block(where, code):
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert proc.returncode == 0, f"{where}\n{proc.stderr}"


@pytest.mark.parametrize("doc", ALL_DOCS, ids=[d.name for d in ALL_DOCS])
def test_relative_links_exist(doc):
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", doc.read_text()):
        if "://" in target:
            continue
        assert (doc.parent / target).exists(), f"{doc.name}: broken link {target}"


def test_readme_pictures_are_committed_and_small():
    """The pictures scripts/make_readme_images.py makes: present, 800x600, under 200 KB."""
    import importlib.util

    from PIL import Image

    spec = importlib.util.spec_from_file_location(
        "make_readme_images", ROOT / "scripts" / "make_readme_images.py"
    )
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.PICTURES
    for name in script.PICTURES:
        path = ROOT / "docs" / "images" / name
        assert path.exists(), f"{path}: run scripts/make_readme_images.py"
        assert Image.open(path).size == (800, 600), name
        assert path.stat().st_size < script.MAX_BYTES, name
