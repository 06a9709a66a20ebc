"""Ctrl-C during ``xft``'s start-up: exit status 130 and one line, never a traceback, from
the first line of the package on.

What cannot be tested, and is not claimed: a SIGINT that arrives while Python itself is
starting, before the console script's first import reaches the package's first line (the
interpreter's initialisation, ``site`` and the .pth files of the environment, e.g. an
editable install's import finder, and the launcher's own ``import``). No code of ours runs
there: the process either dies of the signal (status -2, nothing printed) or Python prints
its own KeyboardInterrupt traceback, whose frames are all Python's or the launcher's. The
sweep below accepts exactly that for a signal that came that early, and nothing else: a
traceback through any file of the package fails, as does any other status or message.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

XFT = Path(sys.executable).with_name("xft")
TIMEOUT = 60
ONE_LINE = b"xformtree: interrupted\n"


def _interrupt(delay: float) -> tuple[int, bytes, bytes]:
    """``xft rot euler quat`` (it reads rotations from stdin, so it waits once started),
    SIGINT after ``delay`` seconds."""
    proc = subprocess.Popen(
        [str(XFT), "rot", "euler", "quat"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=TIMEOUT)
    return proc.returncode, out, err


def _python_still_starting(code: int, err: bytes) -> bool:
    """The signal came before any line of the package ran (see the module docstring)."""
    if code == -signal.SIGINT and err == b"":
        return True
    ours = (b"/xformtree_cli/", b"/xformtree/")
    return err.rstrip().endswith(b"KeyboardInterrupt") and not any(p in err for p in ours)


@pytest.mark.parametrize("delay", [0.0, 0.002, 0.005, 0.01, 0.02, 0.03, 0.05, 0.08, 0.12])
def test_early_ctrl_c_is_one_line_or_before_our_code(delay):
    code, out, err = _interrupt(delay)
    if _python_still_starting(code, err):
        return
    assert (code, out, err) == (130, b"", ONE_LINE)


@pytest.mark.parametrize("delay", [0.2, 0.4])
def test_ctrl_c_once_started_is_one_line(delay):
    # On a loaded machine Python's own start-up can outlast the delay: try later then.
    for attempt in range(6):
        code, out, err = _interrupt(delay + 0.2 * attempt)
        if not _python_still_starting(code, err):
            break
    assert (code, out, err) == (130, b"", ONE_LINE)


def test_the_handler_is_the_packages_first_statement():
    """Importing the package (as the console script does first) installs the handler and
    imports nothing but the package itself (`_signal` is built in, os and sys are loaded
    by Python's start-up)."""
    code = (
        "import sys; before = set(sys.modules); sys.argv = ['xft']; import xformtree_cli; "
        "import signal; new = sorted(set(sys.modules) - before - {'signal', 'enum'}); "
        "print(signal.getsignal(signal.SIGINT).__module__, new)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.split(" ", 1) == ["xformtree_cli", "['_signal', 'xformtree_cli']\n"] or (
        out.stdout.split(" ", 1) == ["xformtree_cli", "['xformtree_cli']\n"]
    ), out.stderr
