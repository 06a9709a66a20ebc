"""World matrices of big trees: our composition vs a Python loop, trimesh, USD, a matmul floor.

Run: .venv/bin/python bench/compose.py [--sizes 100000 1000000] [--repeat 3] [--usd-max N]
     [--trimesh-sample K] [--no-yaml]

For each size, a random tree is generated in depth-first order (random branching, depth up to
20, random TRS locals), and the world matrices of all frames are computed by:

- ``xformtree``          ``ComposePlan.world`` (level order computed once and reused, as
                         ``Scene.world`` does; locals validated); also the cold call
                         ``world_from_local(parents, local)`` that orders the levels first,
                         and the unchecked compose Scene uses for locals it built itself
- ``python loop``        one ``W[p] @ L[i]`` per node in a Python loop
- ``trimesh``            ``trimesh.scene.transforms.SceneGraph``: one ``update`` per edge,
                         then ``get(node)`` for every node on a fresh graph. Uncached gets
                         are slow (a path walk each), so above ``--trimesh-sample`` nodes a
                         random sample is timed and the total extrapolated (printed as such)
- ``USD XformCache``     an in-memory stage with one ``xformOp:transform`` per Xform prim;
                         ``GetLocalToWorldTransform`` for every prim with a fresh cache
                         (sizes up to ``--usd-max``; building a 1M-prim stage takes minutes)
- ``matmul floor``       one ``np.matmul`` over N stacked 4x4 pairs: the least any batched
                         method can cost

Each timing is the best of ``--repeat`` runs. Ratios are peer / xformtree (> 1: xformtree is
faster) and xformtree / floor (the issue's target: within 3x). Results are cross-checked
(max |difference| printed). Then bench/yaml_load.py's ``run()`` is called if that file exists.
Not a test: the machine is shared and the numbers are noisy.
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"  # before numpy is imported

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from xformtree.scene.compose import ComposePlan, world_from_local  # noqa: E402
from xformtree.transform.ops import trs_matrices  # noqa: E402


def random_tree(n: int, max_depth: int, rng: np.random.Generator) -> np.ndarray:
    """Parents (n,) of a random tree in depth-first order (every parent precedes its child).

    Level sizes follow a bell over depths 1..max_depth; each frame picks a random parent on
    the level above, so branching varies from 0 to dozens of children.
    """
    depth_w = np.exp(-0.5 * ((np.arange(max_depth + 1) - 6) / 4.0) ** 2)
    depth_w[0] = 0
    sizes = np.maximum(1, (depth_w / depth_w.sum() * (n - 1)).astype(np.int64))
    sizes[0] = 1
    sizes[1] += n - sizes.sum()
    starts = np.concatenate([[0], np.cumsum(sizes)])
    bfs_parent = np.full(n, -1, dtype=np.int64)
    for d in range(1, len(sizes)):
        bfs_parent[starts[d] : starts[d + 1]] = np.sort(
            rng.integers(starts[d - 1], starts[d], sizes[d])
        )
    # Depth-first order: sort by the chain of ancestors from the root down (lexsort).
    depth = np.repeat(np.arange(len(sizes)), sizes)
    anc = np.full((n, len(sizes)), -1, dtype=np.int64)
    cur = np.arange(n)
    for k in range(len(sizes)):
        ok = cur >= 0
        anc[ok, depth[ok] - k] = cur[ok]
        cur = np.where(ok, bfs_parent[np.maximum(cur, 0)], -1)
    order = np.lexsort(anc.T[::-1])
    pos = np.empty(n, dtype=np.int64)
    pos[order] = np.arange(n)
    bp = bfs_parent[order]
    return np.where(bp >= 0, pos[np.maximum(bp, 0)], -1)


def random_trs(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 4, 4) TRS locals with pivots: translations ~ ±2, scales 0.8..1.25."""
    q = rng.normal(size=(n, 4))
    return trs_matrices(
        rng.uniform(-2, 2, (n, 3)), q, rng.uniform(0.8, 1.25, (n, 3)), rng.uniform(-1, 1, (n, 3))
    )


