"""Root mode for glTF: one transform put above every scene's roots, nothing else touched.

Given M (4x4, column vectors), every world matrix W of the file becomes M·W. When no
root is animated and each product M·L of a root's local matrix L is a valid glTF matrix
(decomposable into T·R·S: its linear part has orthogonal columns), the roots' own
transforms are premultiplied; otherwise a new node ``xformtree_root`` holding M is
appended to ``nodes`` (no existing index moves, so skins, animations and extensions that
name nodes stay valid) and becomes each scene's only root. A skinned mesh node's own
transform, which glTF ignores (its joints place it), is left as it is. Meshes, accessors, buffers,
materials, textures, skins, animations, cameras, lights, extensions and extras are
unchanged.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .gltf_doc import GltfDocument
from .gltf_nodes import animated_nodes, local_matrix, node_parents, scene_roots
from .losses import LossLog

__all__ = ["ROOT_NAME", "is_trs_matrix", "matrix_list", "root_edit"]

Array = NDArray[np.float64]
ROOT_NAME = "xformtree_root"


def is_trs_matrix(m: Array, tol: float = 1e-9) -> bool:
    """Whether ``m`` is affine with orthogonal linear columns (T·R·S, as glTF requires)."""
    if not np.allclose(m[3], (0.0, 0.0, 0.0, 1.0), atol=tol, rtol=0):
        return False
    a = m[:3, :3]
    g = a.T @ a
    scale = max(float(np.max(np.abs(np.diag(g)))), 1e-300)
    off = g - np.diag(np.diag(g))
    return bool(np.max(np.abs(off)) <= tol * scale) and abs(np.linalg.det(a)) > 0


def matrix_list(m: Array) -> list[float]:
    """A 4x4 as glTF's 16 column-major numbers."""
    return [float(v) for v in np.asarray(m, dtype=np.float64).T.reshape(16)]


def root_edit(doc: GltfDocument, matrix: Array, log: LossLog) -> None:
    """Apply ``matrix`` above the roots of every scene of ``doc`` (in place)."""
    gltf = doc.gltf
    nodes: list[dict[str, Any]] = gltf.setdefault("nodes", [])
    if np.array_equal(matrix, np.eye(4)):
        log.note("the transform is the identity: the document is unchanged")
        return
    if not is_trs_matrix(matrix, 1e-9):
        log.loss(
            "matrix-not-trs",
            "the transform shears, which a glTF node matrix may not (T·R·S only); "
            "viewers that decompose node matrices will misplace the scene: bake it instead",
        )
    parents = node_parents(gltf)
    roots = sorted(
        {r for scene in scene_roots(gltf) for r in scene}
        | {i for i, p in enumerate(parents) if p == -1}
    )
    animated = animated_nodes(gltf)
    # A skinned mesh node's own transform is ignored (its joints place it): left as it is.
    products = {r: matrix @ local_matrix(nodes[r]) for r in roots if "skin" not in nodes[r]}
    if not any(r in animated for r in products) and all(
        is_trs_matrix(p) for p in products.values()
    ):
        for r, p in products.items():
            node = nodes[r]
            for key in ("translation", "rotation", "scale"):
                node.pop(key, None)
            node["matrix"] = matrix_list(p)
        log.note(f"transform premultiplied into the {len(products)} root node(s)")
        return
    scenes = gltf.get("scenes", [])
    for s, scene in enumerate(scenes):
        children = list(scene.get("nodes", []))
        if not children:
            continue
        taken = [c for c in children if parents[c] != -1]
        if taken:  # a root already moved below another scene's new root
            log.loss(
                "scene-roots-merged",
                f"scene {s} shares root nodes with another scene: both now show the union",
                f"/scenes/{s}",
            )
            scene["nodes"] = [parents[taken[0]]]
            continue
        nodes.append({"name": ROOT_NAME, "matrix": matrix_list(matrix), "children": children})
        new = len(nodes) - 1
        for c in children:
            parents[c] = new
        scene["nodes"] = [new]
    why = "animated" if any(r in animated for r in products) else "not T·R·S after the transform"
    log.note(f"transform held by a new root node '{ROOT_NAME}' (root nodes {why})")
