"""Compare xformtree's world matrices with UsdGeom.XformCache on every stage under folders.

Run: .venv/bin/python scripts/compare_usd.py DIR [DIR ...] [--tolerance 1e-9]

For every .usd/.usda/.usdc/.usdz file below the folders that pxr opens: the world matrix
of every Imageable prim xformtree lists, at the default time and, for a stage with a time
range, at its start, a point between the keys and after its end, against
``XformCache.GetLocalToWorldTransform`` (USD's row-vector layout transposed). A stage that
xformtree refuses is listed with the reason (stages with time rates <= 0 are refused by
design: pxr loops forever on them). Exit status 1 when any matrix differs by more than the
tolerance, relative to the matrix's largest entry.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
from pxr import Usd, UsdGeom

import xformtree
from xformtree.errors import XformtreeError

SUFFIXES = {".usd", ".usda", ".usdc", ".usdz"}


def times_of(stage: Usd.Stage) -> list[float | None]:
    start, end = stage.GetStartTimeCode(), stage.GetEndTimeCode()
    if end <= start:
        return [None]
    return [None, start, (start + end) / 2 + 0.37, end + 3.0]


def worst_difference(stage: Usd.Stage, paths: list[str], worlds: np.ndarray, t: float | None):
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if t is None else Usd.TimeCode(t))
    worst, count = 0.0, 0
    for path, m in zip(paths, worlds, strict=True):
        prim = stage.GetPrimAtPath(path)
        if not prim or not prim.IsA(UsdGeom.Imageable):
            continue  # a PointInstancer instance frame has no prim of its own
        ref = np.array(cache.GetLocalToWorldTransform(prim)).T
        worst = max(worst, float(np.abs(ref - m).max() / max(1.0, np.abs(ref).max())))
        count += 1
    return worst, count


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path)
    ap.add_argument("--tolerance", type=float, default=1e-9)
    args = ap.parse_args()
    files = sorted(p for d in args.folders for p in d.rglob("*") if p.suffix.lower() in SUFFIXES)
    same = differ = refused = unopened = 0
    for f in files:
        try:
            stage = Usd.Stage.Open(str(f))
        except Exception as exc:  # noqa: BLE001 - pxr raises Tf errors of several kinds
            unopened += 1
            print(f"pxr cannot open {f}: {str(exc).strip().splitlines()[0][:120]}")
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                scene = xformtree.load(f)
                paths = scene.paths()
                per_time = [(t, scene.world(t)) for t in times_of(stage)]
        except XformtreeError as exc:
            refused += 1
            print(f"refused {f}: {str(exc)[:160]}")
            continue
        for t, worlds in per_time:
            try:
                worst, count = worst_difference(stage, paths, worlds, t)
            except Exception as exc:  # noqa: BLE001 - the reference itself fails
                unopened += 1
                print(f"XformCache fails on {f} at time {t}: {str(exc).strip()[:120]}")
                continue
            if worst > args.tolerance:
                differ += 1
                print(f"DIFFERS {f} at time {t}: {worst:.3g} over {count} prims")
            else:
                same += 1
    print(
        f"{len(files)} files: {same} (stage, time) pairs equal to XformCache within "
        f"{args.tolerance:g}, {differ} differ, {refused} stages refused, "
        f"{unopened} that pxr cannot open or evaluate"
    )
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
