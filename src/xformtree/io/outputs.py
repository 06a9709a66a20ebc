"""Where outputs may go: the one output policy every writing job (batch, apply, convert,
plot) calls before it writes anything.

- An output never replaces a file the job reads (scene, meshes, layers, references), with
  or without overwrite, through any alias: existing files are compared by identity
  (``st_dev``, ``st_ino``: symlinks, hard links and ``..`` included), others by real path.
- An existing output is refused unless ``overwrite``; ``skip_existing`` keeps it.
- No output is written through a symbolically linked folder below the output root (that
  would put files outside the folder the user named).
"""

from __future__ import annotations

import json
import os
import stat
import struct
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import unquote

from ..errors import XformtreeError

__all__ = [
    "ReadFiles",
    "check_outputs",
    "existing_outputs",
    "output_complete",
    "refuse_linked_folders",
    "refuse_reads",
    "scene_files",
    "side_files",
]

PathLike = str | os.PathLike[str]


class ReadFiles:
    """The files a job reads, to be recognised through any alias (see the module text)."""

    def __init__(self, paths: Iterable[PathLike] = ()) -> None:
        self._keys: dict[tuple[Any, ...], str] = {}
        self._folders: dict[str, str] = {}  # folder -> its real path (one job's planning)
        self.add(paths)

    def _realpath(self, path: PathLike) -> str:
        """``os.path.realpath``, the folder part resolved once per folder (planning a
        batch asks for thousands of files in a few folders)."""
        head, tail = os.path.split(os.fspath(path))
        if tail in ("", ".", ".."):
            return os.path.realpath(path)
        folder = self._folders.get(head)
        if folder is None:
            folder = self._folders[head] = os.path.realpath(head or ".")
        full = os.path.join(folder, tail)
        return os.path.realpath(full) if os.path.islink(full) else full

    def _key(self, path: PathLike) -> tuple[Any, ...]:
        try:
            st = os.stat(path)
        except OSError:
            return ("path", self._realpath(path))
        return ("id", st.st_dev, st.st_ino)

    def add(self, paths: Iterable[PathLike]) -> None:
        for p in paths:
            self._keys.setdefault(self._key(p), os.fspath(p))
            if os.path.exists(p):  # also by real path: a name that a later write could create
                self._keys.setdefault(("path", self._realpath(p)), os.fspath(p))

    def which(self, path: PathLike) -> str | None:
        """The read file that ``path`` is (by identity or real path), else None."""
        hit = self._keys.get(self._key(path))
        if hit is None:
            hit = self._keys.get(("path", self._realpath(path)))
        return hit

    def __len__(self) -> int:
        return len(self._keys)


def scene_files(scene: Any) -> list[str]:
    """Every file ``scene`` was read from (``Scene.input_files()``: the scene file, its mesh
    sources' files, a reader's other files such as USD layers), with the :func:`side_files`
    of each mesh file."""
    names = list(scene.input_files())
    for name in names[1:]:
        if os.path.isfile(name):
            names += side_files(name)
    return list(dict.fromkeys(names))


def refuse_reads(outputs: Iterable[PathLike], reads: ReadFiles) -> None:
    """XformtreeError if an output is a file the job reads (whatever the flags)."""
    if not len(reads):
        return
    for out in outputs:
        src = reads.which(out)
        if src is not None:
            raise XformtreeError(
                f"this output is an input ({src}): xformtree never overwrites its inputs "
                "(choose another output)",
                file=os.fspath(out),
            )


def refuse_linked_folders(root: PathLike, outputs: Iterable[PathLike]) -> None:
    """XformtreeError naming the first folder strictly below ``root`` on the way to an
    output that is a symbolic link (``root`` itself may be one: the user named it)."""
    base = Path(os.path.abspath(root))
    checked: set[Path] = set()
    for out in outputs:
        folder = Path(os.path.abspath(out)).parent
        try:
            rel = folder.relative_to(base)
        except ValueError:
            continue
        cur = base
        for part in rel.parts:
            cur = cur / part
            if cur in checked:
                continue
            checked.add(cur)
            if os.path.islink(cur):
                raise XformtreeError(
                    f"this output folder is a symbolic link (to {os.readlink(cur)}): outputs "
                    "are never written through a linked folder below the output folder",
                    file=str(cur),
                )


