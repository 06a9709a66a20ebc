"""What the scene inspection commands report, as data (``xft world``, ``tree``, ``relative``).

Each function takes a loaded Scene and returns a report: the numbers (world or local
matrices, their decompositions) and the facts a reader needs to interpret them (which
time they are for, in the scene's own terms). Formatting them as text, json or csv is the
caller's business. Matrices are column-vector 4x4 (translation in the last column).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .compose import depths
from .model import Frame, Scene
from .queries import Decomposed, decompose_matrices, relative_matrix, select_world

__all__ = [
    "RelativeReport",
    "TimeInfo",
    "TreeReport",
    "WorldReport",
    "relative_report",
    "time_info",
    "tree_report",
    "world_report",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TimeInfo:
    """Which time the numbers are for: ``time`` as given (None: the default) and
    ``description``, a phrase that says what it means for this scene's format."""

    time: float | None
    description: str
    time_codes_per_second: float | None = None


def time_info(scene: Scene, time: float | None) -> TimeInfo:
    """Describe ``time`` for ``scene`` from its metadata: without a time, what the reader
    says the numbers are for (``default_time``: USD's default time code ignores time
    samples; a YAML keyed frame takes its first key); with one, in the scene's time unit."""
    tps = scene.time_codes_per_second
    if time is None:
        return TimeInfo(None, scene.default_time, tps)
    if scene.time_unit == "time codes":
        rate = f" ({tps:g} per second)" if tps else ""
        return TimeInfo(time, f"time code {time:g}{rate}", tps)
    if scene.time_unit == "seconds":
        return TimeInfo(time, f"{time:g} s (animation sampled there, clamped to its keys)")
    return TimeInfo(time, f"{time:g} (keyed frames sampled there, clamped to their keys)")


def _finite(mats: Array) -> NDArray[np.bool_]:
    return np.isfinite(mats).all(axis=(-2, -1))


@dataclass(frozen=True)
class WorldReport:
    """World matrices (or W_F⁻¹·W with ``relative_to``) of the selected frames.

    ``finite`` is False where a matrix has a non-finite value (its decomposition is then
    undefined for that reason, not because it is singular). ``failed``: the frames whose
    local matrix cannot be computed at the time (``Scene.frame_errors``), as (path,
    reason); they and the frames below them are left out of ``paths``.
    """

    paths: list[str]
    matrices: Array
    decomposition: Decomposed | None
    relative_to: str | None
    time: TimeInfo
    finite: NDArray[np.bool_]
    #: the format's own identifiers of the selected frames (:meth:`Scene.frame_ids`),
    #: None where a frame has none (glTF: {"node": [...]})
    ids: dict[str, list[int | None]] = field(default_factory=dict)
    failed: tuple[tuple[str, str], ...] = ()


def world_report(
    scene: Scene,
    patterns: Sequence[str] = (),
    *,
    time: float | None = None,
    relative_to: str | None = None,
    decompose: bool = False,
    order: str = "xyz",
) -> WorldReport:
    """The frames matching ``patterns`` (all when empty), depth-first, with their world
    matrices at ``time`` (expressed in ``relative_to`` when given) and, with
    ``decompose``, M = T·R·S·H with Euler angles of sequence ``order`` in degrees."""
    paths, mats = select_world(scene, patterns, time=time, relative_to=relative_to)
    errors = scene.frame_errors(time)
    failed: tuple[tuple[str, str], ...] = ()
    if errors:
        failed = tuple((scene.path(i), m) for i, m in sorted(errors.items()))
        roots = tuple(p + "/" for p, _ in failed)
        keep = [k for k, p in enumerate(paths) if not (p + "/").startswith(roots)]
        paths, mats = [paths[k] for k in keep], mats[keep]
    dec = decompose_matrices(mats, order) if decompose else None
    rows = [scene.index(p) for p in paths]
    ids = {
        key: [None if v < 0 else v for v in col[rows].tolist()]
        for key, col in scene.frame_ids().items()
    }
    return WorldReport(
        paths,
        mats,
        dec,
        relative_to,
        time_info(scene, time),
        _finite(mats),
        ids,
        failed,
    )


@dataclass(frozen=True)
class RelativeReport:
    """The matrix mapping coordinates in ``from_path`` to ``to_path`` and its
    decomposition (one row)."""

    from_path: str
    to_path: str
    matrix: Array
    decomposition: Decomposed
    time: TimeInfo
    finite: bool


def relative_report(
    scene: Scene, from_path: str, to_path: str, *, time: float | None = None, order: str = "xyz"
) -> RelativeReport:
    """M = W_TO⁻¹·W_FROM at ``time`` (p_to = M·p_from) and its decomposition."""
    m = relative_matrix(scene, from_path, to_path, time)
    dec = decompose_matrices(m[None], order)
    return RelativeReport(
        from_path, to_path, m, dec, time_info(scene, time), bool(np.isfinite(m).all())
    )


@dataclass(frozen=True)
class TreeReport:
    """The hierarchy: every frame (depth-first) with its parent, depth, local matrix and
    its decomposition, and with ``world`` its world matrix and decomposition."""

    frames: list[Frame]
    paths: list[str]
    parents: NDArray[np.int64]
    depth: NDArray[np.int64]
    local: Array
    local_decomposition: Decomposed
    world: Array | None
    world_decomposition: Decomposed | None
    time: TimeInfo

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.frames]

    def notes(self) -> list[dict[str, Any]]:
        """Per frame what a reader should know besides the numbers: shear (xy, xz, yz),
        mirror, the reader's own lines (``reader``: URDF joints), instance_of, keyframed,
        mesh (only the keys that apply)."""
        dec = self.local_decomposition
        shear = dec.valid & (np.abs(np.nan_to_num(dec.shear)) > 1e-12).any(axis=1)
        mirror = dec.valid & (np.nan_to_num(dec.scale[:, 0]) < 0)
        out: list[dict[str, Any]] = [{} for _ in self.frames]
        for i in np.flatnonzero(shear | mirror).tolist():
            if shear[i]:
                out[i]["shear"] = dec.shear[i]
            if mirror[i]:
                out[i]["mirror"] = True
        for i, f in enumerate(self.frames):
            lines = f.tree_notes(self.time)
            if lines:
                out[i]["reader"] = list(lines)
            if f.instance_of:
                out[i]["instance_of"] = f.instance_of
            if f.track is not None:
                out[i]["keyframed"] = True
            if f.mesh:
                out[i]["mesh"] = f.mesh.label
        return out


def tree_report(
    scene: Scene, *, time: float | None = None, with_world: bool = False, order: str = "xyz"
) -> TreeReport:
    """Every frame's local transform at ``time`` (and world with ``with_world``),
    decomposed with Euler angles of sequence ``order`` in degrees."""
    parents = np.asarray(scene.parents, dtype=np.int64)
    local = np.asarray(scene.local(time))
    world = np.asarray(scene.world(time)) if with_world else None
    return TreeReport(
        frames=scene.frames,
        paths=scene.paths(),
        parents=parents,
        depth=np.asarray(depths(parents), dtype=np.int64),
        local=local,
        local_decomposition=decompose_matrices(local, order),
        world=world,
        world_decomposition=decompose_matrices(world, order) if world is not None else None,
        time=time_info(scene, time),
    )
