"""glTF animations sampled at a time in seconds, vectorized over channels and keys.

One :class:`Channel` per ``animations[a].channels[c]`` that targets a node's
``translation``, ``rotation`` or ``scale`` (morph ``weights`` are not transforms). Sampling
follows the glTF 2.0 spec (Appendix C), with the time clamped to each channel's keys:

- LINEAR: lerp ``v_k + u·(v_k+1 − v_k)``, ``u = (t − t_k) / (t_k+1 − t_k)``; rotations by
  slerp along the shorter arc (the second key negated when the dot product is < 0).
- STEP: the value of key k for t_k <= t < t_k+1 (the last key's value from t_last on).
- CUBICSPLINE: each key holds (in-tangent a, value v, out-tangent b); with
  ``td = t_k+1 − t_k`` and ``s = u``:
  ``p = (2s³−3s²+1)·v_k + (s³−2s²+s)·td·b_k + (−2s³+3s²)·v_k+1 + (s³−s²)·td·a_k+1``;
  rotations are normalized afterwards.

Quaternions are x y z w inside this module, as glTF stores them; :meth:`AnimationSet.sample`
returns them as w x y z, the library's order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...scene.model import Finding
from .document import GltfDocument

__all__ = ["PATHS", "AnimationSet", "Channel", "read_channels"]

Array = NDArray[np.float64]

#: animated node property -> number of components
PATHS = {"translation": 3, "rotation": 4, "scale": 3}
INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")


@dataclass(frozen=True)
class Channel:
    """One sampled node property. ``times`` (K,) strictly increasing seconds; ``values``
    (K, d), or (K, 3, d) for CUBICSPLINE (in-tangent, value, out-tangent); ``where`` is
    the channel's JSON path (``animations[0].channels[2]``)."""

    node: int
    path: str
    interpolation: str
    times: Array
    values: Array
    where: str


class _Group:
    """Channels of one interpolation and width, padded to the longest key list."""

    def __init__(self, channels: list[Channel], interpolation: str, width: int) -> None:
        c = len(channels)
        self.kmax = kmax = max(len(ch.times) for ch in channels)
        self.counts = np.array([len(ch.times) for ch in channels], dtype=np.int64)
        self.times = np.full((c, kmax), np.inf)
        cubic = interpolation == "CUBICSPLINE"
        self.values = np.zeros((c, kmax, 3, width) if cubic else (c, kmax, width))
        for i, ch in enumerate(channels):
            self.times[i, : len(ch.times)] = ch.times
            self.values[i, : len(ch.times)] = ch.values
        self.first = self.times[:, 0]
        self.last = self.times[np.arange(c), self.counts - 1]
        self.interpolation = interpolation
        self.rotation = width == 4

    def sample(self, t: float) -> Array:
        c = len(self.counts)
        rows = np.arange(c)
        tc = np.clip(t, self.first, self.last)
        k = (self.times <= tc[:, None]).sum(axis=1) - 1
        k = np.clip(k, 0, np.maximum(self.counts - 2, 0))
        k1 = np.minimum(k + 1, self.counts - 1)
        t0, t1 = self.times[rows, k], self.times[rows, k1]
        span = t1 - t0
        u = np.where(span > 0, (tc - t0) / np.where(span > 0, span, 1.0), 0.0)
        if self.interpolation == "STEP":
            v0, v1 = self.values[rows, k], self.values[rows, k1]
            return np.where((u >= 1.0)[:, None], v1, v0)
        if self.interpolation == "CUBICSPLINE":
            v0, b0 = self.values[rows, k, 1], self.values[rows, k, 2]
            v1, a1 = self.values[rows, k1, 1], self.values[rows, k1, 0]
            s = u[:, None]
            s2, s3 = s * s, s * s * s
            td = span[:, None]
            out = (
                (2 * s3 - 3 * s2 + 1) * v0
                + (s3 - 2 * s2 + s) * td * b0
                + (-2 * s3 + 3 * s2) * v1
                + (s3 - s2) * td * a1
            )
            if self.rotation:
                out = out / np.linalg.norm(out, axis=1, keepdims=True)
            return out
        v0, v1 = self.values[rows, k], self.values[rows, k1]
        if not self.rotation:
            return v0 + u[:, None] * (v1 - v0)
        return _slerp(v0, v1, u)


