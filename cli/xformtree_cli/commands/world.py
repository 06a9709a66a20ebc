"""``xft world SCENE [PATH…]``: world matrices of all frames or of those matching globs."""

from __future__ import annotations

import click

from ..options import load_scene, scene_command
from ..render.output import write

__all__ = ["world"]


# --- the command -------------------------------------------------------------------------


@scene_command("world", order=True, usd_layout=True)
@click.argument("patterns", nargs=-1, metavar="[PATH]...")
@click.option(
    "--relative-to",
    metavar="FRAME",
    default=None,
    help="Express the matrices in FRAME (W_FRAME⁻¹·W); / is the world.",
)
@click.option(
    "--decompose",
    is_flag=True,
    help="Add translate, quaternion (w x y z), Euler angles (--order, degrees), scale "
    "and shear (M = T·R·S·H).",
)
@click.option(
    "--joints-stream",
    is_flag=True,
    help="Robots: read a header of joint names and rows of joint values from stdin and "
    "stream the poses of the PATH links per row (csv path,m00..m33; text; JSON Lines).",
)
def world(
    scene: str,
    patterns: tuple[str, ...],
    relative_to: str | None,
    decompose: bool,
    joints_stream: bool,
    order: str,
    usd_layout: bool,
    time: float | None,
    fmt: str,
    precision: int,
) -> None:
    """World matrices of every frame, or of the frames matching PATH globs
    (* within a name, ** any depth: '/car/**/wheel*'), in depth-first order.

    \b
    xft world samples/robot_arm.yaml
    xft world samples/robot_arm.yaml /base/shoulder/elbow --decompose --format json
    """
    if joints_stream:
        if decompose or relative_to is not None:
            raise click.UsageError("--joints-stream prints matrices only")
        from .joints_stream import stream_poses

        return stream_poses(scene, patterns, fmt, precision, usd_layout)
    from xformtree.scene.report import world_report

    from ..render.scene import render_world, warn_decomposition

    sc = load_scene(scene)
    report = world_report(
        sc,
        patterns,
        time=time,
        relative_to=relative_to,
        decompose=decompose,
        order=order,
    )
    if report.decomposition is not None:
        warn_decomposition(report.decomposition, report.paths, report.finite)
    write(render_world(report, fmt, precision, usd_layout))
    if report.failed:
        from xformtree.errors import XformtreeError

        listed = "; ".join(f"{path}: {why}" for path, why in report.failed)
        n = len(report.failed)
        raise XformtreeError(
            f"{n} prim{'s' if n > 1 else ''} whose local matrix cannot be computed (left out "
            f"with what is below): {listed}",
            file=sc.source,
        )
