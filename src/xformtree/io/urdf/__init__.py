"""URDF robots: links as frames at a joint configuration, forward kinematics for many
configurations (:func:`xformtree.io.urdf.kinematics.link_poses`), link geometry as meshes."""

from ..registry import register_reader

register_reader(
    "urdf",
    (".urdf",),
    "xformtree.io.urdf.read:load_urdf_scene",
    options=("joints", "package_dirs", "degrees", "strict"),
)
