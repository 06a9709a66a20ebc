"""``xft view SCENE -o FILE.html``: one self-contained HTML page to explore a scene."""

from __future__ import annotations

import click

from ..errors import warn
from ..options import Command, debug_option, load_scene, scene_argument

__all__ = ["view"]


@click.command("view", cls=Command, context_settings={"max_content_width": 100})
@scene_argument
@click.option(
    "-o",
    "--output",
    required=True,
    metavar="FILE.html",
    help="The page to write (atomically); it opens from disk, with no network.",
)
@click.option(
    "--samples",
    type=click.IntRange(2, 10_000),
    default=None,
    metavar="N",
    help="Time samples of an animated scene for the slider (default: up to 241, fewer when "
    "many frames move).",
)
@click.option("--no-meshes", is_flag=True, help="Show the frames only.")
@debug_option
def view(scene: str, output: str, samples: int | None, no_meshes: bool) -> None:
    """Write one self-contained HTML page of SCENE: frames as axis triads (x red, y green,
    z blue) with names and lines to their parents, meshes, a time slider for animated
    scenes; click a frame for its local and world matrices and their decomposition.

    \b
    xft view samples/robot_arm.yaml -o robot_arm.html
    """
    from xformtree.view import write_view

    loaded = load_scene(scene)
    for message in write_view(loaded, output, samples=samples, meshes=not no_meshes):
        warn(message)
    click.echo(f"xformtree: wrote {output} ({len(loaded)} frames)", err=True)
