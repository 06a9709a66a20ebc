"""Validation of a scene file: what ``xft check`` reports.

Errors are what leaves a matrix undefined or a reference dangling: a file that does not
load (malformed YAML, unknown parent or prototype, cycles, duplicate siblings, non-finite
or singular ``matrix`` ops — reported as one error at the loader's location), a missing
mesh file, a non-finite local or world matrix, ``invert: true`` on a singular op.
Warnings are legal but suspicious: a ``matrix`` op whose 3x3 part is not orthonormal
(scale or shear in it), shear, a mirror (det < 0), negative or zero scale, rotate / euler
inputs within ``GIMBAL_DEG`` of a gimbal lock (Tait-Bryan middle angle at ±90°, proper
Euler at 0° or 180°), a non-unit quaternion or axis as authored.

Every frame, whatever its reader, gets the same op checks on ``frame.ops_at(time)`` (ops
that do not contribute skipped), plus what the frame itself reports (``frame.warnings()``:
for USD, ``!resetXformStack!`` not first, unmatched ``!invert!`` or pivot ops, time-sampled
``transform`` ops, ops with only time samples, non-unit ``orient`` quaternions), the
reader's findings (USD's missing sublayers, references, payloads and op attributes are
errors; a stage without upAxis or metersPerUnit a warning), and a missing mesh source.

Speed: the scene's one load (the traversal ``world`` does) plus array code. The reader's
``op_table`` (:mod:`.op_table`) holds every frame's op values as arrays; they and the
stacked local matrices are screened with the thresholds below (with a margin), and only
the frames that may have a finding get the op-by-op check, which alone words the
findings, so that they are the same whichever frames were screened out.

Angles are degrees (as in YAML). Findings carry the op's authored location when known,
else the frame's (for USD: the stage file and the prim path).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import XformtreeError
from .model import Finding

if TYPE_CHECKING:
    from ..transform.ops import Op
    from .model import Frame, Scene
    from .op_table import OpGroup, OpTable

Array = NDArray[np.float64]

__all__ = ["GIMBAL_DEG", "ORTHONORMAL_TOL", "check_scene", "check_loaded"]

#: How close (degrees) the middle angle of a rotate / euler input may come to its singular
#: value before ``check`` warns about gimbal lock.
GIMBAL_DEG = 0.1
#: max |AᵀA − I| above which a ``matrix`` op's 3x3 part counts as not orthonormal.
ORTHONORMAL_TOL = 1e-6
_SHEAR_TOL = 1e-9

#: Scene.findings codes that are errors for ``check`` (the others are warnings).
ERROR_CODES = frozenset(
    {
        "missing-mesh",
        "missing-file",
        "missing-sublayer",
        "missing-reference",
        "missing-payload",
        "missing-op-attribute",
        "usd-warning",
        "unreadable-layer",
        "bad-point-instancer",
    }
)
#: Scene.findings codes that commands print as warnings too (legal, but a command's output
#: may surprise without them).
SHOWN_CODES = ERROR_CODES | {"projective-matrix"}


def _finding(
    severity: str,
    code: str,
    message: str,
    frame: str | None = None,
    file: str | None = None,
    line: int | None = None,
    col: int | None = None,
) -> Finding:
    return Finding(code, message, frame, file, line, col, severity)


def check_scene(path: str | os.PathLike[str], time: float | None = None) -> list[Finding]:
    """Load ``path`` and validate it; a load failure is one error at its location."""
    from .. import load

    try:
        scene = load(path)
    except XformtreeError as e:
        return [
            _finding(
                "error",
                "load",
                e.message,
                frame=e.prim,
                file=e.file or str(path),
                line=e.line,
                col=e.col,
            )
        ]
    except OSError as e:
        where = e.filename if getattr(e, "filename", None) else str(path)
        return [_finding("error", "load", e.strerror or str(e), file=str(where))]
    return check_loaded(scene, time)


def check_loaded(scene: Scene, time: float | None = None) -> list[Finding]:
    """Validate a loaded scene (see the module docstring); findings sorted by location.

    The frames are screened with array code first (their local matrices, and the op
    values a reader gathers in ``scene.op_table(time)``); only the frames that may have
    a finding are checked op by op. Without a table every frame is."""
    from ..io.gcpause import gc_paused

    with gc_paused():  # frames, ops and findings: many small objects, no cycles
        return _check_loaded(scene, time)


def _check_loaded(scene: Scene, time: float | None) -> list[Finding]:
    found = [  # plain Findings (a reader's may be a lazy subclass), severity decided here
        _finding(
            "error" if f.code in ERROR_CODES else "warning",
            f.code,
            f.message,
            f.frame,
            f.file,
            f.line,
            f.col,
        )
        for f in scene.findings
    ]
    table = scene.op_table(time)
    found += _missing_sources(scene, table)
    matrices, local = _check_matrices(scene, time)
    if table is None:
        found += _check_frames(scene, scene.frames, time)
    else:
        which = _suspects(scene, table, local).tolist()
        found += _check_frames(scene, [scene.frame(i) for i in which], time)
    found += matrices
    return _dedupe(found)


def _check_frames(scene: Scene, frames: Sequence[Frame], time: float | None) -> list[Finding]:
    """Every op of each frame, its reader's warnings and its keyed scale (frame by frame;
    the ops' matrices computed a kind at a time)."""
    # contributes False: an entry that adds nothing (a reset, a missing or unset value)
    ops_of = [[op for op in _walk(f.ops_at(time)) if op.contributes] for f in frames]
    matrices = iter(_op_matrices([op for ops in ops_of for op in ops]))
    found: list[Finding] = []
    for frame, ops in zip(frames, ops_of, strict=True):
        loc = _loc(frame.source) if frame.source else (scene.source, None, None)
        for op in ops:
            where = _loc(op.source) if op.source else loc
            for severity, code, message in _check_op(op, next(matrices)):
                found.append(_finding(severity, code, message, frame.path, *where))
        for severity, code, message in frame.warnings():
            found.append(_finding(severity, code, message, frame.path, *loc))
        if frame.track is not None and frame.track.scale is not None:
            for severity, code, message in _check_scale(np.asarray(frame.track.scale), "keyed "):
                found.append(_finding(severity, code, message, frame.path, *loc))
    return found


