"""Every command's options keep their promises, audited over the whole command tree:

- each ``--format`` lists in ``--help`` exactly the formats the command accepts: every one
  listed runs (exit 0), and the help text names no other;
- ``--precision`` says text is rounded to 6 decimals by default;
- a single-valued option given twice is a usage error (exit 2), never a silent override;
  the repeatable ``--t`` of ``rot slerp`` appends.

Help is read from the installed ``xft`` (what a user sees); the runs go through click's
runner in-process (the same command objects), checked against hand-written expectations.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import click
import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from xformtree_cli.main import COMMANDS, main

XFT = Path(sys.executable).with_name("xft")
DATA = Path(__file__).resolve().parent / "data" / "cli"
CHAIN = str(DATA / "chain.yaml")
CLEAN = str(DATA / "check_clean.yaml")
TIMEOUT = 60

#: A valid invocation of every command that prints data (the --format is appended), and
#: what it reads on stdin.
RUNS: dict[tuple[str, ...], tuple[list[str], str | None]] = {
    ("rot",): (["rot", "euler", "quat", "90", "0", "0"], None),
    ("rot", "slerp"): (["rot", "slerp", "1", "0", "0", "0", "0", "0", "0", "1"], None),
    ("rot", "explain"): (["rot", "explain", "euler", "10", "20", "30"], None),
    ("world",): (["world", CHAIN], None),
    ("tree",): (["tree", CHAIN], None),
    ("relative",): (["relative", CHAIN, "/a/b", "/a"], None),
    ("points",): (["points", CHAIN, "--from", "/a", "--to", "/"], "0 0 0\n"),
    ("explain",): (["explain", CHAIN, "/a/b/c"], None),
    ("check",): (["check", CLEAN], None),
    ("rot", "spline"): (["rot", "spline", "--times", "0,1", "--at", "0.5"], "1 0 0 0\n0 0 0 1\n"),
    ("vec", "dot"): (["vec", "dot", "1,0,0", "0,1,0"], None),
    ("vec", "cross"): (["vec", "cross", "1,0,0", "0,1,0"], None),
    ("vec", "angle"): (["vec", "angle", "1,0,0", "1,1,0"], None),
    ("vec", "norm"): (["vec", "norm", "3,4,0"], None),
    ("vec", "normalize"): (["vec", "normalize", "3,4,0"], None),
    ("vec", "cosines"): (["vec", "cosines", "1,1,0"], None),
    ("vec", "apply"): (
        ["vec", "apply", "1,0,0,1,0,1,0,0,0,0,1,0,0,0,0,1", "--points"],
        "0 0 0\n",
    ),
}


def command_paths() -> list[tuple[str, ...]]:
    """Every command a user can type: the root's, and each group's subcommands (rot itself
    is the conversion; vec is only a group)."""
    paths: list[tuple[str, ...]] = []
    for name in sorted(COMMANDS):
        cmd = main.get_command(click.Context(main), name)
        if isinstance(cmd, click.Group):
            if name == "rot":
                paths.append((name,))
            paths += [(name, sub) for sub in sorted(cmd.commands) if sub != "convert"]
        else:
            paths.append((name,))
    return paths


def command_of(path: tuple[str, ...]) -> click.Command:
    cmd: click.Command | None = main
    for name in path:
        assert isinstance(cmd, click.Group)
        cmd = cmd.get_command(click.Context(cmd), name)
    if path == ("rot",):  # `xft rot SRC DST` is the hidden conversion command
        assert isinstance(cmd, click.Group)
        cmd = cmd.commands["convert"]
    assert cmd is not None
    return cmd


def help_text(path: tuple[str, ...]) -> str:
    proc = subprocess.run(
        [str(XFT), *path, "--help"], capture_output=True, text=True, timeout=TIMEOUT
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def option_block(text: str, flag: str) -> str:
    """The help lines of one option: its line and the indented continuation lines."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip().startswith(flag))
    out = [lines[start]]
    for line in lines[start + 1 :]:
        if line.strip().startswith("-") or not line.startswith(" " * 10):
            break
        out.append(line)
    return " ".join(s.strip() for s in out)


ALL_PATHS = command_paths()


