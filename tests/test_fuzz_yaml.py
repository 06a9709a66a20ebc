"""Fuzz: random mutations of the sample YAML scenes through the real CLI.

Each mutated file (deleted, duplicated or swapped lines, a value of another type, garbage
bytes, a truncation, changed indentation, a renamed key, a YAML construct inserted, one
name put where another was) is run through ``tree``, ``world`` or ``check``. Every run must
end with exit 0 or 1, every stderr line must be an ``xformtree: `` message (no traceback,
no ``internal error``), an exit 1 must say ``xformtree: error: …``, and nothing may hang.

Two tiers:
- ``make test``: a fixed seed; ~2,000 mutations in-process through the CLI's own entry
  point (``xformtree_cli.main:main`` under click's CliRunner, the code the console script
  runs), ~50 through real subprocesses of the installed ``xft``, and the library path
  (``xformtree.load`` then world matrices: success or XformtreeError, nothing else).
- ``XFORMTREE_FUZZ=N`` (``make fuzz``): N more mutations through subprocesses, with a fresh
  seed (or ``XFORMTREE_FUZZ_SEED``), printed in every failure.

A failure names the case (seed and index), the command, what came back and a diff of the
mutated file; ``python tests/test_fuzz_yaml.py SEED INDEX`` writes that file to stdout.
"""

from __future__ import annotations

import difflib
import json
import os
import random
import re
import secrets
import signal
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"
XFT = Path(sys.executable).with_name("xft")

SEED = 20240603
IN_PROCESS_CASES = 2000
SUBPROCESS_CASES = 50
LIBRARY_CASES = 600
CASE_TIMEOUT = 20.0  # seconds per run: a hang, not a slow run
ENV_CASES = "XFORMTREE_FUZZ"
ENV_SEED = "XFORMTREE_FUZZ_SEED"

#: the command lines each mutated file is run through (FILE is replaced by its path)
COMMANDS: list[list[str]] = [
    ["tree", "FILE"],
    ["world", "FILE"],
    ["check", "FILE"],
    ["world", "FILE", "--decompose", "--format", "json", "--time", "45"],
    ["tree", "FILE", "--world"],
    ["check", "FILE", "--format", "json"],
]


def sample_files() -> list[Path]:
    return sorted(SAMPLES.glob("*.yaml"))


# --- the mutator ------------------------------------------------------------------------

NUMBERS = ["0", "1", "-1", "2.5", "90", "-90", "180", "360", "1e-9", "1e308", "1e999",
           "-0.0", "123456789012345678901234567890", ".nan", ".inf", "-.inf", "0x1F", "0o17",
           "1_000", "+5", "4e-320"]  # fmt: skip
STRINGS = ["abc", '"1.0"', "'x'", "yes", "on", "true", "False", "null", "~", '""', "/car",
           "/", "//a", "xyz", "ZXZ", "sxyz", "qqq", "meshes/none.obj", "meshes", "é",
           "'a b'", "a:b", "'\\n'", '"\\u2028"', "'../../etc'", '"a\\nb"', '"\\e[31m"',
           '"\\0"']  # fmt: skip
LISTS = ["[]", "[1]", "[1, 2]", "[0, 0, 0]", "[1, 2, 3, 4]", "[[1, 2, 3]]", "[a, b, c]",
         "[1, .nan, 3]", "[0, 0, 0, 0]", "[1e308, 1e308, 1e308]", "[[1,0,0,0],[0,1,0,0],"
         "[0,0,1,0],[0,0,0,1]]", "[[0,0,0,0],[0,0,0,0],[0,0,0,0],[0,0,0,1]]", "[[]]"]  # fmt: skip
MAPS = ["{}", "{a: 1}", "{xy: 1}", "{axis: [0, 0, 0], angle: 90}", "{euler: [1, 2, 3], seq: QQQ}",
        "{name: x}", "{time: 1}", "{about: [0, 0, 0], ops: []}", "{invert: true}"]  # fmt: skip