def _op_matrices(ops: list[Op]) -> list[Array | XformtreeError]:
    """``op.matrix()`` of each op, or the error it raises: leaf ops of one kind in one
    call (one by one when that call fails, so that each error is the op's own)."""
    from ..transform.ops import _leaf_matrices

    out: list[Array | XformtreeError] = [np.empty(0)] * len(ops)
    by_kind: dict[str, list[int]] = {}
    for k, op in enumerate(ops):
        by_kind.setdefault("" if op.kind == "about" else op.kind, []).append(k)
    for kind, idx in by_kind.items():
        if kind:
            try:
                batch = _leaf_matrices(kind, [ops[k] for k in idx])
            except XformtreeError:
                pass
            else:
                for k, m in zip(idx, batch, strict=True):
                    out[k] = m
                continue
        for k in idx:
            try:
                out[k] = np.asarray(ops[k].matrix(), dtype=np.float64)
            except XformtreeError as e:
                out[k] = e
    return out


def _missing_sources(scene: Scene, table: OpTable | None) -> list[Finding]:
    """Mesh sources that do not exist and that no reader finding names (errors), as
    :func:`~.findings.missing_meshes` finds them, looking only at the frames the table
    says have a mesh."""
    if table is not None and table.meshes_checked:
        return []
    from .findings import missing_meshes

    frames = None if table is None or table.mesh_frames is None else table.mesh_frames.tolist()
    reported = {id(f) for f in scene.findings}
    extra = [f for f in missing_meshes(scene, frames) if id(f) not in reported]
    return [_finding("error", f.code, f.message, f.frame, f.file, f.line, f.col) for f in extra]


def _loc(source: tuple[str, int, int] | None) -> tuple[str | None, int | None, int | None]:
    return (source[0], source[1], source[2]) if source else (None, None, None)


def _walk(ops: Any) -> Iterator[Op]:
    """Every op, nested ``about`` ops included (iteratively)."""
    stack = list(reversed(list(ops)))
    while stack:
        op = stack.pop()
        yield op
        stack.extend(reversed(list(op.ops)))


def _near(angle_deg: float, singular_deg: float) -> float:
    """Distance (degrees) from ``angle_deg`` to the nearest singular_deg + k·180°."""
    d = (angle_deg - singular_deg) % 180.0
    return min(d, 180.0 - d)


def _gimbal(middle: float, proper: bool, what: str) -> list[tuple[str, str, str]]:
    singular = 0.0 if proper else 90.0
    if _near(middle, singular) > GIMBAL_DEG:
        return []
    at = "0° or 180°" if proper else "±90°"
    return [
        (
            "warning",
            "gimbal-lock",
            f"{what}: middle angle {middle:g}° is within {GIMBAL_DEG:g}° of {at} (gimbal "
            "lock: the first and third axes nearly coincide, so small changes of the "
            "rotation need large changes of the angles)",
        )
    ]


