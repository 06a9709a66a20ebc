"""Rotation benchmarks: xformtree vs scipy and a plain script, measured side by side.

Run: make bench  (or .venv/bin/python bench/rotations.py [--rows N] [--repeat K])

Prints times and ratios (xformtree / peer; < 1 means xformtree is faster). Not a test:
this machine is shared and noisy, so each number is the best of K interleaved runs.
OPENBLAS_NUM_THREADS is pinned to 1 for everything measured (see the last section for
why), set here before numpy is imported.
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from xformtree.rotation.euler import quat_from_euler  # noqa: E402
from xformtree.rotation.matrix import matrix_from_quat  # noqa: E402

XFT = str(Path(sys.executable).with_name("xft"))

PLAIN_SCRIPT = """
import sys
import numpy as np
from scipy.spatial.transform import Rotation
a = np.loadtxt(sys.stdin)
q = Rotation.from_euler("xyz", a, degrees=True).as_quat(scalar_first=True, canonical=True)
np.savetxt(sys.stdout, q, fmt="%.6g")
"""


def best(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def run(cmd: list[str], stdin_path: str | None = None, env: dict[str, str] | None = None) -> float:
    stdin = open(stdin_path, "rb") if stdin_path else subprocess.DEVNULL  # noqa: SIM115
    try:
        t0 = time.perf_counter()
        subprocess.run(cmd, stdin=stdin, stdout=subprocess.DEVNULL, check=True, env=env)
        return time.perf_counter() - t0
    finally:
        if stdin_path:
            stdin.close()  # type: ignore[union-attr]


def line(label: str, ours: float, peer: float, peer_name: str, target: str) -> None:
    print(
        f"  {label:<34} xformtree {ours * 1e3:9.1f} ms   {peer_name} {peer * 1e3:9.1f} ms"
        f"   ratio {ours / peer:6.3f}   (target {target})"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    n, k = args.rows, args.repeat
    rng = np.random.default_rng(0)
    angles = rng.uniform(-180.0, 180.0, (n, 3))
    print(
        f"numpy {np.__version__}, scipy {__import__('scipy').__version__}, {n:,} rows, "
        f"best of {k}, OPENBLAS_NUM_THREADS=1"
    )

    print("library, in process:")
    ours = best(lambda: quat_from_euler(angles, "xyz", degrees=True), k)
    peer = best(lambda: Rotation.from_euler("xyz", angles, degrees=True).as_quat(), k)
    line("euler -> quat", ours, peer, "scipy", "<= 0.2, i.e. 5x faster")
    quats = quat_from_euler(angles, "xyz", degrees=True)
    quats_xyzw = np.ascontiguousarray(np.roll(quats, -1, axis=1))
    ours = best(lambda: matrix_from_quat(quats), k)
    peer = best(lambda: Rotation.from_quat(quats_xyzw).as_matrix(), k)
    line("quat -> matrix", ours, peer, "scipy", "<= 1.5")

    print("command line, streamed stdin rows:")
    with tempfile.TemporaryDirectory() as tmp:
        rows = os.path.join(tmp, "rows.txt")
        np.savetxt(rows, angles, fmt="%.6f")
        script = os.path.join(tmp, "plain.py")
        Path(script).write_text(PLAIN_SCRIPT)
        xs, ps = [], []
        for _ in range(max(2, k // 2)):
            xs.append(run([XFT, "rot", "euler", "quat"], rows))
            ps.append(run([sys.executable, script], rows))
        line(
            f"xft rot euler quat < {n:,} rows",
            min(xs),
            min(ps),
            "loadtxt+scipy+savetxt",
            "<= 1.0, aim 0.7",
        )

    print("cold start (subprocess, best of 15):")
    reps = 15
    starts, numpys = [], []
    for _ in range(reps):
        starts.append(run([XFT, "rot", "euler", "quat", "90", "0", "0"]))
        numpys.append(run([sys.executable, "-c", "import numpy"]))
    s, p = min(starts), min(numpys)
    print(
        f"  xft rot euler quat 90 0 0          {s * 1e3:7.1f} ms   "
        f"python -c 'import numpy' {p * 1e3:7.1f} ms   difference {(s - p) * 1e3:6.1f} ms"
        "   (target <= 150 ms)"
    )

    print("OPENBLAS_NUM_THREADS: `python -c 'import numpy'`, 15 runs each (min / median / max):")
    for value in ("1", None):
        env = dict(os.environ)
        env.pop("OPENBLAS_NUM_THREADS", None)
        if value:
            env["OPENBLAS_NUM_THREADS"] = value
        ts = [run([sys.executable, "-c", "import numpy"], env=env) for _ in range(reps)]
        label = f"OPENBLAS_NUM_THREADS={value}" if value else "unset (all cores)"
        print(
            f"  {label:<28} {min(ts) * 1e3:6.1f} / {statistics.median(ts) * 1e3:6.1f} / "
            f"{max(ts) * 1e3:6.1f} ms"
        )


if __name__ == "__main__":
    main()
