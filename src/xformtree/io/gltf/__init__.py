"""glTF 2.0 scenes (.gltf, .glb): the reader (the nodes of one glTF scene are the frames,
animations sampled in seconds) and the writer. The JSON is read with the standard library
and accessors with numpy; pygltflib is imported only to hand out or write a whole
document."""

from ..registry import register_reader

register_reader(
    "gltf",
    (".gltf", ".glb"),
    "xformtree.io.gltf.read:load_gltf_scene",
    options=("scene", "animation"),
)
