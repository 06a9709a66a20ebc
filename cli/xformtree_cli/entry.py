"""The console scripts' entry point (``xft``, ``xformtree``): process set-up before any import.

Ctrl-C can come at any moment, also while click, numpy, pxr or trimesh are being imported.
The package's first statement (``xformtree_cli/__init__.py``, which the console script
imports before this module) installs a SIGINT handler that ends the process at once with
``xformtree: interrupted`` and exit status 130 (nothing has been written yet); ``main``
installs it again for other launchers. Once the command runs, ``errors.run`` switches to
Python's KeyboardInterrupt so that clean-up code (temporary outputs removed) runs before
the same message and status.

File descriptors 0-2 that the caller closed (``xft … >&-``) are reopened on the null
device, so no file the command opens can take their number; the command then reports a
closed stdout instead of writing into some other file.
"""

import os
import signal

from . import _exit_interrupted


def _occupy_closed_fds() -> tuple[int, ...]:
    closed = []
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            closed.append(fd)
    for fd in closed:
        null = os.open(os.devnull, os.O_RDWR)
        if null != fd:
            os.dup2(null, fd)
            os.close(null)
    return tuple(closed)


def main() -> None:
    """Run ``xft`` as a process: early SIGINT handler, closed std streams, then the CLI."""
    signal.signal(signal.SIGINT, _exit_interrupted)
    closed = _occupy_closed_fds()

    from .main import main as cli

    cli(closed_streams=closed)
