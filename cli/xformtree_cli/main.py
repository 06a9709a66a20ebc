"""``xformtree`` / ``xft``: the root click group.

Subcommands are loaded lazily from ``COMMANDS`` (name -> ``module:attribute`` and a one-line
summary), so ``xft rot …`` imports only what ``rot`` needs (numpy and the rotation core,
never pxr, trimesh, scipy or matplotlib) and ``xft --help`` imports no command at all.
Errors and exit codes are handled once, in ``_errors.run``.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Sequence
from typing import Any

import click

from xformtree import __version__

from .errors import run
from .options import debug_option

__all__ = ["COMMANDS", "main"]

#: name -> (import path of the click command, one-line summary for ``--help``).
COMMANDS: dict[str, tuple[str, str]] = {
    "rot": (
        "xformtree_cli.commands.rot:rot",
        "Convert rotations (euler, quat, matrix, axis-angle, rotvec); slerp; explain.",
    ),
    "tree": ("xformtree_cli.commands.tree:tree", "The hierarchy as a tree, with local transforms."),
    "world": (
        "xformtree_cli.commands.world:world",
        "World matrices of all frames or of PATH globs; --decompose, --relative-to.",
    ),
    "relative": (
        "xformtree_cli.commands.relative:relative",
        "The matrix mapping coordinates in frame FROM to frame TO, decomposed.",
    ),
    "points": (
        "xformtree_cli.commands.points:points",
        "Transform x y z rows (stdin or --input) from one frame to another.",
    ),
    "explain": (
        "xformtree_cli.commands.explain:explain",
        "Why a frame's world matrix is what it is: the chain of ops from the root.",
    ),
    "check": (
        "xformtree_cli.commands.check:check",
        "Validate a scene: errors and warnings; exit 1 on errors.",
    ),
    "batch": (
        "xformtree_cli.commands.batch:batch",
        "Apply one transform to many mesh or USD files (local processes or a Dask cluster).",
    ),
    "convert": (
        "xformtree_cli.commands.convert:convert",
        "Convert a scene: YAML -> USD (.usda/.usdc/.usd), USD -> YAML (ops form).",
    ),
    "plot": (
        "xformtree_cli.commands.plot:plot",
        "A picture of the frames (axis triads, names) and meshes: PNG, SVG or animated GIF.",
    ),
    "apply": (
        "xformtree_cli.commands.apply:apply",
        "Bake world transforms into every mesh of a scene: a folder, --merge, or USD.",
    ),
    "vec": ("xformtree_cli.commands.vec:vec", "Vector algebra: dot, cross, angle, cosines, apply."),
    "view": ("xformtree_cli.commands.view:view", "A self-contained HTML page to explore a scene."),
}


class XformtreeGroup(click.Group):
    """Root group: lazy subcommands, and one error handler around the whole run."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(self.commands) | set(COMMANDS))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name in self.commands:
            return self.commands[cmd_name]
        if cmd_name not in COMMANDS:
            return None
        module_name, attr = COMMANDS[cmd_name][0].split(":")
        cmd = getattr(importlib.import_module(module_name), attr)
        self.commands[cmd_name] = cmd
        return cmd

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, COMMANDS[name][1]) for name in sorted(COMMANDS)]
        rows += [
            (name, cmd.get_short_help_str(formatter.width))
            for name, cmd in sorted(self.commands.items())
            if name not in COMMANDS and not cmd.hidden
        ]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)

    def main(  # type: ignore[override]
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        closed_streams: Sequence[int] = (),
        **extra: Any,
    ) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, **extra)
        code = run(
            lambda: self._invoke(args, prog_name, complete_var, **extra),
            real_process=args is None,
            closed_streams=closed_streams,
        )
        raise SystemExit(code)

    def _invoke(
        self,
        args: Sequence[str] | None,
        prog_name: str | None,
        complete_var: str | None,
        **extra: Any,
    ) -> Any:
        """click's ``main`` minus its own Ctrl-C handling (a bare blank line on stderr)."""
        args = sys.argv[1:] if args is None else list(args)
        if prog_name is None:
            prog_name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "xft"
        self._main_shell_completion(extra, prog_name, complete_var)
        try:
            with self.make_context(prog_name, args, **extra) as ctx:
                return self.invoke(ctx)
        except click.exceptions.Exit as e:
            return e.exit_code


@click.group(
    cls=XformtreeGroup,
    context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
)
@click.version_option(__version__, "--version", prog_name="xformtree")
@debug_option
def main() -> None:
    """Scene-graph transforms: world matrices, rotation conversions, transformed meshes.

    Conventions: column vectors (p' = M·p), right-handed, active rotations, angles in
    degrees on the command line, quaternions w x y z. Data goes to stdout, messages to
    stderr; exit 1 for bad data, 2 for bad usage.
    """