def _check_scale(s: np.ndarray, what: str = "") -> list[tuple[str, str, str]]:
    """Zero / negative components of a scale (one (3,) value or (K, 3) keys)."""
    s = np.atleast_2d(np.asarray(s, dtype=np.float64))
    out = []
    if (s == 0).any():
        out.append(
            (
                "warning",
                "singular",
                f"{what}scale has a zero component: the "
                "transform is singular (no inverse; coordinates cannot be expressed in "
                "this frame or below it)",
            )
        )
    neg = (s < 0).sum(axis=-1)
    if (neg > 0).any():
        mirror = bool((neg % 2 == 1).any())
        note = " (a mirror: det < 0)" if mirror else " (an even count: a 180° rotation)"
        code = "mirror" if mirror else "negative-scale"
        out.append(("warning", code, f"negative {what}scale{note}"))
    return out


def _check_op(op: Op, m: Array | XformtreeError) -> list[tuple[str, str, str]]:
    """The findings of one op whose ``matrix()`` is ``m`` (or raised ``m``)."""
    from ..rotation.euler import parse_seq
    from ..rotation.matrix import orthonormal_error
    from ..transform.affine import decompose

    out: list[tuple[str, str, str]] = []
    label = op.label()
    if isinstance(m, XformtreeError):
        e = m
        what = "inverse is undefined" if op.invert else "matrix is undefined"
        return [("error", "singular" if op.invert else "undefined", f"{label}: {what}: {e}")]
    if not np.isfinite(m).all():
        return [("error", "non-finite", f"{label}: its matrix is not finite")]
    kind = op.kind
    if kind.startswith("rotate_") and len(kind) == len("rotate_xyz"):
        order = kind[-3:]
        angles = np.asarray(op.value, dtype=np.float64)  # about X, Y, Z
        out += _gimbal(float(angles["xyz".index(order[1])]), False, label)
    elif kind == "euler":
        seq = parse_seq(str(op.value["seq"]))
        angles = np.asarray(op.value["angles"], dtype=np.float64)
        out += _gimbal(float(angles[1]), seq.proper, label)
    elif kind == "scale":
        out += [(sev, code, f"{label}: {msg}") for sev, code, msg in _check_scale(op.value)]
    elif kind == "shear":
        coeffs = {k: float(v) for k, v in dict(op.value).items() if float(v) != 0.0}
        if coeffs:
            msg = f"{label}: a shear (the axes stop being perpendicular)"
            out.append(("warning", "shear", msg))
    elif kind == "matrix":
        lin = m[:3, :3]
        det = float(np.linalg.det(lin))
        if orthonormal_error(lin) > ORTHONORMAL_TOL:
            try:
                d = decompose(m)
            except XformtreeError:  # a singular matrix (glTF allows one): no decomposition
                d = None
                parts = ["a singular linear part"]
            if d is not None:
                parts = [f"scale ({', '.join(f'{abs(x):.6g}' for x in d.scale)})"]
                if np.abs(d.shear).max() > _SHEAR_TOL:
                    parts.append(f"shear xy, xz, yz ({', '.join(f'{x:.6g}' for x in d.shear)})")
            out.append(
                (
                    "warning",
                    "non-orthonormal",
                    f"{label}: its 3x3 part is not orthonormal (it carries {' and '.join(parts)})",
                )
            )
        if det < 0:
            out.append(("warning", "mirror", f"{label}: det = {det:.6g} < 0 (a mirror)"))
    return out


def _check_matrices(scene: Scene, time: float | None) -> tuple[list[Finding], Array | None]:
    """Non-finite local or world matrices (overflow down the chain), and the locals (None
    when they cannot be computed)."""
    out: list[Finding] = []
    try:
        local = np.asarray(scene.local(time))
        world = np.asarray(scene.world(time))
    except XformtreeError as e:
        return [_finding("error", "undefined", e.message, None, e.file, e.line, e.col)], None
    with np.errstate(all="ignore"):
        bad_local = ~np.isfinite(local).all(axis=(-2, -1))
        bad_world = ~np.isfinite(world).all(axis=(-2, -1)) & ~bad_local
    for i in np.flatnonzero(bad_local).tolist():
        out.append(
            _finding(
                "error",
                "non-finite",
                "local matrix is not finite",
                scene.path(i),
                *_loc(_frame_source(scene, i)),
            )
        )
    first_world = np.flatnonzero(bad_world)
    if first_world.size:
        i = int(first_world[0])
        more = f" (and {first_world.size - 1} frames below)" if first_world.size > 1 else ""
        out.append(
            _finding(
                "error",
                "non-finite",
                f"world matrix is not finite (the product of the chain overflows){more}",
                scene.path(i),
                *_loc(_frame_source(scene, i)),
            )
        )
    return out, local