def _slerp(q0: Array, q1: Array, u: Array) -> Array:
    """Row-wise slerp of unit quaternions along the shorter arc, normalized."""
    q0 = q0 / np.linalg.norm(q0, axis=1, keepdims=True)
    q1 = q1 / np.linalg.norm(q1, axis=1, keepdims=True)
    dot = np.einsum("ij,ij->i", q0, q1)
    q1 = np.where((dot < 0)[:, None], -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    close = sin < 1e-9
    safe = np.where(close, 1.0, sin)
    w0 = np.where(close, 1.0 - u, np.sin((1.0 - u) * theta) / safe)
    w1 = np.where(close, u, np.sin(u * theta) / safe)
    out = w0[:, None] * q0 + w1[:, None] * q1
    return out / np.linalg.norm(out, axis=1, keepdims=True)


class AnimationSet:
    """The channels of one animation, sampled together (one pass per interpolation and
    width). ``time_range`` is (first, last) key time over all channels."""

    def __init__(self, channels: list[Channel]) -> None:
        self.channels = channels
        self._groups: list[tuple[list[int], _Group]] = []
        keys: dict[tuple[str, int], list[int]] = {}
        for i, ch in enumerate(channels):
            keys.setdefault((ch.interpolation, PATHS[ch.path]), []).append(i)
        for (interp, width), idx in keys.items():
            self._groups.append((idx, _Group([channels[i] for i in idx], interp, width)))
        times = [ch.times for ch in channels if len(ch.times)]
        self.time_range = (
            (float(min(t[0] for t in times)), float(max(t[-1] for t in times))) if times else None
        )

    def sample(self, t: float) -> list[Array]:
        """Each channel's value at ``t`` (seconds), in channel order: (3,) for translation
        and scale, (4,) w x y z for rotation."""
        out: list[Array] = [np.empty(0)] * len(self.channels)
        for idx, group in self._groups:
            vals = group.sample(float(t))
            if group.rotation:
                vals = vals[:, [3, 0, 1, 2]]
            for j, i in enumerate(idx):
                out[i] = vals[j]
        return out


def read_channels(
    doc: GltfDocument, a: int, frame_of_node: dict[int, int], n_nodes: int
) -> tuple[list[Channel], list[Finding]]:
    """The node channels of animation ``a`` whose node is in ``frame_of_node`` (a frame of
    the chosen scene), and findings (a channel whose target node does not exist…)."""
    anim = doc.item("animations", a, "animation")
    here = f"animations[{a}]"
    samplers = anim.get("samplers", [])
    chans = anim.get("channels", [])
    if not isinstance(samplers, list) or not isinstance(chans, list):
        raise doc.error(here, "expected `samplers` and `channels` arrays")
    findings: list[Finding] = []
    out: list[Channel] = []
    cache: dict[int, tuple[str, Array, Array]] = {}
    inputs: dict[Any, Array] = {}  # key times by accessor (samplers often share them)
    for c, ch in enumerate(chans):
        where = f"{here}.channels[{c}]"
        if not isinstance(ch, dict) or not isinstance(ch.get("target"), dict):
            raise doc.error(where, "expected an object with a `target`")
        target = ch["target"]
        path = target.get("path")
        if path == "weights":
            continue
        if not isinstance(path, str) or path not in PATHS:
            if path == "pointer" or isinstance(path, str):
                findings.append(
                    Finding(
                        "unsupported-channel",
                        f"{where}: target path {path!r} is not read",
                        file=doc.file,
                    )
                )
                continue
            raise doc.error(
                f"{where}.target.path", f"expected translation, rotation or scale, got {path!r}"
            )
        node = target.get("node")
        if node is None:
            findings.append(
                Finding("missing-target", f"{where}: no target node (ignored)", file=doc.file)
            )
            continue
        if isinstance(node, bool) or not isinstance(node, int) or not 0 <= node < n_nodes:
            findings.append(
                Finding(
                    "missing-reference",
                    f"{where}.target.node: no node {node!r} (the file has {n_nodes}); "
                    "the channel is ignored",
                    file=doc.file,
                )
            )
            continue
        s = ch.get("sampler")
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < len(samplers):
            raise doc.error(f"{where}.sampler", f"expected a sampler index below {len(samplers)}")
        if node not in frame_of_node:
            continue  # a node of another scene
        if s not in cache:
            cache[s] = _sampler(doc, f"{here}.samplers[{s}]", samplers[s], inputs)
        interp, times, values = cache[s]
        width = PATHS[path]
        n_keys = len(times)
        per_key = 3 if interp == "CUBICSPLINE" else 1
        if values.shape != (n_keys * per_key, width):
            raise doc.error(
                f"{here}.samplers[{s}].output",
                f"expected {n_keys * per_key} values of {width} components for {path} "
                f"({n_keys} keys, {interp}), got {values.shape[0]} of {values.shape[1]}",
            )
        vals = values.reshape(n_keys, 3, width) if per_key == 3 else values
        if path == "rotation":
            norms = np.linalg.norm(vals if per_key == 1 else vals[:, 1], axis=-1)
            if (norms == 0).any():
                raise doc.error(f"{here}.samplers[{s}].output", "a zero rotation quaternion")
        out.append(Channel(node, path, interp, times, vals, where))
    return out, findings


def _sampler(
    doc: GltfDocument, where: str, sampler: Any, inputs: dict[Any, Array]
) -> tuple[str, Array, Array]:
    if not isinstance(sampler, dict):
        raise doc.error(where, "expected an object")
    interp = sampler.get("interpolation", "LINEAR")
    if not isinstance(interp, str) or interp not in INTERPOLATIONS:
        raise doc.error(
            f"{where}.interpolation", f"expected LINEAR, STEP or CUBICSPLINE, got {interp!r}"
        )
    index = sampler.get("input")
    times = inputs.get(index) if type(index) is int else None
    if times is None:
        times = doc.accessor(index, f"{where}.input")
        if times.shape[1] != 1 or len(times) == 0:
            raise doc.error(f"{where}.input", "expected a non-empty SCALAR accessor of times")
        times = times[:, 0]
        if not np.isfinite(times).all() or (np.diff(times) <= 0).any():
            raise doc.error(f"{where}.input", "key times must be finite and strictly increasing")
        times.flags.writeable = False
        if type(index) is int:
            inputs[index] = times
    values = doc.accessor(sampler.get("output"), f"{where}.output")
    if not np.isfinite(values).all():
        raise doc.error(f"{where}.output", "values must be finite")
    return interp, times, values
