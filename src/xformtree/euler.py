"""``xformtree.euler``, the documented import path: :mod:`xformtree.rotation.euler`."""

from .rotation.euler import *  # noqa: F403
from .rotation.euler import __all__  # noqa: F401
