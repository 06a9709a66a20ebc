"""Variant selections applied to a stage before it is read.

A selection is ``SET=NAME`` (the variant set SET on every root prim that has it) or
``/prim/path:SET=NAME`` (on that prim). Selections are authored on the stage's session
layer, so the files on disk are never touched; USD recomposes the stage with them.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from ...errors import XformtreeError

__all__ = ["parse_variant", "select_variants"]


def parse_variant(text: str) -> tuple[str | None, str, str]:
    """``(prim path or None, set, name)`` of one selection; XformtreeError when it is not
    ``SET=NAME`` or ``/prim/path:SET=NAME``."""
    where, _, choice = text.rpartition(":") if text.startswith("/") else ("", "", text)
    vset, eq, name = choice.partition("=")
    vset, name = vset.strip(), name.strip()
    if not eq or not vset or not name or (text.startswith("/") and not where):
        raise XformtreeError(
            f"variant selection {text!r}: expected SET=NAME or /prim/path:SET=NAME"
        )
    return (where or None), vset, name


def select_variants(stage: Any, selections: Iterable[str], file: str) -> None:
    """Author each selection (see the module docstring) on ``stage``'s session layer, in
    order. XformtreeError for a prim that does not exist, a set no targeted prim has, or a
    variant name the set does not offer (the message lists the ones it does)."""
    from pxr import Sdf, Usd

    with Usd.EditContext(stage, stage.GetSessionLayer()):
        for text in selections:
            where, vset, name = parse_variant(text)
            if where is None:
                prims = [p for p in stage.GetPseudoRoot().GetChildren() if p.HasVariantSets()]
                prims = [p for p in prims if p.GetVariantSets().HasVariantSet(vset)]
                if not prims:
                    raise XformtreeError(
                        f"variant selection {text!r}: no root prim has a variant set {vset!r}",
                        file=file,
                    )
            else:
                if not Sdf.Path.IsValidPathString(where):
                    raise XformtreeError(f"variant selection {text!r}: not a prim path", file=file)
                prim = stage.GetPrimAtPath(where)
                if not prim or not prim.GetVariantSets().HasVariantSet(vset):
                    what = "no such prim" if not prim else f"it has no variant set {vset!r}"
                    raise XformtreeError(
                        f"variant selection {text!r}: {what}", file=file, prim=where
                    )
                prims = [prim]
            for prim in prims:
                variant_set = prim.GetVariantSets().GetVariantSet(vset)
                names = variant_set.GetVariantNames()
                if name not in names:
                    raise XformtreeError(
                        f"variant selection {text!r}: the set {vset!r} has "
                        f"{', '.join(names) or 'no variants'}",
                        file=file,
                        prim=str(prim.GetPath()),
                    )
                variant_set.SetVariantSelection(name)
