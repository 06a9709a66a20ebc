"""``xformtree.rotation_matrix``, the documented import path: :mod:`xformtree.rotation.matrix`."""

from .rotation.matrix import *  # noqa: F403
from .rotation.matrix import __all__  # noqa: F401
