"""Reading a big USD stage: xformtree.io.usd.read vs pxr's own UsdGeom.XformCache loop.

Run: .venv/bin/python bench/usd.py [--prims 100000] [--repeat 3] [--file out/bench_usd.usdc]

A random tree of ``--prims`` Xform prims (each prim's parent drawn uniformly from the prims
before it, a few roots; translate double3, rotateXYZ float3 and scale float3 ops, as a DCC
exports TRS) is written once to a .usdc (kept at ``--file``, regenerated when its size
differs). Then, each the best of ``--repeat`` runs, each on a freshly opened stage (the
layer is released between runs, so nothing is cached):

- ``open``                ``Usd.Stage.Open``
- ``bare PrimRange``      ``for prim in Usd.PrimRange(root, TraverseInstanceProxies())``
- ``XformCache loop``     that loop calling ``UsdGeom.XformCache.GetLocalToWorldTransform``
                          on every prim (the peer: what a pxr script does)
- ``xformtree``           ``load_usd_scene(file).world()``: open, one traversal with a few
                          pxr calls per prim (type, name, local matrix, reset flag), the
                          batched composition; broken down into its parts

Then (``--instances``, default 1000; 0 to skip) the same open, loop and library timing
on a stage of that many instanceable prims referencing one prototype of ``--prims`` /
``--instances`` prims: xformtree evaluates the prototype once, the loop every instance
proxy.

Ratios printed: xformtree / (open + XformCache loop) (target: <= 0.7), the same
after the open (both pay it once), and per prim in microseconds. World matrices are
cross-checked against the XformCache loop (max |difference|). ``check`` on the same stage
is timed too (target: within 1.5x of load + world). Not a test: the machine is
shared and the numbers are noisy.
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"  # before numpy is imported

import argparse  # noqa: E402
import gc  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from pxr import Gf, Sdf, Usd, UsdGeom  # noqa: E402

from xformtree.io.gcpause import gc_paused  # noqa: E402
from xformtree.io.usd import read as usdscene  # noqa: E402
from xformtree.io.usd.layout import from_gf  # noqa: E402
from xformtree.io.usd.walk import walk_stage  # noqa: E402
from xformtree.scene.check import check_scene  # noqa: E402

ROOTS = 8
OP_ORDER = ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"]


def generate(path: Path, n: int, seed: int = 0) -> None:
    """A random tree of n Xform prims with TRS ops, written with Sdf (fast, no stage)."""
    rng = np.random.default_rng(seed)
    idx = np.arange(n)
    parents = np.where(idx < ROOTS, -1, (rng.random(n) * idx).astype(np.int64))
    t = rng.normal(scale=2.0, size=(n, 3)).tolist()
    r = rng.uniform(-180, 180, size=(n, 3)).tolist()
    s = rng.uniform(0.5, 2.0, size=(n, 3)).tolist()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    layer = Sdf.Layer.CreateNew(str(tmp))
    layer.SetPermissionToEdit(True)
    specs: list[Any] = []
    names = Sdf.ValueTypeNames
    with Sdf.ChangeBlock():
        for i in range(n):
            owner = layer if parents[i] < 0 else specs[parents[i]]
            spec = Sdf.PrimSpec(owner, f"p{i}", Sdf.SpecifierDef, "Xform")
            specs.append(spec)
            Sdf.AttributeSpec(spec, OP_ORDER[0], names.Double3).default = Gf.Vec3d(*t[i])
            Sdf.AttributeSpec(spec, OP_ORDER[1], names.Float3).default = Gf.Vec3f(*r[i])
            Sdf.AttributeSpec(spec, OP_ORDER[2], names.Float3).default = Gf.Vec3f(*s[i])
            Sdf.AttributeSpec(
                spec, "xformOpOrder", names.TokenArray, variability=Sdf.VariabilityUniform
            ).default = OP_ORDER
    layer.Save()
    del layer, specs
    os.replace(tmp, path)
    (path.with_suffix(".n")).write_text(str(n))


def generate_instanced(path: Path, n: int, instances: int, seed: int = 1) -> None:
    """``instances`` instanceable Xforms under /world, each referencing the class /proto: a
    random tree of n // instances Xform prims (TRS ops as in :func:`generate`)."""
    rng = np.random.default_rng(seed)
    k = max(1, n // instances)
    idx = np.arange(k)
    parents = np.where(idx < ROOTS, -1, (rng.random(k) * idx).astype(np.int64))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    layer = Sdf.Layer.CreateNew(str(tmp))
    specs: list[Any] = []
    with Sdf.ChangeBlock():
        proto = Sdf.PrimSpec(layer, "proto", Sdf.SpecifierClass)
        for i in range(k):
            owner = proto if parents[i] < 0 else specs[parents[i]]
            specs.append(Sdf.PrimSpec(owner, f"p{i}", Sdf.SpecifierDef, "Xform"))
            _trs(specs[-1], rng)
        world = Sdf.PrimSpec(layer, "world", Sdf.SpecifierDef, "Xform")
        for i in range(instances):
            spec = Sdf.PrimSpec(world, f"i{i}", Sdf.SpecifierDef, "Xform")
            spec.referenceList.Prepend(Sdf.Reference("", "/proto"))
            spec.instanceable = True
            _trs(spec, rng)
    layer.Save()
    del layer, specs
    os.replace(tmp, path)
    (path.with_suffix(".n")).write_text(f"{n} {instances}")


def _trs(spec: Any, rng: np.random.Generator) -> None:
    names = Sdf.ValueTypeNames
    t, r, s = rng.normal(scale=2.0, size=3), rng.uniform(-180, 180, 3), rng.uniform(0.5, 2, 3)
    Sdf.AttributeSpec(spec, OP_ORDER[0], names.Double3).default = Gf.Vec3d(*t.tolist())
    Sdf.AttributeSpec(spec, OP_ORDER[1], names.Float3).default = Gf.Vec3f(*r.tolist())
    Sdf.AttributeSpec(spec, OP_ORDER[2], names.Float3).default = Gf.Vec3f(*s.tolist())
    Sdf.AttributeSpec(
        spec, "xformOpOrder", names.TokenArray, variability=Sdf.VariabilityUniform
    ).default = OP_ORDER


def release(path: Path) -> None:
    """Drop every reference to the file's layer, so the next open reads it again."""
    gc.collect()
    if Sdf.Layer.Find(str(path)):
        raise RuntimeError(f"{path} is still open: the timing would reuse it")


def xformcache_loop(path: Path) -> tuple[float, float, float, np.ndarray]:
    """(open, bare PrimRange, XformCache loop) seconds and the world matrices (our layout)
    of the pxr script."""
    release(path)
    t0 = time.perf_counter()
    stage = Usd.Stage.Open(str(path))
    t1 = time.perf_counter()
    for _ in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        pass
    t2 = time.perf_counter()
    cache = UsdGeom.XformCache()
    worlds = [
        cache.GetLocalToWorldTransform(p)
        for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies())
    ]
    t3 = time.perf_counter()
    out = np.array(worlds[1:]).transpose(0, 2, 1)  # without the pseudo-root, column vectors
    del stage, cache, worlds
    return t1 - t0, t2 - t1, t3 - t2, out


