"""OpenUSD stages: the reader (every Xformable prim a frame) and the writer. pxr is
imported only when a stage is read or written."""

from ..registry import register_reader

register_reader(
    "usd",
    (".usd", ".usda", ".usdc", ".usdz"),
    "xformtree.io.usd.read:load_usd_scene",
    options=("variants",),
)
