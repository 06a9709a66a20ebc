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
