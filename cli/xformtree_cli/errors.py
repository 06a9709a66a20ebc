"""The one place that turns failures into messages and exit codes.

- ``XformtreeError`` (bad input data) -> ``xformtree: error: LOCATION: message``, exit 1
- click usage errors (unknown option, wrong count, not a number, unknown --order) -> the
  usage line and ``xformtree: error: …``, exit 2
- ``OSError`` (missing file, permission) -> ``xformtree: error: …``, exit 1
- Ctrl-C -> ``xformtree: interrupted``, exit 130, no traceback (also in forked workers and
  during clean-up: see ``entry``); a reader that goes away (``| head``) -> quiet (SIGPIPE
  restored); a stdout closed from the start (``>&-``) -> one error line, exit 1
- Python warnings that are not ours (numpy's RuntimeWarning) -> one warning line, no source
  path
- anything else is a bug: a one-line message and exit 1, the traceback with ``--debug``
  (or ``XFORMTREE_DEBUG=1``), which also re-raises the data and file errors above (usage
  errors stay plain: their traceback would only show click's parser).

Messages go to stderr only; warnings are ``xformtree: warning: …``.
"""

from __future__ import annotations

import errno
import io
import os
import signal
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import click

__all__ = ["EXIT_DATA", "EXIT_INTERRUPT", "EXIT_USAGE", "run", "set_debug", "warn", "error"]

EXIT_DATA = 1
EXIT_USAGE = 2
EXIT_INTERRUPT = 130

_debug = False


def set_debug(ctx: click.Context | None = None, param: Any = None, value: bool = True) -> None:
    """click callback of ``--debug`` (also callable directly)."""
    global _debug
    if value:
        _debug = True


def debug_enabled() -> bool:
    return _debug or os.environ.get("XFORMTREE_DEBUG", "") not in ("", "0")


def warn(message: str) -> None:
    """``xformtree: warning: message`` on stderr."""
    click.echo(f"xformtree: warning: {message}", err=True)


def error(message: str) -> None:
    """``xformtree: error: message`` on stderr."""
    click.echo(f"xformtree: error: {message}", err=True)


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    from xformtree.errors import XformtreeWarning

    if issubclass(category, XformtreeWarning):
        warn(str(message))
    elif issubclass(category, RuntimeWarning):  # numpy's floating-point warnings
        text = str(message)
        if text not in _said:  # once each: a stack of matrices warns per operation
            _said.add(text)
            warn(f"numerical trouble ({text}): values too large or too small to compute")
    else:
        warn(f"{category.__name__}: {message}")


_said: set[str] = set()


def _restore_sigpipe() -> None:
    # Python ignores SIGPIPE and raises BrokenPipeError instead; a command-line filter
    # should just stop quietly when its reader goes away (`xft rot … | head`).
    if hasattr(signal, "SIGPIPE"):
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)


def _usage_error(e: click.UsageError) -> None:
    ctx = e.ctx
    if ctx is not None and not isinstance(e, click.exceptions.NoArgsIsHelpError):
        path = getattr(ctx.command, "display_path", None)
        path = path(ctx) if path is not None else ctx.command_path
        hint = ctx.help_option_names[0] if ctx.help_option_names else "--help"
        click.echo(ctx.get_usage(), err=True)
        click.echo(f"Try '{path} {hint}' for help.", err=True)
    elif isinstance(e, click.exceptions.NoArgsIsHelpError):
        click.echo(e.format_message(), err=True)
        return
    error(e.format_message())


class _ClosedStdout(io.TextIOBase):
    """Stands in for a stdout the caller closed: any write is an OSError (exit 1)."""

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        raise OSError(errno.EBADF, "standard output is closed: nothing can be printed")

    def flush(self) -> None:
        pass


_main_pid = -1


def _interrupt(signum: int, frame: Any) -> None:
    """SIGINT while a command runs: KeyboardInterrupt in the main process (clean-up code
    runs, then ``run`` reports it); a forked worker just ends (its parent reports).

    Inside an import the exception could be swallowed (pxr's C++ module loader catches
    it, prints a traceback and goes on), so there the process ends at once: nothing has
    been written half-way, as every output file is written atomically."""
    if os.getpid() != _main_pid:
        os._exit(EXIT_INTERRUPT)
    f = frame
    while f is not None:
        if f.f_code.co_filename.startswith("<frozen importlib"):
            _exit_at_once(signum, frame)
        f = f.f_back
    raise KeyboardInterrupt


def _exit_at_once(signum: int, frame: Any) -> None:
    """SIGINT once the outcome is decided (reporting, shutdown): end quietly, status 130."""
    if os.getpid() == _main_pid:
        try:
            os.write(2, b"xformtree: interrupted\n")
        except OSError:
            pass
    os._exit(EXIT_INTERRUPT)


def run(
    invoke: Callable[[], Any], *, real_process: bool, closed_streams: Sequence[int] = ()
) -> int:
    """Call ``invoke`` (a click ``main`` in non-standalone mode) and return the exit code.

    ``real_process``: running as the console script (signals, warnings, closed streams);
    False under click's test runner, which must not change process state.
    ``closed_streams``: the standard file descriptors the caller had closed.
    """
    global _main_pid
    if real_process:
        _main_pid = os.getpid()
        signal.signal(signal.SIGINT, _interrupt)
        _restore_sigpipe()
        warnings.showwarning = _show_warning
        if 1 in closed_streams or sys.stdout is None:
            sys.stdout = _ClosedStdout()
    try:
        try:
            return _run(invoke)
        finally:
            if real_process:  # from here on a Ctrl-C cannot interrupt half a report
                signal.signal(signal.SIGINT, _exit_at_once)
    except KeyboardInterrupt:
        if real_process:
            signal.signal(signal.SIGINT, _exit_at_once)
            _silence_stdout()  # no half-written row is flushed at exit
        click.echo("xformtree: interrupted", err=True)
        return EXIT_INTERRUPT


def _run(invoke: Callable[[], Any]) -> int:
    from xformtree.errors import XformtreeError

    try:
        rv = invoke()
        return rv if isinstance(rv, int) else 0
    except XformtreeError as e:
        if debug_enabled():
            raise
        error(str(e))
        return EXIT_DATA
    except click.UsageError as e:  # a traceback would only show click's parser
        _usage_error(e)
        return e.exit_code
    except click.exceptions.Abort as e:
        if isinstance(e.__cause__, KeyboardInterrupt):
            raise e.__cause__ from None
        if debug_enabled():
            raise
        error("aborted")
        return EXIT_DATA
    except click.ClickException as e:
        if debug_enabled():
            raise
        error(e.format_message())
        return e.exit_code
    except BrokenPipeError:
        # Only reached where SIGPIPE cannot be restored: silence the final flush.
        _silence_stdout()
        return EXIT_DATA
    except OSError as e:
        if debug_enabled():
            raise
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        error(f"{where}{e.strerror or e}")
        return EXIT_DATA
    except MemoryError:
        if debug_enabled():
            raise
        error("out of memory")
        return EXIT_DATA
    except Exception as e:  # a bug, not a user mistake: short message, traceback on demand
        if debug_enabled():
            raise
        error(f"internal error: {type(e).__name__}: {e} (run with --debug for a traceback)")
        return EXIT_DATA


def _silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass
