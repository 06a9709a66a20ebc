"""The stream flags of ``xft rot SRC DST``: ``--header``, ``--columns``, ``--keep``,
``--continuous`` (the work is in ``xformtree.io.columns`` and ``rotation.continuity``)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import click

__all__ = ["StreamFlags", "check_stream_flags", "stream_options"]

F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class StreamFlags:
    """How stdin rows are read: a header line, picked columns, kept columns, continuity."""

    header: bool = False
    columns: tuple[str, ...] | None = None
    keep: bool = False
    continuous: bool = False

    def columns_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`xformtree.io.columns.open_columns`."""
        return {"header": self.header, "columns": self.columns, "keep": self.keep}


def stream_options(f: F) -> F:
    """Add the four flags; the command receives them as one ``stream: StreamFlags``."""

    @functools.wraps(f)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        cols = kwargs.pop("columns")
        kwargs["stream"] = StreamFlags(
            header=kwargs.pop("header"),
            columns=tuple(cols.split(",")) if cols else None,
            keep=kwargs.pop("keep"),
            continuous=kwargs.pop("continuous"),
        )
        return f(*args, **kwargs)

    options = [
        click.option(
            "--header", is_flag=True, help="Stdin rows: skip one header line (column names)."
        ),
        click.option(
            "--columns",
            metavar="A,B,…",
            help="Stdin rows: the columns holding the values, by header name or 1-based index.",
        ),
        click.option(
            "--keep",
            is_flag=True,
            help="Stdin rows: pass the other columns through, the converted values in place "
            "of the picked ones (all columns must be numbers).",
        ),
        click.option(
            "--continuous",
            is_flag=True,
            help="Stdin rows: Euler output unwrapped to the triple nearest the previous row's "
            "(no ±180° jumps); quaternion signs kept continuous (overrides canonical w >= 0).",
        ),
    ]
    for option in reversed(options):
        wrapper = option(wrapper)
    return wrapper  # type: ignore[return-value]


def check_stream_flags(ctx: click.Context, stream: StreamFlags, has_values: bool, dst: str):
    """Usage errors (exit 2): stream flags with values as arguments; --continuous where
    the output has no other representative to choose."""
    if has_values and stream != StreamFlags():
        raise click.UsageError(
            "--header, --columns, --keep and --continuous apply to rows from stdin", ctx=ctx
        )
    if stream.continuous and dst not in ("euler", "quat"):
        raise click.UsageError("--continuous applies to euler and quat output", ctx=ctx)
