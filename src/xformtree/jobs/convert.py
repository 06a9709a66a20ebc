"""``convert``: a scene file to another scene format, without losing a transform.

YAML -> USD (.usda text, .usdc/.usd crate) through :mod:`xformtree.io.usd.write`; USD -> YAML
(and YAML -> YAML) in the ``ops`` form through :mod:`xformtree.io.yaml.write`. The output
format is the output file's extension. Kept exactly (double precision): every frame's ops,
one USD op per YAML op and back, ``!invert!`` flags, pivots, keyframes as time samples and
back, prototypes as instanceable references and back, meshes (as UsdGeom.Mesh prims, or as
mesh files exported next to a YAML output), up axis and metres per unit. What one format
cannot hold exactly is refused with the reason (e.g. USD animation that is not TRS), and
``time`` then writes the scene as it is at one time. USD -> USD is refused: usdcat keeps
every opinion, a scene model cannot.

Rules: the output is written atomically (temporary file beside it, then
rename: an error leaves no partial file); the input is never overwritten (OUT naming the
SCENE is refused, whatever the flags); an existing OUT is refused unless ``overwrite`` (or
kept with ``skip_existing``); a missing mesh file is an error for convert.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import XformtreeError
from ..io import atomic, outputs
from ..io.gltf.write import GLTF_EXTENSIONS
from ..io.usd.write import USD_EXTENSIONS
from ..io.yaml.write import YAML_EXTENSIONS
from ..scene.model import PrototypeInfo, Scene, refuse_missing_meshes

__all__ = ["OUTPUT_EXTENSIONS", "ConvertResult", "convert", "output_kind"]

#: Extensions ``convert`` writes.
OUTPUT_EXTENSIONS = USD_EXTENSIONS + YAML_EXTENSIONS + GLTF_EXTENSIONS


@dataclass
class ConvertResult:
    """What ``convert`` did: ``status`` "written" or "skipped" (OUT existed, kept), the
    counts of what was written, and warnings to pass on (USD's, normalized values…)."""

    source: str
    output: str
    status: str
    kind: str  # "usd" or "yaml"
    frames: int = 0
    prims: int = 0
    meshes: int = 0
    instances: int = 0
    prototypes: int = 0
    animated_frames: int = 0
    mesh_files: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def output_kind(out: str | os.PathLike[str]) -> str:
    """ "usd", "yaml" or "gltf" by OUT's extension; XformtreeError for any other."""
    ext = Path(out).suffix.lower()
    if ext in GLTF_EXTENSIONS:
        return "gltf"
    if ext in USD_EXTENSIONS:
        return "usd"
    if ext in YAML_EXTENSIONS:
        return "yaml"
    hint = " (.usdz is a package: write .usdc, then package it)" if ext == ".usdz" else ""
    raise XformtreeError(
        f"cannot convert to {ext or 'a file without extension'}{hint}: expected "
        f"{', '.join(OUTPUT_EXTENSIONS)}",
        file=os.fspath(out),
    )


def _check_paths(src: Path, out: Path, overwrite: bool, skip_existing: bool) -> bool:
    """Validate SCENE and OUT; False when OUT exists and is to be kept."""
    if overwrite and skip_existing:
        raise XformtreeError("overwrite and skip_existing exclude each other")
    if not src.exists():
        raise XformtreeError("no such file", file=str(src))
    outputs.refuse_reads([out], outputs.ReadFiles([src]))
    if out.is_dir():
        raise XformtreeError("OUT is a folder: expected a file name", file=str(out))
    found = outputs.existing_outputs([out], overwrite=overwrite, skip_existing=skip_existing)
    return not (found and skip_existing)


def _yaml_prototypes(src: Path) -> dict[str, PrototypeInfo]:
    """From a YAML scene file: per prototype, how many children it gives an instance (they
    come first among the instance's children) and whether it has a mesh."""
    from ..io.yaml.parser import load_yaml_file

    data = load_yaml_file(src).data
    protos = data.get("prototypes") if isinstance(data, dict) else None
    out: dict[str, PrototypeInfo] = {}
    for name, body in (protos or {}).items():
        body = body if isinstance(body, dict) else {}
        out[name] = PrototypeInfo(len(body.get("children") or []), body.get("mesh") is not None)
    return out


def _finding_warnings(scene: Scene) -> list[str]:
    out = []
    for f in scene.findings:
        if f.code == "missing-mesh":
            continue
        loc = f.location()
        out.append(f"{loc}: {f.message}" if loc else f.message)
    return out


def _refuse_projective(scene: Scene, time: float | None, file: str) -> None:
    """YAML holds affine locals only: a projective one (USD allows it) is refused."""
    if not scene.projective.any():
        return
    local = scene.local(time)
    bad = np.flatnonzero((local[:, 3, :] != (0.0, 0.0, 0.0, 1.0)).any(axis=1))
    bad = [i for i in bad.tolist() if np.isfinite(local[i]).all()]
    if bad:
        row = " ".join(f"{x:g}" for x in local[bad[0], 3])
        raise XformtreeError(
            f"local matrix is projective (last row {row}): YAML scenes hold affine matrices "
            "only (last row 0 0 0 1)",
            file=file,
            prim=scene.path(bad[0]),
        )


def convert(
    source: str | os.PathLike[str],
    output: str | os.PathLike[str],
    *,
    time: float | None = None,
    overwrite: bool = False,
    skip_existing: bool = False,
    fsync: bool = True,
    mesh_format: str = "usdc",
) -> ConvertResult:
    """Convert the scene file ``source`` to ``output`` (format by its extension).

    ``time``: write the scene as it is at that time, static (keyed frames sampled);
    default: animation kept (keyframes <-> time samples). ``overwrite`` replaces an existing
    output, ``skip_existing`` keeps it (status "skipped"); neither ever lets the output be
    the input. ``mesh_format``: the files a USD -> YAML conversion exports the Mesh prims
    to (``<OUT stem>_meshes/<prim path>.<format>``). Raises XformtreeError for bad input
    (located), a missing mesh file, an output that exists, or a write failure; the output
    is then left as it was.
    """
    src, out = Path(source), Path(output)
    kind = output_kind(out)
    result = ConvertResult(str(src), str(out), "written", kind)
    if not _check_paths(src, out, overwrite, skip_existing):
        result.status = "skipped"
        return result
    from .. import load

    ext = src.suffix.lower()
    scene = load(src)
    if kind == "usd" and scene.format == "usd":
        raise XformtreeError(
            "SCENE is already USD: to change between .usda and .usdc use usdcat (it keeps "
            "every opinion); convert writes USD from other scene formats, and YAML from USD",
            file=str(src),
        )
    outputs.refuse_reads([out], outputs.ReadFiles(outputs.scene_files(scene)))
    refuse_missing_meshes(scene, "convert writes every mesh")
    if kind != "usd":
        _refuse_projective(scene, time, str(src))
    result.warnings.extend(_finding_warnings(scene))
    protos: Mapping[str, PrototypeInfo] = (
        _yaml_prototypes(src) if ext in YAML_EXTENSIONS and _has_instances(scene) else {}
    )
    atomic.check_writable_folder(out.parent if str(out.parent) else Path("."))
    opts = atomic.WriteOptions(overwrite=overwrite, fsync=fsync)
    comment = f"Converted by xformtree from {src.name}"
    if kind == "usd" and hasattr(scene, "keyframe_time_scale"):
        scene.keyframe_time_scale = 24.0  # seconds -> time codes at USD's default 24 per second
    if kind == "usd":  # the USD writer reads tracks and ops: a reader's own animation as them
        for f in scene.frames:
            if f.track is None and f.animated:
                if time is None:
                    f.track = f.keyframes()
                else:
                    f.ops = f.ops_at(time)
    if kind == "gltf":
        from ..io.gltf.write import write_gltf

        s: Any = write_gltf(scene, out, time=time, opts=opts)
        result.animated_frames = s.animated_frames
    elif kind == "usd":
        from ..io.usd.write import write_usd

        s = write_usd(scene, out, time=time, prototypes=protos, opts=opts, comment=comment)
        result.prims, result.instances = s.prims, s.instances
        result.animated_frames = s.animated_frames
    else:
        from ..io.yaml.write import write_yaml

        comment += " (ops form: M = ops[0]·ops[1]·…, column vectors, degrees)"
        s = write_yaml(
            scene,
            out,
            time=time,
            prototypes=protos,
            mesh_format=mesh_format,
            opts=opts,
            comment=comment,
        )
        result.animated_frames = s.keyed_frames
        result.mesh_files = list(s.mesh_files)
    result.frames, result.meshes, result.prototypes = s.frames, s.meshes, s.prototypes
    result.warnings.extend(s.warnings)
    return result


def _has_instances(scene: Scene) -> bool:
    return any(f.instance_of is not None for f in scene.frames)
