"""The ops of every frame as arrays: what a reader hands ``check`` so that it inspects
op by op only the frames that may have a finding.

A table has R rows (a reader's own unit: YAML definitions, glTF nodes, USD prims; by
default one per frame) and ``row_of`` maps each frame to its row. Each :class:`OpGroup`
holds the values of every contributing op of one kind (``scale`` (k, 3); ``rotate_<order>``
(k, 3) angles in degrees about X, Y and Z; ``euler`` (k, 3) angles in sequence order with
``proper`` per op; ``shear`` (k, m) coefficients; ``matrix`` (k, 4, 4), column vectors)
and the row of each. Kinds ``check`` finds nothing in (translate, single-axis rotations,
orient) need not be listed: a non-finite value of theirs makes the frame's local matrix
non-finite, which ``check`` sees. Rows whose ops the reader cannot tabulate are
``opaque``, rows whose ``Frame.warnings()`` may say something ``warned``: both are checked
op by op. ``meshes_checked``: the reader's findings already name every missing mesh;
else ``mesh_frames`` lists the frames that have a mesh source (None: any frame may).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["OpGroup", "OpTable"]


@dataclass
class OpGroup:
    """The values of the ops of one kind (see the module docstring), one per op."""

    kind: str
    rows: NDArray[np.int64]
    values: NDArray[np.float64]
    proper: NDArray[np.bool_] | None = None


@dataclass
class OpTable:
    """Every frame's checkable ops as arrays (see the module docstring)."""

    n_rows: int
    row_of: NDArray[np.int64] | None = None
    groups: list[OpGroup] = field(default_factory=list)
    opaque: NDArray[np.bool_] | None = None
    warned: NDArray[np.bool_] | None = None
    meshes_checked: bool = False
    mesh_frames: NDArray[np.int64] | None = None

    def add(
        self, kind: str, rows: ArrayLike, values: ArrayLike, proper: ArrayLike | None = None
    ) -> None:
        """Append a group (rows (k,), values (k, …)); empty groups are dropped."""
        r = np.asarray(rows, dtype=np.int64).reshape(-1)
        if not len(r):
            return
        v = np.asarray(values, dtype=np.float64)
        p = None if proper is None else np.asarray(proper, dtype=bool).reshape(-1)
        self.groups.append(OpGroup(kind, r, v.reshape(len(r), *v.shape[1:]), p))

    def mark(self, which: str, rows: ArrayLike) -> None:
        """Mark rows ``opaque`` or ``warned``."""
        mask = getattr(self, which)
        if mask is None:
            mask = np.zeros(self.n_rows, dtype=bool)
            setattr(self, which, mask)
        mask[np.asarray(rows, dtype=np.int64)] = True

    def frames_of(self, row_mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """A per-row mask as a per-frame mask."""
        return row_mask if self.row_of is None else row_mask[self.row_of]