def test_every_command_is_audited():
    assert set(ALL_PATHS) >= set(RUNS)
    rot_subs = {p[1] for p in ALL_PATHS if p[0] == "rot" and len(p) == 2}
    assert rot_subs == {"slerp", "explain", "spline"}
    assert len([p for p in ALL_PATHS if p[0] == "vec"]) == 7


@pytest.mark.parametrize("path", ALL_PATHS, ids=" ".join)
def test_every_listed_format_is_accepted_and_no_other_is_named(path):
    text = help_text(path)
    if "--format" not in text:
        assert path not in RUNS, "a command that prints data must take --format"
        return
    block = option_block(text, "--format")
    listed = re.search(r"--format \[([a-z|]+)\]", block)
    assert listed, block
    formats = listed.group(1).split("|")
    assert formats[0] == "text"
    described = block[listed.end() :]
    for other in {"text", "json", "csv"} - set(formats):
        assert other not in described, f"{' '.join(path)} --help names {other}: {block}"
    args, stdin = RUNS[path]
    runner = CliRunner()
    for fmt in formats:
        res = runner.invoke(main, [*args, "--format", fmt], input=stdin)
        assert res.exit_code == 0, (path, fmt, res.output)
        assert res.stdout.strip(), (path, fmt)
    for other in {"text", "json", "csv"} - set(formats):
        res = runner.invoke(main, [*args, "--format", other], input=stdin)
        assert res.exit_code == 2, (path, other)


@pytest.mark.parametrize("path", [p for p in ALL_PATHS if p in RUNS], ids=" ".join)
def test_precision_help_states_the_default_rounding(path):
    text = help_text(path)
    if "--precision" not in text:
        assert path == ("check",)  # findings, no numbers to round
        return
    block = option_block(text, "--precision")
    assert "rounds to 6 decimals" in block and "[default: 6" in block, block


def single_valued_options(cmd: click.Command) -> list[click.Option]:
    return [
        p
        for p in cmd.params
        if isinstance(p, click.Option) and not (p.multiple or p.count or p.is_eager)
    ]


def repeated(opt: click.Option) -> list[str]:
    """The option given twice, with a value that parses where it takes one."""
    name = opt.opts[-1]
    if opt.is_flag:
        second = opt.secondary_opts[0] if opt.secondary_opts else name
        return [name, second]
    return [name, "1", name, "1"]


AUDIT = [(path, opt.name) for path in ALL_PATHS for opt in single_valued_options(command_of(path))]


def test_the_audit_covers_the_options_users_tripped_on():
    names = {(" ".join(p), n) for p, n in AUDIT}
    assert ("rot", "order") in names and ("world", "time") in names
    assert ("batch", "translate") in names and ("rot slerp", "steps") in names
    assert len(AUDIT) > 60


@pytest.mark.parametrize("path,name", AUDIT, ids=[f"{' '.join(p)} {n}" for p, n in AUDIT])
def test_a_single_valued_option_given_twice_is_a_usage_error(path, name):
    opt = next(o for o in single_valued_options(command_of(path)) if o.name == name)
    args = [*path, *repeated(opt)]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2, (args, res.output)
    assert "is given more than once" in res.output, res.output


def test_repeated_t_appends_through_the_installed_script():
    proc = subprocess.run(
        [str(XFT), "rot", "slerp", "1", "0", "0", "0", "0", "0", "0", "1",
         "--t", "0.25", "--t", "0.5,1", "--format", "csv"],
        capture_output=True, text=True, timeout=TIMEOUT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rows = np.loadtxt(proc.stdout.splitlines()[1:], delimiter=",", ndmin=2)
    t = np.array([0.25, 0.5, 1.0])
    np.testing.assert_array_equal(rows[:, 0], t)
    # q1 = identity, q2 = 180° about z: the path is (t·180)° about z.
    want = Rotation.from_euler("z", t[:, None] * 180.0, degrees=True).as_quat(scalar_first=True)
    np.testing.assert_allclose(rows[:, 1:], want, atol=1e-12)


def test_repeated_option_error_through_the_installed_script():
    proc = subprocess.run(
        [str(XFT), "rot", "euler", "quat", "90", "0", "0", "--order", "xyz", "--order", "zyx"],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert "xformtree: error: --order is given more than once" in proc.stderr
