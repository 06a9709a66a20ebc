"""Lossless edits of whole asset files (glTF, USD; OBJ, PLY, STL, OFF baked in place): a
transform put above the roots, or baked into the geometry, with everything else in the file
kept.

Entry point: :func:`edit_asset` (``xformtree.assets.edit``). Every loss a mode cannot
avoid is a named :class:`Loss` in the returned :class:`EditResult`; ``strict=True`` makes
any loss an error before anything is written. Importing this package loads nothing heavy:
pxr is imported only for USD files.
"""

from .losses import EditResult, Loss

__all__ = ["EDITABLE_EXTENSIONS", "EditResult", "Loss", "edit_asset", "plan_losses"]

#: The file extensions :func:`edit_asset` reads and writes (lowercase, with the dot).
EDITABLE_EXTENSIONS = (
    ".gltf", ".glb", ".usd", ".usda", ".usdc", ".usdz", ".obj", ".ply", ".stl", ".off"
)  # fmt: skip


def __getattr__(name: str):  # type: ignore[no-untyped-def]
    if name in ("edit_asset", "plan_losses"):
        from . import edit

        return getattr(edit, name)
    raise AttributeError(f"module 'xformtree.assets' has no attribute {name!r}")