def library(path: Path) -> tuple[float, np.ndarray]:
    """Seconds of ``load_usd_scene(path).world()`` and the world matrices."""
    release(path)
    t0 = time.perf_counter()
    scene = usdscene.load_usd_scene(path)
    world = scene.world()
    dt = time.perf_counter() - t0
    out = np.array(world)
    del scene, world
    return dt, out


def check(path: Path) -> float:
    """Seconds of ``check_scene(path)`` (load, then every check)."""
    release(path)
    t0 = time.perf_counter()
    check_scene(path)
    dt = time.perf_counter() - t0
    release(path)
    return dt


def breakdown(path: Path) -> dict[str, float]:
    """The library's parts, timed one after the other on one fresh stage."""
    release(path)
    out: dict[str, float] = {}
    t0 = time.perf_counter()
    stage, _ = usdscene._open_stage(str(path))
    out["open"] = time.perf_counter() - t0
    with gc_paused():
        t0 = time.perf_counter()
        (paths, parents, prims, types, mats, resets), _ = walk_stage(stage, str(path))
        out["traversal (pxr calls per prim)"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        local = from_gf(mats)
        out["GfMatrix4d -> numpy, transpose"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        scene = usdscene.UsdScene.from_arrays(paths, parents, local)
        out["Scene (checks, path index)"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        scene.world()
        out["composition (ComposePlan, first call)"] = time.perf_counter() - t0
    del stage, prims, mats, scene
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--prims", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--file", type=Path, default=Path("out/bench_usd.usdc"))
    ap.add_argument("--instances", type=int, default=1000, help="0: no instanced stage")
    args = ap.parse_args()
    path: Path = args.file.resolve()
    n = args.prims
    marker = path.with_suffix(".n")
    if not path.exists() or not marker.exists() or marker.read_text() != str(n):
        t0 = time.perf_counter()
        generate(path, n)
        print(
            f"generated {path} ({n} prims, {path.stat().st_size / 1e6:.1f} MB) in "
            f"{time.perf_counter() - t0:.1f} s"
        )
    print(
        f"{n} Xform prims, TRS ops (translate double3, rotateXYZ float3, scale float3); "
        f"best of {args.repeat}; pxr {Usd.GetVersion()}"
    )

    peer_runs, lib_runs, parts_runs, check_runs = [], [], [], []
    for _ in range(args.repeat):  # interleaved, so both see the same machine load
        peer_runs.append(xformcache_loop(path))
        lib_runs.append(library(path))
        parts_runs.append(breakdown(path))
        check_runs.append(check(path))
    t_open = min(r[0] for r in peer_runs)
    t_bare = min(r[1] for r in peer_runs)
    t_loop = min(r[2] for r in peer_runs)
    t_lib = min(r[0] for r in lib_runs)
    paired = sorted(
        lib[0] / (peer[0] + peer[2]) for lib, peer in zip(lib_runs, peer_runs, strict=True)
    )
    parts = {k: min(p[k] for p in parts_runs) for k in parts_runs[0]}
    want, got = peer_runs[0][3], lib_runs[0][1]
    release(path)

    us = 1e6 / n
    peer = t_open + t_loop
    rows = [
        ("open (Usd.Stage.Open)", t_open),
        ("bare PrimRange", t_bare),
        ("XformCache loop (after open)", t_loop),
        ("open + XformCache loop", peer),
        ("xformtree load_usd_scene + world", t_lib),
    ]
    width = max(len(k) for k in [*(r[0] for r in rows), *parts])
    for name, t in rows:
        print(f"  {name:<{width}}  {t:8.3f} s  {t * us:7.2f} µs/prim")
    print(
        f"ratio xformtree / (open + XformCache loop): {t_lib / peer:.2f} (best runs), "
        f"{paired[len(paired) // 2]:.2f} (median of paired runs)  (target <= 0.7)"
    )
    after = sum(t for k, t in parts.items() if k != "open")
    print(
        f"ratio after the open, xformtree (its parts but the open) / XformCache loop: "
        f"{after / t_loop:.2f}"
    )
    print(f"ratio XformCache loop / bare PrimRange: {t_loop / t_bare:.1f}")
    t_check = min(check_runs)
    check_paired = sorted(c / lib[0] for c, lib in zip(check_runs, lib_runs, strict=True))
    print(
        f"check: {t_check:.3f} s; ratio check / (load_usd_scene + world): {t_check / t_lib:.2f} "
        f"(best runs), {check_paired[len(check_paired) // 2]:.2f} (median of paired runs)  "
        "(target <= 1.5)"
    )
    print("where xformtree's time goes (best of each part):")
    for name, t in parts.items():
        print(f"  {name:<{width}}  {t:8.3f} s  {t * us:7.2f} µs/prim")
    err = float(np.abs(got - want).max() / max(1.0, float(np.abs(want).max())))
    print(f"max |xformtree - XformCache| (relative to the largest entry): {err:.2e}")
    if args.instances > 0:
        instanced(path.with_name(path.stem + "_instanced" + path.suffix), n, args)


def instanced(path: Path, n: int, args: argparse.Namespace) -> None:
    """The same timing on a stage of instances (a prototype's prims read once by xformtree,
    every instance proxy by the XformCache loop)."""
    k = args.instances
    marker = path.with_suffix(".n")
    if not path.exists() or not marker.exists() or marker.read_text() != f"{n} {k}":
        generate_instanced(path, n, k)
    peer_runs, lib_runs = [], []
    for _ in range(args.repeat):
        peer_runs.append(xformcache_loop(path))
        lib_runs.append(library(path))
    t_open = min(r[0] for r in peer_runs)
    t_loop = min(r[2] for r in peer_runs)
    t_lib = min(r[0] for r in lib_runs)
    want, got = peer_runs[0][3], lib_runs[0][1]
    release(path)
    print(
        f"instanced stage: {k} instances of a {n // k}-prim prototype ({len(want)} prims with "
        "the instance proxies)"
    )
    for name, t in (
        ("open (Usd.Stage.Open)", t_open),
        ("XformCache loop (after open)", t_loop),
        ("xformtree load_usd_scene + world", t_lib),
    ):
        print(f"  {name:<34}  {t:8.3f} s")
    print(f"ratio xformtree / (open + XformCache loop): {t_lib / (t_open + t_loop):.2f}")
    err = float(np.abs(got - want).max() / max(1.0, float(np.abs(want).max())))
    print(f"max |xformtree - XformCache| (relative to the largest entry): {err:.2e}")


if __name__ == "__main__":
    main()
