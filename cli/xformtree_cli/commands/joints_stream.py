"""``xft world ROBOT.urdf LINK… --joints-stream``: one pose per configuration read from stdin.

Input: a header line of joint names (spaces or commas), then one row of values per
configuration (degrees for revolute and continuous joints unless ``--radians``, meters
for prismatic ones); joints not in the header are 0. Output, per row and link: csv
``path,m00..m33`` (full precision), text (``path`` then the 16 numbers, rounded), or JSON
Lines ``{"row": N, "path": …, "matrix": [[…] × 4]}``. Chunks of rows (a read of up to
1 MiB of stdin, parsed at once by :func:`~xformtree.io.textrows.iter_row_chunks`) are
converted with one :func:`~xformtree.io.urdf.kinematics.link_poses` call per link and
formatted 1024 rows at a time (the digits of one orjson call: full precision, see
:func:`~xformtree_cli.render.format.exact_json`, or rounded, see
:func:`~xformtree_cli.render.format.text_lines`), then written as bytes to stdout's
binary layer: no Python loop per row.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Sequence
from typing import Any

import click
import numpy as np

from ..errors import warn
from ..render import format as _format

__all__ = ["stream_poses"]

_STDIN = "<stdin>"
_SPLIT = re.compile(r"[\s,]+")
_AFFINE_ROW = ",0.0,0.0,0.0,1.0"  # csv: the last row of an affine matrix, as text


class _Rest:
    """The bytes after the header line, then the rest of the stream (``read1``)."""

    def __init__(self, first: bytes, read: Any) -> None:
        self.first, self.read = first, read

    def read1(self, n: int = -1) -> bytes:
        if self.first:
            out, self.first = self.first, b""
            return out
        return self.read(n if n > 0 else 1 << 20)  # type: ignore[no-any-return]


def _source() -> tuple[list[str], int, Any]:
    """(header names, header line number, the reader of the rows after it)."""
    from xformtree.errors import XformtreeError

    if sys.stdin is None:
        raise XformtreeError("stdin is closed: the joint rows are read from stdin", file=_STDIN)
    try:
        fd = sys.stdin.fileno()
        read = lambda n: os.read(fd, n)  # noqa: E731
    except (AttributeError, OSError, ValueError):
        stream = sys.stdin.buffer
        read = getattr(stream, "read1", stream.read)
    buf, line = b"", 0
    while True:  # skip blank and comment lines; the first other line is the header
        while b"\n" not in buf:
            data = read(1 << 16)
            if not data:
                break
            buf += data
        head, nl, buf = buf.partition(b"\n")
        line += 1
        text = head.decode("utf-8", errors="replace").removeprefix("\ufeff").split("#")[0]
        if text.strip():
            return [n for n in _SPLIT.split(text.strip()) if n], line, _Rest(buf, read)
        if not nl:
            raise XformtreeError("no header line of joint names", file=_STDIN, line=line)


def _binary_stdout() -> Any:
    """stdout's bytes layer (the text layer flushed first), or an adapter onto the text
    layer when there is none (a captured stdout)."""
    out = sys.stdout
    out.flush()
    buffer = getattr(out, "buffer", None)
    if buffer is not None:
        return buffer

    class _Text:
        def write(self, data: bytes) -> None:
            out.write(data.decode())

        def writelines(self, pieces: list[bytes]) -> None:
            out.write(b"".join(pieces).decode())

        def flush(self) -> None:
            out.flush()

    return _Text()


def stream_poses(
    scene: str, patterns: Sequence[str], fmt: str, precision: int, usd_layout: bool
) -> None:
    """Stream the poses of the links matching ``patterns`` for the stdin configurations."""
    from xformtree.errors import XformtreeError
    from xformtree.io.textrows import iter_row_chunks
    from xformtree.io.urdf.kinematics import KinematicModel
    from xformtree.io.urdf.read import load_robot

    robot_opts = click.get_current_context().meta["xformtree.robot"]
    if not scene.lower().endswith(".urdf"):
        raise XformtreeError("joint rows are read for URDF robots only", file=scene)
    if not patterns:
        raise XformtreeError("name the link (or links) whose poses to stream", file=scene)
    model = KinematicModel(load_robot(scene))
    scene_obj = _path_scene(model)
    links = [scene_obj.paths()[i] for i in _select(scene_obj, patterns)]
    names, header_line, rest = _source()
    cols = []
    for name in names:
        try:
            cols.append(model.column_of(name))
        except XformtreeError as e:
            raise XformtreeError(e.message, file=_STDIN, line=header_line) from None
    if len(set(cols)) != len(cols):
        raise XformtreeError("a joint is named twice in the header", file=_STDIN, line=header_line)
    degrees, strict = not robot_opts["radians"], robot_opts["strict"]
    every = list(range(len(model.joint_names)))
    out = _binary_stdout()
    if fmt == "csv":
        head = _format.csv_header(["path", *[f"m{i}{j}" for i in range(4) for j in range(4)]])
        out.write(head.encode())
    warned: set[str] = set()
    row0 = 0
    try:
        for chunk in iter_row_chunks(rest, len(names), name=_STDIN, columns=names):
            n = len(chunk)
            if cols == every:  # the header names each joint in order: the rows are q
                q = chunk.values
            else:
                q = np.zeros((n, len(model.joint_names)))
                q[:, cols] = chunk.values
            q = model.to_radians(q, True) if degrees else q
            for joint, row in model.outside_limits(q):
                if strict:
                    out.writelines(_emit(model, links, q[:row], fmt, precision, usd_layout, row0))
                    out.flush()
                    raise XformtreeError(
                        f"joint {joint}: value outside its limits",
                        file=_STDIN,
                        line=chunk.line_of(row) + header_line,
                    )
                if joint not in warned:
                    warned.add(joint)
                    warn(f"{_STDIN}:{chunk.line_of(row) + header_line}: joint {joint}: value "
                         "outside its limits (the first such row)")  # fmt: skip
            out.writelines(_emit(model, links, q, fmt, precision, usd_layout, row0))
            out.flush()
            row0 += n
    except XformtreeError as e:
        if e.file == _STDIN and e.line is not None and "outside its limits" not in e.message:
            raise XformtreeError(e.message, file=_STDIN, line=e.line + header_line) from None
        raise


#: Rows formatted at a time: a chunk's text is made in pieces that stay in cache (the
#: orjson text of 10^4 rows and its copies do not; in pieces formatting runs ~1.5x faster).
_FORMAT_ROWS = 1024


def _emit(
    model: Any,
    links: list[str],
    q: np.ndarray,
    fmt: str,
    precision: int,
    usd_layout: bool,
    row0: int,
) -> list[bytes]:
    """The output lines of the configurations ``q`` (rows ``row0 + 1`` on), in pieces."""
    from xformtree.io.urdf.kinematics import link_poses

    n, k = len(q), len(links)
    if n == 0:
        return []
    poses = np.stack([link_poses(model, p, q) for p in links], axis=1)  # (n, k, 4, 4)
    if usd_layout:
        poses = np.swapaxes(poses, -1, -2)
    width = 16 if usd_layout else 12
    flat = poses.reshape(n, k, 16)[:, :, :width]
    step = max(_FORMAT_ROWS // k, 1)
    return [
        _lines(flat[s : s + step], links, fmt, precision, usd_layout, row0 + s)
        for s in range(0, n, step)
    ]


def _lines(
    flat: np.ndarray,
    links: list[str],
    fmt: str,
    precision: int,
    usd_layout: bool,
    row0: int,
) -> bytes:
    """The output lines of the rows ``flat`` (n, links, 12 or 16 matrix entries)."""
    n, k, width = flat.shape
    if fmt == "text":
        tail = b"" if usd_layout else b" 0 0 0 1"
        if k == 1:
            head = (links[0] + "  ").encode()
            return _format.text_lines(flat.reshape(n, width), precision, head, tail)
        rows = _format.text_lines(flat.reshape(n * k, width), precision, b"  ", tail)
        return _interleave(n, [p.encode() for p in links], rows.splitlines(keepends=True))
    if fmt == "json":
        return _json_lines(flat.reshape(n * k, width // 4, 4), links, usd_layout, row0)
    suffix = b"" if usd_layout else _AFFINE_ROW.encode()
    if k == 1:  # one link: the block's rows are the lines
        return _format.csv_lines(flat.reshape(n, width), (links[0] + ",").encode(), suffix)
    lines = _format.csv_lines(flat.reshape(n * k, width), b"", suffix).splitlines(keepends=True)
    return _interleave(n, [(p + ",").encode() for p in links], lines)


def _interleave(n: int, heads: list[bytes], lines: list[bytes]) -> bytes:
    """Row by row, link by link: the link's head, then its line (no loop per row)."""
    pieces = np.empty((n, len(heads), 2), dtype=object)
    pieces[:, :, 0] = np.array(heads, dtype=object)[None, :]
    pieces[:, :, 1] = np.array(lines, dtype=object).reshape(n, len(heads))
    return b"".join(pieces.ravel().tolist())


