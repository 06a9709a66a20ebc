"""``xft plot SCENE -o FILE``: a picture of the frames (axis triads, names, lines to parents)
and meshes, at ``--time`` or animated over ``--times`` (GIF). Drawing: ``xformtree.plot.figure``."""

from __future__ import annotations

from typing import Any

import click

from ..options import Command, debug_option, scene_argument, time_option

__all__ = ["plot"]


def _parsed(parse_name: str, keep_text: bool = False) -> Any:
    """A click callback running ``xformtree.plot.figure.<parse_name>``: a bad value is a usage
    error (exit 2), found while parsing the command line. ``keep_text``: check the value
    but pass it on as given."""

    def callback(ctx: click.Context, param: click.Parameter, value: str | None) -> Any:
        if value is None:
            return None
        from xformtree.errors import XformtreeError
        from xformtree.plot import figure as plotlib

        try:
            parsed = getattr(plotlib, parse_name)(value)
        except XformtreeError as e:
            raise click.BadParameter(e.message, ctx=ctx, param=param) from None
        return value if keep_text else parsed

    return callback


def _positive(ctx: click.Context, param: click.Parameter, value: float | None) -> float | None:
    import math

    if value is not None and not (math.isfinite(value) and value > 0):
        raise click.BadParameter(f"expected a finite number > 0, got {value!r}", ctx, param)
    return value


_EXTENSIONS = {False: ("png", "svg"), True: ("gif",)}


@click.command("plot", cls=Command)
@scene_argument
@click.option(
    "-o",
    "--output",
    required=True,
    metavar="FILE",
    help="The picture: FILE.png or FILE.svg; FILE.gif with --animate. Its folder must exist.",
)
@time_option
@click.option(
    "--view",
    default="iso",
    show_default=True,
    metavar="VIEW",
    callback=_parsed("parse_view", keep_text=True),
    help="iso, front, top, side, or AZ,EL in degrees: azimuth about the up axis from +X "
    "(-90 = front, 0 = side), elevation above the horizon (matplotlib's view_init).",
)
@click.option(
    "--meshes",
    type=click.Choice(["wire", "solid", "none"]),
    default="wire",
    show_default=True,
    help="Meshes as light wireframes, shaded surfaces, or not at all.",
)
@click.option(
    "--frames",
    "frames",
    multiple=True,
    metavar="GLOB",
    help="Draw only the frames matching GLOB (repeatable; * within a name, ** any depth).",
)
@click.option(
    "--axes-length",
    type=float,
    default=None,
    metavar="L",
    callback=_positive,
    help="Length of the axis triads in scene units (default: from the scene's size).",
)
@click.option(
    "--size",
    default="800x600",
    show_default=True,
    metavar="WxH",
    callback=_parsed("parse_size"),
    help="Picture size in pixels.",
)
@click.option("--no-labels", is_flag=True, help="Do not write the frames' names.")
@click.option(
    "--animate",
    is_flag=True,
    help="Write an animated GIF over --times (default: 48 times across the keyframes).",
)
@click.option(
    "--times",
    default=None,
    metavar="A:B:STEP",
    callback=_parsed("parse_times"),
    help="With --animate: the times A, A+STEP, … up to B.",
)
@click.option(
    "--fps",
    type=click.FloatRange(0, 100, min_open=True),
    default=10.0,
    show_default=True,
    help="With --animate: pictures per second.",
)
@debug_option
def plot(
    scene: str,
    output: str,
    time: float | None,
    view: str,
    meshes: str,
    frames: tuple[str, ...],
    axes_length: float | None,
    size: tuple[int, int],
    no_labels: bool,
    animate: bool,
    times: Any,
    fps: float,
) -> None:
    """A picture of SCENE's frames and meshes: every frame an axis triad (x red, y green,
    z blue), its name and a dashed line to its parent; orthographic, equal scales, the
    scene's up axis up. Needs matplotlib (pip install 'xformtree[plot]').

    \b
    xft plot samples/robot_arm.yaml -o arm.png
    xft plot samples/car.yaml -o car.svg --view front --meshes solid
    xft plot samples/solar_system.yaml -o year.gif --animate --times 0:360:5
    """
    from xformtree import load
    from xformtree.plot.figure import animate_scene, plot_scene

    from ..errors import warn

    ext = output.rsplit(".", 1)[-1].lower() if "." in output else ""
    if ext not in _EXTENSIONS[animate]:
        want = " or ".join(f".{e}" for e in _EXTENSIONS[animate])
        hint = "" if animate or ext != "gif" else " (a .gif needs --animate)"
        raise click.BadParameter(
            f"{output!r}: expected a file name ending in {want}{hint}", param_hint="'-o'"
        )
    if animate and time is not None:
        raise click.UsageError("--time draws one picture; with --animate give --times A:B:STEP")
    if times is not None and not animate:
        raise click.UsageError("--times needs --animate")
    sc = load(scene)
    if meshes == "none":  # no geometry needed: a missing mesh is only worth a warning
        for finding in sc.findings:
            if finding.code == "missing-mesh":
                where = finding.location()
                warn(f"{where}: {finding.message}" if where else finding.message)
    common = dict(
        view=view,
        meshes=meshes,
        frames=list(frames) or None,
        axes_length=axes_length,
        size=size,
        labels=not no_labels,
    )
    if animate:
        result = animate_scene(sc, output, times=times, fps=fps, **common)
        what = f"{len(result.times)} pictures, times {result.times[0]:g} … {result.times[-1]:g}"
    else:
        result = plot_scene(sc, output, time=time, **common)
        what = "time: default" if time is None else f"time {time:g}"
    w, h = result.camera.size
    n = len(result.shown)
    click.echo(
        f"xformtree: wrote {output} ({w}x{h}, {n} frame{'s' if n != 1 else ''}, {what})",
        err=True,
    )
