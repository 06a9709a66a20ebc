"""Pictures of scenes: every frame as an axis triad, its name, a line to its parent, meshes.

Drawing conventions
- Axis triads: x red, y green, z blue, each drawn along the (normalized) column of the
  frame's world matrix, so a sheared frame shows non-perpendicular axes and a mirrored one a
  left-handed triad. Length: ``axes_length`` or :func:`auto_axes_length` (the scene's size).
- Orthographic projection with equal scales on both screen axes, so angles and lengths in
  planes facing the viewer look right. The scene's up axis (``Scene.up_axis``, Y or Z) points
  up on the screen for every view but ``top``.
- Views (:func:`parse_view`): ``front`` looks at the scene from its front (Y-up: from +Z
  towards -Z; Z-up: from -Y towards +Y), ``side`` from +X, ``top`` from above (X to the
  right), ``iso`` from the isometric direction (+X, up, front), or ``AZ,EL`` in degrees:
  azimuth about the up axis from +X (counter-clockwise seen from above: -90 is ``front``,
  0 is ``side``) and elevation above the horizon, as matplotlib's ``view_init``.
- Meshes (``wire``: polygon edges, light grey; ``solid``: flat-shaded triangles drawn far to
  near; ``none``). Triads, lines and names are drawn over the meshes.

:class:`Camera` is the projection the picture uses, exposed so that a caller (or a test)
can find a world point's pixel: ``camera.project(points)`` -> (N, 2) pixel coordinates
(column, row) from the image's top-left corner.

matplotlib (and Pillow for GIFs) are imported only inside the drawing functions; pictures
are drawn on a bare ``Figure`` with the Agg canvas (no pyplot, no display needed).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from .camera import (
    _MAX_ANIMATION_FRAMES,
    _MAX_SIZE,
    VIEWS,
    Camera,
    camera_rotation,
    fit_camera,
    parse_size,
    parse_times,
    parse_view,
)
from .content import _axes_length, _Content, _content, _Geometry, _geometry, auto_axes_length

if TYPE_CHECKING:
    from ..scene.model import Scene

__all__ = [
    "AXIS_COLORS",
    "FORMATS",
    "MESH_MODES",
    "VIEWS",
    "Camera",
    "PlotResult",
    "animate_scene",
    "auto_axes_length",
    "camera_rotation",
    "fit_camera",
    "parse_size",
    "parse_times",
    "parse_view",
    "plot_scene",
]

Array = NDArray[np.float64]

FORMATS = ("png", "svg")
MESH_MODES = ("wire", "solid", "none")
#: x, y, z axis colours (RGB in [0, 1]).
AXIS_COLORS = ((0.84, 0.10, 0.11), (0.10, 0.63, 0.17), (0.12, 0.35, 0.90))
_PARENT_COLOR = (0.45, 0.45, 0.45)
_WIRE_COLOR = (0.55, 0.58, 0.62)
_SOLID_COLOR = np.array([0.72, 0.76, 0.82])
#: Frames beyond which names are not drawn (they would cover the picture).
MAX_LABELS = 400
_DENSE = 300  # frames beyond which triads are drawn thinner
_LABEL_PT = 8.0  # label font size, points
_PT = 72.0 / 100  # points per pixel at the pictures' 100 dpi
_DPI = 100

# --------------------------------------------------------------------------------------------
# drawing


@dataclass
class PlotResult:
    """What was drawn: the output file, the camera (the same for every picture of an
    animation), the triad length, the indices of the frames shown, and the times drawn."""

    path: Path
    camera: Camera
    axes_length: float
    shown: NDArray[np.int64]
    times: list[float | None]


def _import_matplotlib() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise XformtreeError(
            "plotting needs matplotlib: pip install 'xformtree[plot]' (or pip install matplotlib)"
        ) from None
    return matplotlib


def _check_output(
    scene: Scene, output: str | os.PathLike[str], allowed: Sequence[str]
) -> tuple[Path, str]:
    from ..io import outputs

    out = Path(output)
    ext = out.suffix.lower().lstrip(".")
    if ext not in allowed:
        raise XformtreeError(
            f"output {out.name!r}: expected a file name ending in "
            + " or ".join(f".{a}" for a in allowed),
            file=str(out),
        )
    folder = out.parent
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise XformtreeError(f"output folder {what}", file=str(folder))
    if out.is_dir():
        raise XformtreeError("output is a folder, not a file", file=str(out))
    outputs.refuse_reads([out], outputs.ReadFiles(outputs.scene_files(scene)))
    return out, ext


def _new_figure(size: tuple[int, int]) -> tuple[Any, Any]:
    _import_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size[0] / _DPI, size[1] / _DPI), dpi=_DPI, facecolor="white")
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    return fig, ax


def _shaded(tri: Array) -> Array:
    """(T, 3) RGB of flat-shaded triangles (T, 3, 3) in camera coordinates (two-sided,
    a light above-left of the viewer)."""
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nn = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, nn, out=np.zeros_like(n), where=nn > 0)
    light = np.array([-0.35, 0.55, 1.0])
    shade = 0.35 + 0.65 * np.abs(n @ (light / np.linalg.norm(light)))
    return np.clip(shade[:, None] * _SOLID_COLOR, 0.0, 1.0)


def _subdivide(tri: Array, max_edge: float, budget: int = 200_000) -> Array:
    """Split triangles (T, 3, 3) into four at their edge midpoints until no edge is longer
    than ``max_edge`` (or the count would pass ``budget``): small pieces make the painter's
    far-to-near order right where large faces of one mesh meet small ones of another."""
    while len(tri):
        e = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
        big = e > max_edge
        n_big = int(big.sum())
        if n_big == 0 or len(tri) + 3 * n_big > budget:
            break
        t = tri[big]
        m01, m12, m20 = (t[:, 0] + t[:, 1]) / 2, (t[:, 1] + t[:, 2]) / 2, (t[:, 2] + t[:, 0]) / 2
        parts = [
            np.stack(p, axis=1)
            for p in (
                (t[:, 0], m01, m20),
                (m01, t[:, 1], m12),
                (m20, m12, t[:, 2]),
                (m01, m12, m20),
            )
        ]
        tri = np.concatenate([tri[~big], *parts])
    return tri


def _mesh_collection(geom: _Geometry, rot: Array, mode: str, max_edge: float) -> Any:
    """One collection for every mesh (one painter's order across meshes for ``solid``)."""
    from matplotlib.collections import LineCollection, PolyCollection

    views = [(vw @ rot.T, d) for vw, d in geom.meshes]
    if mode == "wire":
        segs = [v[d.edges][:, :, :2] for v, d in views if len(d.edges)]
        if not segs:
            return None
        return LineCollection(
            np.concatenate(segs), colors=[_WIRE_COLOR], linewidths=0.5, alpha=0.6, zorder=1
        )
    tris = [v[d.triangles] for v, d in views if len(d.triangles)]
    if mode != "solid" or not tris:
        return None
    tri = _subdivide(np.concatenate(tris), max_edge)
    order = np.argsort(tri[:, :, 2].mean(axis=1), kind="stable")  # far first
    tri = tri[order]
    colors = _shaded(tri)
    return PolyCollection(
        tri[:, :, :2], facecolors=colors, edgecolors=colors, linewidths=0.25, zorder=1
    )


def _draw(
    ax: Any,
    camera: Camera,
    content: _Content,
    geom: _Geometry,
    *,
    length: float,
    meshes: str,
    labels: bool,
    caption: str,
) -> None:
    from matplotlib import patheffects
    from matplotlib.collections import LineCollection

    ax.clear()
    ax.set_axis_off()
    ax.set_xlim(*camera.xlim)
    ax.set_ylim(*camera.ylim)
    ax.set_aspect("auto")  # the limits already give equal units per pixel on both axes
    rot = camera.rotation
    if meshes != "none":
        # solid: pieces at most ~12 pixels across
        coll = _mesh_collection(geom, rot, meshes, 12.0 / camera.pixels_per_unit)
        if coll is not None:
            ax.add_collection(coll)
    o = geom.origins @ rot.T
    pos = np.full(len(content.scene), -1, dtype=np.int64)
    pos[content.shown] = np.arange(len(content.shown))
    if len(content.lines):
        segs = np.stack([o[pos[content.lines[:, 1]], :2], o[pos[content.lines[:, 0]], :2]], axis=1)
        ax.add_collection(
            LineCollection(
                segs, colors=[_PARENT_COLOR], linewidths=0.9, linestyles=(0, (4, 2)), zorder=2
            )
        )
    # every axis of every frame as a segment, far to near, over the meshes
    tips = (geom.origins[:, None, :] + length * geom.axes) @ rot.T  # (S, 3, 3)
    segs = np.stack([np.repeat(o[:, None, :], 3, axis=1), tips], axis=2).reshape(-1, 2, 3)
    colors = np.tile(np.asarray(AXIS_COLORS), (len(o), 1))
    keep = np.linalg.norm(geom.axes, axis=2).reshape(-1) > 0
    segs, colors = segs[keep], colors[keep]
    order = np.argsort(segs[:, :, 2].mean(axis=1), kind="stable")
    ax.add_collection(
        LineCollection(
            segs[order][:, :, :2],
            colors=colors[order],
            linewidths=2.2 if len(o) <= _DENSE else 1.0,
            zorder=3,
            capstyle="round",
        )
    )
    ax.scatter(o[:, 0], o[:, 1], s=10 if len(o) <= _DENSE else 2, c="black", zorder=4, linewidths=0)
    fig = ax.figure
    if labels and len(content.names) <= MAX_LABELS:
        halo = [patheffects.withStroke(linewidth=2.5, foreground="white")]
        fractions = np.linspace(0.15, 1.0, 8)
        axis_pts = geom.origins[:, None, None, :] + (
            length * fractions[None, None, :, None] * geom.axes[:, :, None, :]
        )
        offsets = _label_offsets(
            camera.project(geom.origins), content.names, camera.project(axis_pts.reshape(-1, 3))
        )
        for (x, y), name, (dx, dy) in zip(
            o[:, :2].tolist(), content.names, offsets.tolist(), strict=True
        ):
            ax.annotate(
                name,
                (x, y),
                xytext=(dx * _PT, -dy * _PT),
                textcoords="offset points",
                ha="left",
                va="top",
                fontsize=_LABEL_PT,
                zorder=5,
                path_effects=halo,
                annotation_clip=False,
            )
    # the world axes, bottom-left; positions in inches from the figure's corner, so SVG
    # (72 dpi inside matplotlib) and PNG agree
    inch = fig.dpi_scale_trans
    w, h = camera.size
    base = np.array([46.0, 34.0]) / _DPI
    glen = (0.04 * min(w, h) + 6.0) / _DPI
    for k, letter in enumerate("XYZ"):
        d = rot[:2, k]
        end = base + glen * d
        ax.plot(
            [base[0], end[0]],
            [base[1], end[1]],
            color=AXIS_COLORS[k],
            lw=1.4,
            transform=inch,
            zorder=6,
            solid_capstyle="round",
            clip_on=False,
        )
        lx, ly = base + (glen + 7.0 / _DPI) * d
        ax.text(lx, ly, letter, transform=inch, fontsize=7, color=AXIS_COLORS[k],
                ha="center", va="center", zorder=6)  # fmt: skip
    if labels and len(content.names) > MAX_LABELS:
        caption += f" · names not drawn ({len(content.names)} frames; choose some with --frames)"
    if caption:
        ax.text(6 / _DPI, (h - 5) / _DPI, caption, transform=inch, fontsize=7,
                color=(0.35, 0.35, 0.35), ha="left", va="top", zorder=6)  # fmt: skip


def _label_offsets(origins_px: Array, names: Sequence[str], obstacles_px: Array) -> Array:
    """(N, 2) offsets in pixels (x right, y down) of each label's top-left corner from its
    frame's origin: of a few places around the origin, the one whose box covers the fewest
    labels placed before it (in frame order), then the fewest ``obstacles_px`` (M, 2)
    points (the axes), then the first in the list."""
    char_w, box_h = 0.62 * _LABEL_PT / 72 * _DPI, 1.2 * _LABEL_PT / 72 * _DPI
    placed = np.zeros((0, 4))
    obs = np.asarray(obstacles_px, dtype=np.float64).reshape(-1, 2)
    out = np.zeros((len(names), 2))
    for k, ((px, py), name) in enumerate(zip(origins_px.tolist(), names, strict=True)):
        bw = char_w * len(name)
        cands = np.array([
            (5.0, 4.0), (5.0, -4.0 - box_h), (-5.0 - bw, 4.0), (-5.0 - bw, -4.0 - box_h),
            (5.0, 6.0 + box_h), (5.0, -6.0 - 2 * box_h), (-5.0 - bw, 6.0 + box_h),
            (-5.0 - bw, -6.0 - 2 * box_h), (-bw / 2, 8.0), (-bw / 2, -8.0 - box_h),
        ])  # fmt: skip
        x0, y0 = px + cands[:, 0], py + cands[:, 1]  # (C,) top-left corners, y down
        x1, y1 = x0 + bw, y0 + box_h
        overlaps = (
            (x0[:, None] < placed[None, :, 2]) & (placed[None, :, 0] < x1[:, None])
            & (y0[:, None] < placed[None, :, 3]) & (placed[None, :, 1] < y1[:, None])
        ).sum(axis=1)  # fmt: skip
        covered = (
            (x0[:, None] <= obs[None, :, 0]) & (obs[None, :, 0] <= x1[:, None])
            & (y0[:, None] <= obs[None, :, 1]) & (obs[None, :, 1] <= y1[:, None])
        ).sum(axis=1)  # fmt: skip
        best = int(np.argmin(overlaps * 100_000 + covered))
        placed = np.vstack([placed, [x0[best], y0[best], x1[best], y1[best]]])
        out[k] = cands[best]
    return out


def _fit(geoms: Sequence[_Geometry], length: float, rot: Array, size: tuple[int, int]) -> Camera:
    pts = [
        np.concatenate(
            [g.origins, (g.origins[:, None, :] + length * g.axes).reshape(-1, 3), g.corners]
        )
        for g in geoms
    ]
    return fit_camera(rot, np.concatenate(pts), size)


def _time_text(t: float | None) -> str:
    return "time: default" if t is None else f"time {t:g}"


def _caption(scene: Scene, view: str | tuple[float, float], az: float, el: float) -> str:
    name = os.path.basename(str(scene.source)) if scene.source else "scene"
    vname = view if isinstance(view, str) and view.strip().lower() in VIEWS else f"{az:g},{el:g}"
    return f"{name} · {{time}} · view {vname} · {scene.up_axis} up"


def _prepare(
    scene: Scene,
    view: str | tuple[float, float],
    meshes: str,
    frames: Sequence[str] | None,
    size: tuple[int, int],
) -> tuple[_Content, Array, str]:
    if meshes not in MESH_MODES:
        raise XformtreeError(f"meshes {meshes!r}: expected one of {', '.join(MESH_MODES)}")
    w, h = (int(size[0]), int(size[1]))
    if not (16 <= w <= _MAX_SIZE and 16 <= h <= _MAX_SIZE):
        raise XformtreeError(f"size {w}x{h}: width and height must be 16 … {_MAX_SIZE} pixels")
    az, el = parse_view(view) if isinstance(view, str) else (float(view[0]), float(view[1]))
    content = _content(scene, frames, meshes)
    return content, camera_rotation(az, el, scene.up_axis), _caption(scene, view, az, el)


def _check_length(axes_length: float | None) -> None:
    if axes_length is not None and not (math.isfinite(axes_length) and axes_length > 0):
        raise XformtreeError(f"axes length {axes_length!r}: expected a finite number > 0")


def plot_scene(
    scene: Scene,
    output: str | os.PathLike[str],
    *,
    time: float | None = None,
    view: str | tuple[float, float] = "iso",
    meshes: str = "wire",
    frames: Sequence[str] | None = None,
    axes_length: float | None = None,
    size: tuple[int, int] = (800, 600),
    labels: bool = True,
) -> PlotResult:
    """Draw ``scene`` at ``time`` into ``output`` (.png or .svg, written atomically).

    ``view``: a name of :data:`VIEWS`, ``"AZ,EL"`` or (azimuth, elevation) in degrees;
    ``meshes``: wire, solid or none; ``frames``: path globs of the frames to draw (default
    all); ``axes_length`` in scene units (default :func:`auto_axes_length`); ``size`` (W, H)
    in pixels. A shown frame's mesh file that does not exist is an error unless
    ``meshes="none"``.
    """
    out, ext = _check_output(scene, output, FORMATS)
    _check_length(axes_length)
    content, rot, caption = _prepare(scene, view, meshes, frames, size)
    geom = _geometry(content, time)
    length = axes_length if axes_length is not None else _axes_length([geom], content)
    camera = _fit([geom], length, rot, size)
    fig, ax = _new_figure(camera.size)
    _draw(ax, camera, content, geom, length=length, meshes=meshes, labels=labels,
          caption=caption.format(time=_time_text(time)))  # fmt: skip
    from ..io import atomic

    metadata = {"Date": None} if ext == "svg" else {"Software": None}
    with atomic.atomic_path(out, atomic.WriteOptions(fsync=False)) as tmp:
        fig.savefig(tmp, format=ext, dpi=_DPI, facecolor="white", metadata=metadata)
    return PlotResult(out, camera, length, content.shown, [time])


def animate_scene(
    scene: Scene,
    output: str | os.PathLike[str],
    *,
    times: ArrayLike | None = None,
    fps: float = 10.0,
    view: str | tuple[float, float] = "iso",
    meshes: str = "wire",
    frames: Sequence[str] | None = None,
    axes_length: float | None = None,
    size: tuple[int, int] = (800, 600),
    labels: bool = True,
) -> PlotResult:
    """Write an animated GIF of ``scene`` at each of ``times`` (default: 48 times evenly
    over the scene's keyframes), ``fps`` pictures per second, one camera for all of them.
    Needs Pillow (matplotlib's PillowWriter). Other arguments as :func:`plot_scene`."""
    out, _ = _check_output(scene, output, ("gif",))
    _check_length(axes_length)
    if not (math.isfinite(fps) and 0 < fps <= 100):
        raise XformtreeError(f"fps {fps!r}: expected a number in (0, 100]")
    if times is None:
        rng = scene.time_range
        if rng is None:
            raise XformtreeError(
                "the scene has no keyframes: give the times to draw (--times A:B:STEP)",
                file=scene.source,
            )
        ts = np.linspace(rng[0], rng[1], 48) if rng[1] > rng[0] else np.array([rng[0]])
    else:
        ts = np.asarray(times, dtype=np.float64).reshape(-1)
    if len(ts) == 0 or not np.isfinite(ts).all():
        raise XformtreeError("expected at least one finite time to draw")
    if len(ts) > _MAX_ANIMATION_FRAMES:
        raise XformtreeError(f"{len(ts)} pictures; at most {_MAX_ANIMATION_FRAMES}")
    _import_matplotlib()
    try:
        import PIL  # noqa: F401
    except ImportError:
        raise XformtreeError(
            "animated GIFs need Pillow (matplotlib's PillowWriter): pip install pillow"
        ) from None
    content, rot, caption = _prepare(scene, view, meshes, frames, size)
    tlist = [float(t) for t in ts.tolist()]
    frames_geom = [_geometry(content, t, with_meshes=False) for t in tlist]
    length = axes_length if axes_length is not None else _axes_length(frames_geom, content)
    camera = _fit(frames_geom, length, rot, size)
    del frames_geom
    fig, ax = _new_figure(camera.size)
    from matplotlib.animation import PillowWriter

    from ..io import atomic

    writer = PillowWriter(fps=fps)
    with atomic.atomic_path(out, atomic.WriteOptions(fsync=False)) as tmp:
        with writer.saving(fig, str(tmp), dpi=_DPI):
            for t in tlist:
                _draw(ax, camera, content, _geometry(content, t), length=length, meshes=meshes,
                      labels=labels, caption=caption.format(time=_time_text(t)))  # fmt: skip
                writer.grab_frame(facecolor="white")
    return PlotResult(out, camera, length, content.shown, list(tlist))
