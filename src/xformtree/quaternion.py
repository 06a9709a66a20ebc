"""``xformtree.quaternion``, the documented import path: :mod:`xformtree.rotation.quaternion`."""

from .rotation.quaternion import *  # noqa: F403
from .rotation.quaternion import __all__  # noqa: F401
