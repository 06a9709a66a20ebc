"""``xft tree SCENE``: the hierarchy as a tree, with local (and world) transforms."""

from __future__ import annotations

import click

from ..options import load_scene, scene_command
from ..render.output import write
from ..render.tree import render_tree

__all__ = ["tree"]


@scene_command("tree", order=True)
@click.option("--world", "with_world", is_flag=True, help="Also show world translate/rotate.")
def tree(
    scene: str, with_world: bool, order: str, time: float | None, fmt: str, precision: int
) -> None:
    """The hierarchy as a tree: each frame's local translate, rotate (Euler --order,
    degrees) and scale; with --world also its world translate and rotate.

    \b
    xft tree samples/robot_arm.yaml --world
    """
    from xformtree.scene.report import tree_report

    report = tree_report(load_scene(scene), time=time, with_world=with_world, order=order)
    write(render_tree(report, scene, fmt, precision))
