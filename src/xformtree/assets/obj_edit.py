"""Wavefront OBJ baked in place: the file edited line by line, everything else kept.

Changed: ``v`` positions (``A·p + t``; a ``w`` weight or the ``r g b`` colour extension
after them kept as written), ``vn`` normals (``A⁻ᵀ·n`` renormalized) and, on a mirror, the
corner order of every ``f`` face (``f a b c d`` -> ``f a d c b``, each corner keeping its
``v/vt/vn`` triple). Kept byte for byte: comments, ``vt`` UVs, ``o`` objects, ``g`` groups,
``s`` smoothing, ``usemtl`` assignments, lines, free-form statements, line ends.

Material libraries (``mtllib``) and the images they name are copied beside the output
under the same relative names; a file whose name would leave the output's folder (``..``,
an absolute path) is copied into it as ``<stem>.<hash><suffix>`` and the referring line
rewritten.
A library or image that cannot be found is a named loss (the output still names it).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..io import atomic
from .losses import LossLog
from .mesh_text import Edit, Text, reverse_faces, rewrite, split_lines

__all__ = ["TEXTURE_KEYS", "edit_obj", "obj_lines", "obj_material_files"]

#: .mtl statements whose last argument is an image file.
TEXTURE_KEYS = frozenset(
    b"map_ka map_kd map_ks map_ns map_d map_bump bump disp decal refl map_pr map_pm map_ps "
    b"map_ke map_rma map_orm norm map_tr".split()
)


def obj_lines(data: bytes) -> tuple[Text, dict[bytes, NDArray[np.int64]]]:
    """An OBJ's lines (continuations joined) and the line numbers (0-based, sorted) of each
    statement kind: ``v``, ``vn``, ``vt``, ``f`` found with array comparisons, the rest
    (``o``, ``g``, ``usemtl``, ``mtllib``, ``l``, ``curv``, indented lines) by their first
    word."""
    if b"\\\n" in data or b"\\\r\n" in data:
        data = data.replace(b"\\\r\n", b" ").replace(b"\\\n", b" ")
    text = Text(data)
    kinds = {k: text.starting(k) for k in (b"v", b"vn", b"vt", b"f")}
    known = np.zeros(len(text), dtype=bool)
    for idx in kinds.values():
        known[idx] = True
    h0 = text.head[:, 0]
    extra: dict[bytes, list[int]] = {}
    for i in np.flatnonzero(~known & (h0 != 0) & (h0 != ord("#"))).tolist():
        head = text.lines[i].split(None, 1)[:1]
        if head:
            extra.setdefault(head[0], []).append(i)
    for k, found in extra.items():
        kinds[k] = np.union1d(kinds.get(k, np.zeros(0, np.int64)), found).astype(np.int64)
    return text, {k: v for k, v in kinds.items() if v.size}


def _indent(line: bytes) -> bytes:
    return line[: len(line) - len(line.lstrip())]


def edit_obj(
    src: Path, edit: Edit, log: LossLog
) -> tuple[bytes, dict[str, bytes], dict[str, Path]]:
    """The edited OBJ's bytes, its side files (names relative to the output's folder ->
    bytes: material libraries and their images) and the file each was read from. Counts
    go to ``log``."""
    path = str(src)
    text, kinds = obj_lines(src.read_bytes())
    none = np.zeros(0, dtype=np.int64)
    v_idx, f_idx = kinds.get(b"v", none), kinds.get(b"f", none)
    rewrite(text, v_idx, (1, 2, 3), edit.points, path)
    rewrite(text, kinds.get(b"vn", none), (1, 2, 3), edit.normals, path)
    if edit.mirror:
        reverse_faces(text, f_idx, 1, counted=False)
    placer = _Placer()
    side = _materials(src, text, kinds.get(b"mtllib", none).tolist(), log, placer)
    log.counts = {"vertices": int(v_idx.size), "faces": int(f_idx.size), "meshes": 1}
    return text.join(), side, placer.taken


def _safe(name: str) -> bool:
    """A relative name that stays inside the folder it is relative to."""
    p = Path(name)
    return not p.is_absolute() and ".." not in p.parts and not name.startswith(("/", "\\"))


class _Placer:
    """Where side files go in the output folder: their own relative name when it stays
    inside, else ``<base stem>.<hash><suffix>`` in the output folder, the hash of the
    source's path and bytes (so files of two inputs that share an output folder never
    take each other's place, and one file named by several inputs is copied once)."""

    def __init__(self) -> None:
        self.taken: dict[str, Path] = {}

    def place(self, name: str, source: Path, folder: Path = Path()) -> str:
        """The output name of ``source`` (named ``name`` relative to ``folder``)."""
        name = name.replace("\\", "/")
        if _safe(name):
            out = name
        else:
            base = Path(name)
            key = os.fsencode(str(source.resolve())) + b"\0" + source.read_bytes()
            out = atomic.content_name(base.stem, key, base.suffix)
        self.taken[(folder / out).as_posix()] = source.resolve()
        return out


