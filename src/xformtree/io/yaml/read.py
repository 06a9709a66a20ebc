"""The YAML scene reader: a parsed :class:`~xformtree.io.yaml.parser.YamlDoc` -> :class:`Scene`.

The format is the reference's "YAML scenes". Conventions: column vectors; a TRS frame's local
matrix is M = T(translate)·T(pivot)·R·S·T(-pivot) (USD's XformCommonAPI order), an ``ops``
frame's is M = ops[0]·ops[1]·…·ops[n-1] (USD's xformOpOrder); every angle in the file is
in degrees; quaternions are w x y z. ``rotate: [x, y, z]`` is always the angles about X, Y
and Z, ``rotate_order`` (default ``xyz``, as USD's rotateXYZ) says which is applied first.

Errors are :class:`XformtreeError` located ``FILE:LINE:COL`` at the offending value (a
list's element; a duplicate at its second occurrence; a cycle at one member, all members
listed). Missing mesh files and non-unit quaternions or axes as authored (normalized here)
are :attr:`Scene.findings`, not errors.

Speed: one pass over the parsed data collects the TRS numbers of every frame and key into
lists; the numbers are then checked and turned into quaternions and matrices with array
operations (one :func:`~xformtree.transform.ops.trs_matrices` call, rotations grouped by form).
Source locations (``Frame.source``, ``Op.source``) are computed on first use: on yamlio's
fast path a location costs a second parse of the text, which a load that reports nothing
never pays. Everything is iterative (explicit stacks): no recursion limit on nesting depth
or chain length. Frame paths are not built at load time: the Scene keeps the names and
joins a path up the parent chain when asked (a chain d levels deep would hold O(d²)
characters of paths: ~3·10^10 for 100,000 levels).

Big flat scenes: :func:`load_yaml_scene` first tries :mod:`.columns`, which reads the
regular TRS items of the top-level ``frames`` list straight into arrays (and its regular
``ops`` and ``keyframes`` items into op and key tables, :mod:`.column_items`) and leaves
the rest of the document to the YAML loader; the reader takes those rows as whole columns
(:mod:`.rows`: no record per row when no entry has a ``parent:``; one record per ops or
keyframes item, whose ops are made when asked for). The Scene is the same
either way; anything the reader would refuse there is reported by reading the whole text
as usual (errors and their locations are the exact reader's).

The reader's parts, one module each (mixed into :class:`_Reader`, sharing the state of
:class:`~.records._ReaderBase`): :mod:`.rows` (columns of regular items), :mod:`.schema`
(keys, names, single values), :mod:`.entries` and :mod:`.trs` (frame entries and their
TRS keys), :mod:`.op_lists`, :mod:`.prototypes` (instancing, prototype cycles),
:mod:`.parents` (flat ``parent:`` references), :mod:`.evaluate` (numbers -> matrices)
and :mod:`.findings`.
"""

from __future__ import annotations

import os
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import XformtreeError
from ...mesh.sources import FileMeshSource
from ...scene.model import Frame, Scene, _LazyFrame
from ...transform.keyframes import Track
from ...transform.ops import Op
from ..gcpause import gc_paused
from .columns import scan
from .entries import _Entries
from .evaluate import _Evaluation
from .findings import _Findings, _OpTables
from .op_lists import _OpLists
from .parents import _Parents
from .parser import YamlDoc, load_yaml, read_source
from .prototypes import _Prototypes
from .records import _Where
from .rows import RowsDeclined, _Rows
from .schema import (
    _NO,
    _ROOT_KEYS,
    MAX_FRAMES,
    NAME_PATTERN,
    UNIT_TOL,
    _describe,
    _unknown_key_message,
)

__all__ = ["MAX_FRAMES", "NAME_PATTERN", "UNIT_TOL", "load_yaml_scene", "scene_from_yaml"]


