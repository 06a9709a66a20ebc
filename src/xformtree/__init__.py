"""xformtree: scene-graph transforms, rotation conversions and transformed meshes.

Conventions: column vectors (p' = M·p), active rotations, quaternions w x y z, angles in
radians unless ``degrees=True``. Importing this package loads no third-party module; numpy
and the rest come with the first call that needs them.

The documented modules: ``xformtree.euler``, ``xformtree.quaternion``,
``xformtree.rotation_matrix``, ``xformtree.axis_angle``, ``xformtree.slerp``,
``xformtree.affine``, ``xformtree.errors``; the package layout is in docs/architecture.md.
"""

from .errors import XformtreeError, XformtreeWarning
from .io.registry import load, readers

__version__ = "0.1.0"
__all__ = ["Finding", "Frame", "Scene", "XformtreeError", "XformtreeWarning", "load", "readers"]

_LAZY = {"Scene", "Frame", "Finding"}


def __getattr__(name: str):  # type: ignore[no-untyped-def]
    if name in _LAZY:
        from .scene import model

        return getattr(model, name)
    raise AttributeError(f"module 'xformtree' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
