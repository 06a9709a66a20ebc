"""``xft batch`` and xformtree.jobs.batch: the transform, planning, outputs, failures.

Expected outputs are computed here per file with numpy from the flags (the matrices are
written out by hand below) and compared with the outputs read by trimesh and pxr directly,
not by xformtree's reader. The CLI runs in-process through click's runner; a real
subprocess runs in test_batch_kill.py.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from scipy.spatial import cKDTree

from xformtree.errors import XformtreeError
from xformtree.io import atomic
from xformtree.jobs.batch import BatchTransform, plan_batch, up_axis_matrix
from xformtree_cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "assets"
USD_EXT = {".usda", ".usdc", ".usd"}


def xft(*args: str):
    result = CliRunner().invoke(cli_main.main, list(args), catch_exceptions=False)
    assert "Traceback" not in result.stderr, result.stderr
    return result


@pytest.fixture
def assets(tmp_path: Path) -> Path:
    dest = tmp_path / "assets"
    shutil.copytree(SAMPLES, dest, ignore=shutil.ignore_patterns("*.py", "__pycache__"))
    return dest


def points_of(path: Path) -> np.ndarray:
    """Every vertex position of a file, read without xformtree: trimesh's flattened scene,
    or pxr's points moved by UsdGeom.XformCache's world matrices."""
    if path.suffix in USD_EXT:
        from pxr import Usd, UsdGeom

        stage = Usd.Stage.Open(str(path))
        cache = UsdGeom.XformCache()
        out = []
        for prim in Usd.PrimRange(stage.GetPseudoRoot()):
            if prim.IsA(UsdGeom.Mesh):
                pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64)
                world = np.array(cache.GetLocalToWorldTransform(prim)).T
                out.append(pts @ world[:3, :3].T + world[:3, 3])
        return np.concatenate(out)
    scene = trimesh.load(str(path), force="scene", process=False)
    out = []
    for node in scene.graph.nodes_geometry:  # (to_geometry() copies materials: needs Pillow)
        world, name = scene.graph[node]
        out.append(np.asarray(scene.geometry[name].vertices) @ world[:3, :3].T + world[:3, 3])
    return np.concatenate(out)


def same_point_sets(a: np.ndarray, b: np.ndarray, tol: float) -> None:
    """Every point of a is within tol of a point of b and the other way round."""
    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    assert max(da.max(), db.max()) <= tol, (da.max(), db.max())


def rz(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def affine(lin: np.ndarray, t=(0.0, 0.0, 0.0)) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = lin, t
    return m


# --- the transform ------------------------------------------------------------------------


def test_transform_composition_by_hand():
    t = BatchTransform(translate=(1, 2, 3), rotation=rz(90), scale=(2, 2, 2), pivot=(1, 0, 0))
    # M = T(t)·T(p)·R·S·T(-p): the point p stays at p + t; p + x̂ -> p + R·2x̂ + t = p + 2ŷ + t
    m = t.matrix()
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [2, 2, 3, 1], atol=1e-12)
    np.testing.assert_allclose(m @ [2, 0, 0, 1], [2, 4, 3, 1], atol=1e-12)
    want = affine(np.eye(3), (1, 2, 3)) @ affine(np.eye(3), (1, 0, 0))
    want = want @ affine(rz(90)) @ affine(2 * np.eye(3)) @ affine(np.eye(3), (-1, 0, 0))
    np.testing.assert_allclose(m, want, atol=1e-12)


def test_units_and_up_axis_by_hand():
    t = BatchTransform(up_from="Y", up_to="Z", units_from="cm", units_to="m")
    # 100 cm up (Y) is 1 m up (Z); 100 cm toward +Z (front, Y-up) is 1 m toward -Y
    np.testing.assert_allclose(t.matrix() @ [0, 100, 0, 1], [0, 0, 1, 1], atol=1e-12)
    np.testing.assert_allclose(t.matrix() @ [0, 0, 100, 1], [0, -1, 0, 1], atol=1e-12)
    np.testing.assert_allclose(up_axis_matrix("Z", "Y") @ up_axis_matrix("Y", "Z"), np.eye(3))
    back = BatchTransform(up_from="Z", up_to="Y", units_from="in", units_to="mm")
    np.testing.assert_allclose(back.matrix() @ [0, 0, 1, 1], [0, 25.4, 0, 1], atol=1e-12)


def test_pivots_from_bounds():
    bounds = np.array([[0.0, 0, 0], [2, 4, 6]])
    for pivot, p in (("center", [1, 2, 3]), ("bbox-min", [0, 0, 0]), ("origin", [0, 0, 0])):
        m = BatchTransform(scale=(3, 3, 3), pivot=pivot).matrix(bounds)
        np.testing.assert_allclose(m @ [*p, 1], [*p, 1], atol=1e-12)  # the pivot stays put


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"scale": (1, 0, 1)}, "singular"),
        ({"translate": (np.nan, 0, 0)}, "not finite"),
        ({"up_from": "Y"}, "go together"),
        ({"units_from": "cm", "units_to": "parsec"}, "unknown unit"),
        ({"pivot": "middle"}, "unknown pivot"),
        ({"rotation": np.diag([1.0, 1, -1])}, "proper rotation"),
    ],
)
def test_bad_transforms(kwargs, words):
    with pytest.raises(XformtreeError, match=words):
        BatchTransform(**kwargs)


# --- end to end ---------------------------------------------------------------------------

FLAGS = ["--up-from", "Y", "--up-to", "Z", "--units-from", "cm", "--units-to", "m",
         "--rotate", "0,30,0", "--translate", "-10,0,5", "--pivot", "center"]  # fmt: skip


def expected_matrix(points: np.ndarray) -> np.ndarray:
    """FLAGS by hand: C · T(t) · T(p) · Ry(30) · T(-p), p the bounding-box centre."""
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    p = 0.5 * (points.min(axis=0) + points.max(axis=0))
    y_to_z = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    conv = affine(y_to_z * 0.01)
    return (
        conv
        @ affine(np.eye(3), (-10, 0, 5))
        @ affine(np.eye(3), p)
        @ affine(ry)
        @ affine(np.eye(3), -p)
    )


def test_batch_outputs_match_numpy(assets, tmp_path):
    out = tmp_path / "out"
    report = tmp_path / "report.json"
    r = xft("batch", str(assets / "**" / "*"), "-o", str(out), *FLAGS, "--report", str(report))
    assert r.exit_code == 0, r.stderr
    doc = json.loads(report.read_text())
    inputs = sorted(p for p in assets.rglob("*") if p.suffix in {
        ".glb", ".gltf", ".obj", ".ply", ".stl", ".off", ".usda", ".usdc", ".usd"})  # fmt: skip
    assert len(inputs) == 34 and doc["summary"]["ok"] == 34
    by_input = {Path(f["input"]).resolve(): f for f in doc["files"]}
    for src in inputs:
        entry = by_input[src.resolve()]
        dst = out / src.relative_to(assets)
        assert Path(entry["output"]) == dst and dst.is_file(), entry
        assert entry["status"] == "ok" and entry["error"] is None
        pts = points_of(src)
        m = expected_matrix(pts)
        np.testing.assert_allclose(entry["matrix"], m, atol=1e-12, err_msg=str(src))
        want = pts @ m[:3, :3].T + m[:3, 3]
        same_point_sets(points_of(dst), want, tol=1e-6 * max(1.0, np.abs(want).max()))
        assert entry["vertices"] > 0 and entry["faces"] > 0
    # USD outputs say what they now are
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(out / "props" / "vase.usda"))
    assert UsdGeom.GetStageUpAxis(stage) == "Z"
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(1.0)
    assert "34 written, 0 skipped, 0 failed" in r.stderr


def test_to_changes_format_and_mirrors_folders(assets, tmp_path):
    out = tmp_path / "usd"
    r = xft("batch", str(assets / "furniture"), "-o", str(out), "--to", "usdc", "--scale", "-1,1,1")
    assert r.exit_code == 0, r.stderr
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*.usdc"))
    assert files == ["chair.usdc", "chairs/armchair.usdc", "chairs/bench.usdc",
                     "chairs/stool.usdc", "shelves/cabinet.usdc", "shelves/shelf_low.usdc",
                     "shelves/shelf_tall.usdc", "table.usdc"]  # fmt: skip
    src = points_of(assets / "furniture" / "table.glb")
    same_point_sets(points_of(out / "table.usdc"), src * [-1, 1, 1], tol=1e-4)


def test_corrupt_file_among_good_ones(assets, tmp_path):
    (assets / "props" / "broken.glb").write_bytes(b"glTF\x02\x00\x00\x00 not really")
    (assets / "props" / "empty.stl").write_bytes(b"")
    out = tmp_path / "out"
    report = tmp_path / "r.json"
    r = xft("batch", str(assets / "props" / "**" / "*"), "-o", str(out), "-j", "2",
            "--report", str(report))  # fmt: skip
    assert r.exit_code == 1
    doc = json.loads(report.read_text())
    failed = {Path(f["input"]).name: f["error"] for f in doc["files"] if f["status"] == "failed"}
    assert set(failed) == {"broken.glb", "empty.stl"}
    assert "broken.glb: cannot read this glb file" in failed["broken.glb"]
    assert "empty.stl: no mesh found" in failed["empty.stl"]
    assert doc["summary"] == {"ok": 13, "skipped": 0, "failed": 2, "planned": 0}
    assert "xformtree: error: " in r.stderr and "broken.glb" in r.stderr
    assert not (out / "broken.glb").exists() and (out / "ball.obj").exists()
    assert all(f["output"] for f in doc["files"])


def _tree_bytes(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}  # fmt: skip


def test_two_jobs_give_byte_identical_outputs_and_report(assets, tmp_path):
    docs = []
    trees = []
    for jobs in ("1", "2"):
        out = tmp_path / f"j{jobs}"
        report = tmp_path / f"j{jobs}.json"
        r = xft("batch", str(assets), "-o", str(out), *FLAGS, "-j", jobs, "--report", str(report))
        assert r.exit_code == 0, r.stderr
        trees.append(_tree_bytes(out))
        doc = json.loads(report.read_text())
        for f in doc["files"]:
            f.pop("seconds")
            f["output"] = str(Path(f["output"]).relative_to(out))
        doc.pop("output_dir")
        docs.append(doc)
    assert trees[0].keys() == trees[1].keys() and len(trees[0]) >= 34
    for name in trees[0]:
        assert trees[0][name] == trees[1][name], name
    assert docs[0] == docs[1]


def test_existing_outputs_refused_skipped_or_overwritten(assets, tmp_path):
    src = str(assets / "props" / "*.glb")
    out = tmp_path / "out"
    assert xft("batch", src, "-o", str(out)).exit_code == 0
    before = _tree_bytes(out)
    r = xft("batch", src, "-o", str(out), "--scale", "2")
    assert r.exit_code == 1 and "output exists" in r.stderr and "--overwrite" in r.stderr
    assert _tree_bytes(out) == before  # nothing was touched
    report = tmp_path / "r.json"
    r = xft(
        "batch", src, "-o", str(out), "--scale", "2", "--skip-existing", "--report", str(report)
    )
    assert r.exit_code == 0 and _tree_bytes(out) == before
    assert {f["status"] for f in json.loads(report.read_text())["files"]} == {"skipped"}
    r = xft("batch", src, "-o", str(out), "--scale", "2", "--overwrite")
    assert r.exit_code == 0
    same_point_sets(
        points_of(out / "crate.glb"), 2 * points_of(assets / "props" / "crate.glb"), 1e-4
    )


def test_dry_run_writes_nothing(assets, tmp_path):
    out = tmp_path / "out"
    report = tmp_path / "r.json"
    r = xft("batch", str(assets / "nature"), "-o", str(out), "--dry-run", "--to", "glb",
            "--report", str(report))  # fmt: skip
    assert r.exit_code == 0
    assert not out.exists()
    lines = r.stdout.splitlines()
    assert len(lines) == 5 and all(ln.startswith("planned\t") for ln in lines)
    assert any(ln.endswith(str(out / "rocks" / "rock_1.glb")) for ln in lines)
    assert json.loads(report.read_text())["summary"]["planned"] == 5


def test_output_inside_inputs_is_refused(assets, tmp_path):
    r = xft("batch", str(assets / "**" / "*.obj"), "-o", str(assets / "converted"))
    assert r.exit_code == 1 and "inside the input folder" in r.stderr
    assert not (assets / "converted").exists()
    # a plain file whose output would be itself
    ball = assets / "props" / "ball.obj"
    r = xft("batch", str(ball), "-o", str(ball.parent), "--overwrite")
    assert r.exit_code == 1 and "is an input" in r.stderr


def test_two_inputs_one_output_is_refused(assets, tmp_path):
    r = xft("batch", str(assets / "props" / "ball.obj"), str(assets / "props" / "kitchen" /
            "bowl.obj"), str(assets / "nature" / "rocks" / "rock_1.obj"), "-o", str(tmp_path / "o"),
            "--to", "glb")  # fmt: skip
    assert r.exit_code == 0, r.stderr
    (assets / "props" / "kitchen" / "ball.obj").write_bytes(
        (assets / "props" / "ball.obj").read_bytes()
    )
    ball, other = assets / "props" / "ball.obj", assets / "props" / "kitchen" / "ball.obj"
    r = xft("batch", str(ball), str(other), "-o", str(tmp_path / "o2"))
    assert r.exit_code == 1 and "would both be written" in r.stderr


def test_missing_inputs_are_reported_and_the_rest_go_on(assets, tmp_path):
    out = tmp_path / "out"
    (tmp_path / "notes.txt").write_text("hello")
    r = xft("batch", str(assets / "props" / "ball.obj"), str(tmp_path / "nope.obj"),
            str(assets / "*.fbx"), str(tmp_path / "notes.txt"), "-o", str(out))  # fmt: skip
    assert r.exit_code == 1
    assert "nope.obj: no such file" in r.stderr
    assert "no mesh file matches" in r.stderr
    assert "notes.txt: unknown mesh format .txt" in r.stderr
    assert (out / "ball.obj").is_file()
    assert "1 written, 0 skipped, 3 failed" in r.stderr


def test_singular_transform_is_a_data_error(assets, tmp_path):
    r = xft("batch", str(assets), "-o", str(tmp_path / "o"), "--scale", "0")
    assert r.exit_code == 1
    assert "singular" in r.stderr and not (tmp_path / "o").exists()
    r = xft("batch", str(assets), "-o", str(tmp_path / "o"), "--translate", "nan,0,0")
    assert r.exit_code == 1 and "not finite" in r.stderr


@pytest.mark.parametrize(
    "flags, words",
    [
        (["--rotate", "1,2"], "expected 3 numbers"),
        (["--rotate", "a,b,c"], "not a list of numbers"),
        (["--up-from", "Y"], "go together"),
        (["--up-from", "X", "--up-to", "Z"], "is not one of"),
        (["--rotate", "0,0,1", "--orient", "1,0,0,0"], "exclude each other"),
        (["--overwrite", "--skip-existing"], "exclude each other"),
        (["--units-from", "parsec", "--units-to", "m"], "not a unit"),
        (["--executor", "dask"], "needs --scheduler"),
        (["--order", "xyq", "--rotate", "1,2,3"], "order"),
        (["-j", "0"], "-j"),
    ],
)
def test_usage_errors_exit_2(assets, tmp_path, flags, words):
    r = xft("batch", str(assets), "-o", str(tmp_path / "o"), *flags)
    assert r.exit_code == 2, r.stderr
    assert words in r.stderr
    assert not (tmp_path / "o").exists()


def test_negative_values_and_quaternion(assets, tmp_path):
    out = tmp_path / "o"
    src = assets / "props" / "crate.glb"
    # 90° about Z as a quaternion (w, x, y, z), then a negative translation
    q = f"{np.cos(np.pi / 4)},0,0,{np.sin(np.pi / 4)}"
    r = xft("batch", str(src), "-o", str(out), "--orient", q, "--translate", "-1,-2,-3")
    assert r.exit_code == 0, r.stderr
    pts = points_of(src)
    want = pts @ rz(90).T + [-1, -2, -3]
    same_point_sets(points_of(out / "crate.glb"), want, 1e-4)


def test_full_disk_fails_each_file_cleanly(assets, tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    real_write = os.write
    state = {"probe": True}

    def write(fd, data):
        if state["probe"]:  # let the folder check pass, then the disk is full
            state["probe"] = False
            return real_write(fd, data)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(atomic.os, "write", write)
    r = xft("batch", str(assets / "props" / "toys"), "-o", str(out), "--to", "ply")
    monkeypatch.undo()
    assert r.exit_code == 1
    assert r.stderr.count("No space left on device") == 3
    assert "cube.ply" in r.stderr
    assert list(out.rglob("*")) == []  # no partial file, no temporary


def test_read_only_output_folder(assets, tmp_path, monkeypatch):
    real_open = os.open

    def refuse(path, flags, *args):
        if flags & os.O_CREAT:
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
        return real_open(path, flags, *args)

    monkeypatch.setattr(atomic.os, "open", refuse)
    r = xft("batch", str(assets / "props" / "toys"), "-o", str(tmp_path / "ro"))
    monkeypatch.undo()
    assert r.exit_code == 1
    assert "output folder is on a read-only file system" in r.stderr
    assert r.stderr.count("error") == 1  # one clear message, not one per file


def test_dask_missing_names_the_pip_command(assets, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    r = xft("batch", str(assets / "props" / "toys"), "-o", str(tmp_path / "o"),
            "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9")  # fmt: skip
    assert r.exit_code == 1
    assert "pip install 'xformtree[dask]'" in r.stderr


def test_progress_only_when_asked_or_on_a_terminal(assets, tmp_path):
    r = xft("batch", str(assets / "props" / "toys"), "-o", str(tmp_path / "a"))
    assert "3/3" not in r.stderr  # the runner's stderr is not a terminal
    r = xft("batch", str(assets / "props" / "toys"), "-o", str(tmp_path / "b"), "--progress")
    assert "3/3" in r.stderr and "100%" in r.stderr
    assert r.stdout == ""  # data channel stays clean


def test_plan_mirrors_relative_folders(assets, tmp_path):
    t = BatchTransform()
    inputs = [str(assets / "props" / "**" / "*.obj"), str(assets / "furniture" / "table.glb")]
    plan = plan_batch(inputs, tmp_path / "o", t, to="usda")
    rel = sorted(str(Path(task.output).relative_to(tmp_path / "o")) for task in plan.tasks)
    assert rel == ["ball.usda", "kitchen/bowl.usda", "table.usda"]


def test_help_documents_the_order():
    r = xft("batch", "--help")
    assert r.exit_code == 0
    assert "T(translate) · T(p) · R · S · T(-p)" in r.stdout
    assert "Y -> Z is +90 degrees about X" in r.stdout


@pytest.mark.skipif(
    __import__("multiprocessing").get_start_method() != "fork",
    reason="the crashing reader is patched in before the workers fork",
)
def test_a_crashing_worker_fails_only_its_file(assets, tmp_path, monkeypatch):
    from xformtree.jobs.batch import work

    real_check = work.not_regular

    def check(path):
        if Path(path).name == "crash.obj":
            os._exit(70)  # what a segfault in a reader looks like to the pool
        return real_check(path)

    monkeypatch.setattr(work, "not_regular", check)
    # 35 files in chunks of several: the crash also takes processed, uncommitted neighbours
    shutil.copy(assets / "props" / "ball.obj", assets / "props" / "crash.obj")
    report = tmp_path / "r.json"
    r = xft("batch", str(assets), "-o", str(tmp_path / "o"), "-j", "2", "--report", str(report))
    assert r.exit_code == 1
    files = {Path(f["input"]).name: f for f in json.loads(report.read_text())["files"]}
    assert len(files) == 35
    assert files["crash.obj"]["status"] == "failed"
    assert "worker process died on this file" in files["crash.obj"]["error"]
    others = {n: f["status"] for n, f in files.items() if n != "crash.obj"}
    assert set(others.values()) == {"ok"}, others
    assert "34 written, 0 skipped, 1 failed" in r.stderr


def test_outputs_are_flushed_in_groups_before_their_rename(assets, tmp_path, monkeypatch):
    """Default fsync: each group's temporaries are flushed (one sync_files call for the
    group, not one fsync per file) while no final name exists yet, then renamed."""
    from xformtree.jobs import batch as lib

    monkeypatch.setattr(lib.work, "GROUP_FILES", 3)
    monkeypatch.setattr(lib.work, "GROUP_SECONDS", 1e9)
    out = tmp_path / "out"
    calls: list[list[Path]] = []
    real_sync = atomic.sync_files

    def spy(paths):
        paths = [Path(p) for p in paths]
        for p in paths:  # flushed while still a temporary, its final name not there yet
            assert atomic.TEMP_MARK in p.name and p.is_file()
        calls.append(paths)
        real_sync(paths)

    monkeypatch.setattr(atomic, "sync_files", spy)
    single = []
    monkeypatch.setattr(atomic, "_fsync_file", lambda p: single.append(p))
    plan = plan_batch([str(assets / "**" / "*.ply")], out, BatchTransform(scale=(2, 2, 2)))
    n = len(plan.tasks)
    assert n >= 4
    results = lib.run_batch(plan)
    assert [r.status for r in results] == ["ok"] * n
    assert [len(c) for c in calls] == [3] * (n // 3) + ([n % 3] if n % 3 else [])
    assert len(single) == sum(len(c) for c in calls)  # each file flushed once, in sync_files
    finals = sorted(p for p in out.rglob("*") if p.is_file())
    assert len(finals) == n and not [p for p in finals if atomic.TEMP_MARK in p.name]


def test_no_fsync_flushes_nothing(assets, tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(atomic, "sync_files", lambda paths: calls.append(list(paths)))
    monkeypatch.setattr(atomic, "_fsync_file", lambda p: calls.append(p))
    plan = plan_batch([str(assets / "**" / "*.ply")], tmp_path / "o", BatchTransform(), fsync=False)
    from xformtree.jobs.batch import run_batch

    assert all(r.status == "ok" for r in run_batch(plan))
    assert calls == []


def test_a_rename_refused_at_commit_fails_only_that_file(tmp_path, monkeypatch):
    """An output that appears between the write and the group's commit (another process)
    is not overwritten without --overwrite: that file fails, the others are written."""
    from xformtree.jobs.batch import FileTask, process_files

    src = tmp_path / "in"
    src.mkdir()
    tasks = []
    for i in range(3):
        trimesh.creation.box().export(src / f"b{i}.ply")
        out = tmp_path / "out" / f"b{i}.ply"
        tasks.append(FileTask(i, str(src / f"b{i}.ply"), str(out), "ply", BatchTransform()))

    real_add = atomic.DeferredCommits.add

    def add(self, tmp, final, overwrite):
        real_add(self, tmp, final, overwrite)
        if final.name == "b1.ply":
            final.write_bytes(b"someone else's")

    monkeypatch.setattr(atomic.DeferredCommits, "add", add)
    results = process_files(tasks)
    assert [r.status for r in results] == ["ok", "failed", "ok"]
    assert "output exists" in results[1].error and "b1.ply" in results[1].error
    assert results[1].vertices is None
    assert (tmp_path / "out" / "b1.ply").read_bytes() == b"someone else's"
    left = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert left == ["b0.ply", "b1.ply", "b2.ply"]  # no temporary left behind
    box = trimesh.creation.box()
    got = trimesh.load(str(tmp_path / "out" / "b2.ply"), process=False)
    assert np.allclose(np.sort(got.vertices, axis=0), np.sort(box.vertices, axis=0))


def test_a_failed_flush_fails_its_group_and_renames_nothing(assets, tmp_path, monkeypatch):
    def eio(paths):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(atomic, "sync_files", eio)
    out = tmp_path / "out"
    plan = plan_batch([str(assets / "**" / "*.ply")], out, BatchTransform())
    from xformtree.jobs.batch import run_batch

    results = run_batch(plan)
    assert results and all(r.status == "failed" for r in results)
    assert all("Input/output error" in r.error for r in results)
    assert [p for p in out.rglob("*") if p.is_file()] == []  # no final name, no temporary


def test_process_files_tells_each_start_and_stops_between_files(tmp_path):
    """What the worker pool relies on: on_start(index) before each file, on_start(None)
    before each group's commit, and stop() ending the run between files with the files
    done so far committed (complete outputs) and the rest untouched."""
    from xformtree.jobs.batch import FileTask, process_files

    src = tmp_path / "in"
    src.mkdir()
    tasks = []
    for i in range(4):
        trimesh.creation.box().apply_translation([i, 0, 0]).export(src / f"b{i}.ply")
        out = tmp_path / "out" / f"b{i}.ply"
        tasks.append(FileTask(i, str(src / f"b{i}.ply"), str(out), "ply", BatchTransform()))
    events: list[int | None] = []
    results = process_files(tasks, on_start=events.append, stop=lambda: len(events) >= 2)
    assert events == [0, 1, None]  # two files, then the commit; b2 is never started
    assert [r.status for r in results] == ["ok", "ok"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["b0.ply", "b1.ply"]
    got = trimesh.load(str(tmp_path / "out" / "b1.ply"), process=False)
    want = trimesh.creation.box().apply_translation([1, 0, 0])
    assert np.allclose(np.sort(got.vertices, axis=0), np.sort(want.vertices, axis=0))
