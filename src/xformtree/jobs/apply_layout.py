"""``apply``'s outputs: OUT checked against the flags (pure string checks: the CLI turns
their errors into usage errors), the one-file name, and the refusal to write over any
input of the scene (``Scene.input_files()`` and the side files beside its mesh files)."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import XformtreeError

__all__ = ["SIDE_FILES", "USD_FORMATS", "WRITABLE_FORMATS", "check_output_args"]

#: Formats ``apply`` writes (``--to`` and OUT's extension).
WRITABLE_FORMATS = ("glb", "gltf", "obj", "ply", "stl", "off", "usda", "usdc", "usd")
#: The USD ones (``keep_hierarchy`` writes only these).
USD_FORMATS = ("usda", "usdc", "usd")
#: Side files a format writes beside its main file (main file's stem + this suffix).
SIDE_FILES = {"gltf": (".bin",), "obj": (".mtl",)}


def _ext_of(out: str) -> str | None:
    """OUT's extension when it names a file (no trailing separator), lowercase, no dot."""
    if out.endswith(("/", os.sep)):
        return None
    suffix = Path(out).suffix.lower().lstrip(".")
    return suffix or None


def check_output_args(
    out: str | os.PathLike[str], *, merge: bool, to: str | None, keep_hierarchy: bool
) -> tuple[bool, str | None]:
    """Validate OUT against the flags, from the strings alone; returns (OUT is one file,
    the single file's format or None for the folder layout's per-mesh formats).

    XformtreeError for: an unknown ``to``; OUT named like a mesh file without ``merge`` or
    ``keep_hierarchy``; ``to`` disagreeing with OUT's extension; one file with no format
    (neither ``to`` nor an extension); ``keep_hierarchy`` with a format that is not USD.
    """
    out_s = os.fspath(out)
    if to is not None:
        to = to.lower().lstrip(".")
        if to not in WRITABLE_FORMATS:
            raise XformtreeError(
                f"unknown output format {to!r}: expected one of {', '.join(WRITABLE_FORMATS)}"
            )
    ext = _ext_of(out_s)
    single = merge or keep_hierarchy
    if not single:
        if ext in WRITABLE_FORMATS:
            raise XformtreeError(
                f"OUT {out_s!r} is named like a .{ext} file, but without --merge apply writes "
                "a folder of files (one per mesh): add --merge to write one file, or give a "
                "folder",
                file=out_s,
            )
        return False, to
    fmt = to
    if ext in WRITABLE_FORMATS:
        if to is not None and to != ext:
            raise XformtreeError(
                f"--to {to} disagrees with OUT's extension .{ext}: give one of them",
                file=out_s,
            )
        fmt = ext
    elif ext in ("usdz", "yaml", "yml"):  # scene or mesh files apply cannot write
        raise XformtreeError(
            f"cannot write .{ext}: expected one of {', '.join('.' + e for e in WRITABLE_FORMATS)}",
            file=out_s,
        )
    if fmt is None:
        raise XformtreeError(
            "one output file needs a format: give --to, or an OUT file name with one of "
            f"the extensions {', '.join('.' + e for e in WRITABLE_FORMATS)}",
            file=out_s,
        )
    if keep_hierarchy and fmt not in USD_FORMATS:
        raise XformtreeError(
            f"--keep-hierarchy writes a USD file (the frames as prims with xformOps): "
            f"expected {', '.join('.' + e for e in USD_FORMATS)}, got {fmt}",
            file=out_s,
        )
    return True, fmt


def _single_path(out: str, fmt: str, scene_source: str | None) -> Path:
    """The one output file: OUT itself when it carries the format's extension (and is not
    a folder), else ``OUT/<scene stem>.<fmt>``."""
    p = Path(out)
    if _ext_of(out) == fmt and not p.is_dir():
        return p
    stem = Path(scene_source).stem if scene_source else "scene"
    return p / f"{stem or 'scene'}.{fmt}"