def best(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def python_loop(parents: np.ndarray, local: np.ndarray) -> np.ndarray:
    world = np.empty_like(local)
    for i, p in enumerate(parents.tolist()):
        world[i] = local[i] if p < 0 else world[p] @ local[i]
    return world


def trimesh_graph(parents: np.ndarray, local: np.ndarray) -> Any:
    from trimesh.scene.transforms import SceneGraph

    graph = SceneGraph(base_frame="world")
    for i, p in enumerate(parents.tolist()):
        graph.update(frame_to=i, frame_from="world" if p < 0 else p, matrix=local[i])
    return graph


def trimesh_query(graph: Any, nodes: np.ndarray) -> np.ndarray:
    graph._cache.clear()  # every get below is an uncached path walk
    return np.stack([graph.get(int(i))[0] for i in nodes])


def usd_stage(parents: np.ndarray, local: np.ndarray) -> tuple[Any, list[str]]:
    """In-memory stage, authored through Sdf in one change block (fast), one Xform prim per
    frame with ``xformOp:transform`` = the transpose of our matrix (USD row vectors)."""
    from pxr import Gf, Sdf, Usd

    layer = Sdf.Layer.CreateAnonymous("bench.usda")
    specs: list[Any] = []
    paths: list[str] = []
    order = Sdf.ValueTypeNames.TokenArray
    mat = Sdf.ValueTypeNames.Matrix4d
    with Sdf.ChangeBlock():
        for i, p in enumerate(parents.tolist()):
            owner = layer.pseudoRoot if p < 0 else specs[p]
            spec = Sdf.PrimSpec(owner, f"n{i}", Sdf.SpecifierDef, "Xform")
            attr = Sdf.AttributeSpec(spec, "xformOp:transform", mat)
            attr.default = Gf.Matrix4d(local[i].T.tolist())
            ops = Sdf.AttributeSpec(spec, "xformOpOrder", order, variability=Sdf.VariabilityUniform)
            ops.default = ["xformOp:transform"]
            specs.append(spec)
            paths.append(str(spec.path))
    return Usd.Stage.Open(layer), paths


def usd_world(stage: Any, paths: list[str]) -> np.ndarray:
    from pxr import UsdGeom

    cache = UsdGeom.XformCache()
    get = stage.GetPrimAtPath
    return np.stack([np.array(cache.GetLocalToWorldTransform(get(p))).T for p in paths])


def maxdiff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a − b| relative to max(1, |b|) per matrix."""
    scale = np.maximum(1.0, np.abs(b).max(axis=(-2, -1)))[..., None, None]
    return float(np.abs((a - b) / scale).max())


def matmul_floor(n: int, repeat: int, rng: np.random.Generator) -> float:
    """Seconds of one np.matmul over n stacked 4x4 pairs (output allocated, as ours is)."""
    a, b = random_trs(n, rng), random_trs(n, rng)
    return best(lambda: np.matmul(a, b), repeat)[0]


def bench_size(n: int, args: argparse.Namespace, rng: np.random.Generator) -> None:
    repeat = args.repeat
    parents = random_tree(n, 20, rng)
    local = random_trs(n, rng)
    depth = ComposePlan(parents).depths
    inner = int((np.bincount(parents[parents >= 0], minlength=n) > 0).sum())
    print(
        f"\n== {n:,} frames, depth {int(depth.max())}, {inner:,} with children, "
        f"TRS locals; best of {repeat} =="
    )
    t_floor = matmul_floor(n, repeat, rng)
    t_plan, plan = best(lambda: ComposePlan(parents), repeat)
    t_ours, ours = best(lambda: plan.world(local), repeat)
    t_unchecked, _ = best(lambda: plan.world(local, check=False), repeat)
    t_cold, _ = best(lambda: world_from_local(parents, local), repeat)
    rows: list[tuple[str, float, str]] = [
        ("matmul floor (1 np.matmul of N 4x4)", t_floor, ""),
        ("xformtree ComposePlan.world (checked)", t_ours, ""),
        ("xformtree, unchecked (Scene.world)", t_unchecked, ""),
        ("xformtree level ordering (once)", t_plan, ""),
        ("xformtree world_from_local (cold)", t_cold, ""),
    ]
    t_loop, loop = best(lambda: python_loop(parents, local), repeat)
    rows.append(("python loop (W[p] @ L[i] per node)", t_loop, f"diff {maxdiff(ours, loop):.1e}"))
    if n <= args.trimesh_max:
        t_build, graph = best(lambda: trimesh_graph(parents, local), 1)
        k = min(n, args.trimesh_sample)
        nodes = np.arange(n) if k == n else np.sort(rng.choice(n, k, replace=False))
        t_q, got = best(lambda: trimesh_query(graph, nodes), repeat)
        note = f"diff {maxdiff(got, ours[nodes]):.1e}"
        if k < n:
            note += f"; {k:,} gets timed, total extrapolated"
        rows.append(("trimesh SceneGraph: update edges", t_build, "(once)"))
        rows.append(("trimesh SceneGraph: get every node", t_q * n / k, note))
        del graph
    if n <= args.usd_max:
        t_stage, (stage, paths) = best(lambda: usd_stage(parents, local), 1)
        t_usd, usd = best(lambda: usd_world(stage, paths), repeat)
        rows.append(("USD: build the in-memory stage", t_stage, "(once, Sdf API)"))
        rows.append(("USD XformCache GetLocalToWorld", t_usd, f"diff {maxdiff(ours, usd):.1e}"))
        del stage, usd
    for what, t, note in rows:
        print(f"  {what:<40} {t * 1e3:10.1f} ms  {note}")
    print("  ratios:")
    print(f"    xformtree / matmul floor        = {t_ours / t_floor:6.2f}x  (target <= 3x)")
    print(f"    xformtree unchecked / floor     = {t_unchecked / t_floor:6.2f}x")
    print(f"    python loop / xformtree         = {t_loop / t_ours:6.1f}x  (target >= 8x)")
    print(f"    python loop / xformtree (cold)  = {t_loop / t_cold:6.1f}x")
    for what, t, _ in rows:
        peer = {"trimesh SceneGraph: get every node": "trimesh", "USD XformCache": "USD"}
        for key, short in peer.items():
            if what.startswith(key):
                print(f"    {short + ' / xformtree':<31} = {t / t_ours:6.0f}x")


def bench_chain(n: int, repeat: int) -> None:
    """The other shape: one long chain (and a comb, a chain with a leaf on every link)."""
    rng = np.random.default_rng(1)
    print(f"\n== thin shapes, {n:,} levels; best of {repeat} ==")
    for name, parents in (
        ("chain", np.arange(n) - 1),
        ("comb (chain + a leaf per link)", np.r_[np.arange(n) - 1, np.arange(n)]),
    ):
        local = random_trs(len(parents), rng)
        local[:, :3, :3] /= np.cbrt(np.linalg.det(local[:, :3, :3]))[:, None, None]
        t_plan, plan = best(lambda p=parents: ComposePlan(p), repeat)
        t, w = best(lambda lo=local, pl=plan: pl.world(lo), repeat)
        t_loop, ref = best(lambda p=parents, lo=local: python_loop(p, lo), 1)
        print(
            f"  {name:<32} ordering {t_plan * 1e3:7.1f} ms, world {t * 1e3:7.1f} ms "
            f"({t / n * 1e6:.2f} µs/level); python loop {t_loop * 1e3:7.1f} ms; "
            f"diff {maxdiff(w, ref):.1e}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[100_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--trimesh-max", type=int, default=100_000, help="largest size for trimesh")
    ap.add_argument("--trimesh-sample", type=int, default=5_000, help="gets timed per run")
    ap.add_argument("--usd-max", type=int, default=100_000, help="largest size for USD")
    ap.add_argument("--chain", type=int, default=100_000, help="levels of the thin shapes")
    ap.add_argument("--no-yaml", action="store_true", help="skip bench/yaml_load.py")
    args = ap.parse_args()
    print(f"numpy {np.__version__}, OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}")
    rng = np.random.default_rng(2026)
    for n in args.sizes:
        bench_size(n, args, rng)
    if args.chain:
        bench_chain(args.chain, args.repeat)
    yaml_bench = Path(__file__).with_name("yaml_load.py")
    if not args.no_yaml and yaml_bench.exists():
        spec = importlib.util.spec_from_file_location("yaml_load", yaml_bench)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        print()
        try:
            spec.loader.exec_module(module)
            module.run()
        except Exception as e:  # another helper's bench: report, do not hide our results
            print(f"bench/yaml_load.py failed: {type(e).__name__}: {e}")


if __name__ == "__main__":
    main()
