"""Benchmark: baking transforms into meshes, and `xft batch`, against peers in one run.

1. Baking a 1M- and a 10M-vertex mesh (2 faces per vertex, float64) with xformtree.mesh.bake
   vs trimesh's ``Trimesh.apply_transform`` (without cached normals, with cached vertex
   normals, and with a mirror that flips the winding) and vs the memory bound: a numpy copy
   of the same arrays (vertices + normals, + faces when the winding flips).
2. ``xft batch`` of 200 small meshes (glb -> glb) with ``-j 1`` vs ``-j 2``: the real
   console command (wall clock, start-up included) and ``run_batch`` in process.
   The console ratio is bounded by the start-up both runs pay (interpreter, click, and
   trimesh's import, which pulls in scipy): measured here as ``xft batch`` of one file (S),
   it gives the ceiling T1 / (S + (T1 - S) / 2) of a perfect 2x on the rest of the run.
3. Per-file overhead of the batch machinery (in-process, ``jobs=1``: read, bake, atomic
   write, outputs flushed to the disk in groups, report entry) vs a bare trimesh loop
   (load, apply_transform, export, plain write, no flush) over the same files.

Targets: bake with normals >= 2x faster than trimesh's apply_transform with
normals; within 5x of the copy bound; -j 2 >= 1.6x faster than -j 1; per-file overhead
< 20% over the bare loop. Prints the measured times and ratios; exits 0 either way.

Usage: python bench/meshes.py [--quick]   (--quick: 1M only, 60 files)
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh

from xformtree.jobs.batch import BatchTransform, plan_batch, run_batch
from xformtree.mesh.bake import bake
from xformtree.mesh.formats import Mesh

SHIM = (
    "import sys; from xformtree_cli.main import COMMANDS, main; "
    "COMMANDS.setdefault('batch', ('xformtree_cli.commands.batch:batch', 'batch')); "
    "sys.argv[0] = 'xft'; main()"
)


def best(fn: Callable[[], object], repeat: int, setup: Callable[[], object] | None = None) -> float:
    """Best wall time of ``repeat`` runs (setup, untimed, before each)."""
    times = []
    for _ in range(repeat):
        arg = setup() if setup is not None else None
        t0 = time.perf_counter()
        fn() if arg is None else fn(arg)  # type: ignore[call-arg]
        times.append(time.perf_counter() - t0)
    return min(times)


def random_mesh(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    nrm = v / np.linalg.norm(v, axis=1, keepdims=True)
    f = rng.integers(0, n, size=(2 * n, 3), dtype=np.int64)
    return v, nrm, f


def bench_bake(n: int, repeat: int) -> None:
    v, nrm, f = random_mesh(n)
    rot = trimesh.transformations.rotation_matrix(0.7, [1, 2, 3])
    m = rot @ np.diag([2.0, 3.0, 0.5, 1.0])
    m[:3, 3] = [1, 2, 3]
    mirror = m @ np.diag([-1.0, 1.0, 1.0, 1.0])
    mesh = Mesh("m", v, np.full(len(f), 3), f.reshape(-1), normals=nrm)

    def fresh(normals: bool) -> Callable[[], trimesh.Trimesh]:
        def make() -> trimesh.Trimesh:
            tm = trimesh.Trimesh(v.copy(), f.copy(), process=False, validate=False)
            if normals:
                tm.vertex_normals = nrm.copy()
            tm._cache.verify()  # trimesh's array hashes computed outside the timing (fairer)
            return tm

        return make

    t_tm = best(lambda tm: tm.apply_transform(m), repeat, fresh(False))
    t_tm_n = best(lambda tm: tm.apply_transform(m), repeat, fresh(True))
    t_tm_flip = best(lambda tm: tm.apply_transform(mirror), repeat, fresh(True))
    t_ours_v = best(lambda: bake(mesh.replace(normals=None), m), repeat)
    t_ours = best(lambda: bake(mesh, m), repeat)
    t_ours_flip = best(lambda: bake(mesh, mirror), repeat)
    t_copy = best(lambda: (v.copy(), nrm.copy()), repeat)
    t_copy_flip = best(lambda: (v.copy(), nrm.copy(), f.copy()), repeat)
    t_np = best(lambda: v @ m[:3, :3].T + m[:3, 3], repeat)
    ms = 1e3
    print(f"\n== bake, {n / 1e6:g}M vertices, {2 * n / 1e6:g}M faces (float64; best of {repeat})")
    print(f"  trimesh apply_transform, no cached normals : {t_tm * ms:8.1f} ms")
    print(f"  trimesh apply_transform, cached normals    : {t_tm_n * ms:8.1f} ms")
    print(f"  trimesh apply_transform, normals + flip    : {t_tm_flip * ms:8.1f} ms")
    print(f"  numpy v @ A.T + t (vertices only)          : {t_np * ms:8.1f} ms")
    print(f"  xformtree bake, vertices only              : {t_ours_v * ms:8.1f} ms")
    print(f"  xformtree bake, vertices + normals         : {t_ours * ms:8.1f} ms")
    print(f"  xformtree bake, vertices + normals + flip  : {t_ours_flip * ms:8.1f} ms")
    print(f"  copy bound (vertices + normals)            : {t_copy * ms:8.1f} ms")
    print(f"  copy bound (+ faces)                       : {t_copy_flip * ms:8.1f} ms")
    print(f"  ratio trimesh(no normals) / ours(vertices)  : {t_tm / t_ours_v:5.2f}x")
    print(f"  ratio trimesh(normals) / ours(normals)      : {t_tm_n / t_ours:5.2f}x  (target >= 2)")
    print(f"  ratio trimesh(flip) / ours(flip)            : {t_tm_flip / t_ours_flip:5.2f}x")
    print(f"  ratio ours(normals) / copy bound            : {t_ours / t_copy:5.2f}x  (target <= 5)")
    print(f"  ratio ours(flip) / copy bound (+ faces)     : {t_ours_flip / t_copy_flip:5.2f}x")


def _busy(n: int) -> int:
    s = 0
    for i in range(n):
        s += i
    return s


def parallel_headroom() -> float:
    """How much faster 2 processes run a CPU-bound loop than 1, right now: on a shared
    machine this is the ceiling for any -j 2 ratio measured in the same run."""
    from concurrent.futures import ProcessPoolExecutor

    work = [2_000_000] * 8
    t0 = time.perf_counter()
    for n in work:
        _busy(n)
    serial = time.perf_counter() - t0
    with ProcessPoolExecutor(2) as pool:
        list(pool.map(_busy, [1]))  # workers started
        t0 = time.perf_counter()
        list(pool.map(_busy, work))
        parallel = time.perf_counter() - t0
    return serial / parallel


def make_files(folder: Path, count: int) -> list[Path]:
    base = trimesh.creation.icosphere(3)  # 642 vertices, 1,280 faces
    files = []
    for i in range(count):
        m = base.copy()
        m.apply_translation([i, 0, 0])
        m.vertex_normals  # noqa: B018  (cached, so the glb carries normals)
        p = folder / f"d{i % 10}" / f"m{i:03d}.glb"
        p.parent.mkdir(parents=True, exist_ok=True)
        m.export(p)
        files.append(p)
    return files


def bench_batch(count: int) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="xft-bench-"))
    try:
        src = tmp / "in"
        files = make_files(src, count)
        flags = ["--up-from", "Y", "--up-to", "Z", "--units-from", "cm", "--units-to", "m"]
        times = {}
        for jobs in (1, 2):
            out = tmp / f"out{jobs}"
            cmd = [sys.executable, "-c", SHIM, "batch", str(src), "-o", str(out), "-j", str(jobs)]
            t0 = time.perf_counter()
            subprocess.run(cmd + flags, check=True, capture_output=True)
            times[jobs] = time.perf_counter() - t0
            shutil.rmtree(out)
        one = tmp / "one"  # start-up: the same command on one file
        cmd = [sys.executable, "-c", SHIM, "batch", str(files[0]), "-o", str(one), *flags]

        def start_up() -> None:
            subprocess.run(cmd, check=True, capture_output=True)
            shutil.rmtree(one)

        t_start = best(start_up, 3)
        # per-file overhead, in process (no start-up), -j 1
        transform = BatchTransform(up_from="Y", up_to="Z", units_from="cm", units_to="m")
        m = transform.matrix()

        def bare() -> None:
            out = tmp / "bare"
            for p in files:
                tm = trimesh.load(str(p), force="mesh", process=False)
                tm.apply_transform(m)
                data = tm.export(file_type="glb")
                dst = out / p.relative_to(src)
                dst.parent.mkdir(parents=True, exist_ok=True)
                dst.write_bytes(data)
            shutil.rmtree(out)

        def ours(fsync: bool = True) -> None:
            out = tmp / "ours"
            run_batch(plan_batch([str(src)], out, transform, fsync=fsync), jobs=1)
            shutil.rmtree(out)

        def ours_jobs(jobs: int) -> None:
            out = tmp / "ours"
            run_batch(plan_batch([str(src)], out, transform), jobs=jobs)
            shutil.rmtree(out)

        bare()
        ours()  # warm both (imports, caches)
        t_bare = best(bare, 3)
        t_ours = best(ours, 3)
        t_nosync = best(lambda: ours(False), 3)
        t_j1 = best(lambda: ours_jobs(1), 3)
        t_j2 = best(lambda: ours_jobs(2), 3)
        print(f"\n== xft batch, {count} small meshes (glb -> glb, 642 vertices each)")
        print(f"  xft batch -j 1 (console, wall)    : {times[1]:6.2f} s")
        print(f"  xft batch -j 2 (console, wall)    : {times[2]:6.2f} s")
        print(f"  ratio -j 1 / -j 2 (console)       : {times[1] / times[2]:5.2f}x  (target >= 1.6;"
              " both include ~0.8 s of interpreter and import start-up)")  # fmt: skip
        print(f"  run_batch jobs=1 (in process)     : {t_j1:6.2f} s")
        print(f"  run_batch jobs=2 (in process)     : {t_j2:6.2f} s  (pool start included)")
        print(f"  ratio jobs=1 / jobs=2             : {t_j1 / t_j2:5.2f}x  (target >= 1.6)")
        headroom = parallel_headroom()
        print(f"  machine's 2-process headroom now  : {headroom:5.2f}x  (a CPU-bound "
              "loop, 2 processes vs 1: the ceiling of the ratios above)")  # fmt: skip
        work = max(times[1] - t_start, 0.0)
        ceiling = times[1] / (t_start + work / 2)
        print(f"  xft batch start-up (one file)     : {t_start:6.2f} s  (console ratio if the "
              f"rest scaled perfectly: {ceiling:4.2f}x)")  # fmt: skip
        print(f"  bare trimesh load+export loop     : {t_bare * 1e3 / count:6.2f} ms/file")
        print(f"  batch machinery, in process, j=1  : {t_ours * 1e3 / count:6.2f} ms/file")
        print(f"    the same with --no-fsync        : {t_nosync * 1e3 / count:6.2f} ms/file")
        print(
            f"  per-file overhead (fsync)         : {100 * (t_ours / t_bare - 1):+5.1f} %"
            "  (target < 20 %; the bare loop does not flush)"
        )
        print(
            f"  per-file overhead (--no-fsync)    : {100 * (t_nosync / t_bare - 1):+5.1f} %"
            "  (target < 20 %)"
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1M vertices only, 60 files")
    args = ap.parse_args()
    print(f"numpy {np.__version__}, trimesh {trimesh.__version__}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")  # fmt: skip
    bench_bake(1_000_000, repeat=5)
    if not args.quick:
        bench_bake(10_000_000, repeat=2)
    bench_batch(60 if args.quick else 200)


if __name__ == "__main__":
    main()
