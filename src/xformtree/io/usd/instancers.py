"""UsdGeom.PointInstancer instances as frames ``<instancer path>/instance_<i>``.

Conventions: column vectors, (4, 4) matrices with the translation in ``M[:3, 3]``.
Instance i's local matrix (relative to the instancer) is, as USD's
``UsdGeom.PointInstancer.ComputeInstanceTransformsAtTime`` computes it (its default
``IncludeProtoXform``)::

    T(positions[i]) · R(orientations[i]) · S(scales[i]) · P(protoIndices[i])

with P the local matrix of the prototype's root prim; orientations (quath / quatf, w x y
z as USD stores them) are used as USD uses them, not normalized (the unit-quaternion
formula applied to the stored values); missing orientations or scales are the identity.
All instances are computed at once (numpy); velocities are not extrapolated.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError
from .layout import from_gf

__all__ = ["Instances", "add_instances", "instance_locals", "is_time_varying"]

Array = NDArray[np.float64]

_ATTRS = ("positions", "orientations", "scales", "protoIndices")


def _values(attr: Any, time: Any) -> Any:
    value = attr.Get(time)
    return [] if value is None else value


def is_time_varying(prim: Any) -> bool:
    """Whether an attribute the instance matrices depend on has time samples."""
    from pxr import UsdGeom

    inst = UsdGeom.PointInstancer(prim)
    attrs = [inst.GetPositionsAttr(), inst.GetOrientationsAttr(), inst.GetScalesAttr()]
    attrs.append(inst.GetProtoIndicesAttr())
    return any(a.GetNumTimeSamples() > 0 for a in attrs)


def instance_locals(prim: Any, time: float | None, file: str) -> tuple[Array, list[str]]:
    """(k, 4, 4) instance matrices relative to the instancer ``prim`` at ``time`` (None:
    USD's default time code) and each instance's prototype path. XformtreeError naming
    the prim when the arrays do not match (USD refuses them too)."""
    from pxr import Usd, UsdGeom

    tc = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    inst = UsdGeom.PointInstancer(prim)
    path = str(prim.GetPath())
    pos = np.asarray(_values(inst.GetPositionsAttr(), tc), dtype=np.float64).reshape(-1, 3)
    idx = np.asarray(_values(inst.GetProtoIndicesAttr(), tc), dtype=np.int64).reshape(-1)
    k = len(idx)
    orient = _values(inst.GetOrientationsAttr(), tc)
    scales = np.asarray(_values(inst.GetScalesAttr(), tc), dtype=np.float64).reshape(-1, 3)
    protos = [str(t) for t in inst.GetPrototypesRel().GetTargets()]
    for name, n in (
        ("positions", len(pos)),
        ("orientations", len(orient)),
        ("scales", len(scales)),
    ):
        if n not in (k, 0) or (name == "positions" and n != k):
            raise XformtreeError(
                f"PointInstancer {name} has {n} values for {k} protoIndices", file=file, prim=path
            )
    if k and (idx.min() < 0 or idx.max() >= len(protos)):
        raise XformtreeError(
            f"PointInstancer protoIndices reach {int(idx.max())}, it has {len(protos)} prototypes",
            file=file,
            prim=path,
        )
    m = np.zeros((k, 4, 4))
    m[:, 3, 3] = 1.0
    if len(orient):
        q = np.array([[o.GetReal(), *o.GetImaginary()] for o in orient], dtype=np.float64)
        w, x, y, z = q.T
        m[:, 0, 0] = 1 - 2 * (y * y + z * z)
        m[:, 0, 1] = 2 * (x * y - w * z)
        m[:, 0, 2] = 2 * (x * z + w * y)
        m[:, 1, 0] = 2 * (x * y + w * z)
        m[:, 1, 1] = 1 - 2 * (x * x + z * z)
        m[:, 1, 2] = 2 * (y * z - w * x)
        m[:, 2, 0] = 2 * (x * z - w * y)
        m[:, 2, 1] = 2 * (y * z + w * x)
        m[:, 2, 2] = 1 - 2 * (x * x + y * y)
    else:
        m[:, :3, :3] = np.eye(3)
    if len(scales):
        m[:, :3, :3] *= scales[:, None, :]  # R · S: column j scaled by s_j
    m[:, :3, 3] = pos
    if protos:
        stage = prim.GetStage()
        cache = UsdGeom.XformCache(tc)
        proto_local = from_gf(
            [cache.GetLocalTransformation(stage.GetPrimAtPath(p))[0] for p in protos]
        )
        m = m @ proto_local[idx]
    return m, [protos[i] for i in idx.tolist()]


class Instances:
    """Where the instance frames are: per instancer, its frame index and its instances'
    frame indices (consecutive); per instance frame, its prototype path; the instancers
    whose arrays USD cannot use at the default time (path, reason): they have no instance
    frames, as USD computes no instances for them."""

    def __init__(self) -> None:
        self.groups: list[tuple[int, NDArray[np.int64]]] = []
        self.prototype: dict[int, str] = {}
        self.varying: list[int] = []  # positions in ``groups`` whose arrays have samples
        self.failed: list[tuple[str, str]] = []


def add_instances(
    file: str,
    paths: list[str],
    parents: list[int],
    prims: list[Any],
    types: list[str],
    local: Array,
    resets: list[bool],
) -> tuple[list[str], list[int], list[Any], list[str], Array, list[bool], Instances]:
    """The frames with each PointInstancer's instances inserted after its subtree
    (depth-first order kept): prim None, type "PointInstancer instance", their locals
    from :func:`instance_locals` at USD's default time."""
    found = Instances()
    where = [i for i, t in enumerate(types) if t == "PointInstancer"]
    if not where:
        return paths, parents, prims, types, local, resets, found
    extra: dict[int, tuple[Array, list[str]]] = {}
    for i in where:
        try:
            extra[i] = instance_locals(prims[i], None, file)
        except XformtreeError as e:
            found.failed.append((paths[i], e.message))
    if not extra:
        return paths, parents, prims, types, local, resets, found
    depth = [0] * len(paths)
    for i, p in enumerate(parents):
        depth[i] = depth[p] + 1 if p >= 0 else 0
    new_of = [0] * len(paths)
    out_paths: list[str] = []
    out_parents: list[int] = []
    out_prims: list[Any] = []
    out_types: list[str] = []
    out_resets: list[bool] = []
    mats: list[Array] = []
    open_: list[int] = []

    def close(i: int) -> None:
        m, protos = extra[i]
        start = len(out_paths)
        for k in range(len(m)):
            out_paths.append(f"{paths[i]}/instance_{k}")
            out_parents.append(new_of[i])
            out_prims.append(None)
            out_types.append("PointInstancer instance")
            out_resets.append(False)
            found.prototype[start + k] = protos[k]
        mats.append(m)
        if is_time_varying(prims[i]):
            found.varying.append(len(found.groups))
        found.groups.append((new_of[i], np.arange(start, start + len(m), dtype=np.int64)))

    for i in range(len(paths)):
        while open_ and depth[i] <= depth[open_[-1]]:
            close(open_.pop())
        new_of[i] = len(out_paths)
        out_paths.append(paths[i])
        out_parents.append(new_of[parents[i]] if parents[i] >= 0 else -1)
        out_prims.append(prims[i])
        out_types.append(types[i])
        out_resets.append(resets[i])
        mats.append(local[i : i + 1])
        if i in extra:
            open_.append(i)
    while open_:
        close(open_.pop())
    return out_paths, out_parents, out_prims, out_types, np.concatenate(mats), out_resets, found