def existing_outputs(
    outputs: Sequence[PathLike],
    *,
    overwrite: bool = False,
    skip_existing: bool = False,
    what: str = "output",
) -> set[str]:
    """The outputs that exist now (a dangling symlink counts). XformtreeError if there are
    any and neither ``overwrite`` (replace them) nor ``skip_existing`` (keep them);
    ``what`` names them in the message."""
    if overwrite and skip_existing:
        raise XformtreeError("overwrite and skip_existing exclude each other")
    names = [os.fspath(p) for p in outputs]
    existing = {p for p in names if os.path.lexists(p)}
    if existing and not (overwrite or skip_existing):
        first = next(p for p in names if p in existing)
        more = f" and {len(existing) - 1} more" if len(existing) > 1 else ""
        raise XformtreeError(
            f"{what} exists{more} (use --overwrite to replace or --skip-existing to keep)",
            file=first,
        )
    return existing


def check_outputs(
    outputs: Sequence[PathLike],
    *,
    reads: ReadFiles | Iterable[PathLike] = (),
    overwrite: bool = False,
    skip_existing: bool = False,
    root: PathLike | None = None,
) -> set[str]:
    """The whole policy before a job writes: no output is a read file, none goes through a
    linked folder below ``root``, existing ones need ``overwrite`` or ``skip_existing``.
    Returns the outputs that exist (to keep, with ``skip_existing``)."""
    rf = reads if isinstance(reads, ReadFiles) else ReadFiles(reads)
    refuse_reads(outputs, rf)
    if root is not None:
        refuse_linked_folders(root, outputs)
    return existing_outputs(outputs, overwrite=overwrite, skip_existing=skip_existing)


def _gltf_uris(path: PathLike) -> list[tuple[str, int | None]] | None:
    """(file name, byteLength or None) of a .gltf's external buffers and images; None if
    the file is not readable JSON."""
    try:
        with open(path, "rb") as fh:
            doc = json.loads(fh.read())
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict):
        return None
    out: list[tuple[str, int | None]] = []
    for key in ("buffers", "images"):
        items = doc.get(key)
        for item in items if isinstance(items, list) else []:
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and uri and not uri.startswith("data:") and "://" not in uri:
                size = item.get("byteLength") if key == "buffers" else None
                out.append((unquote(uri), size if isinstance(size, int) else None))
    return out


def side_files(path: PathLike) -> list[str]:
    """The files a mesh file refers to and a reader opens with it: a .gltf's external
    buffers and images, an .obj's ``<stem>.mtl``."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".gltf":
        return [str(p.parent / uri) for uri, _ in _gltf_uris(p) or []]
    if ext == ".obj":
        return [str(p.with_suffix(".mtl"))]
    return []


def output_complete(path: PathLike) -> bool:
    """Whether an existing output is whole, so that keeping it is right: a non-empty
    regular file; a .glb whose header length is its size; a .gltf whose external buffers
    exist and are at least as long as it says (a pair written half-way is redone)."""
    try:
        st = os.stat(path)
    except OSError:
        return False
    if not stat.S_ISREG(st.st_mode) or st.st_size == 0:
        return False
    ext = Path(path).suffix.lower()
    if ext == ".glb":
        try:
            with open(path, "rb") as fh:
                head = fh.read(12)
        except OSError:
            return False
        return (
            len(head) == 12
            and head[:4] == b"glTF"
            and struct.unpack("<I", head[8:])[0] == (st.st_size)
        )
    if ext == ".gltf":
        uris = _gltf_uris(path)
        if uris is None:
            return False
        for uri, size in uris:
            try:
                have = os.stat(Path(path).parent / uri).st_size
            except OSError:
                return False
            if size is not None and have < size:
                return False
    return True
