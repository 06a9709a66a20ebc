"""Benchmark: OBJ, PLY, STL and OFF baked in place (``edit_asset``) vs re-authored through
the mesh model (``read_mesh_file`` + ``bake`` + ``write_mesh_file``, what batch did before
it kept these files whole), on the same files in one run.

The mesh: an icosphere of 163,842 vertices and 327,680 triangles with UVs, written by
trimesh in each format (PLY and STL in binary and ascii). The transform mirrors
(det < 0), so winding is reversed too. Best of ``--repeat`` runs each, alternating the two paths.

Target: the in-place edit is no slower than re-authoring (ratio <= 1.0) for OBJ, OFF and
the binary formats. Re-authoring writes PLY and STL as binary whatever the input was, so
the ascii rows compare formatting text (which an ascii file keeps) with writing binary:
shown, not targeted. Prints the times and ratios; exits 0 either way.

Usage: python bench/mesh_edit.py [--repeat N]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from xformtree.assets import edit_asset
from xformtree.mesh.bake import bake
from xformtree.mesh.formats import Asset, read_mesh_file, write_mesh_file

MIRROR = np.diag([-2.0, 1.0, 0.5, 1.0])
MIRROR[:3, 3] = (1.0, 2.0, 3.0)


def in_place(src: Path, dst: Path) -> None:
    edit_asset(src, dst, MIRROR)


def re_authored(src: Path, dst: Path) -> None:
    asset = read_mesh_file(src)
    write_mesh_file(Asset([bake(m, MIRROR) for m in asset.meshes]), dst)


def best(fn, src: Path, out: Path, repeat: int) -> float:  # noqa: ANN001
    times = []
    for i in range(repeat):
        dst = out / f"{i}" / src.name
        dst.parent.mkdir(parents=True, exist_ok=True)
        t = time.perf_counter()
        fn(src, dst)
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="xft-bench-edit-"))
    try:
        sphere = trimesh.creation.icosphere(subdivisions=7)
        rng = np.random.default_rng(0)
        sphere.visual = trimesh.visual.TextureVisuals(uv=rng.random((len(sphere.vertices), 2)))
        files = {
            "obj": ("obj", {}),
            "ply (binary)": ("ply", {"encoding": "binary"}),
            "ply (ascii)": ("ply", {"encoding": "ascii"}),
            "stl (binary)": ("stl", {}),
            "stl (ascii)": ("stl_ascii", {}),
            "off": ("off", {}),
        }
        print(f"{'format':14} {'MB':>6} {'in place':>9} {'re-authored':>12} {'ratio':>6}")
        worst = 0.0
        for label, (kind, kw) in files.items():
            ext = "stl" if kind == "stl_ascii" else kind
            src = work / f"{label.split()[0]}_{len(kw)}_{kind}.{ext}"
            sphere.export(src, file_type=kind, **kw)
            a = best(in_place, src, work / "a" / label, args.repeat)
            b = best(re_authored, src, work / "b" / label, args.repeat)
            if "ascii" not in label:
                worst = max(worst, a / b)
            size = src.stat().st_size / 1e6
            print(f"{label:14} {size:6.1f} {a:8.3f}s {b:11.3f}s {a / b:6.2f}")
        verdict = "met" if worst <= 1.0 else "NOT met"
        print(
            f"target: in place <= 1.0x re-authored (binary, OBJ, OFF): {verdict}, worst {worst:.2f}"
        )
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
