"""``xft explain SCENE PATH``: why PATH's world matrix is what it is.

The chain from the root down to PATH; for each frame its ops with each op's matrix
(``about`` pivots expanded as T(p)·(ops)·T(-p), the factors then their product), the local
matrix (the product of the ops, left to right: the last op acts first) and the running
product world = world(parent)·local, which ends at PATH's world matrix.
"""

from __future__ import annotations

import click

from ..options import load_scene, scene_command
from ..render.chain import render_chain
from ..render.output import write

__all__ = ["explain"]


@scene_command("explain", formats=("text", "json"), usd_layout=True)
@click.argument("path", metavar="PATH")
def explain(
    scene: str, path: str, usd_layout: bool, time: float | None, fmt: str, precision: int
) -> None:
    """The chain from the root to PATH: each frame's ops and their matrices, pivots
    expanded as T(p)·R·T(-p), the local matrix, and the running product down to PATH's
    world matrix.

    \b
    xft explain samples/robot_arm.yaml /base/shoulder/elbow
    """
    from xformtree.scene.queries import explain_chain
    from xformtree.scene.report import time_info

    sc = load_scene(scene)
    chain = explain_chain(sc, path, time)
    write(render_chain(chain, time_info(sc, time), fmt, precision, usd_layout))
