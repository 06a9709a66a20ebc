"""The one transform of a batch, its units and up axes (see :mod:`xformtree.jobs.batch`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import XformtreeError
from ...transform.affine import singular

__all__ = [
    "ORDER_TEXT",
    "PIVOTS",
    "UNITS",
    "BatchTransform",
    "meters_per_unit",
    "up_axis_matrix",
]

Array = NDArray[np.float64]

#: How the flags compose (the same words as the module docstring and ``xft batch --help``).
ORDER_TEXT = (
    "M = C · T(translate) · T(p) · R · S · T(-p), C = U(up-from -> up-to) · K(units-from / "
    "units-to): scale about the pivot p, rotate about it, translate, then change units and up "
    "axis; translate and pivot are in the input's units and axes"
)

#: Unit names -> metres per unit.
UNITS: dict[str, float] = {
    "km": 1000.0,
    "m": 1.0,
    "dm": 0.1,
    "cm": 0.01,
    "mm": 0.001,
    "um": 1e-6,
    "in": 0.0254,
    "ft": 0.3048,
    "yd": 0.9144,
    "mi": 1609.344,
}

PIVOTS = ("origin", "center", "bbox-min")


def meters_per_unit(spec: str | float) -> float:
    """A unit name from :data:`UNITS` or a positive number of metres per unit."""
    if isinstance(spec, str):
        key = spec.strip().lower()
        if key in UNITS:
            return UNITS[key]
        try:
            value = float(key)
        except ValueError:
            raise XformtreeError(
                f"unknown unit {spec!r}: expected one of {', '.join(UNITS)} or metres per "
                "unit as a positive number"
            ) from None
    else:
        value = float(spec)
    if not (math.isfinite(value) and value > 0):
        raise XformtreeError(f"metres per unit must be a positive finite number, got {spec!r}")
    return value


def up_axis_matrix(up_from: str, up_to: str) -> Array:
    """(3, 3) rotation taking ``up_from`` to ``up_to`` (Y or Z): Y -> Z is +90° about X."""
    a, b = up_from.upper(), up_to.upper()
    for v in (a, b):
        if v not in ("Y", "Z"):
            raise XformtreeError(f"unknown up axis {v!r}: expected Y or Z")
    if a == b:
        return np.eye(3)
    if a == "Y":  # Rx(+90): y -> z, z -> -y
        return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _vec3(value: ArrayLike, name: str) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (3,):
        raise XformtreeError(f"expected `{name}` to have 3 numbers, got {arr.shape[0]}")
    if not np.isfinite(arr).all():
        raise XformtreeError(f"`{name}` is not finite: {arr.tolist()}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclass(frozen=True)
class BatchTransform:
    """The one transform of a batch (see the module docstring for the order).

    ``rotation`` is a (3, 3) matrix (rows), ``scale`` three factors, ``pivot`` one of
    :data:`PIVOTS` or a point; up axes are "Y"/"Z" and units metres per unit, both None
    for no change. Validated on construction: finite, a proper rotation, and a non-singular
    result (a zero scale is an error).
    """

    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    pivot: str | tuple[float, float, float] = "origin"
    up_from: str | None = None
    up_to: str | None = None
    units_from: float | None = None
    units_to: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "translate", _vec3(self.translate, "translate"))
        set_(self, "scale", _vec3(self.scale, "scale"))
        rot = np.asarray(self.rotation, dtype=np.float64)
        if rot.shape != (3, 3) or not np.isfinite(rot).all():
            raise XformtreeError("expected `rotation` to be a finite (3, 3) matrix")
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
            raise XformtreeError("`rotation` is not a proper rotation matrix")
        set_(self, "rotation", tuple(tuple(float(x) for x in row) for row in rot))
        if isinstance(self.pivot, str):
            if self.pivot not in PIVOTS:
                raise XformtreeError(
                    f"unknown pivot {self.pivot!r}: expected {', '.join(PIVOTS)} or x,y,z"
                )
        else:
            set_(self, "pivot", _vec3(self.pivot, "pivot"))
        if (self.up_from is None) != (self.up_to is None):
            raise XformtreeError("--up-from and --up-to go together: give both or neither")
        if (self.units_from is None) != (self.units_to is None):
            raise XformtreeError("--units-from and --units-to go together: give both or neither")
        if self.up_from is not None:
            up_axis_matrix(self.up_from, self.up_to or "")
            set_(self, "up_from", self.up_from.upper())
            set_(self, "up_to", (self.up_to or "").upper())
        if self.units_from is not None:
            set_(self, "units_from", meters_per_unit(self.units_from))
            set_(self, "units_to", meters_per_unit(self.units_to or 0.0))
        lin = self.matrix(np.zeros((2, 3)))[:3, :3]
        if singular(lin):
            raise XformtreeError(
                f"the transform is singular (scale {list(self.scale)}): it would flatten "
                "every mesh and has no inverse for the normals"
            )

    @property
    def needs_bounds(self) -> bool:
        return self.pivot in ("center", "bbox-min")

    def conversion(self) -> Array:
        """C (4, 4): units then up axis (identity when neither is asked)."""
        c = np.eye(4)
        if self.up_from is not None and self.up_to is not None:
            c[:3, :3] = up_axis_matrix(self.up_from, self.up_to)
        if self.units_from is not None and self.units_to is not None:
            c[:3, :3] *= self.units_from / self.units_to
        return c

    def pivot_point(self, bounds: ArrayLike | None) -> Array:
        """The pivot for a file with these bounds ((2, 3) min/max; None for an empty file)."""
        if not isinstance(self.pivot, str):
            return np.asarray(self.pivot, dtype=np.float64)
        if self.pivot == "origin" or bounds is None:
            return np.zeros(3)
        b = np.asarray(bounds, dtype=np.float64)
        return b[0] if self.pivot == "bbox-min" else 0.5 * (b[0] + b[1])

    def matrix(self, bounds: ArrayLike | None = None) -> Array:
        """M (4, 4), column vectors, for a file with these bounds."""
        p = self.pivot_point(bounds)
        rs = np.asarray(self.rotation) * np.asarray(self.scale)  # R · diag(s)
        m = np.eye(4)
        m[:3, :3] = rs
        m[:3, 3] = np.asarray(self.translate) + p - rs @ p  # T(t)·T(p)·R·S·T(-p)
        return self.conversion() @ m

    def describe(self) -> dict[str, Any]:
        """The transform for the report (JSON-ready)."""
        return {
            "order": ORDER_TEXT,
            "translate": list(self.translate),
            "rotation_matrix": [list(r) for r in self.rotation],
            "scale": list(self.scale),
            "pivot": self.pivot if isinstance(self.pivot, str) else list(self.pivot),
            "up_from": self.up_from,
            "up_to": self.up_to,
            "meters_per_unit_from": self.units_from,
            "meters_per_unit_to": self.units_to,
        }
