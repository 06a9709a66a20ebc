"""``xformtree.axis_angle``, the documented import path: :mod:`xformtree.rotation.axis_angle`."""

from .rotation.axis_angle import *  # noqa: F403
from .rotation.axis_angle import __all__  # noqa: F401
