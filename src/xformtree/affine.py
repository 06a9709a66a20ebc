"""``xformtree.affine``, the documented import path: :mod:`xformtree.transform.affine`."""

from .transform.affine import *  # noqa: F403
from .transform.affine import __all__  # noqa: F401
