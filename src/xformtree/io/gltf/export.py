"""A glTF scene made writable by the YAML and USD writers: keyframe tracks and mesh files.

- Tracks: a node whose channels are all LINEAR gets a keyframe
  :class:`~xformtree.transform.keyframes.Track` (``frame.track``) at the union of its
  channels' key times, with all of T, R, S (the unanimated ones at their authored values).
  That is exact, not a resampling: between two union keys each LINEAR channel is still one
  lerp (or one slerp along the same arc), which is what YAML keyframes and USD time
  samples of translate/orient/scale do. STEP and CUBICSPLINE channels have no such form:
  converting them is refused unless one time is written.
- Meshes: each glTF mesh used by a frame is exported once to ``folder/<mesh label>.<fmt>``
  in node-local coordinates, and ``frame.mesh`` names that file.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import XformtreeError
from ...transform.keyframes import Track

__all__ = ["prepare_conversion", "track_of"]


def track_of(scene: Any, frame: int) -> Track | None:
    """The keyframe track of ``frame`` (None when it is not animated or not all LINEAR)."""
    anim = scene._dynamic_part
    node = int(scene.nodes[frame])
    if anim is None or node < 0 or node not in anim.channels_of:
        return None
    chans = [anim.sets.channels[c] for c in anim.channels_of[node]]
    if any(ch.interpolation != "LINEAR" for ch in chans):
        return None
    times = np.unique(np.concatenate([ch.times for ch in chans]))
    t0, q0, s0 = anim.base(node)
    k = len(times)
    t, q, s = np.tile(t0, (k, 1)), np.tile(q0, (k, 1)), np.tile(s0, (k, 1))
    for j, time in enumerate(times.tolist()):
        vals, _ = anim.node_values(node, time)
        if "translation" in vals:
            t[j] = vals["translation"]
        if "rotation" in vals:
            q[j] = vals["rotation"]
        if "scale" in vals:
            s[j] = vals["scale"]
    for j in range(1, k):  # neighbouring keys on one hemisphere: slerp takes the same arc
        if np.dot(q[j], q[j - 1]) < 0:
            q[j] = -q[j]
    return Track(times=times, translate=t, rotation=q, scale=s)


def prepare_conversion(
    scene: Any,
    folder: Path | None,
    time: float | None,
    fmt: str = "glb",
    time_codes_per_second: float = 1.0,
) -> list[str]:
    """Make ``scene`` (a GltfScene) writable by the YAML / USD writers: refuse what they
    cannot hold, scale key times from seconds to the target's time codes
    (``time_codes_per_second``: 1 for YAML, USD's default 24 for USD), export meshes to
    ``folder`` (None: keep none) as ``fmt`` files and point each frame's ``mesh`` at its
    file. Returns warnings."""
    warnings: list[str] = []
    if time_codes_per_second != 1.0:
        for f in scene.frames:
            if f.track is not None:
                f.track.times = np.asarray(f.track.times) * time_codes_per_second
    anim = scene._dynamic_part
    if anim is not None and time is not None:  # one time: every node's ops at that time
        for f in scene.frames:
            if f.track is not None or (f.node >= 0 and f.node in anim.channels_of):
                f.ops, f.track = f.ops_at(time), None
    if anim is not None and time is None:
        other = sorted(
            {f"{ch.where} ({ch.interpolation})" for ch in anim.sets.channels}
            - {f"{ch.where} (LINEAR)" for ch in anim.sets.channels}
        )
        if other:
            raise XformtreeError(
                f"{anim.title} has channels that are not LINEAR ({', '.join(other[:3])}"
                f"{' …' if len(other) > 3 else ''}): YAML keyframes and USD time samples "
                "interpolate linearly, so they cannot hold them; convert one time with "
                "--time T (or write glTF)",
                file=scene.source,
            )
        if anim.sets.time_range is not None:
            unit = (
                "seconds"
                if time_codes_per_second == 1.0
                else f"time codes at {time_codes_per_second:g} per second"
            )
            warnings.append(
                f"{anim.title}: key times written as {unit}; the authored pose of animated "
                "nodes is replaced by their first key (YAML and USD take the first key as "
                "the default)"
            )
    if folder is None:
        return warnings
    from ...mesh.formats import Asset, write_mesh_file

    files: dict[tuple[int, int | None], str] = {}
    for f in scene.frames:
        src = getattr(f, "mesh_source", None)
        if src is None:
            continue
        key = (src.index, None)
        if key not in files:
            meshes = src.load()
            if not meshes:
                warnings.append(f"{f.path}: {src.label} has no triangles (not exported)")
                files[key] = ""
                continue
            name = re.sub(r"[^A-Za-z0-9_.-]", "_", src.name or f"mesh_{src.index}")
            path = folder / f"{src.index}_{name}.{fmt}"
            folder.mkdir(parents=True, exist_ok=True)
            write_mesh_file(Asset(meshes), path)
            files[key] = str(path)
        if files[key]:
            f.mesh = files[key]
    return warnings
