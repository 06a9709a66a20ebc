"""Forward kinematics of a 6-DoF arm (the UR5 of tests/data/urdf) for many configurations.

Run: .venv/bin/python bench/urdf.py [--n 1000000] [--loop-sample 2000] [--repeat 3]
     [--stream-runs 3]

Timed, per configuration (the pose of ``tool0`` for N random configurations):

- ``link_poses``        the library call on an (N, 6) array (best of ``--repeat``)
- ``xft --joints-stream`` end to end: a header and N rows of degrees (``%.17g``) piped
                         through ``xft world ROBOT tool0 --joints-stream`` (start-up,
                         parsing, kinematics and output included), ``--format csv`` (full
                         precision: Python's shortest repr of 12 numbers a row, written a
                         block at a time), ``--format json`` and ``--format text`` (6
                         decimals); the median of ``--stream-runs`` runs. Its parts, per
                         row: start-up (the same command on the header alone), parsing
                         (``iter_row_chunks`` over the rows' bytes), kinematics
                         (``link_poses`` on those chunks) and formatting (the stream's own
                         chunk writer less its ``link_poses``), timed in this process
- ``matmul chain``      the floor: the stacked (N, 4, 4) factors of the chain (the joint
                         motions and the constant origins between them, prebuilt)
                         multiplied with ``np.matmul`` one after the other: what one
                         batched 4x4 chain of the same size costs without computing a
                         single joint matrix; also in blocks of ``BLOCK`` rows, as
                         ``link_poses`` runs (at 10^6 rows the unblocked chain is slowed
                         by its memory traffic)
- ``yourdfpy loop``     ``update_cfg`` + ``get_transform`` per configuration
- ``pytransform3d loop`` ``set_joint`` x 6 + ``get_transform`` per configuration

The loops run on ``--loop-sample`` configurations and are scaled per configuration.
Results are cross-checked on the sample (max |difference| printed). Ratios: peer /
xformtree (> 1: xformtree is faster); xformtree / matmul chain (target: within 3x).
Not a test: the machine is shared and the numbers are noisy.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from functools import partial
from pathlib import Path

import numpy as np

from xformtree.io.urdf.kinematics import BLOCK, KinematicModel, joint_motion, link_poses
from xformtree.io.urdf.read import load_robot

ROOT = Path(__file__).resolve().parent.parent
ROBOT = ROOT / "tests" / "data" / "urdf" / "ur5_robot.urdf"
LINK = "tool0"


def best(fn, repeat):
    out, times = None, []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def chain_floor(model, q, repeat):
    """The stacked factors of tool0's chain, prebuilt; then only the matmuls are timed."""
    n = len(q)
    i = model.index(LINK)
    path = []
    while i >= 0:
        path.append(i)
        i = int(model.parents[i])
    factors = []
    const = np.eye(4)
    for j in reversed(path):
        const = const @ model.origins[j]
        if model.source[j] >= 0:
            factors.append(np.broadcast_to(const, (n, 4, 4)).copy())
            factors.append(joint_motion(model.types[j], model.axes[j], q[:, model.source[j]]))
            const = np.eye(4)
    factors[0] = factors[0] @ factors[1]  # the leading constant folds into the first joint
    del factors[1]
    factors.append(np.broadcast_to(const, (n, 4, 4)).copy())

    def run(block=None):
        step = block or n
        out = np.empty((n, 4, 4))
        for s in range(0, n, step):
            w = factors[0][s : s + step]
            for f in factors[1:]:
                w = np.matmul(w, f[s : s + step])
            out[s : s + step] = w
        return out

    t, w = best(run, repeat)
    t_blocked, _ = best(lambda: run(BLOCK), repeat)
    return t, t_blocked, len(factors)


def write_rows(model, q_deg, path):
    with open(path, "w") as fh:
        fh.write(" ".join(model.joint_names) + "\n")
        np.savetxt(fh, q_deg, fmt="%.17g")


def stream(src, fmt, runs):
    """Median wall time of ``runs`` runs of the stream on the file ``src``."""
    xft = Path(sys.executable).with_name("xft")
    times = []
    for _ in range(runs):
        with open(src, "rb") as fin, open(os.devnull, "wb") as fout:
            t = time.perf_counter()
            subprocess.run([str(xft), "world", str(ROBOT), LINK, "--joints-stream",
                            "--format", fmt], stdin=fin, stdout=fout, check=True)  # fmt: skip
            times.append(time.perf_counter() - t)
    return float(np.median(times))