TYPES = {"number": NUMBERS, "string": STRINGS, "list": LISTS, "map": MAPS}
KEYS = ["xformtree", "up_axis", "meters_per_unit", "prototypes", "frames", "name", "translate",
        "rotate", "rotate_order", "orient", "axis_angle", "scale", "pivot", "mesh", "children",
        "instance", "parent", "ops", "keyframes", "time", "about", "matrix", "shear",
        "rotate_x", "rotate_y", "rotate_z", "rotate_xyz", "rotate_zyx", "euler", "seq",
        "angles", "axis", "angle", "invert", "xy", "yz"]  # fmt: skip
WEIRD_KEYS = ['"quoted"', "1", "null", "true", "<<", "? x", "a b", "Name", "_", "x" * 300,
              '"x\\ny"']  # fmt: skip
YAML_BITS = ["---", "...", "--- |", "%YAML 1.2", "%TAG ! tag:x,2000:", "&a ", "*a", "*nope",
             "<<: *a", "!!python/object/apply:os.system ['echo pwned']", "!!binary aGk=",
             "!!str ", "!!float ", "!!int 3", "? [a, b]", ": x", "- ", "- - -", "|", ">-",
             "{", "}", "[", "]", "'", '"', "#", "&a [*a]", "@", "`", "\t"]  # fmt: skip
GARBAGE = [b"\x00", b"\xff\xfe", b"\xc3", b"\xef\xbb\xbf", b"\r", b"\r\n", b"\x1b[2J",
           "\u2028".encode(), "é".encode(), b"\x85", b"\xf0\x9f\x92\xa5", b"\x7f"]  # fmt: skip

_NUM = re.compile(rb"(?<![\w.])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![\w.])")
_WORD = re.compile(rb"(?<=[:\[,{] )[A-Za-z_/.][\w/.\-]*")
_LIST = re.compile(rb"\[[^\[\]\n]*\]")
_MAP = re.compile(rb"\{[^{}\n]*\}")
_KEY = re.compile(rb"(?m)(?:^[ \t-]*|[{,] ?)([A-Za-z_]\w*)(?=:)")
_REF = re.compile(rb"\b(name|parent|instance): *([^\s,}#]+)")


