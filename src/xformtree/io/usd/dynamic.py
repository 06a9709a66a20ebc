"""The time-varying locals of a USD scene: prims whose ops have time samples and the
instances of time-varying PointInstancers, re-evaluated with one XformCache per time.

Conventions: column vectors, (4, 4) matrices with the translation in ``M[:3, 3]``.
A projective local (last row not 0 0 0 1) is XformCache's result and kept, with a warning
once per prim; a singular ``!invert!`` gives a NaN local (an error for that prim only).
"""

from __future__ import annotations

import mmap
import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError, XformtreeWarning
from ...transform.ops import _num
from .diagnostics import diagnostics, tf_error
from .instancers import Instances, instance_locals
from .layout import from_gf

__all__ = ["UsdDynamic", "projective_mask", "projective_text"]

Array = NDArray[np.float64]


def projective_mask(local: Array) -> NDArray[np.bool_]:
    """Frames whose (finite) local has a projective part: last row not 0 0 0 1."""
    if len(local) == 0:
        return np.zeros(0, dtype=bool)
    with np.errstate(invalid="ignore"):
        return (local[:, 3, :] != (0.0, 0.0, 0.0, 1.0)).any(axis=1) & np.isfinite(local).all(
            axis=(1, 2)
        )


def projective_text(local: Array) -> str:
    row = " ".join(_num(x) for x in local[3])
    return (
        f"local matrix is projective (last row {row}, not 0 0 0 1): printed as USD computes "
        "it; meshes and points cannot be transformed by it"
    )


def _may_author_clips(layer: Any) -> bool:
    """Whether ``layer`` may author value clips (``clips``, or the older ``clipAssetPaths``
    and ``clipTemplateAssetPath``), whose layers are not among the stage's used layers
    until a value is read. A text layer is searched for the word "clip"; a binary (crate)
    layer stores its tokens compressed, so it may."""
    if layer.anonymous:
        return b"clip" in layer.ExportToString().encode()
    try:
        with open(layer.realPath, "rb") as f:
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
                return m[:8] == b"PXR-USDC" or m.find(b"clip") >= 0
    except (OSError, ValueError):  # inside a package (.usdz), empty, or not a plain file
        return True


class UsdDynamic:
    """The dynamic-local provider of a USD scene: the frames whose ops have time samples
    (found on the first numeric time; none when no layer of the stage has a time sample),
    re-evaluated with one XformCache per time."""

    def __init__(
        self,
        scene_file: str,
        stage: Any,
        paths: list[str],
        prims: list[Any],
        xformable: NDArray[np.bool_],
        instances: Instances,
    ) -> None:
        self.instances = instances
        self.file = scene_file
        self.stage = stage
        self.paths = paths
        self.xformable = xformable
        self.prims = prims
        self.index: NDArray[np.int64] | None = None
        self.warned: set[Any] = set()
        #: instancer frame -> why its instances have no matrices at the last time asked
        self.instance_errors: dict[int, str] = {}

    def varying(self) -> NDArray[np.int64]:
        """The frames whose xformOps have time samples (in a layer or through value
        clips), found once."""
        if self.index is None:
            self.index = self._find()
        return self.index

    def _find(self) -> NDArray[np.int64]:
        from pxr import UsdGeom

        layers = self.stage.GetUsedLayers()
        if not any(layer.ListAllTimeSamples() for layer in layers) and not any(
            map(_may_author_clips, layers)
        ):
            return np.zeros(0, dtype=np.int64)
        samples = UsdGeom.Xformable.GetTimeSamples
        xf = UsdGeom.Xformable
        varying = [i for i in np.flatnonzero(self.xformable).tolist() if samples(xf(self.prims[i]))]
        return np.asarray(varying, dtype=np.int64)

    def _instances(
        self, time: float, idx: NDArray[np.int64], local: Array
    ) -> tuple[NDArray[np.int64], Array]:
        """``idx``/``local`` with the instances of time-varying PointInstancers added."""
        if not self.instances.varying:
            return idx, local
        idxs, mats = [idx], [local]
        for g in self.instances.varying:
            frame, rows = self.instances.groups[g]
            try:
                m, _ = instance_locals(self.prims[frame], time, self.file)
            except XformtreeError as e:
                m, why = np.zeros((0, 4, 4)), f"{e.message} at time {_num(time)}"
            else:
                why = (
                    f"PointInstancer has {len(m)} instances at time {_num(time)}, "
                    f"{len(rows)} at the default time (instance frames are fixed when the "
                    "stage is read)"
                )
            if len(m) != len(rows):
                # an error for these instances only (Scene.frame_errors)
                m = np.full((len(rows), 4, 4), np.nan)
                self.instance_errors[frame] = why
                if not len(rows) and (frame, time) not in self.warned:
                    self.warned.add((frame, time))
                    warnings.warn(
                        XformtreeWarning(f"{self.file}: {self.paths[frame]}: {why}"), stacklevel=3
                    )
            else:
                self.instance_errors.pop(frame, None)
            idxs.append(rows)
            mats.append(m)
        return np.concatenate(idxs), np.concatenate(mats)

    def __call__(self, time: float) -> tuple[NDArray[np.int64], Array]:
        from pxr import Usd, UsdGeom

        with diagnostics(self.file):
            idx = self.varying()
            if len(idx) == 0:
                return self._instances(time, idx, np.empty((0, 4, 4)))
            cache = UsdGeom.XformCache(Usd.TimeCode(time))
            local_of = cache.GetLocalTransformation
            prims = [self.prims[i] for i in idx.tolist()]
            mats = []
            for i, prim in zip(idx.tolist(), prims, strict=True):
                try:
                    mats.append(local_of(prim)[0])
                except Exception as e:
                    from pxr import Gf, Tf

                    if isinstance(e, Tf.ErrorException) and "singular" in str(e):
                        mats.append(Gf.Matrix4d(float("nan")))  # an error for this prim only
                        continue
                    if isinstance(e, Tf.ErrorException):
                        err = tf_error(e, self.file, self.paths[i])
                        raise XformtreeError(
                            f"{err.message} (at time {_num(time)})", file=self.file, prim=err.prim
                        ) from None
                    raise
        local = from_gf(mats)
        idx, local = self._instances(time, idx, local)
        for k in np.flatnonzero(projective_mask(local)).tolist():
            if k not in self.warned:
                self.warned.add(k)
                warnings.warn(
                    XformtreeWarning(
                        f"{self.file}: {self.paths[int(idx[k])]}: {projective_text(local[k])} "
                        f"(at time {_num(time)})"
                    ),
                    stacklevel=2,
                )
        return idx, local
