"""``xft relative SCENE FROM TO``: the matrix mapping coordinates in FROM to TO, W_TO⁻¹·W_FROM,
with its decomposition (M = T·R·S·H)."""

from __future__ import annotations

import click

from ..options import load_scene, scene_command
from ..render.output import write
from ..render.scene import render_relative, warn_decomposition

__all__ = ["relative"]


@scene_command("relative", order=True, usd_layout=True)
@click.argument("from_path", metavar="FROM")
@click.argument("to_path", metavar="TO")
def relative(
    scene: str,
    from_path: str,
    to_path: str,
    order: str,
    usd_layout: bool,
    time: float | None,
    fmt: str,
    precision: int,
) -> None:
    """The matrix that maps coordinates in frame FROM to frame TO: p_TO = M·p_FROM with
    M = W_TO⁻¹·W_FROM, and its decomposition. / is the world frame.

    \b
    xft relative samples/robot_arm.yaml /base/shoulder/elbow/gripper /base
    """
    from xformtree.scene.report import relative_report

    report = relative_report(load_scene(scene), from_path, to_path, time=time, order=order)
    warn_decomposition(report.decomposition, [f"{from_path} -> {to_path}"], [report.finite])
    write(render_relative(report, fmt, precision, usd_layout))