def _json_lines(mats: np.ndarray, links: list[str], usd_layout: bool, row0: int) -> bytes:
    """One JSON object a (row, link): ``{"row": N, "path": P, "matrix": [[…], …]}``, the
    numbers as ``repr`` writes them, ", " between items (as ``json.dumps`` writes)."""
    k = len(links)
    n = len(mats) // k
    text = _format.exact_json(mats)[3:-3].replace(b",", b", ")  # a, b, c, d], [e, …]], [[…
    end = b"]" + (b"" if usd_layout else b", [0.0, 0.0, 0.0, 1.0]") + b']}\n{"row": '
    import orjson

    numbers = orjson.dumps(np.arange(row0 + 1, row0 + n + 1), option=orjson.OPT_SERIALIZE_NUMPY)
    pieces = np.empty((n, k, 4), dtype=object)
    pieces[:, :, 0] = np.array(numbers[1:-1].split(b","), dtype=object)[:, None]
    heads = [
        (', "path": ' + _format.json_document(p)[:-1] + ', "matrix": [[').encode() for p in links
    ]
    pieces[:, :, 1] = np.array(heads, dtype=object)[None, :]
    pieces[:, :, 2] = np.array(text.split(b"]], [["), dtype=object).reshape(n, k)
    pieces[:, :, 3] = end
    return b'{"row": ' + b"".join(pieces.ravel().tolist())[: -len(b'{"row": ')]


def _path_scene(model: Any) -> Any:
    """A static scene of the link paths only (for globs), at the zero configuration."""
    from xformtree.scene.model import Scene

    paths: list[str] = []
    for i, name in enumerate(model.links):
        p = int(model.parents[i])
        paths.append(("" if p < 0 else paths[p]) + "/" + name)
    return Scene.from_arrays(paths, model.parents, model.origins)


def _select(scene: Any, patterns: Sequence[str]) -> list[int]:
    from xformtree.scene.queries import select_world

    paths = scene.paths()
    names = {p.rsplit("/", 1)[-1]: i for i, p in enumerate(paths)}
    globs = [p for p in patterns if "/" in p or p not in names]  # a bare link name is a link
    chosen, _ = select_world(scene, globs) if globs else ([], None)
    index = {p: i for i, p in enumerate(paths)}
    picked = {index[p] for p in chosen} | {names[p] for p in patterns if p not in globs}
    return sorted(picked)
