"""What an asset edit could not keep, by name.

A :class:`Loss` is something of the input that the output no longer has or has changed
beyond the requested edit ("quantization of POSITION dropped", "animation frozen at
t=1.5"). A note is information that loses nothing ("file has no mesh"). A report that
lists no loss means the output is the input plus the edit.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import XformtreeError

__all__ = ["ROOT_REFUSED", "EditResult", "Loss", "LossLog", "raise_if_strict"]

#: Why a file that is not glTF or USD has no root mode (only its geometry can be baked).
ROOT_REFUSED = (
    "root mode keeps a glTF or USD file's hierarchy in the same format: this file can only be baked"
)


@dataclass(frozen=True)
class Loss:
    """One named loss: ``code`` (a stable kebab-case word scripts can match), ``message``
    (one sentence for people) and ``where`` (a glTF JSON pointer such as ``/meshes/0`` or
    a USD prim path; empty when it is the whole file)."""

    code: str
    message: str
    where: str = ""

    def __str__(self) -> str:
        return f"{self.where}: {self.message}" if self.where else self.message


@dataclass
class EditResult:
    """What :func:`xformtree.assets.edit_asset` wrote: ``outputs`` (the main file first,
    then side files: buffers, images, in the order they were written), ``losses`` and
    ``notes`` (strings), and the output's ``vertices``, ``faces`` and ``meshes`` (mesh
    primitives or Mesh prims, counted once per placement)."""

    outputs: list[Path] = field(default_factory=list)
    losses: list[Loss] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    vertices: int = 0
    faces: int = 0
    meshes: int = 0

    @property
    def warnings(self) -> list[str]:
        """The losses as report lines (what a batch report's ``warnings`` lists)."""
        return [str(loss) for loss in self.losses]


class LossLog:
    """Collects losses and notes while an edit runs (each distinct one once)."""

    def __init__(self) -> None:
        self.losses: list[Loss] = []
        self.notes: list[str] = []
        self.counts: dict[str, int] = {}

    def loss(self, code: str, message: str, where: str = "") -> None:
        item = Loss(code, message, where)
        if item not in self.losses:
            self.losses.append(item)

    def note(self, message: str) -> None:
        if message not in self.notes:
            self.notes.append(message)


def raise_if_strict(losses: Iterable[Loss], strict: bool, file: str) -> None:
    """XformtreeError naming every loss when ``strict`` and there is any."""
    items = list(losses)
    if strict and items:
        text = "; ".join(str(x) for x in items)
        raise XformtreeError(f"the edit would lose: {text} (strict)", file=file)
