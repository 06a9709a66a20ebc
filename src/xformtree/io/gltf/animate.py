"""The animation a glTF writer emits for a scene: keyframes, a glTF scene's own channels,
or a USD stage's time samples (see :mod:`.write`). Accessors are float32, as glTF
requires for animation data: keyed values survive to ~1e-7 relative."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from ...scene.model import Scene

__all__ = ["AnimationOut", "animation_of"]

Array = NDArray[np.float64]


@dataclass
class _Chan:
    frame: int
    path: str  # translation, rotation (x y z w), scale
    interpolation: str
    times: Array  # seconds
    values: Array  # (K, d) or (3K, d) for CUBICSPLINE
    node: int | None = None  # set for split pivot frames (an inner node)


class AnimationOut:
    """Channels per frame, ready to be written; ``pivot_frames`` maps a keyed frame with a
    constant non-zero pivot to that pivot (it is written as three nodes)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.channels: list[_Chan] = []
        self.pivot_frames: dict[int, Array] = {}
        self._rs: dict[int, Array] = {}
        self._t0: dict[int, Array] = {}

    @property
    def animated_frames(self) -> int:
        return len({c.frame for c in self.channels})

    def base_local(self, i: int, local: Array) -> Array:
        return local

    def base_translation(self, i: int) -> Array:
        return self._t0[i]

    def base_rs(self, i: int) -> Array:
        return self._rs[i]

    def retarget(self, frame: int, node: int) -> None:
        """Rotation and scale channels of a split frame drive its ``_pivot`` node."""
        for c in self.channels:
            if c.frame == frame and c.path in ("rotation", "scale"):
                c.node = node

    def build(self, buf: Any, node_of: list[int]) -> Any:
        import pygltflib as g

        samplers: list[Any] = []
        channels: list[Any] = []
        inputs: dict[bytes, int] = {}
        for c in self.channels:
            key = np.asarray(c.times, dtype="<f4").tobytes()
            if key not in inputs:
                inputs[key] = buf.add(np.asarray(c.times)[:, None], "SCALAR", 5126)
            out = buf.add(c.values, "VEC4" if c.path == "rotation" else "VEC3", 5126)
            samplers.append(
                g.AnimationSampler(input=inputs[key], output=out, interpolation=c.interpolation)
            )
            node = c.node if c.node is not None else node_of[c.frame]
            channels.append(
                g.AnimationChannel(
                    sampler=len(samplers) - 1,
                    target=g.AnimationChannelTarget(node=node, path=c.path),
                )
            )
        return g.Animation(name=self.name, samplers=samplers, channels=channels)


def _from_tracks(scene: Scene) -> AnimationOut | None:
    from ...rotation.matrix import matrix_from_quat

    out = AnimationOut("keyframes")
    for i, f in enumerate(scene.frames):
        tr = f.track
        if tr is None:
            continue
        times = np.asarray(tr.times, dtype=np.float64)
        k = len(times)
        t = None if tr.translate is None else np.asarray(tr.translate, dtype=np.float64)
        r = None if tr.rotation is None else np.asarray(tr.rotation, dtype=np.float64)
        s = None if tr.scale is None else np.asarray(tr.scale, dtype=np.float64)
        p = None if tr.pivot is None else np.asarray(tr.pivot, dtype=np.float64)
        if p is not None and np.abs(p).max() > 0:
            if np.abs(p - p[0]).max() > 0:
                raise XformtreeError(
                    f"frame {f.path}: its pivot is keyed to more than one value, which glTF "
                    "cannot hold (glTF animates translation, rotation and scale only); "
                    "write the scene at one time (--time T) instead"
                )
            out.pivot_frames[i] = p[0]
            out._t0[i] = np.zeros(3) if t is None else t[0]
            rs = np.eye(4)
            rot = np.eye(3) if r is None else matrix_from_quat(r[0] / np.linalg.norm(r[0]))
            rs[:3, :3] = rot * (np.ones(3) if s is None else s[0])[None, :]
            out._rs[i] = rs
            tt = (np.zeros((k, 3)) if t is None else t) + p[0]
            out.channels.append(_Chan(i, "translation", "LINEAR", times, tt))
        elif t is not None:
            out.channels.append(_Chan(i, "translation", "LINEAR", times, t))
        if r is not None:
            q = r / np.linalg.norm(r, axis=1, keepdims=True)
            out.channels.append(_Chan(i, "rotation", "LINEAR", times, q[:, [1, 2, 3, 0]]))
        if s is not None:
            out.channels.append(_Chan(i, "scale", "LINEAR", times, s))
    return out if out.channels else None