@dataclass
class Case:
    """One mutated sample: which (seed, index), what was done to it, and the bytes."""

    seed: int
    index: int
    sample: Path
    steps: list[str] = field(default_factory=list)
    data: bytes = b""

    @property
    def command(self) -> list[str]:
        return COMMANDS[(self.index // len(sample_files())) % len(COMMANDS)]

    def describe(self) -> str:
        return f"seed={self.seed} index={self.index} {self.sample.name}: {'; '.join(self.steps)}"


def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def _pick_line(rng: random.Random, lines: list[bytes]) -> int:
    """A random line; nine times in ten one with YAML on it (not blank, not a comment)."""
    idx = [i for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith(b"#")]
    return rng.choice(idx) if idx and rng.random() < 0.9 else rng.randrange(len(lines))


_COMMENT = re.compile(rb"(?:^|\s)#")


def _in_comment(data: bytes, pos: int) -> bool:
    return _COMMENT.search(data[data.rfind(b"\n", 0, pos) + 1 : pos]) is not None


def _spans(data: bytes, *patterns: re.Pattern[bytes], group: int = 0) -> list[tuple[int, int]]:
    """Spans of the patterns' matches outside comments."""
    spans = [m.span(group) for rx in patterns for m in rx.finditer(data)]
    return [(a, b) for a, b in spans if not _in_comment(data, a)]


def m_delete_lines(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    lines = _lines(data)
    i = _pick_line(rng, lines)
    n = rng.choice([1, 1, 1, 2, 3])
    return b"\n".join(lines[:i] + lines[i + n :]), f"deleted lines {i + 1}..{i + n}"


def m_duplicate_line(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    lines = _lines(data)
    i = _pick_line(rng, lines)
    j = rng.choice([i, i, rng.randrange(len(lines))])
    lines.insert(j, lines[i])
    return b"\n".join(lines), f"duplicated line {i + 1} before line {j + 1}"


def m_swap_lines(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    lines = _lines(data)
    i, j = _pick_line(rng, lines), _pick_line(rng, lines)
    lines[i], lines[j] = lines[j], lines[i]
    return b"\n".join(lines), f"swapped lines {i + 1} and {j + 1}"


def _type_of(token: bytes) -> str:
    if token.startswith(b"["):
        return "list"
    if token.startswith(b"{"):
        return "map"
    return "number" if _NUM.fullmatch(token) else "string"


def m_swap_type(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    spans = _spans(data, _NUM, _WORD, _LIST, _MAP)
    if not spans:
        return m_garbage(rng, data)
    a, b = rng.choice(spans)
    old = data[a:b]
    kind = _type_of(old)
    # mostly another type; sometimes an odd value of the same type (nan, 1e999, …)
    new_kind = kind if rng.random() < 0.25 else rng.choice([k for k in TYPES if k != kind])
    new = rng.choice(TYPES[new_kind]).encode()
    line = data.count(b"\n", 0, a) + 1
    return data[:a] + new + data[b:], f"line {line}: {old!r} -> {new!r} ({kind} -> {new_kind})"


def m_garbage(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    at = rng.randrange(len(data) + 1)
    if rng.random() < 0.5:
        junk = rng.randbytes(rng.randint(1, 8))
    else:
        junk = b"".join(rng.choice(GARBAGE) for _ in range(rng.randint(1, 3)))
    return data[:at] + junk + data[at:], f"inserted {junk!r} at byte {at}"


def m_overwrite(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    if not data:
        return m_garbage(rng, data)
    at = rng.randrange(len(data))
    junk = rng.randbytes(rng.randint(1, 4))
    return data[:at] + junk + data[at + len(junk) :], f"overwrote byte {at} with {junk!r}"


def m_truncate(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    at = rng.randrange(len(data) + 1)
    return data[:at], f"truncated at byte {at} of {len(data)}"


def m_indent(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    lines = _lines(data)
    i = _pick_line(rng, lines)
    body = lines[i].lstrip(b" \t")
    old = len(lines[i]) - len(body)
    choice = rng.choice(["shift", "shift", "shift", "tab", "strip"])
    if choice == "tab":
        lines[i] = b"\t" + lines[i]
        what = "a tab"
    elif choice == "strip":
        lines[i] = body
        what = "no indentation"
    else:
        new = max(0, old + rng.choice([-4, -2, -1, 1, 2, 4]))
        lines[i] = b" " * new + body
        what = f"indentation {old} -> {new}"
    return b"\n".join(lines), f"line {i + 1}: {what}"


def m_rename_key(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    keys = _spans(data, _KEY, group=1)
    if not keys:
        return m_garbage(rng, data)
    a, b = rng.choice(keys)
    old = data[a:b].decode()
    r = rng.random()
    if r < 0.5:
        new = rng.choice([k for k in KEYS if k != old])
    elif r < 0.75 and len(old) > 1:  # a typo: one character dropped or doubled
        k = rng.randrange(len(old))
        new = old[:k] + old[k + 1 :] if rng.random() < 0.5 else old[:k] + old[k] + old[k:]
    else:
        new = rng.choice(WEIRD_KEYS)
    line = data.count(b"\n", 0, a) + 1
    return data[:a] + new.encode() + data[b:], f"line {line}: key {old!r} -> {new!r}"


def m_yaml_bit(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    bit = rng.choice(YAML_BITS).encode()
    line = lines[i]
    if rng.random() < 0.5:  # at the start of the line's content
        indent = len(line) - len(line.lstrip(b" "))
        lines[i] = line[:indent] + bit + b" " + line[indent:]
    else:  # after the line's first ': ' or at its end
        k = line.find(b": ")
        lines[i] = line[: k + 2] + bit + b" " + line[k + 2 :] if k >= 0 else line + b" " + bit
    return b"\n".join(lines), f"line {i + 1}: inserted YAML {bit!r}"


def m_swap_ref(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    """One name/parent/instance value replaced by another name or path of the file:
    duplicate siblings, cycles, dangling and ambiguous references."""
    refs = [m for m in _REF.finditer(data) if not _in_comment(data, m.start())]
    if len(refs) < 2:
        return m_rename_key(rng, data)
    target = rng.choice(refs)
    values = sorted({m.group(2) for m in refs} | {b"/" + m.group(2) for m in refs})
    new = rng.choice([v for v in values if v != target.group(2)] or [b"nobody"])
    a, b = target.span(2)
    line = data.count(b"\n", 0, a) + 1
    return data[:a] + new + data[b:], f"line {line}: {target.group(2)!r} -> {new!r}"


MUTATIONS: dict[str, Callable[[random.Random, bytes], tuple[bytes, str]]] = {
    "delete": m_delete_lines,
    "duplicate": m_duplicate_line,
    "swap_lines": m_swap_lines,
    "swap_type": m_swap_type,
    "garbage": m_garbage,
    "overwrite": m_overwrite,
    "truncate": m_truncate,
    "indent": m_indent,
    "rename_key": m_rename_key,
    "yaml_bit": m_yaml_bit,
    "swap_ref": m_swap_ref,
}
#: relative frequencies: structure-preserving mutations more often than wrecking ones, so
#: that many cases get past the parser into the scene validation
WEIGHTS = {"delete": 3, "duplicate": 2, "swap_lines": 1, "swap_type": 6, "garbage": 2,
           "overwrite": 1, "truncate": 2, "indent": 2, "rename_key": 3, "yaml_bit": 2,
           "swap_ref": 3}  # fmt: skip


def make_case(seed: int, index: int) -> Case:
    """The index-th mutated sample of a seed: one to three mutations, deterministic."""
    files = sample_files()
    rng = random.Random(f"{seed}:{index}")
    case = Case(seed, index, files[index % len(files)])
    data = case.sample.read_bytes()
    names = list(MUTATIONS)
    for _ in range(rng.choice([1, 1, 1, 1, 2, 2, 3])):
        kind = rng.choices(names, weights=[WEIGHTS[n] for n in names])[0]
        data, what = MUTATIONS[kind](rng, data)
        case.steps.append(f"{kind}: {what}")
    case.data = data
    return case


# --- the oracle ---------------------------------------------------------------------------


def _check_errors(stdout: str, as_json: bool) -> tuple[int | None, str | None]:
    """(number of errors ``check`` reported, a problem with its report or None)."""
    if as_json:
        try:
            doc = json.loads(stdout)
        except ValueError as e:
            return None, f"check --format json printed no JSON document: {e}"
        unplaced = [f for f in doc["findings"] if f["severity"] == "error" and not f["line"]]
        if unplaced:
            return doc["errors"], f"a check error without file:line: {unplaced[0]}"
        return doc["errors"], None
    if re.search(r": ok, no findings$", stdout, re.M):
        return 0, None
    m = re.search(r": (\d+) errors?, \d+ warnings?$", stdout, re.M)
    if m is None:
        return None, "check printed no summary line"
    return int(m.group(1)), None


def judge(
    exit_code: int | None, stderr: str, stdout: str = "", args: Sequence[str] = ()
) -> str | None:
    """None when a run ended cleanly, else what was wrong with it. ``check`` reports its
    findings (errors included) on stdout and exits 1 when there is an error among them; the
    other commands print ``xformtree: error: …`` on stderr and exit 1."""
    if exit_code is None:
        return f"no exit within {CASE_TIMEOUT:g} s (a hang)"
    if exit_code not in (0, 1):
        return f"exit {exit_code} (expected 0 or 1)"
    lines = stderr.split("\n")  # "\n" only: a U+2028 in a message is not a line break
    lines = lines[:-1] if lines and not lines[-1] else lines
    bad = [line for line in lines if not line.startswith("xformtree: ")]
    if bad:
        return f"stderr line that is not an xformtree message: {bad[0][:200]!r}"
    if "Traceback" in stderr or "internal error" in stderr:
        return "internal error / traceback"
    errors = [line for line in lines if line.startswith("xformtree: error: ")]
    as_json = "json" in args
    if args and args[0] == "check" and not errors:
        count, problem = _check_errors(stdout, as_json)
        if problem is not None:
            return problem
        if (exit_code == 1) != (count > 0):
            return f"check exited {exit_code} with {count} error(s) in its report"
        return None
    if exit_code == 1 and not errors:
        return "exit 1 without an `xformtree: error:` message"
    if exit_code == 0 and errors:
        return "exit 0 with an error message"
    if exit_code == 0 and as_json:
        try:
            json.loads(stdout)
        except ValueError as e:
            return f"--format json printed no JSON document: {e}"
    return None


@dataclass
class Outcome:
    case: Case
    args: list[str]
    exit_code: int | None
    stdout: str
    stderr: str
    problem: str | None
    path: Path


def report(failures: list[Outcome], limit: int = 5) -> str:
    out = [f"{len(failures)} bad run(s); the first {min(limit, len(failures))}:"]
    for f in failures[:limit]:
        original = f.case.sample.read_bytes().decode("utf-8", "backslashreplace")
        mutated = f.case.data.decode("utf-8", "backslashreplace")
        diff = difflib.unified_diff(
            original.splitlines(), mutated.splitlines(), "original", "mutated", n=1, lineterm=""
        )
        out += [
            "",
            f"* {f.problem}",
            f"  case: {f.case.describe()}",
            f"  run: xft {' '.join(f.args)}   (the mutated file: {f.path})",
            f"  exit {f.exit_code}, stderr: {f.stderr[-1500:]!r}",
            f"  stdout: {f.stdout[:600]!r}",
            f"  reproduce: python tests/test_fuzz_yaml.py {f.case.seed} {f.case.index}",
            *("  " + line for line in list(diff)[:40]),
        ]
    return "\n".join(out)


def workdir(base: Path) -> Path:
    """A folder with a ``meshes`` link to the samples' meshes, so that mesh paths in the
    mutated files resolve as in the originals."""
    base.mkdir(parents=True, exist_ok=True)
    link = base / "meshes"
    if not link.exists():
        link.symlink_to(SAMPLES / "meshes", target_is_directory=True)
    return base


def write_case(case: Case, folder: Path) -> Path:
    path = folder / case.sample.name
    path.write_bytes(case.data)
    return path


# --- runners ------------------------------------------------------------------------------


class _Timeout(BaseException):
    """Raised by the alarm inside an in-process run (a BaseException, so that neither the
    CLI's handler nor CliRunner swallows it)."""


@contextmanager
def alarm(seconds: float) -> Iterator[None]:
    def fire(signum, frame):
        raise _Timeout

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """What the console script does with a warning (``_errors.run`` installs the same):
    ours become ``xformtree: warning: …``, any other (numpy's RuntimeWarning, …) is
    printed by Python's default hook to stderr. pytest's own warning capture would hide
    the latter, so it is written out here as Python would."""
    from xformtree.errors import XformtreeWarning
    from xformtree_cli import errors as _errors

    if issubclass(category, XformtreeWarning):
        _errors.warn(str(message))
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def run_in_process(args: list[str]) -> tuple[int | None, str, str]:
    """The console script's code path under click's CliRunner, warnings shown as the real
    process shows them."""
    from click.testing import CliRunner

    from xformtree_cli.main import main

    runner = CliRunner()
    try:
        with alarm(CASE_TIMEOUT), warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.showwarning = _show_warning
            result = runner.invoke(main, args, catch_exceptions=True)
    except _Timeout:
        return None, "", ""
    stderr = result.stderr
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        stderr += f"\nTraceback: {type(result.exception).__name__}: {result.exception}"
    return result.exit_code, result.stdout, stderr


def run_subprocess(args: list[str]) -> tuple[int | None, str, str]:
    env = dict(os.environ, XFORMTREE_DEBUG="", OPENBLAS_NUM_THREADS="1")
    try:
        proc = subprocess.run(
            [str(XFT), *args], capture_output=True, timeout=CASE_TIMEOUT, env=env, check=False
        )
    except subprocess.TimeoutExpired:
        return None, "", ""
    text = [s.decode("utf-8", "backslashreplace") for s in (proc.stdout, proc.stderr)]
    return proc.returncode, *text


def run_case(case: Case, folder: Path, runner) -> Outcome:
    path = write_case(case, folder)
    args = [str(path) if a == "FILE" else a for a in case.command]
    code, stdout, stderr = runner(args)
    return Outcome(case, args, code, stdout, stderr, judge(code, stderr, stdout, args), path)


def run_cases(cases: list[Case], base: Path, runner, workers: int = 1) -> list[Outcome]:
    if workers == 1:
        folder = workdir(base / "w0")
        return [run_case(c, folder, runner) for c in cases]
    local = threading.local()

    def one(case: Case) -> Outcome:
        if not hasattr(local, "folder"):
            local.folder = workdir(base / f"w{threading.get_ident()}")
        return run_case(case, local.folder, runner)

    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(one, cases))


def summary(outcomes: list[Outcome]) -> dict[int | None, int]:
    counts: dict[int | None, int] = {}
    for o in outcomes:
        counts[o.exit_code] = counts.get(o.exit_code, 0) + 1
    return counts


def assert_clean(outcomes: list[Outcome]) -> None:
    failures = [o for o in outcomes if o.problem is not None]
    assert not failures, report(failures)
    # a fuzz run that only ever hits the parser (or never fails) tests little: the
    # mutations must reach both outcomes in fair numbers
    counts = summary(outcomes)
    assert counts.get(0, 0) >= 0.05 * len(outcomes), counts
    assert counts.get(1, 0) >= 0.2 * len(outcomes), counts


# --- tests --------------------------------------------------------------------------------


def test_samples_present():
    names = {p.name for p in sample_files()}
    assert {"robot_arm.yaml", "car.yaml", "solar_system.yaml", "flat.yaml"} <= names


def test_mutations_are_deterministic_and_change_the_input():
    for index in range(60):
        a, b = make_case(SEED, index), make_case(SEED, index)
        assert a.data == b.data and a.steps == b.steps, index
    changed = sum(make_case(SEED, i).data != make_case(SEED, i).sample.read_bytes()
                  for i in range(300))  # fmt: skip
    assert changed >= 285  # a few mutations may undo themselves (duplicate + delete, …)


@pytest.mark.parametrize("kind", sorted(MUTATIONS))
def test_each_mutation_kind_changes_every_sample(kind):
    for sample in sample_files():
        data = sample.read_bytes()
        results = {MUTATIONS[kind](random.Random(f"{kind}:{i}"), data)[0] for i in range(20)}
        assert len(results - {data}) >= 10, (kind, sample.name)


def test_judge_rejects_unclean_runs():
    """The oracle itself: each kind of unclean ending is caught."""
    assert judge(0, "") is None
    assert judge(0, "xformtree: warning: x.yaml:3:4: mesh file not found\n") is None
    assert judge(1, "xformtree: error: x.yaml:3:4: expected a number\n") is None
    assert judge(None, "") is not None
    assert judge(2, "xformtree: error: no such option\n") is not None
    assert judge(1, "Traceback (most recent call last):\n  File …\n") is not None
    assert judge(1, "xformtree: error: internal error: KeyError: 'x'\n") is not None
    assert judge(1, "") is not None
    assert judge(0, "xformtree: error: x\n") is not None
    assert judge(1, "xformtree: error: a\nsecond line\n") is not None
    # check: its report on stdout decides
    check = ["check", "x.yaml"]
    assert judge(1, "", "x.yaml:3:1: error: bad\nx.yaml: 1 error, 0 warnings\n", check) is None
    assert judge(0, "", "x.yaml: ok, no findings\n", check) is None
    assert judge(0, "", "x.yaml: 0 errors, 2 warnings\n", check) is None
    assert judge(0, "", "x.yaml: 1 error, 0 warnings\n", check) is not None
    assert judge(1, "", "x.yaml: 0 errors, 1 warning\n", check) is not None
    assert judge(1, "", "", check) is not None
    as_json = [*check, "--format", "json"]
    err = '{"errors": 1, "findings": [{"severity": "error", "line": %s}]}'
    assert judge(1, "", err % 3, as_json) is None
    assert judge(1, "", err % "null", as_json) is not None
    assert judge(1, "", "{", as_json) is not None
    assert judge(0, "", "[1, 2", ["world", "x.yaml", "--format", "json"]) is not None


def test_runner_catches_crashes_and_hangs(tmp_path, monkeypatch):
    """The in-process runner and the oracle together: a loader that raises something other
    than XformtreeError, or never returns, is a failed run."""
    import xformtree

    path = tmp_path / "car.yaml"
    path.write_bytes((SAMPLES / "car.yaml").read_bytes())

    def crash(p):
        raise KeyError("frames")

    monkeypatch.setattr(xformtree, "load", crash)
    code, stdout, stderr = run_in_process(["world", str(path)])
    assert judge(code, stderr, stdout, ["world"]) == "internal error / traceback"

    def hang(p):
        time.sleep(30)

    monkeypatch.setattr(xformtree, "load", hang)
    monkeypatch.setattr(sys.modules[__name__], "CASE_TIMEOUT", 0.5)
    start = time.perf_counter()
    code, stdout, stderr = run_in_process(["tree", str(path)])
    assert code is None and time.perf_counter() - start < 5
    assert judge(code, stderr) is not None


def test_unmutated_samples_run_cleanly(tmp_path):
    """The baseline: every command line on every untouched sample; only check on
    check_me fails (its missing mesh)."""
    folder = workdir(tmp_path)
    for sample in sample_files():
        path = folder / sample.name
        path.write_bytes(sample.read_bytes())
        for command in COMMANDS:
            args = [str(path) if a == "FILE" else a for a in command]
            code, stdout, stderr = run_in_process(args)
            assert judge(code, stderr, stdout, args) is None, (args, code, stdout, stderr)
            expected = 1 if sample.name == "check_me.yaml" and command[0] == "check" else 0
            assert code == expected, (args, stderr)


def test_library_load_fuzz(tmp_path):
    """xformtree.load on mutated files: a Scene whose world matrices evaluate, or an
    XformtreeError with a location in the file; nothing else."""
    import numpy as np

    import xformtree
    from xformtree.errors import XformtreeError

    folder = workdir(tmp_path)
    bad, loaded = [], 0
    for index in range(LIBRARY_CASES):
        case = make_case(SEED + 1, index)
        path = write_case(case, folder)
        try:
            with alarm(CASE_TIMEOUT), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                scene = xformtree.load(path)
                for t in (None, 45.0):
                    world = scene.world(t)
                    assert world.shape == (len(scene), 4, 4)
                    np.asarray(scene.local(t))
            loaded += 1
        except XformtreeError as e:
            if e.file is None or e.line is None:
                bad.append((case, f"error without file:line: {e}"))
        except _Timeout:
            bad.append((case, "hang"))
        except Exception as e:  # noqa: BLE001 - anything else is the finding
            bad.append((case, f"{type(e).__name__}: {e}"))
    assert not bad, "\n".join(f"{c.describe()}\n  -> {what}" for c, what in bad[:10])
    assert 0.05 * LIBRARY_CASES <= loaded <= 0.8 * LIBRARY_CASES, loaded


def test_cli_fuzz_in_process(tmp_path):
    """~2,000 mutations through the CLI's entry point, in this process."""
    cases = [make_case(SEED, i) for i in range(IN_PROCESS_CASES)]
    start = time.perf_counter()
    outcomes = run_cases(cases, tmp_path, run_in_process)
    elapsed = time.perf_counter() - start
    assert_clean(outcomes)
    assert elapsed < 120, f"{len(cases)} in-process runs took {elapsed:.1f} s"


def test_cli_fuzz_subprocess(tmp_path):
    """A few mutations through the installed console script (the real process: its
    SIGPIPE and warning set-up, its exit codes)."""
    cases = [make_case(SEED + 2, i) for i in range(SUBPROCESS_CASES)]
    outcomes = run_cases(cases, tmp_path, run_subprocess, workers=2)
    failures = [o for o in outcomes if o.problem is not None]
    assert not failures, report(failures)
    assert summary(outcomes).get(1, 0) >= 5, summary(outcomes)


@pytest.mark.skipif(not os.environ.get(ENV_CASES), reason=f"set {ENV_CASES}=N (make fuzz)")
def test_cli_fuzz_many(tmp_path):
    """``XFORMTREE_FUZZ=N``: N mutations through subprocesses, fresh seed unless
    ``XFORMTREE_FUZZ_SEED`` fixes one."""
    n = int(os.environ[ENV_CASES])
    seed = int(os.environ.get(ENV_SEED) or secrets.randbelow(2**31))
    cases = [make_case(seed, i) for i in range(n)]
    outcomes = run_cases(cases, tmp_path, run_subprocess, workers=os.cpu_count() or 2)
    failures = [o for o in outcomes if o.problem is not None]
    assert not failures, f"{ENV_SEED}={seed}\n" + report(failures, limit=20)
    assert_clean(outcomes)


#: inputs of fuzz findings that were fixed: they must stay clean
REGRESSIONS: list[tuple[list[str], bytes]] = [
    # numpy overflow warning on stderr from the text formatter (ab7cba7)
    (["tree"], b"frames:\n  - {name: far, translate: [1e308, 0.33, -1.3]}\n"),
    (["world"], b"frames:\n  - {name: far, translate: [1e308, 0, 0]}\n"),
    # a user string with a newline echoed raw, so the message spanned lines (unknown key,
    # unknown op kind or prototype, missing mesh file)
    (["world"], b'frames:\n  - {name: ok, "x\\ny": 1}\n'),
    (["tree"], b'frames:\n  - {name: ok, ops: [{"x\\ny": 1}]}\n'),
    (["world"], b'prototypes: {w: {}}\nframes:\n  - {name: ok, instance: "x\\ny"}\n'),
    (["world"], b'frames:\n  - {name: ok, mesh: "a\\nb"}\n'),
    (["check"], b'frames:\n  - {name: ok, mesh: "a\\nb"}\n'),
]


@pytest.mark.parametrize(("command", "data"), REGRESSIONS)
def test_fixed_fuzz_findings_stay_fixed(tmp_path, command, data):
    path = tmp_path / "case.yaml"
    path.write_bytes(data)
    args = [command[0], str(path), *command[1:]]
    code, stdout, stderr = run_in_process(args)
    assert judge(code, stderr, stdout, args) is None, stderr


if __name__ == "__main__":  # python tests/test_fuzz_yaml.py SEED INDEX > case.yaml
    if len(sys.argv) != 3:
        sys.exit("usage: python tests/test_fuzz_yaml.py SEED INDEX")
    case = make_case(int(sys.argv[1]), int(sys.argv[2]))
    sys.stderr.write(f"{case.describe()}\ncommand: xft {' '.join(case.command)}\n")
    sys.stdout.buffer.write(case.data)
