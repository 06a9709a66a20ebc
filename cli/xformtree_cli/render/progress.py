"""``xft batch``'s progress on stderr: a one-line bar redrawn in place, and each failure
or warning on its own line above it."""

from __future__ import annotations

import sys
import time

from xformtree.jobs.batch import FileResult
from xformtree.jobs.batch_run import BatchOutcome

from ..errors import error, warn

__all__ = ["Progress", "on_result", "render_batch", "shown", "summary"]


class Progress:
    """A one-line progress bar on stderr, redrawn in place."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.start = time.monotonic()
        self.last = 0.0
        self.drawn = False

    def draw(self, done: int, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self.last < 0.1 and done < self.total:
            return
        self.last = now
        width = 30
        frac = done / self.total if self.total else 1.0
        filled = int(round(width * frac))
        rate = done / (now - self.start) if now > self.start else 0.0
        line = (
            f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{self.total} "
            f"{100 * frac:3.0f}%  {rate:.1f} files/s"
        )
        sys.stderr.write(line)
        sys.stderr.flush()
        self.drawn = True

    def clear(self) -> None:
        if self.drawn:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()

    def close(self) -> None:
        self.draw(self.total if self.total else 0, force=True)
        sys.stderr.write("\n")
        sys.stderr.flush()


def on_result(r: FileResult, done: int, total: int, bar: Progress | None) -> None:
    if r.status == "failed" or r.warnings:
        if bar is not None:
            bar.clear()
        for w in r.warnings:
            warn(w)
        if r.status == "failed":
            error(r.error or r.input)
    if bar is not None:
        bar.draw(done, force=r.status == "failed")


def render_batch(outcome: BatchOutcome, outdir: str) -> str:
    """stdout of ``xft batch``: for a dry run, ``status<TAB>input<TAB>output`` per planned
    or skipped file; else nothing (the summary goes to stderr: ``summary``)."""
    if not outcome.dry_run:
        return ""
    return "".join(
        f"{r.status}\t{shown(r.input)}\t{shown(r.output or r.note or '')}\n"
        for r in outcome.results
        if r.status != "failed"
    )


def summary(outcome: BatchOutcome, outdir: str) -> str | None:
    """The closing stderr line of a run (None for a dry run)."""
    if outcome.dry_run:
        return None
    c = outcome.counts
    return (
        f"xformtree: {c['ok']} written, {c['skipped']} skipped, {c['failed']} failed "
        f"(output folder {outdir})"
    )


def shown(name: str) -> str:
    """A path for a tab-separated line: backslashes, tabs, newlines and other control
    characters escaped (``\\t``, ``\\n``, ``\\x1b``), so each entry stays one line of
    three fields."""
    out = []
    for ch in name:
        if ch == "\\":
            out.append("\\\\")
        elif ch in "\t\n\r":
            out.append({"\t": "\\t", "\n": "\\n", "\r": "\\r"}[ch])
        elif not ch.isprintable():
            out.append(f"\\x{ord(ch):02x}" if ord(ch) < 256 else f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return "".join(out)
