"""Root mode for USD: the root layer edited, not the stage re-authored.

The output is the input's root layer (every prim spec, property, variant set, metadata,
sublayer offset and custom datum), plus, on each topmost Xformable prim under the root
prims (the root prim itself unless it is a Scope or another non-Xformable group), one op
``xformOp:transform:xformtree`` holding M, inserted first in ``xformOpOrder`` (after any
``!resetXformStack!``, which keeps its meaning). Points in world space become M·p.
Sublayers, references and payloads are not opened for writing; relative asset paths are
re-anchored so they resolve from the output's folder as they did from the input's.

``metrics`` (``{"upAxis": "Z", "metersPerUnit": 0.01}``) are set as the output's stage
metadata (what the transform leads to); with ``metrics_only`` they are set instead of
the op, for an edit that is nothing but an up-axis or unit change. ``flatten`` writes the
composed stage as one layer (then edited the same way). A ``.usdz`` is written as a new
package holding the edited layer.
USD's row-vector matrices are transposed in one place: :func:`gf_from_matrix` and
:func:`matrix_from_gf`. :func:`usd_edit` also runs bake mode (:mod:`.usd_bake`).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from ..io import atomic
from .losses import LossLog, raise_if_strict

__all__ = [
    "OP_NAME",
    "RESET",
    "edit_targets",
    "gf_from_matrix",
    "matrix_from_gf",
    "open_stage",
    "usd_edit",
]

Array = NDArray[np.float64]
OP_NAME = "xformOp:transform:xformtree"
RESET = "!resetXformStack!"
_DEFAULT_WRITE = atomic.WriteOptions()


def gf_from_matrix(m: Array) -> Any:
    """A Gf.Matrix4d (row vectors) from a 4x4 for column vectors."""
    from pxr import Gf

    return Gf.Matrix4d(*[float(v) for v in np.asarray(m, dtype=np.float64).T.reshape(16)])


def matrix_from_gf(g: Any) -> Array:
    """A 4x4 for column vectors from a Gf.Matrix4d (row vectors)."""
    return np.array(g, dtype=np.float64).T


def open_stage(src: Path) -> Any:
    """The stage at ``src`` (XformtreeError if USD cannot open it or a layer's time rate
    is <= 0)."""
    from pxr import Tf, Usd

    from ..io.usd.layers import stage_layers

    try:
        stage = Usd.Stage.Open(str(src))
    except Tf.ErrorException as e:
        raise XformtreeError(f"USD cannot open the stage: {e}", file=str(src)) from None
    if stage is None:
        raise XformtreeError("USD cannot open the stage", file=str(src))
    stage_layers(stage)  # refuses time rates <= 0 before any time query
    return stage


def edit_targets(stage: Any) -> list[Any]:
    """The topmost Xformable prims under the stage's root prims (classes and over-only
    prims skipped, non-Xformable groups such as Scope descended into)."""
    from pxr import UsdGeom

    out: list[Any] = []
    stack = list(reversed(stage.GetPseudoRoot().GetChildren()))
    while stack:
        prim = stack.pop()
        if prim.IsA(UsdGeom.Xformable):
            out.append(prim)
        else:
            stack.extend(reversed(prim.GetChildren()))
    return out


def _reanchor(layer: Any, src_dir: Path, dst_dir: Path, package: Path | None) -> int:
    """Rewrite relative asset paths of ``layer`` (authored relative to ``src_dir``) so
    they resolve from ``dst_dir``; inside a .usdz ``package`` they become
    package-relative paths. Returns how many changed."""
    from pxr import UsdUtils

    changed = 0
    src_dir, dst_dir = src_dir.resolve(), dst_dir.resolve()

    def fix(path: str) -> str:
        nonlocal changed
        if not path or "://" in path or path.startswith("`") or "[" in path:
            return path
        if os.path.isabs(path):
            if package is not None:
                return path
            new = os.path.relpath(path, dst_dir).replace(os.sep, "/")
            new = new if new.startswith("../") else "./" + new
        elif path.startswith(("./", "../")):
            if package is not None:
                new = f"{package}[{os.path.normpath(path)}]"
            elif src_dir == dst_dir:
                return path
            else:
                absolute = os.path.normpath(src_dir / path)
                new = os.path.relpath(absolute, dst_dir).replace(os.sep, "/")
                new = new if new.startswith("../") else "./" + new
        else:  # a search path ("model.usd"): resolved against the anchor first
            if src_dir == dst_dir and package is None:
                return path
            if package is not None:
                new = f"{package}[{path}]"
            else:
                absolute = src_dir / path
                if not absolute.exists():
                    return path
                new = os.path.relpath(absolute, dst_dir).replace(os.sep, "/")
                new = new if new.startswith("../") else "./" + new
        if new != path:
            changed += 1
        return new

    UsdUtils.ModifyAssetPaths(layer, fix)
    return changed


def _author_op(layer: Any, prim: Any, matrix: Array) -> None:
    """Author M as the outermost op of ``prim`` in ``layer`` (composing with an op of the
    same name from an earlier edit)."""
    from pxr import Sdf, UsdGeom, Vt

    spec = Sdf.CreatePrimInLayer(layer, prim.GetPath())
    xformable = UsdGeom.Xformable(prim)
    order = [str(t) for t in (xformable.GetXformOpOrderAttr().Get() or [])]
    total = matrix
    existing = prim.GetAttribute(OP_NAME)
    if OP_NAME in order and existing and existing.HasAuthoredValue():
        total = matrix @ matrix_from_gf(existing.Get())
    else:
        cut = max((i + 1 for i, t in enumerate(order) if t == RESET), default=0)
        order = order[:cut] + [OP_NAME] + order[cut:]
    attr = spec.attributes.get(OP_NAME) if spec.attributes else None
    if attr is None:
        attr = Sdf.AttributeSpec(spec, OP_NAME, Sdf.ValueTypeNames.Matrix4d)
    attr.default = gf_from_matrix(total)
    order_attr = spec.attributes.get("xformOpOrder") if spec.attributes else None
    if order_attr is None:
        order_attr = Sdf.AttributeSpec(
            spec, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, Sdf.VariabilityUniform
        )
    order_attr.default = Vt.TokenArray(order)


def _check_metrics(metrics: dict[str, Any]) -> None:
    unknown = set(metrics) - {"upAxis", "metersPerUnit"}
    if unknown:
        raise XformtreeError(f"unknown stage metrics {sorted(unknown)}: upAxis, metersPerUnit")
    if "upAxis" in metrics and str(metrics["upAxis"]).upper() not in ("Y", "Z"):
        raise XformtreeError(f"upAxis must be Y or Z, got {metrics['upAxis']!r}")
    if "metersPerUnit" in metrics:
        value = float(metrics["metersPerUnit"])
        if not (np.isfinite(value) and value > 0):
            raise XformtreeError(f"metersPerUnit must be positive, got {value!r}")


def _usda_source(src: Path) -> bool:
    with open(src, "rb") as fh:
        return not fh.read(8).startswith(b"PXR-USDC")


def usd_edit(
    src: Path,
    dst: Path,
    matrix: Array,
    log: LossLog,
    *,
    mode: str = "root",
    time: float | None = None,
    metrics: dict[str, Any] | None = None,
    metrics_only: bool = False,
    flatten: bool = False,
    strict: bool = False,
    write: bool = True,
    opts: atomic.WriteOptions = _DEFAULT_WRITE,
) -> list[Path]:
    """Edit ``src``'s root layer and write it to ``dst``: root mode (the module
    docstring) or bake mode (:mod:`xformtree.assets.usd_bake`, ``time`` in time codes).
    ``metrics`` are authored as the output's stage metadata; ``metrics_only`` (root mode)
    authors them instead of the matrix. With ``strict`` any loss is an XformtreeError and
    nothing is written. Mesh counts go to ``log.counts``."""
    from pxr import Sdf, Usd, UsdGeom, UsdUtils

    stage = open_stage(src)
    if mode == "bake":
        from .usd_bake import check_bakeable, usd_bake_edit

        check_bakeable(stage, time, str(src))
        if metrics_only:
            log.note("stage metrics alone are a root-mode edit: the transform is baked")
            metrics_only = False
    elif time is not None:
        log.note("time ignored in root mode: time samples are kept")
    targets = edit_targets(stage) if mode == "root" else []
    log.counts = _mesh_counts(stage)
    if not any(p.IsA(UsdGeom.Gprim) for p in stage.Traverse()):
        log.note("the stage has no geometry (no Gprim)")
    if metrics:
        _check_metrics(metrics)
        log.note(
            "stage metadata set ("
            + ", ".join(f"{k}={v}" for k, v in metrics.items())
            + ("" if metrics_only else ") with the transform")
            + "); referenced layers keep their own (USD does not convert them)"
        )
    if metrics_only and metrics:
        pass
    elif mode == "bake":
        pass
    elif not targets:
        log.note("no Xformable prim under the root prims: nothing to transform")
    elif np.array_equal(matrix, np.eye(4)):
        log.note("the transform is the identity: the layer is unchanged")
    else:
        log.note(f"{OP_NAME} authored on {len(targets)} prim(s)")
    if flatten:
        log.note("composed stage written as one flattened layer")
    if not write:
        if mode == "bake":  # the edit goes to the session layer, which is never saved
            stage.SetEditTarget(stage.GetSessionLayer())
            usd_bake_edit(stage, matrix, time, log)
        raise_if_strict(log.losses, strict, str(src))
        return [dst]

    package = src.resolve() if src.suffix.lower() == ".usdz" else None
    content = stage.Flatten() if flatten else stage.GetRootLayer()

    def build(path: Path) -> None:
        args = {}
        if path.suffix.lower() == ".usd":
            args["format"] = "usda" if (flatten or _usda_source(src)) else "usdc"
        layer = Sdf.Layer.CreateNew(str(path), args)
        if layer is None:
            raise XformtreeError("USD cannot create the output layer", file=str(dst))
        layer.TransferContent(content)
        if not flatten:
            _reanchor(layer, src.parent, dst.parent, package)
        else:
            _reanchor(layer, src.parent, dst.parent, None)
        if mode == "bake":
            if not layer.Save():
                raise XformtreeError("USD cannot save the output layer", file=str(dst))
            baked = Usd.Stage.Open(layer)
            usd_bake_edit(baked, matrix, time, log)
            log.counts = _mesh_counts(baked)  # primitive shapes are meshes now
        elif not (metrics_only and metrics) and not np.array_equal(matrix, np.eye(4)):
            for prim in targets:
                _author_op(layer, prim, matrix)
        for key, value in (metrics or {}).items():
            value = str(value).upper() if key == "upAxis" else float(value)
            layer.pseudoRoot.SetInfo(key, value)
        if not layer.Save():
            raise XformtreeError("USD cannot save the output layer", file=str(dst))

    with atomic.atomic_path(dst, opts) as tmp:
        if package is None:
            build(tmp)
        else:
            work = Path(tempfile.mkdtemp(prefix=".xft-usdz-", dir=dst.parent))
            try:
                inner = work / (dst.stem + ".usdc")
                build(inner)
                if not UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(inner)), str(tmp)):
                    raise XformtreeError("USD cannot write the .usdz package", file=str(dst))
            finally:
                shutil.rmtree(work, ignore_errors=True)
        raise_if_strict(log.losses, strict, str(src))
    if opts.deferred is None:
        cached = Sdf.Layer.Find(str(dst))
        if cached is not None:  # a layer this process read before: show the new file
            cached.Reload(True)
    return [dst]


def _mesh_counts(stage: Any) -> dict[str, int]:
    """Vertices, faces and meshes of the stage's Mesh prims (instance proxies included)."""
    from pxr import Usd, UsdGeom

    counts = {"vertices": 0, "faces": 0, "meshes": 0}
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        if prim.IsA(UsdGeom.Mesh):
            mesh = UsdGeom.Mesh(prim)
            counts["meshes"] += 1
            counts["vertices"] += len(mesh.GetPointsAttr().Get() or [])
            counts["faces"] += len(mesh.GetFaceVertexCountsAttr().Get() or [])
    return counts