def _from_gltf(scene: Any) -> AnimationOut | None:
    part = getattr(scene, "_dynamic_part", None)
    if part is None:
        return None
    frame_of_node = {int(n): f for f, n in enumerate(scene.nodes.tolist()) if n >= 0}
    out = AnimationOut(scene.animation_name or "animation")
    for ch in part.sets.channels:
        vals = ch.values.reshape(-1, ch.values.shape[-1])
        out.channels.append(
            _Chan(frame_of_node[ch.node], ch.path, ch.interpolation, ch.times, vals)
        )
    return out


def _from_usd(scene: Any, summary: Any) -> AnimationOut | None:
    """A USD stage's transform time samples as LINEAR channels, at every time code."""
    from ...rotation.matrix import quat_from_matrix
    from ...transform.affine import decompose

    stage = scene.stage
    codes = sorted({t for layer in stage.GetUsedLayers() for t in layer.ListAllTimeSamples()})
    if not codes:
        return None
    tcps = float(stage.GetTimeCodesPerSecond())
    mats = np.stack([np.asarray(scene.local(t)) for t in codes])  # (T, N, 4, 4)
    varying = np.flatnonzero(np.abs(mats - mats[:1]).max(axis=(0, 2, 3)) > 0)
    if not len(varying):
        return None
    out = AnimationOut("usd time samples")
    times = np.asarray(codes, dtype=np.float64) / tcps
    for i in varying.tolist():
        m = mats[:, i]
        try:
            d = decompose(m)
        except XformtreeError:
            raise XformtreeError(
                f"frame {scene.path(i)}: a time sample has a singular matrix, which glTF "
                "TRS animation cannot hold; write one time with --time T"
            ) from None
        if np.abs(d.shear).max() > 1e-9:
            raise XformtreeError(
                f"frame {scene.path(i)}: its time samples shear, which glTF TRS animation "
                "cannot hold; write one time with --time T"
            )
        q = quat_from_matrix(d.rotation)[:, [1, 2, 3, 0]]
        for k in range(1, len(q)):  # keep neighbouring keys on one hemisphere
            if np.dot(q[k], q[k - 1]) < 0:
                q[k] = -q[k]
        out.channels += [
            _Chan(i, "translation", "LINEAR", times, d.translate),
            _Chan(i, "rotation", "LINEAR", times, q),
            _Chan(i, "scale", "LINEAR", times, d.scale),
        ]
    summary.warnings.append(
        f"USD time samples written as glTF LINEAR keys at each of the {len(codes)} time "
        f"codes (seconds = time code / {tcps:g}): exact at the samples; between them glTF "
        "interpolates T, R (slerp) and S, USD each op's values"
    )
    return out


def animation_of(scene: Scene, summary: Any) -> AnimationOut | None:
    """The animation to write for ``scene`` (None when it has none)."""
    if getattr(scene, "_dynamic_part", None) is not None:
        return _from_gltf(scene)  # exactly as read, STEP and CUBICSPLINE included
    if any(f.track is not None for f in scene.frames):
        return _from_tracks(scene)
    if getattr(scene, "stage", None) is not None:
        return _from_usd(scene, summary)
    return None
