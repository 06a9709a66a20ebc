"""Meshes: the in-memory model, file formats (trimesh, pxr) and baking a 4x4 into a mesh."""