class _Reader(_Rows, _Entries, _OpLists, _Prototypes, _Parents, _Evaluation, _Findings, _OpTables):
    """One load: structure (entries, prototypes, parents), numbers -> matrices, then the
    frames in output order."""

    def read(self, *, drop_data: bool = False) -> Scene:
        """The whole load: structure, then numbers -> matrices; the Frame objects (and
        their ops) are made when the scene's frames are first asked for (a world matrix
        needs the parents and locals only).
        ``drop_data``: the document is the reader's own, its data is not needed after the
        structure pass (freed before the matrices and frames are made)."""
        lists = self.structure()
        # as arrays: a million frames' ints as Python objects would take ~70 MB
        def_of = np.asarray(lists[0], dtype=np.int64)
        parents = np.asarray(lists[1], dtype=np.int64)
        del lists
        if drop_data:
            self.doc.drop_data()
        static_local, tracks = self._evaluate(def_of)
        defs = self.defs
        if tracks:
            keyed = np.flatnonzero(np.isin(def_of, np.fromiter(tracks, dtype=np.int64))).tolist()
        else:
            keyed = []

        def make_frames() -> list[Frame]:  # on first use of scene.frames
            with gc_paused(promote=True):
                return self._frames(def_of.tolist(), parents.tolist(), self._def_ops(), tracks)

        names = [rec.name for rec in defs]
        if self.n_virtual:
            names += self.rows.names
        scene = Scene.from_names(
            [names[d] for d in def_of.tolist()],
            parents,
            static_local,
            keyed={i: tracks[int(def_of[i])] for i in keyed},
            make_frames=make_frames,
            up_axis=self.up_axis,
            meters_per_unit=self.meters_per_unit,
            source=self.file,
        )
        del names, static_local
        scene.findings = self._findings(scene, def_of)  # paths of the frames concerned only
        scene._op_table_of = lambda time: self._op_table(def_of)  # for check
        self.locator.freeze(self.defs)
        if self.n_virtual:
            self.locator.add_rows(self.rows.index)
        return scene

    def structure(self) -> tuple[list[int], list[int]]:
        """Validate the document and resolve the tree (no matrices, no paths yet): the def
        of each output frame in depth-first order, and the index of its parent."""
        data = self.doc.data
        if type(data) is not dict:
            raise self._at(
                (),
                f"the document: found {_describe(data)}, expected a mapping "
                f"with keys {', '.join(_ROOT_KEYS)}",
            )
        for k in data:
            if k not in _ROOT_KEYS:
                raise self._at((k,), _unknown_key_message(k, _ROOT_KEYS, "the document"), key=True)
        version = data.get("xformtree", 1)
        if type(version) is not int or version != 1:
            raise self._at(
                ("xformtree",), f"xformtree: found schema version {_describe(version)}, expected 1"
            )
        up_axis = data.get("up_axis", "Y")
        if up_axis not in ("Y", "Z") or type(up_axis) is not str:
            raise self._at(("up_axis",), f"up_axis: found {_describe(up_axis)}, expected Y or Z")
        mpu = data.get("meters_per_unit", 1.0)
        mpu_f = self._num(mpu, ("meters_per_unit",), "meters_per_unit")
        if not mpu_f > 0:
            raise self._at(
                ("meters_per_unit",),
                f"meters_per_unit: found {_describe(mpu)}, expected a number > 0",
            )
        if "frames" not in data:
            raise self._at(
                (),
                "the document has no `frames`: expected a list of frames "
                "(`frames: []` for an empty scene)",
            )
        frames = data["frames"]
        if type(frames) is not list:
            raise self._at(
                ("frames",), f"frames: found {_describe(frames)}, expected a list of frames"
            )

        self.interpolation = self._interpolation(data, None)
        self._read_prototypes(data.get("prototypes", _NO))
        if self.rows is not None:
            n_authored = self._read_frames_rows(frames, self.rows)
        else:
            n_authored = self._read_entries(frames, ("frames",), None, top=True)
        for p in self.protos.values():
            base = ("prototypes", p.name, "children")
            first = len(self.defs)
            self._read_entries(
                data["prototypes"][p.name].get("children", []), base, p.name, top=False
            )
            p.kids = [d for d in range(first, len(self.defs)) if self.defs[d].up < 0]
        if self.rows is not None and self.row_virtual:
            self.row_def0 = len(self.defs)
            self.n_virtual = self.rows.n
        self._check_prototype_graph(n_authored)
        roots: list[Any] = self._resolve_parents(n_authored)
        if self.n_virtual:  # no `parent:` anywhere: the top-level items are the roots
            d0 = self.row_def0
            roots = [
                range(d0 + x.start, d0 + x.stop) if type(x) is range else x for x in self.top_items
            ]
        self.up_axis = up_axis
        self.meters_per_unit = mpu_f
        return self._order(roots)

    def _children(self, d: int) -> list[int]:
        """Children of def ``d`` in output order: the prototype's, nested, then flat ones."""
        rec = self.defs[d]
        inst = rec.instance
        if inst is None and not rec.flat:
            return rec.kids
        out = (list(self.protos[inst].kids) if inst is not None else []) + list(rec.kids)
        out += rec.flat or []
        if len(out) > 1:
            self._check_unique(out, f"`{rec.name}`")
        return out

    def _check_unique(self, kids: list[int], owner: str) -> None:
        seen: dict[str, int] = {}
        for k in kids:
            name = self.defs[k].name
            first = seen.get(name)
            if first is not None:
                line, col = self.doc.loc(self._yp(first) + ("name",))
                place = "the top-level frames" if owner == "" else f"the children of {owner}"
                raise self._err(
                    k,
                    ("name",),
                    f"duplicate name `{name}` among {place} (first at "
                    f"{line}:{col}): expected names unique among siblings",
                )
            seen[name] = k

    def _order(self, roots: list[int]) -> tuple[list[int], list[int]]:
        """Output order, depth-first from the roots (explicit stack): the def of each frame
        and its parent's index. Sibling names are checked here, where each frame's children
        are put together (the prototype's, its nested ones, then flat ones)."""
        defs = self.defs
        def_of: list[int] = []
        parents: list[int] = []
        first_out = np.full(len(defs) + self.n_virtual, -1, dtype=np.int64)
        kids_of: dict[int, list[int]] = {}
        if self.n_virtual:
            # every root a frame without children (no `parent:` anywhere: no flat ones):
            # the frames are the roots, whose names the Scene checks unique (a duplicate
            # is its error, and the whole text's reading then reports it where it is)
            if all(
                type(r) is range or not defs[r].kids and defs[r].instance is None for r in roots
            ):
                order = np.fromiter(
                    chain.from_iterable(r if type(r) is range else (r,) for r in roots),
                    dtype=np.int64,
                )
                first_out[order] = np.arange(len(order))
                self.first_out = first_out
                return order, np.full(len(order), -1, dtype=np.int64)  # type: ignore[return-value]
            self._check_unique_rows(roots)
            runs = roots
        else:
            self._check_unique(roots, "")
            runs = [roots]
        stack: list[tuple[int, int]] = []
        for run in runs:
            if type(run) is range:  # virtual rows: roots without children
                i = len(def_of)
                def_of.extend(run)
                parents.extend([-1] * len(run))
                first_out[run.start : run.stop] = np.arange(i, i + len(run))
                continue
            if type(run) is list:
                stack.extend((r, -1) for r in reversed(run))
            else:
                stack.append((run, -1))
            self._order_from(stack, def_of, parents, first_out, kids_of)
        self.first_out = first_out
        return def_of, parents

    def _check_unique_rows(self, roots: list[Any]) -> None:
        """Top-level names unique, virtual rows among them (a duplicate is reported by the
        reading of the whole text)."""
        names = [self.defs[r].name for r in roots if type(r) is not range]
        n = len(names) + self.n_virtual
        if len(set(names).union(self.rows.names)) != n:
            raise RowsDeclined("duplicate top-level names")

    def _order_from(
        self,
        stack: list[tuple[int, int]],
        def_of: list[int],
        parents: list[int],
        first_out: np.ndarray,
        kids_of: dict[int, list[int]],
    ) -> None:
        defs = self.defs
        protos = self.protos
        while stack:
            d, parent = stack.pop()
            i = len(def_of)
            def_of.append(d)
            parents.append(parent)
            if first_out[d] < 0:
                first_out[d] = i
            rec = defs[d]
            inst = rec.instance
            if inst is None and not rec.flat:
                kids = rec.kids
            else:
                if inst is not None and protos[inst].first_use < 0:
                    protos[inst].first_use = i
                kids = kids_of.get(d)  # type: ignore[assignment]
                if kids is None:
                    kids = kids_of[d] = self._children(d)
            for k in reversed(kids):
                stack.append((k, i))

    def _frames(
        self,
        def_of: list[int],
        parents: list[int],
        def_ops: list[list[Op]],
        tracks: dict[int, Track],
    ) -> list[Frame]:
        """The Frame objects, without paths (the Scene joins them from the names)."""
        defs = self.defs
        protos = self.protos
        locator = self.locator
        frame_mesh = self._frame_mesh
        self._mesh_sources = FileMeshSource.per_file()
        sources: dict[int, _Where] = {}
        frames: list[Frame] = []
        row_rec = self._virtual_row if self.n_virtual else None
        for i, d in enumerate(def_of):
            rec = defs[d] if row_rec is None or d < self.row_def0 else row_rec(d)
            src = sources.get(d)
            if src is None:
                src = sources[d] = _Where(locator, d, ())
            inst = rec.instance
            mesh = rec.mesh
            if mesh is None and inst is not None:
                mesh = protos[inst].mesh
            frames.append(
                _LazyFrame(
                    None,
                    rec.name,
                    parents[i],
                    list(def_ops[d]),
                    tracks.get(d),
                    None if mesh is None else frame_mesh(mesh),
                    inst,
                    src,  # type: ignore[arg-type]
                    rec.form,
                )
            )
        return frames

    def _frame_mesh(self, mesh: str) -> Any:
        """A frame's mesh source for the mesh file ``mesh`` as written: the path joined to
        the YAML file's folder, one source per file (the one place frames get their mesh)."""
        return self._mesh_sources(self._mesh_path(mesh))

    def _mesh_path(self, mesh: str) -> str:
        """``mesh`` (as written) joined to the YAML file's folder, one string per path."""
        full = self.mesh_paths.get(mesh)
        if full is None:
            full = self.mesh_paths[mesh] = os.path.join(self.base_dir, mesh)
        return full


