"""The camera of scene pictures: views, the orthographic projection, and option parsing.

Views (:func:`parse_view`): ``front`` looks at the scene from its front (Y-up: from +Z
towards -Z; Z-up: from -Y towards +Y), ``side`` from +X, ``top`` from above (X to the
right), ``iso`` from the isometric direction (+X, up, front), or ``AZ,EL`` in degrees:
azimuth about the up axis from +X (counter-clockwise seen from above: -90 is ``front``, 0 is
``side``) and elevation above the horizon, as matplotlib's ``view_init``. The scene's up
axis points up on the screen for every view but ``top``. :class:`Camera` maps world points
to pixels (column, row) from the image's top-left corner.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError

__all__ = [
    "VIEWS",
    "Camera",
    "camera_rotation",
    "fit_camera",
    "parse_size",
    "parse_times",
    "parse_view",
]

Array = NDArray[np.float64]

_MAX_SIZE = 8000
_MAX_ANIMATION_FRAMES = 2000

#: Named views: (azimuth, elevation) in degrees, about the scene's up axis.
VIEWS: dict[str, tuple[float, float]] = {
    "iso": (-45.0, math.degrees(math.atan(1 / math.sqrt(2)))),  # 35.264°: true isometric
    "front": (-90.0, 0.0),
    "top": (-90.0, 90.0),
    "side": (0.0, 0.0),
}
#: Picture formats by extension (GIF only with animation).
# World -> display coordinates (east, north, up), right-handed, up = display z.
_TO_DISPLAY = {
    "Z": np.eye(3),
    # Y up: east = X, north = -Z, up = Y (front viewer at +Z, as Y-up tools put it).
    "Y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}


# --------------------------------------------------------------------------------------------
# parsing


def parse_view(text: str) -> tuple[float, float]:
    """(azimuth, elevation) in degrees of a view: a name of :data:`VIEWS` or ``AZ,EL``."""
    key = text.strip().lower()
    if key in VIEWS:
        return VIEWS[key]
    parts = key.split(",")
    if len(parts) == 2:
        try:
            az, el = float(parts[0]), float(parts[1])
        except ValueError:
            pass
        else:
            if math.isfinite(az) and math.isfinite(el) and -90.0 <= el <= 90.0:
                return az, el
            raise XformtreeError(
                f"view {text!r}: expected a finite azimuth and an elevation in [-90, 90]"
            )
    raise XformtreeError(
        f"unknown view {text!r}: expected {', '.join(VIEWS)} or AZ,EL (degrees, e.g. -60,30)"
    )


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` in pixels -> (W, H); each between 16 and 8000."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if m is None:
        raise XformtreeError(f"size {text!r}: expected WxH in pixels, e.g. 800x600")
    w, h = int(m[1]), int(m[2])
    if not (16 <= w <= _MAX_SIZE and 16 <= h <= _MAX_SIZE):
        raise XformtreeError(f"size {text!r}: width and height must be 16 … {_MAX_SIZE} pixels")
    return w, h


def parse_times(text: str) -> Array:
    """``A:B:STEP`` -> the times A, A+STEP, … up to B included (within 1e-9 of a step)."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        a, b, step = (float(p) for p in parts)
    except ValueError:
        raise XformtreeError(f"times {text!r}: expected A:B:STEP, e.g. 0:360:10") from None
    if not all(math.isfinite(v) for v in (a, b, step)):
        raise XformtreeError(f"times {text!r}: expected finite numbers")
    if step <= 0 or b < a:
        raise XformtreeError(f"times {text!r}: expected A <= B and STEP > 0")
    n = math.floor((b - a) / step + 1e-9) + 1
    if n > _MAX_ANIMATION_FRAMES:
        raise XformtreeError(
            f"times {text!r}: {n} pictures; at most {_MAX_ANIMATION_FRAMES} (use a larger STEP)"
        )
    return a + step * np.arange(n, dtype=np.float64)


# --------------------------------------------------------------------------------------------
# the camera


def camera_rotation(azimuth: float, elevation: float, up_axis: str = "Y") -> Array:
    """(3, 3) world -> camera rotation; its rows are the screen's right, the screen's up and
    the direction towards the viewer, in world coordinates. Degrees, see the module doc."""
    if up_axis not in _TO_DISPLAY:
        raise XformtreeError(f"up axis {up_axis!r}: expected Y or Z")
    az, el = math.radians(azimuth), math.radians(elevation)
    toward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    right = np.array([-math.sin(az), math.cos(az), 0.0])
    up = np.cross(toward, right)
    return np.stack([right, up, toward]) @ _TO_DISPLAY[up_axis]


@dataclass(frozen=True)
class Camera:
    """An orthographic camera fitted to a picture of ``size`` (W, H) pixels.

    ``rotation`` (3, 3) maps world coordinates to camera coordinates (x right, y up, z
    towards the viewer); ``xlim``/``ylim`` are the camera x and y at the picture's edges,
    with equal pixels per unit on both axes.
    """

    rotation: Array
    xlim: tuple[float, float]
    ylim: tuple[float, float]
    size: tuple[int, int]

    @property
    def pixels_per_unit(self) -> float:
        return self.size[0] / (self.xlim[1] - self.xlim[0])

    def view(self, points: ArrayLike) -> Array:
        """(N, 3) camera coordinates of (N, 3) world points (z: larger is nearer)."""
        return np.asarray(points, dtype=np.float64).reshape(-1, 3) @ self.rotation.T

    def project(self, points: ArrayLike) -> Array:
        """(N, 2) pixel coordinates (column, row) of (N, 3) world points, measured from the
        image's top-left corner (pixel (i, j) covers [i, i+1) x [j, j+1))."""
        v = self.view(points)
        w, h = self.size
        col = (v[:, 0] - self.xlim[0]) / (self.xlim[1] - self.xlim[0]) * w
        row = (self.ylim[1] - v[:, 1]) / (self.ylim[1] - self.ylim[0]) * h
        return np.stack([col, row], axis=1)


def fit_camera(
    rotation: ArrayLike, points: ArrayLike, size: tuple[int, int], margin: float = 0.1
) -> Camera:
    """The camera with this rotation that shows every one of ``points`` (N, 3), centred,
    with ``margin`` (a fraction of the picture) left free on each side."""
    rot = np.asarray(rotation, dtype=np.float64)
    v = np.asarray(points, dtype=np.float64).reshape(-1, 3) @ rot.T
    lo, hi = (v[:, :2].min(axis=0), v[:, :2].max(axis=0)) if len(v) else (np.zeros(2),) * 2
    centre = (lo + hi) / 2
    extent = np.maximum(hi - lo, 1e-9)
    w, h = size
    inner = 1.0 - 2.0 * margin
    units_per_pixel = max(extent[0] / (w * inner), extent[1] / (h * inner))
    if not (math.isfinite(units_per_pixel) and units_per_pixel > 0):
        units_per_pixel = 1.0 / min(w, h)
    half_w, half_h = w * units_per_pixel / 2, h * units_per_pixel / 2
    return Camera(
        rot,
        (float(centre[0] - half_w), float(centre[0] + half_w)),
        (float(centre[1] - half_h), float(centre[1] + half_h)),
        (int(w), int(h)),
    )
