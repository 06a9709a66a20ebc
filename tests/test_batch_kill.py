"""Killing a real ``xft batch`` mid-run leaves only complete outputs; a rerun with
``--skip-existing`` finishes the rest.

The batch runs in its own process group with ``-j 2``; the test waits until a few outputs
exist, SIGKILLs the whole group (the parent and its workers, as an OOM kill or a lost node
would), then checks every output file by reading it with trimesh and comparing it with
``2·v + (1, 2, 3)`` computed here from the inputs. Ctrl-C (SIGINT to the group) stops
the workers between files: only complete outputs, no temporary, no process left.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from xformtree.io.atomic import TEMP_MARK

# The installed console script.
XFT = str(Path(sys.executable).with_name("xft"))
N_FILES = 80

pytestmark = pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX process groups")


def make_inputs(root: Path) -> dict[str, np.ndarray]:
    """PLY spheres written by trimesh itself; returns relative path -> vertices."""
    base = trimesh.creation.icosphere(4)  # 2,562 vertices, 5,120 faces
    out = {}
    for i in range(N_FILES):
        rel = f"set{i % 3}/mesh_{i:02d}.ply"
        m = base.copy()
        m.apply_translation([i, 0.5 * i, -i])
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        m.export(root / rel)
        out[rel] = np.asarray(m.vertices, dtype=np.float64)
    return out


def check_output(path: Path, vertices: np.ndarray) -> None:
    scene = trimesh.load(str(path), force="scene", process=False)
    (geom,) = scene.geometry.values()
    got = np.asarray(geom.vertices, dtype=np.float64)
    want = 2 * vertices + [1, 2, 3]
    assert got.shape == want.shape, path
    d, _ = cKDTree(want).query(got)
    assert d.max() < 1e-4, (path, d.max())


def batch_cmd(src: Path, out: Path, *extra: str) -> list[str]:
    return [XFT, "batch", str(src / "**" / "*.ply"), "-o", str(out),
            "--to", "glb", "--scale", "2", "--translate", "1,2,3", *extra]  # fmt: skip


def finals_and_temps(out: Path) -> tuple[list[Path], list[Path]]:
    files = [p for p in out.rglob("*") if p.is_file()]
    temps = [p for p in files if TEMP_MARK in p.name]
    return [p for p in files if p not in temps], temps


def start_until(src: Path, out: Path, outputs: int, stderr: Any) -> subprocess.Popen:
    """``-j 2`` batch in its own process group, returned once ``outputs`` outputs exist
    (or it ended, or a minute passed)."""
    proc = subprocess.Popen(
        batch_cmd(src, out, "-j", "2"),
        stdout=subprocess.DEVNULL,
        stderr=stderr,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if out.exists() and len(finals_and_temps(out)[0]) >= outputs:
                break
            time.sleep(0.01)
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    return proc


def test_sigkill_mid_run_then_skip_existing(tmp_path):
    src, out = tmp_path / "in", tmp_path / "out"
    inputs = make_inputs(src)
    proc = start_until(src, out, 4, subprocess.PIPE)
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, (
        f"the batch ended before it was killed (exit {proc.returncode}): make it longer; "
        f"{proc.stderr.read().decode() if proc.stderr else ''}"
    )
    finals, temps = finals_and_temps(out)
    assert 4 <= len(finals) < N_FILES
    for path in finals:  # every file under a final name is complete
        assert not path.name.startswith(".")
        check_output(path, inputs[str(path.relative_to(out).with_suffix(".ply"))])
    for t in temps:  # what a kill may leave: hidden temporaries, never a final name
        assert t.name.startswith(".")
    done_before = {str(p.relative_to(out)) for p in finals}

    report = tmp_path / "report.json"
    rerun = subprocess.run(
        batch_cmd(src, out, "--skip-existing", "--report", str(report)),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert rerun.returncode == 0, rerun.stderr
    assert "Traceback" not in rerun.stderr
    doc = json.loads(report.read_text())
    status = {str(Path(f["output"]).relative_to(out)): f["status"] for f in doc["files"]}
    assert {k for k, v in status.items() if v == "skipped"} == done_before
    assert doc["summary"] == {
        "ok": N_FILES - len(done_before),
        "skipped": len(done_before),
        "failed": 0,
        "planned": 0,
    }
    finals, temps = finals_and_temps(out)
    assert temps == []  # the rerun removed what the killed run left
    assert len(finals) == N_FILES
    for path in finals:
        check_output(path, inputs[str(path.relative_to(out).with_suffix(".ply"))])


def test_ctrl_c_mid_run_stops_the_workers_and_leaves_complete_outputs(tmp_path):
    """SIGINT to the process group (what Ctrl-C sends): the parent tells the workers to
    stop, each commits the files it finished; exit 130, no temporary, no worker left."""
    src, out = tmp_path / "in", tmp_path / "out"
    inputs = make_inputs(src)
    proc = subprocess.Popen(
        batch_cmd(src, out, "-j", "2", "--no-progress"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            finals, _ = finals_and_temps(out) if out.exists() else ([], [])
            if len(finals) >= 4:
                break
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    stderr = proc.stderr.read().decode() if proc.stderr else ""
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    with pytest.raises(ProcessLookupError):  # the group is empty: no worker left behind
        os.killpg(proc.pid, 0)
    finals, temps = finals_and_temps(out)
    assert temps == []
    assert 4 <= len(finals) < N_FILES
    for path in finals:
        check_output(path, inputs[str(path.relative_to(out).with_suffix(".ply"))])


def test_workers_end_when_the_parent_alone_is_killed(tmp_path):
    """SIGKILL to the parent only (its workers are not signalled): the workers see their
    pipes close and end within seconds instead of running or waiting forever; what they
    leave is complete outputs and hidden temporaries only."""
    src, out = tmp_path / "in", tmp_path / "out"
    inputs = make_inputs(src)
    proc = start_until(src, out, 2, subprocess.DEVNULL)
    try:
        assert proc.poll() is None, "the batch ended before it was killed: make it longer"
        proc.kill()
        proc.wait(timeout=30)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            try:
                os.killpg(proc.pid, 0)  # a worker is still in the group
            except ProcessLookupError:
                break
            time.sleep(0.05)
        else:
            pytest.fail("the workers outlived their parent by 20 s")
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    finals, temps = finals_and_temps(out)
    assert len(finals) < N_FILES
    for path in finals:
        check_output(path, inputs[str(path.relative_to(out).with_suffix(".ply"))])
    assert all(t.name.startswith(".") for t in temps)