# --------------------------------------------------------------------------------------------
# public API


def scene_from_yaml(doc: YamlDoc, base_dir: str | os.PathLike[str]) -> Scene:
    """The scene a parsed YAML document describes (docs/reference.md "YAML scenes").

    ``base_dir`` is the folder mesh paths are relative to (the YAML file's folder). Raises
    XformtreeError located in the document for anything docs/reference.md calls an error; missing
    mesh files and non-unit quaternions or axes as authored are ``Scene.findings``.
    """
    return _read(doc, base_dir, drop_data=False)


def _read(
    doc: YamlDoc, base_dir: str | os.PathLike[str], *, drop_data: bool, rows: Any = None
) -> Scene:
    # The load makes millions of small objects and no reference cycles: the cyclic
    # collector would only rescan the parsed document over and over.
    with gc_paused(promote=True):
        reader = _Reader(doc, Path(base_dir))
        reader.rows = rows
        return reader.read(drop_data=drop_data)


def load_yaml_scene(path: str | os.PathLike[str]) -> Scene:
    """Read a YAML scene file; mesh paths in it are relative to its folder.

    A big scene whose ``frames`` items are mostly regular TRS mappings has those read
    straight into arrays (:mod:`.columns`); the Scene is the same. Anything that would be
    an error there is reported by reading the whole text as usual."""
    name = os.fspath(path)
    src = read_source(path)
    base = Path(path).parent
    with gc_paused(promote=True):
        rows = scan(src, name)
    if rows is not None:
        data, rows.data = rows.data, None
        doc = YamlDoc(data, name, loader="columns", src=src)
        del data
        try:
            return _read(doc, base, drop_data=True, rows=rows)
        except (XformtreeError, RowsDeclined):
            pass  # the whole text's reading says what is wrong, as it always does
        del doc, rows
    return _read(load_yaml(src, name), base, drop_data=True)