def _names(rest: bytes, folder: Path) -> list[bytes]:
    """The file names of an ``mtllib`` line (the whole rest when it names one file with
    spaces, else its words)."""
    rest = rest.strip()
    if (folder / os.fsdecode(rest)).is_file():
        return [rest]
    return rest.split()


def _materials(
    src: Path, text: Text, idx: list[int], log: LossLog, placer: _Placer
) -> dict[str, bytes]:
    lines = text.lines
    side: dict[str, bytes] = {}
    for i in idx:
        names = _names(lines[i].lstrip()[len(b"mtllib") :], src.parent)
        placed = []
        for raw in names:
            name = os.fsdecode(raw)
            lib = src.parent / name
            if not lib.is_file():
                log.loss(
                    "missing-material-library",
                    f"material library {name} not found: the output names it as the input did",
                )
                placed.append(raw)
                continue
            out = placer.place(name, lib)
            placed.append(os.fsencode(out))
            if out not in side:
                side[out] = _mtl(lib, Path(out).parent, placer, side, log)
        if placed != names:
            lines[i] = _indent(lines[i]) + b"mtllib " + b" ".join(placed)
    return side


def _mtl(lib: Path, folder: Path, placer: _Placer, side: dict[str, bytes], log: LossLog) -> bytes:
    """The .mtl's bytes for the output (an image name rewritten only where the image had
    to move); its images are added to ``side`` (names relative to the output's folder;
    ``folder``: the .mtl's folder relative to it, which image names are relative to)."""
    data = lib.read_bytes()
    lines, ends = split_lines(data)
    changed = False
    for j, line in enumerate(lines):
        t = line.split()
        if len(t) < 2 or t[0].lower() not in TEXTURE_KEYS:
            continue
        raw = _image_name(t[1:], lib.parent)
        name = os.fsdecode(raw)
        image = lib.parent / name
        if not image.is_file():
            log.loss(
                "missing-texture",
                f"texture {name} (named by {lib.name}) not found: the output names it as the "
                "input did",
            )
            continue
        out = placer.place(name, image, folder)
        side[(folder / out).as_posix()] = image.read_bytes()
        if out != name.replace("\\", "/"):
            stripped = line.rstrip()
            lines[j] = stripped[: len(stripped) - len(raw)] + os.fsencode(out)
            changed = True
    if not changed:
        return data
    return b"".join(line + end for line, end in zip(lines, ends, strict=True))


def _image_name(args: list[bytes], folder: Path) -> bytes:
    """The file name at the end of a texture statement's arguments (options come first):
    the shortest run of last words naming an existing file (names may hold spaces), else
    the last word."""
    for k in range(1, len(args) + 1):
        name = b" ".join(args[-k:])
        if (folder / os.fsdecode(name)).is_file():
            return name
    return args[-1]


def obj_material_files(src: Path) -> list[Path]:
    """The material libraries and images an OBJ names that exist (what its edit copies)."""
    text, kinds = obj_lines(src.read_bytes())
    lines = text.lines
    found: list[Path] = []
    for i in kinds.get(b"mtllib", np.zeros(0, np.int64)).tolist():
        for raw in _names(lines[i].lstrip()[len(b"mtllib") :], src.parent):
            lib = src.parent / os.fsdecode(raw)
            if lib.is_file():
                found.append(lib)
    return found
