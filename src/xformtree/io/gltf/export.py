"""A glTF node's animation as keyframes, for the YAML and USD writers (``Frame.keyframes``).

- Tracks: a node whose channels are all LINEAR gets a keyframe
  :class:`~xformtree.transform.keyframes.Track` (``frame.keyframes()``) at the union of its
  channels' key times, with all of T, R, S (the unanimated ones at their authored values).
  That is exact, not a resampling: between two union keys each LINEAR channel is still one
  lerp (or one slerp along the same arc), which is what YAML keyframes and USD time
  samples of translate/orient/scale do. STEP and CUBICSPLINE channels have no such form:
  converting them is refused unless one time is written.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...transform.keyframes import Track

__all__ = ["track_of"]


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