def stream_parts(model, src, fmts, repeat):
    """Seconds of the stream's parts on the rows of ``src``, in this process: parsing,
    kinematics, and per format the chunk writer less its kinematics."""
    import io

    from xformtree.io.textrows import iter_row_chunks
    from xformtree_cli.commands.joints_stream import _emit, _path_scene

    body = Path(src).read_bytes().partition(b"\n")[2]
    width = len(model.joint_names)
    t_parse, chunks = best(lambda: list(iter_row_chunks(io.BytesIO(body), width)), repeat)
    qs = [model.to_radians(c.values, True) for c in chunks]
    t_kin, _ = best(lambda: [link_poses(model, LINK, q) for q in qs], repeat)
    path = _path_scene(model).paths()[model.index(LINK)]
    out = {"parse": t_parse, "kinematics": t_kin}

    def write(fmt):
        return [_emit(model, [path], q, fmt, 6, False, 0) for q in qs]

    for fmt in fmts:
        out[fmt] = best(partial(write, fmt), repeat)[0] - t_kin
    return out


def yourdfpy_loop(q):
    import yourdfpy

    robot = yourdfpy.URDF.load(str(ROBOT), load_meshes=False, build_collision_scene_graph=False,
                               load_collision_meshes=False)  # fmt: skip
    names = robot.actuated_joint_names
    root = robot.base_link
    out = np.empty((len(q), 4, 4))
    t = time.perf_counter()
    for k in range(len(q)):
        robot.update_cfg(dict(zip(names, q[k], strict=True)))
        out[k] = robot.get_transform(frame_to=LINK, frame_from=root)
    return time.perf_counter() - t, out


def pytransform3d_loop(model, q):
    from pytransform3d.urdf import UrdfTransformManager

    tm = UrdfTransformManager()
    tm.load_urdf(ROBOT.read_text())
    root = model.links[0]
    out = np.empty((len(q), 4, 4))
    t = time.perf_counter()
    for k in range(len(q)):
        for c, name in enumerate(model.joint_names):
            tm.set_joint(name, q[k, c])
        out[k] = tm.get_transform(LINK, root)
    return time.perf_counter() - t, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--loop-sample", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--stream-runs", type=int, default=3)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    model = KinematicModel(load_robot(ROBOT))
    rng = np.random.default_rng(0)
    q = rng.uniform(model.lower, model.upper, (args.n, len(model.joint_names)))
    n, k = args.n, min(args.loop_sample, args.n)
    print(f"{ROBOT.name}: {len(model.joint_names)} actuated joints, link {LINK}, N = {n:,}")

    t_lib, poses = best(lambda: link_poses(model, LINK, q), args.repeat)
    t_floor, t_floor_blocked, n_factors = chain_floor(model, q, args.repeat)
    q_deg = q.copy()
    q_deg[:, model.revolute] = np.degrees(q_deg[:, model.revolute])
    fmts = ("csv", "json", "text")
    with tempfile.TemporaryDirectory() as tmp:
        src, head = Path(tmp) / "rows.txt", Path(tmp) / "header.txt"
        write_rows(model, q_deg, src)
        write_rows(model, q_deg[:0], head)
        t_stream = {f: stream(src, f, args.stream_runs) for f in fmts}
        t_start = stream(head, "csv", args.stream_runs)
        parts = stream_parts(model, src, fmts, args.repeat)
    t_yd, ref_yd = yourdfpy_loop(q[:k])
    t_p3, ref_p3 = pytransform3d_loop(model, q[:k])
    err_yd = float(np.abs(ref_yd - poses[:k]).max())
    err_p3 = float(np.abs(ref_p3 - poses[:k]).max())

    chain = f"matmul chain ({n_factors} factors)"
    per = {
        "link_poses": t_lib / n,
        **{f"xft --joints-stream {f}": t_stream[f] / n for f in fmts},
        chain: t_floor / n,
        f"{chain} in blocks of {BLOCK}": t_floor_blocked / n,
        "yourdfpy loop": t_yd / k,
        "pytransform3d loop": t_p3 / k,
    }
    for name, s in per.items():
        print(f"  {name:<40} {s * 1e9:12.1f} ns / configuration")
    print(f"  max |difference| vs yourdfpy {err_yd:.2e}, vs pytransform3d {err_p3:.2e}")
    print("ratios (peer / xformtree, > 1: xformtree faster; target >= 100):")
    for peer in ("yourdfpy loop", "pytransform3d loop"):
        for ours in ("link_poses", *(f"xft --joints-stream {f}" for f in fmts)):
            print(f"  {peer:<20} / {ours:<26} {per[peer] / per[ours]:10.1f}x")
    us = {k: v / n * 1e6 for k, v in {**parts, "start-up": t_start}.items()}
    print(f"xft --joints-stream (median of {args.stream_runs} runs), us / row: start-up "
          f"{us['start-up']:.2f}, parsing {us['parse']:.2f}, kinematics {us['kinematics']:.2f}, "
          "formatting " + ", ".join(f"{f} {us[f]:.2f}" for f in fmts) + "; end to end "
          + ", ".join(f"{f} {t_stream[f] / n * 1e6:.2f}" for f in fmts))  # fmt: skip
    blocked = per[f"{chain} in blocks of {BLOCK}"]
    print(f"link_poses / {chain}: {per['link_poses'] / per[chain]:.2f} (target <= 3); "
          f"/ the same in blocks: {per['link_poses'] / blocked:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