def _frame_source(scene: Scene, i: int) -> tuple[str, int, int] | None:
    return scene.frame(i).source


def _suspects(scene: Scene, table: OpTable, local: Array | None) -> NDArray[np.int64]:
    """The frames that may have a finding of their own, found with array code: rows the
    table marks opaque or warned, rows with an op value near a finding's threshold (a
    superset: the op-by-op check decides), frames with a non-finite local and keyed
    frames with a scale key <= 0."""
    rows = np.zeros(table.n_rows, dtype=bool)
    for mask in (table.opaque, table.warned):
        if mask is not None:
            rows |= mask
    for g in table.groups:
        rows[g.rows[_suspect_ops(g)]] = True
    frames = table.frames_of(rows).copy()
    if local is None:
        frames[:] = True
    elif len(local):
        with np.errstate(all="ignore"):
            frames |= ~np.isfinite(local.reshape(len(local), 16)).all(axis=1)
    tracks = scene._tracks
    if tracks.n:
        scale = tracks.values["scale"]
        owner = np.repeat(np.arange(tracks.n), tracks.counts)
        bad = owner[~(scale > 0).all(axis=1)]
        frames[scene._keyed[bad]] = True
    return np.flatnonzero(frames)


def _suspect_ops(g: OpGroup) -> NDArray[np.bool_]:
    """The ops of a group that may have a finding (a superset of what ``_check_op`` finds:
    thresholds with a margin; non-finite values always)."""
    v = g.values
    with np.errstate(all="ignore"):
        finite = np.isfinite(v.reshape(len(v), -1)).all(axis=1)
        kind = g.kind
        if kind == "scale":
            return ~finite | ~(v > 0).all(axis=1)
        if kind == "shear":
            return ~finite | (v != 0).any(axis=1)
        if kind.startswith("rotate_") and len(kind) == len("rotate_xyz"):
            return ~finite | _near_lock(v[:, "xyz".index(kind[-2])], np.full(len(v), 90.0))
        if kind == "euler":
            proper = np.zeros(len(v), bool) if g.proper is None else g.proper
            return ~finite | _near_lock(v[:, 1], np.where(proper, 0.0, 90.0))
        if kind == "matrix":
            lin = v[:, :3, :3]
            gram = np.einsum("...ki,...kj->...ij", lin, lin)
            err = np.abs(gram - np.eye(3)).max(axis=(-2, -1))
            # orthonormal => |det| = 1, so det < 0.5 is every mirror among those
            return ~finite | ~(err <= ORTHONORMAL_TOL * 0.999) | ~(np.linalg.det(lin) >= 0.5)
    return np.ones(len(v), dtype=bool)  # a kind without a screen: checked op by op


def _near_lock(middle: Array, singular: Array) -> NDArray[np.bool_]:
    d = np.mod(middle - singular, 180.0)
    return ~(np.minimum(d, 180.0 - d) > GIMBAL_DEG * 1.001)


def _dedupe(found: list[Finding]) -> list[Finding]:
    """One finding per (severity, code, location, message): an op shared by instances of
    one prototype is reported once, naming the first frame and how many more."""
    groups: dict[tuple[Any, ...], list[Finding]] = {}
    for f in found:
        # Without a line (USD: the stage file only), findings of different frames differ.
        who = f.frame if f.line is None else None
        groups.setdefault((f.severity, f.code, f.file, f.line, f.col, f.message, who), []).append(f)
    out = []
    for fs in groups.values():
        f = fs[0]
        if len(fs) > 1 and f.file is not None:
            f = _finding(
                f.severity,
                f.code,
                f"{f.message} (and {len(fs) - 1} more frames instancing it)",
                f.frame,
                f.file,
                f.line,
                f.col,
            )
        out.append(f)
    big = 1 << 62
    out.sort(key=lambda f: (f.file or "\uffff", f.line or big, f.col or big))
    return out
