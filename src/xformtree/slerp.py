"""``xformtree.slerp``, the documented import path: :mod:`xformtree.rotation.slerp`."""

from .rotation.slerp import *  # noqa: F403
from .rotation.slerp import __all__  # noqa: F401
