"""``check`` on big YAML and glTF scenes vs loading them and composing every world matrix.

Run: .venv/bin/python bench/check.py [--frames 100000] [--repeat 3] [--dir out]

The scenes are the ones the format benchmarks generate (kept in ``--dir``, regenerated
when the size differs): bench/yaml_load.py's ``generate_scene`` (nested and flat frames,
TRS, ops and keyframes, mesh references whose files do not exist) and bench/gltf.py's
``generate`` (TRS on every node, a matrix on every tenth, a mesh on every hundredth, one
animation). Each the best of ``--repeat`` rounds, in which they take turns:

- ``load + world``  ``xformtree.load(file).world()``
- ``check``         ``check_scene(file)``: the same load, then every check

Printed: both times, the ratio check / (load + world) (target <= 1.5) and the number of
findings. USD is timed by bench/usd.py. Not a test: the machine is shared and noisy.
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"  # before numpy is imported

import argparse  # noqa: E402
import gc  # noqa: E402
import importlib.util  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from types import ModuleType  # noqa: E402

import xformtree  # noqa: E402
from xformtree.scene.check import check_scene  # noqa: E402

HERE = Path(__file__).resolve().parent


def _bench(name: str) -> ModuleType:
    """A sibling benchmark script as a module (for its generator)."""
    spec = importlib.util.spec_from_file_location(f"bench_{name}", HERE / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def scene_files(n: int, folder: Path) -> dict[str, Path]:
    """The YAML and glTF scenes of ``n`` frames, generated when missing."""
    folder.mkdir(parents=True, exist_ok=True)
    out = {"yaml": folder / "bench_check.yaml", "gltf": folder / "bench_check.glb"}
    marker = folder / "bench_check.n"
    if marker.exists() and marker.read_text() == str(n) and all(p.exists() for p in out.values()):
        return out
    out["yaml"].write_text(_bench("yaml_load").generate_scene(n), encoding="utf-8")
    _bench("gltf").generate(out["gltf"], n)
    marker.write_text(str(n))
    return out


def _timed(fn: object, path: Path) -> tuple[float, int]:
    gc.collect()
    t0 = time.perf_counter()
    result = fn(path)  # type: ignore[operator]
    dt = time.perf_counter() - t0
    return dt, len(result) if isinstance(result, list) else 0


def _world(path: Path) -> list[object]:
    xformtree.load(path).world()
    return []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dir", type=Path, default=Path("out"))
    args = ap.parse_args()
    files = scene_files(args.frames, args.dir)
    print(f"{args.frames} frames; best of {args.repeat}")
    for fmt, path in files.items():
        world, check, found = [], [], 0
        for _ in range(args.repeat):  # interleaved: both see the same machine load
            world.append(_timed(_world, path)[0])
            dt, found = _timed(check_scene, path)
            check.append(dt)
        w, c = min(world), min(check)
        paired = sorted(ci / wi for ci, wi in zip(check, world, strict=True))
        print(
            f"  {fmt:<5} load + world {w:7.3f} s   check {c:7.3f} s   ratio {c / w:.2f} (best), "
            f"{paired[len(paired) // 2]:.2f} (median of paired)  (target <= 1.5)  "
            f"{found} findings"
        )


if __name__ == "__main__":
    main()
