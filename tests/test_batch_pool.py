"""The batch pool's two queues: light tasks (no third-party reader) start in a worker
forked before pxr is imported; heavy ones (pxr, trimesh) only in workers forked after.

The real pool, real forks, real files: a subclass records what each worker was fed.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from xformtree.jobs.batch import pool
from xformtree.jobs.batch.executors import run_batch
from xformtree.jobs.batch.plan import plan_batch
from xformtree.jobs.batch.transform import BatchTransform

pytest.importorskip("pxr")

GLB = Path(__file__).parent / "data" / "gltf" / "features.glb"
USDA = """#usda 1.0
(
    upAxis = "Y"
    metersPerUnit = 0.01
    defaultPrim = "root"
)
def Xform "root"
{
    double3 xformOp:translate = (%d, 2, 3)
    uniform token[] xformOpOrder = ["xformOp:translate"]
    def Cube "box"
    {
        double size = 2
    }
}
"""
EDIT = {"up_from": "Y", "up_to": "Z", "units_from": 0.01, "units_to": 1.0}


def _folder(tmp: Path, light: int, heavy: int) -> Path:
    src = tmp / "in"
    src.mkdir()
    for i in range(light):
        shutil.copy(GLB, src / f"g{i:02d}.glb")
    for i in range(heavy):
        (src / f"u{i:02d}.usda").write_text(USDA % i)
    return src


class _Recording(pool._Pool):
    """The real pool, recording (forked light?, input suffixes) of every chunk it sends
    and how many workers it started."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.fed: list[tuple[bool, list[str]]] = []
        self.started = 0

    def start(self):
        self.started += 1
        return super().start()

    def feed(self, slot, size=None):
        super().feed(slot, size)
        if slot in self.slots and slot.chunk:
            self.fed.append((slot.light, [Path(t.input).suffix for t in slot.chunk.values()]))


@pytest.mark.parametrize(("light", "heavy"), [(3, 12), (12, 3)])
def test_light_workers_never_get_heavy_tasks_and_every_file_is_written(tmp_path, light, heavy):
    src = _folder(tmp_path, light, heavy)
    plan = plan_batch([str(src)], tmp_path / "out", BatchTransform(**EDIT), mode="root")
    results = []
    p = _Recording(2, None, results.append)
    p.run(plan.tasks)
    assert sorted(r.index for r in results) == sorted(t.index for t in plan.tasks)
    assert all(r.status == "ok" for r in results), [r.error for r in results]
    assert any(forked_light for forked_light, _ in p.fed)  # one worker started before pxr
    for forked_light, suffixes in p.fed:
        if forked_light:
            assert set(suffixes) == {".glb"}, suffixes
    if heavy > light:  # the light worker ran out of light files: a fork with pxr replaced it
        assert p.started == 3
        assert sum(".usda" in s for fl, s in p.fed if not fl) >= 2


def test_two_jobs_write_what_one_job_writes(tmp_path):
    src = _folder(tmp_path, 4, 6)
    trees = []
    for jobs in (1, 2):
        out = tmp_path / f"j{jobs}"
        plan = plan_batch([str(src)], out, BatchTransform(**EDIT), mode="root")
        results = run_batch(plan, jobs=jobs)
        assert [r.status for r in results] == ["ok"] * 10
        trees.append({p.name: p.read_bytes() for p in sorted(out.iterdir())})
    assert trees[0] == trees[1] and len(trees[0]) == 10


#: Runs the installed CLI's entry point as ``xft`` (its signal handling included), with a
#: Ctrl-C sent from inside the import of pxr.Usd: the module ``interrupting`` (on the path
#: given) signals this process and takes a second, inside the import machinery.
LAUNCH = """
import importlib, sys
sys.path.insert(0, sys.argv.pop(1))
real = importlib.import_module
def import_module(name, *args, **kwargs):
    if name == "pxr.Usd":
        real("interrupting")
    return real(name, *args, **kwargs)
importlib.import_module = import_module
sys.argv[0] = "xft"
from xformtree_cli.entry import main
main()
"""
INTERRUPTING = """import os, signal, time
os.kill(os.getpid(), signal.SIGINT)
time.sleep(1.0)
"""


def test_ctrl_c_while_pxr_is_imported_stops_the_running_worker_cleanly(tmp_path):
    """The first worker edits glTF files while the parent imports pxr; a Ctrl-C inside that
    import stops the pool (exit 130, one line): the worker commits what it finished and
    exits with the parent; nothing partial, nothing written afterwards."""
    import json
    import subprocess
    import sys
    import time

    import pygltflib

    src = _folder(tmp_path, 200, 20)
    mods = tmp_path / "mods"
    mods.mkdir()
    (mods / "interrupting.py").write_text(INTERRUPTING)
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", LAUNCH, str(mods), "batch", str(src), "-o", str(out),
           "--mode", "root", "-j", "2", "--no-progress"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr == "xformtree: interrupted\n"
    time.sleep(0.5)  # a worker left running would still be writing
    written = sorted(p.name for p in out.rglob("*") if p.is_file())
    time.sleep(0.5)
    assert sorted(p.name for p in out.rglob("*") if p.is_file()) == written
    assert written and all(n.startswith("g") and n.endswith(".glb") for n in written), written
    for name in written:  # complete files, the edit applied
        doc = pygltflib.GLTF2().load(str(out / name))
        assert len(doc.nodes) > 0 and json.loads(doc.to_json())
