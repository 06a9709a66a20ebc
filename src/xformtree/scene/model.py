"""The scene model: frames with USD-like paths, local matrices at a time, world matrices.

Conventions: column vectors, (4, 4) matrices with the translation in ``M[:3, 3]``.
``world(i) = world(parent(i)) · local(i)``: a frame's world matrix maps its local
coordinates to world coordinates. ``relative(A, B) = W_B⁻¹ · W_A`` maps coordinates in
frame A to coordinates in frame B (the world frame cancels out in the middle).

Arrays handed out by :class:`Scene` (locals, worlds) are cached and read-only
(``WRITEABLE = False``, as trimesh's SceneGraph does): copy before editing.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import XformtreeError
from ..transform import affine
from ..transform.keyframes import Track, TrackSet
from ..transform.ops import Op
from .compose import ComposePlan, check_parents
from .findings import Finding, missing_meshes, refuse_missing_meshes
from .matrices import SceneMatrices
from .op_table import OpTable
from .paths import ScenePaths, glob_regex
from .sources import MeshSource

__all__ = [
    "Finding",
    "Frame",
    "PrototypeInfo",
    "Scene",
    "glob_regex",
    "missing_meshes",
    "refuse_missing_meshes",
]

Array = NDArray[np.float64]

#: A dynamic-local provider: ``time -> (indices (k,), locals (k, 4, 4))``, the frames whose
#: local matrices change with time and their locals at that (numeric) time.
DynamicLocals = Callable[[float], tuple[ArrayLike, ArrayLike]]

_META = frozenset(
    {
        "format",
        "time_unit",
        "time_codes_per_second",
        "time_note",
        "default_time",
        "prototypes",
    }
)


@dataclass(frozen=True)
class PrototypeInfo:
    """How a prototype's instances are written: how many of an instance's children come
    from the prototype (they come first) and whether the prototype has the mesh."""

    children: int
    has_mesh: bool


@dataclass
class Frame:
    """One frame of a scene. ``parent`` indexes ``Scene.frames`` (-1 for a root); ``ops``
    describe its local transform (for ``explain``; [] = identity; for a keyed frame, its
    first key): objects with ``label()``, ``matrix()``, ``contributes`` and ``resets``
    (:class:`~xformtree.transform.ops.Op` or a subclass). ``mesh`` is a
    :class:`~xformtree.scene.sources.MeshSource` or None; ``source`` the (file, line, col)
    the frame was authored at; ``form`` how it was authored ("trs", "ops", "keyframes", or
    a reader's own word); ``note`` a comment for writers and people (a pass-through prim).

    Readers whose frames know more override the methods below; consumers call them on
    every frame, whatever its origin.
    """

    path: str
    name: str
    parent: int
    ops: list[Op] = field(default_factory=list)
    track: Track | None = None
    mesh: MeshSource | None = None
    instance_of: str | None = None
    source: tuple[str, int, int] | None = None
    form: str = "trs"
    note: str | None = None

    #: False for a grouping node that cannot carry a transform of its own (USD's Scope):
    #: writers keep it one when its local is the identity.
    xformable = True

    def ops_at(self, time: float | None) -> list[Op]:
        """The ops with their values at ``time`` (static ops: ``ops``)."""
        return self.ops

    def notes(self, time: float | None) -> list[str]:
        """What ``explain`` says about this frame beyond its ops (a reader's semantics)."""
        return [self.note] if self.note else []

    def tree_notes(self, time: float | None) -> list[str]:
        """Short lines ``tree`` shows beside the numbers (a reader's semantics: a URDF
        link's joint); none by default."""
        return []

    def warnings(self) -> list[tuple[str, str, str]]:
        """(severity, code, message) findings of ``check`` that only the reader knows
        (for USD: xformOpOrder oddities)."""
        return []

    @property
    def animated(self) -> bool:
        """Whether the local matrix changes with time."""
        return self.track is not None

    def keyframes(self) -> Track | None:
        """The animation as keyframes (translate, pivot, rotation, scale), exact, or None
        for a static frame; an XformtreeError when keyframes cannot hold it exactly."""
        return self.track


class _LazyFrame(Frame):
    """A Frame whose path is joined from its scene's names on first access (``path=None``
    when built; the Scene it is given to binds it). Readers of deep scenes use it: a chain
    d levels deep would otherwise hold O(d²) characters of paths."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._scene: Scene | None = None
        self._index = -1
        super().__init__(*args, **kwargs)

    @property  # type: ignore[override]
    def path(self) -> str:
        if self._path is None:
            if self._scene is None:
                raise XformtreeError(f"frame {self.name!r} has no path until it is in a Scene")
            self._path = self._scene.path(self._index)
        return self._path

    @path.setter
    def path(self, value: str | None) -> None:
        self._path = value


class Scene(SceneMatrices, ScenePaths):
    """Frames in depth-first order (children in file order) and their static locals.

    ``static_local`` (N, 4, 4) holds the local matrices of the static frames (rows of keyed
    frames are ignored: their tracks are sampled). ``parents`` (N,) int64, -1 for roots.

    What every reader fills (the contract consumers rely on, whatever the format): the
    frames (paths, parents, ops objects, mesh sources, tracks), the static locals, and the
    metadata ``up_axis`` ("Y" or "Z"), ``meters_per_unit``, ``source`` (the scene file),
    ``format`` (the reader's format name), ``time_unit`` (what a time value counts:
    "seconds", "time codes", or None for the file's own numbers), ``time_codes_per_second``
    (USD), ``time_note`` (one line for people), ``default_time`` (what the numbers are for
    when no time is given), ``findings``, and, when the format has
    instancing that writers should keep, ``prototypes`` (name -> :class:`PrototypeInfo`).

    Optional, for readers whose model needs them (USD):

    - ``compose_parents`` (N,): the parent each frame's world matrix is composed from,
      ``world[i] = world[compose_parents[i]] · local[i]``, when it differs from the
      hierarchy parent (USD's ``!resetXformStack!``: -1, the world is the local). Default:
      ``parents``. Paths, ``children`` and ``depths`` always follow ``parents``.
    - ``dynamic``: a provider ``time -> (indices, locals (k, 4, 4))`` called for numeric
      times only; its rows replace the static locals at that time (``time=None`` keeps the
      static locals: for USD, the default time code).
    - ``time_range``: (first, last) reported by ``time_range`` when there are no keyframes.
    - ``projective`` (N,) bool: frames whose locals the reader computed itself and that may
      be projective (last row not ``0 0 0 1``, as USD's transform ops allow) or NaN (a
      local that cannot be computed at a time: ``frame_errors`` says why). Other frames'
      locals are checked finite and affine.
    - ``op_table(time)``: the frames' ops as arrays (:class:`~.op_table.OpTable`), so that
      ``check`` screens them with array code and inspects op by op only the frames that
      may have a finding (``frame(i)``: one of them, without building every frame).
    """

    format: str = ""
    time_unit: str | None = None
    time_codes_per_second: float | None = None
    time_note: str = "the scene file's own time values"
    default_time: str = "default (keyed frames at their first key)"
    prototypes: Mapping[str, PrototypeInfo] | None = None
    _make_frames: Callable[[], Sequence[Frame]] | None = None
    #: ``op_table`` of a plain Scene, set by its reader
    _op_table_of: Callable[[float | None], OpTable | None] | None = None

    def __init__(
        self,
        frames: Sequence[Frame],
        static_local: ArrayLike,
        *,
        up_axis: str = "Y",
        meters_per_unit: float = 1.0,
        source: str | None = None,
        findings: Sequence[Finding] = (),
        compose_parents: ArrayLike | None = None,
        dynamic: DynamicLocals | None = None,
        time_range: tuple[float, float] | None = None,
        **meta: Any,
    ) -> None:
        """``meta``: ``format``, ``time_unit``, ``time_codes_per_second``, ``time_note``,
        ``default_time``,
        ``prototypes`` (see the class docstring)."""
        frames = list(frames)
        n = len(frames)
        parents = np.fromiter((f.parent for f in frames), dtype=np.int64, count=n)
        keyed = [i for i, f in enumerate(frames) if f.track is not None]
        lazy = [f for f in frames if isinstance(f, _LazyFrame) and f._path is None]
        if lazy and len(lazy) != n:
            raise XformtreeError("frames without paths cannot be mixed with frames with paths")
        self._init(
            None if lazy else [f.path for f in frames],
            parents,
            static_local,
            keyed,
            [frames[i].track for i in keyed],  # type: ignore[misc]
            up_axis=up_axis,
            meters_per_unit=meters_per_unit,
            source=source,
            findings=findings,
            compose_parents=compose_parents,
            dynamic=dynamic,
            time_range=time_range,
            names=[f.name for f in frames] if lazy else None,
            **meta,
        )
        for i, f in enumerate(lazy):
            f._scene, f._index = self, i
        self._frames: list[Frame] | None = frames

    def _set_meta(self, **meta: Any) -> None:
        for key, value in meta.items():
            if key not in _META:
                raise TypeError(f"unexpected keyword argument {key!r}")
            setattr(self, key, value)

    def _init(
        self,
        paths: list[str] | None,
        parents: ArrayLike,
        static_local: ArrayLike,
        keyed: list[int],
        tracks: list[Track],
        *,
        up_axis: str,
        meters_per_unit: float,
        source: str | None,
        findings: Sequence[Finding],
        compose_parents: ArrayLike | None = None,
        dynamic: DynamicLocals | None = None,
        time_range: tuple[float, float] | None = None,
        names: list[str] | None = None,
        projective: ArrayLike | None = None,
        take_local: bool = False,
        **meta: Any,
    ) -> None:
        # Paths are kept either as given (``paths``) or as names (``names``, paths=None),
        # joined up the parent chain on demand (see ``path``).
        self._path_list = paths
        self._names = names
        self._parent_list: list[int] | None = None  # parents as a list, for path()
        n = len(paths) if paths is not None else len(names or ())
        if up_axis not in ("Y", "Z"):
            raise XformtreeError(f"up_axis {up_axis!r}: expected Y or Z")
        mpu = float(meters_per_unit)
        if not (np.isfinite(mpu) and mpu > 0):
            raise XformtreeError(f"meters_per_unit {meters_per_unit!r}: expected a number > 0")
        self.up_axis = up_axis
        self.meters_per_unit = mpu
        self.source = source
        self._set_meta(**meta)
        self.findings: list[Finding] = list(findings)
        self.parents = check_parents(parents)
        if len(self.parents) != n:
            raise XformtreeError(f"expected {n} parents, got {len(self.parents)}")
        if take_local and type(static_local) is np.ndarray and static_local.dtype == np.float64:
            local = static_local  # the caller's, given up (from_names)
        else:
            local = np.array(static_local, dtype=np.float64)  # our own copy
        if local.shape != (n, 4, 4):
            raise XformtreeError(f"expected `static_local` of shape ({n}, 4, 4), got {local.shape}")
        self._keyed = np.asarray(keyed, dtype=np.int64)
        self._tracks = TrackSet(tracks)
        if len(self._keyed):
            local[self._keyed] = np.eye(4)
        free = np.zeros(n, dtype=bool) if projective is None else np.array(projective, bool)
        if free.shape != (n,):
            raise XformtreeError(f"expected `projective` of shape ({n},), got {free.shape}")
        free.flags.writeable = False
        self.projective = free
        checked = np.flatnonzero(~free) if free.any() else None
        if n:
            try:
                affine.check_affine(
                    local if checked is None else local[checked], "static local matrix"
                )
            except XformtreeError as e:
                i = e.index if e.index is None or checked is None else int(checked[e.index])
                where = "" if i is None else f"frame {self.path(i)}: "
                raise XformtreeError(where + e.message, index=i) from e
        local.flags.writeable = False
        self._static = local
        self._plan: ComposePlan | None = None
        if n and not (self.parents < np.arange(n)).all():
            self._plan = self._make_plan()  # parents after children: find cycles now
        self.compose_parents = self.parents
        self._compose_plan: ComposePlan | None = None
        if compose_parents is not None:
            cp = np.array(check_parents(compose_parents))  # our own copy
            if len(cp) != n:
                raise XformtreeError(f"expected {n} compose parents, got {len(cp)}")
            if not np.array_equal(cp, self.parents):
                cp.flags.writeable = False
                self.compose_parents = cp
                self._compose_plan = ComposePlan(cp)
        self._dynamic = dynamic
        self._time_range = (
            None if time_range is None else (float(time_range[0]), float(time_range[1]))
        )
        self._index: dict[str, int] | None = None
        self._child_index: dict[tuple[int, str], int] | None = None
        self._name_index: dict[str, int] | None = None
        if paths is not None:
            self._index = {p: i for i, p in enumerate(paths)}
            if len(self._index) != n:
                self._duplicate(paths, lambda i: paths[i])
        else:
            assert names is not None
            unique = dict(zip(names, range(n), strict=True))
            if len(unique) == n:  # every name once: found by name, its parent checked
                self._name_index = unique
            else:
                keys = list(zip(self.parents.tolist(), names, strict=True))
                self._child_index = dict(zip(keys, range(n), strict=True))
                if len(self._child_index) != n:
                    self._duplicate(keys, self.path)
        self._children: tuple[NDArray[np.int64], NDArray[np.int64]] | None = None
        self._local_cache: dict[Any, Array] = {}
        self._world_cache: dict[Any, Array] = {}
        self._frames = None

    @staticmethod
    def _duplicate(keys: Sequence[Any], path_of: Callable[[int], str]) -> None:
        seen: set[Any] = set()
        for i, k in enumerate(keys):
            if k in seen:
                raise XformtreeError(f"two frames have the path {path_of(i)}")
            seen.add(k)

    @classmethod
    def from_names(
        cls,
        names: Sequence[str],
        parents: ArrayLike,
        static_local: ArrayLike,
        *,
        keyed: Mapping[int, Track],
        make_frames: Callable[[], Sequence[Frame]],
        **kwargs: Any,
    ) -> Scene:
        """A scene of frame names (paths joined up the parents on demand), parents,
        static locals and the tracks of the keyed frames (index -> track), whose Frame
        objects are made by ``make_frames()`` on first access to ``frames`` (a reader's
        frames without paths, :class:`_LazyFrame`, with the same names, parents and
        tracks). Keyword arguments as for the constructor. A float64 ``static_local``
        array is the scene's from then on (not copied: the caller must not change it)."""
        scene = cls.__new__(cls)
        idx = sorted(keyed)
        scene._init(
            None,
            parents,
            static_local,
            idx,
            [keyed[i] for i in idx],
            up_axis=kwargs.pop("up_axis", "Y"),
            meters_per_unit=kwargs.pop("meters_per_unit", 1.0),
            source=kwargs.pop("source", None),
            findings=kwargs.pop("findings", ()),
            names=list(names),
            take_local=True,
            **kwargs,
        )
        scene._make_frames = make_frames
        return scene

    @classmethod
    def from_arrays(
        cls, paths: Sequence[str], parents: ArrayLike, local: ArrayLike, **kwargs: Any
    ) -> Scene:
        """A static scene from paths (N,), parent indices (N,) (-1 for roots, any order)
        and local matrices (N, 4, 4). Frames keep the given order; each frame's ops are one
        ``matrix`` op, form "ops" (built on first access to ``frames``). Paths are taken as given
        (unique, ``/``-separated); keyword arguments as for the constructor."""
        scene = cls.__new__(cls)
        paths = [p if p.startswith("/") else "/" + p for p in paths]
        scene._init(
            paths,
            parents,
            local,
            [],
            [],
            up_axis=kwargs.pop("up_axis", "Y"),
            meters_per_unit=kwargs.pop("meters_per_unit", 1.0),
            source=kwargs.pop("source", None),
            findings=kwargs.pop("findings", ()),
            **kwargs,
        )
        return scene

    # ---- frames and paths ------------------------------------------------------------------

    @property
    def frames(self) -> list[Frame]:
        """The frames, depth-first (as given to from_arrays)."""
        if self._frames is None and self._make_frames is not None:
            frames = list(self._make_frames())
            if len(frames) != len(self):
                raise XformtreeError(f"expected {len(self)} frames, got {len(frames)}")
            for i, f in enumerate(frames):
                if isinstance(f, _LazyFrame):
                    f._scene, f._index = self, i
            self._frames, self._make_frames = frames, None
        if self._frames is None:
            static, parents = self._static, self.parents.tolist()
            self._frames = [
                Frame(
                    path=p,
                    name=p.rsplit("/", 1)[-1],
                    parent=parents[i],
                    ops=[Op("matrix", tuple(map(tuple, static[i].tolist())))],
                    form="ops",
                )
                for i, p in enumerate(self._paths)
            ]
        return self._frames

    def frame(self, i: int) -> Frame:
        """Frame ``i`` (``frames[i]``; a reader whose frames cost much to build may make
        just this one)."""
        return self.frames[i]

    def __iter__(self) -> Iterator[Frame]:
        return iter(self.frames)

    def __repr__(self) -> str:
        src = f" from {self.source}" if self.source else ""
        return f"<Scene{src}: {len(self)} frames>"

    @property
    def depths(self) -> NDArray[np.int64]:
        """Depth of every frame (roots 0), read-only."""
        d = self._get_plan().depths
        d.flags.writeable = False
        return d

    @property
    def time_range(self) -> tuple[float, float] | None:
        """(first, last) key time over all keyframes (else the reader's ``time_range``);
        None for a static scene."""
        keyed = self._tracks.time_range
        return keyed if keyed is not None else self._time_range

    def input_files(self) -> list[str]:
        """Every file the scene reads, each once, in a stable order: the scene file, the
        files of its mesh sources, and whatever else its reader opened (USD's layers)."""
        files = [self.source] if self.source else []
        files += self._reader_files()
        seen: set[int] = set()
        for f in self.frames:
            m = f.mesh
            if m is not None and id(m) not in seen:
                seen.add(id(m))
                if m.file is not None:
                    files.append(m.file)
        return list(dict.fromkeys(files))

    def _reader_files(self) -> list[str]:
        """Files the reader opened besides the scene file (a reader's override)."""
        return []

    def frame_ids(self) -> dict[str, NDArray[np.int64]]:
        """Identifiers the file format gives frames besides their paths, each an (N,) array
        with -1 where a frame has none (glTF: ``{"node": node index}``); JSON outputs carry
        them. A reader's override; {} by default."""
        return {}

    def op_table(self, time: float | None = None) -> OpTable | None:
        """Every frame's ops at ``time`` as arrays, for ``check`` (a reader's override; see
        :mod:`xformtree.scene.op_table`). None: ``check`` inspects every frame op by op."""
        return None if self._op_table_of is None else self._op_table_of(time)
