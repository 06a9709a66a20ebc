"""Outputs of batch (and apply, convert, plot): nothing lost, nothing escapes.

User-visible rules run the installed ``xft`` in a subprocess. Outputs are read back with
trimesh (meshes), json (reports) and pxr (USD); expected vertices are computed here from
the inputs (``s·v + t``), never by xformtree.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from xformtree.io import atomic, temporaries

XFT = str(Path(sys.executable).with_name("xft"))
BOX = trimesh.creation.box(extents=(1.0, 2.0, 3.0))


def run(*args: str, cwd: Path | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    r = subprocess.run([XFT, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout)
    assert "Traceback" not in r.stderr, r.stderr
    return r


def box(path: Path, offset: float = 0.0) -> np.ndarray:
    path.parent.mkdir(parents=True, exist_ok=True)
    m = BOX.copy()
    m.apply_translation([offset, 0.0, 0.0])
    m.export(path)
    return np.asarray(m.vertices, dtype=np.float64)


def vertices(path: Path) -> np.ndarray:
    scene = trimesh.load(str(path), force="scene", process=False)
    return np.concatenate([np.asarray(g.vertices, dtype=np.float64) for g in scene.dump()])


def same_points(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.unique(a.round(5), axis=0), np.unique(b.round(5), axis=0)
    return a.shape == b.shape and np.allclose(a, b, atol=1e-5)


def files_below(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


# --------------------------------------------------------------------------------------------
# the report is an output like any other


def test_report_never_overwrites_an_input(tmp_path):
    src = tmp_path / "in"
    box(src / "a.stl")
    before = (src / "a.stl").read_bytes()
    r = run("batch", str(src), "-o", str(tmp_path / "out"), "--report", str(src / "a.stl"))
    assert r.returncode == 1 and "is an input" in r.stderr and "a.stl" in r.stderr
    assert (src / "a.stl").read_bytes() == before
    assert not (tmp_path / "out").exists() or files_below(tmp_path / "out") == []
    # through a symlink too
    (tmp_path / "alias.stl").symlink_to(src / "a.stl")
    r = run("batch", str(src), "-o", str(tmp_path / "out"), "--report", str(tmp_path / "alias.stl"),
            "--overwrite")  # fmt: skip
    assert r.returncode == 1 and "is an input" in r.stderr
    assert (src / "a.stl").read_bytes() == before


def test_report_is_not_an_output_nor_an_existing_file_without_overwrite(tmp_path):
    src, out = tmp_path / "in", tmp_path / "out"
    box(src / "a.stl")
    r = run("batch", str(src), "-o", str(out), "--report", str(out / "a.stl"))
    assert r.returncode == 1 and "report is one of the batch's outputs" in r.stderr
    assert not out.exists() or files_below(out) == []
    report = tmp_path / "r.json"
    report.write_text("keep me")
    r = run("batch", str(src), "-o", str(out), "--report", str(report))
    assert r.returncode == 1 and "output exists" in r.stderr and str(report) in r.stderr
    assert report.read_text() == "keep me" and (not out.exists() or files_below(out) == [])
    r = run("batch", str(src), "-o", str(out), "--report", str(report), "--overwrite")
    assert r.returncode == 0, r.stderr
    doc = json.loads(report.read_text())
    assert [f["status"] for f in doc["files"]] == ["ok"]
    assert not [p for p in os.listdir(tmp_path) if atomic.TEMP_MARK in p]


def test_report_in_a_missing_or_read_only_folder_fails_before_any_output(tmp_path):
    src, out = tmp_path / "in", tmp_path / "out"
    box(src / "a.stl")
    r = run("batch", str(src), "-o", str(out), "--report", str(tmp_path / "nope" / "r.json"))
    assert r.returncode == 1 and "does not exist" in r.stderr and "nope" in r.stderr
    assert not out.exists() or files_below(out) == []
    if os.geteuid() == 0:
        return  # root writes to read-only folders anyway
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        r = run("batch", str(src), "-o", str(out), "--report", str(locked / "r.json"))
    finally:
        locked.chmod(0o755)
    assert r.returncode == 1 and "not writable" in r.stderr
    assert not out.exists() or files_below(out) == []


# --------------------------------------------------------------------------------------------
# .gltf + buffers: replaced as a unit; --skip-existing checks what it keeps


def _gltf_buffers(path: Path) -> list[Path]:
    doc = json.loads(path.read_text())
    return [path.parent / b["uri"] for b in doc["buffers"]]


def test_gltf_pair_killed_between_renames_stays_consistent(tmp_path, monkeypatch):
    """A kill after the new buffer is in place but before the .gltf's rename leaves the old
    .gltf with the old buffer it names (fixed buffer names would pair it with the new one);
    a completed run leaves one buffer, the one its .gltf names."""
    from xformtree.jobs.batch import BatchTransform, plan_batch, run_batch

    src, out = tmp_path / "in", tmp_path / "out"
    v = box(src / "a.ply")
    run_batch(plan_batch([str(src)], out, BatchTransform(), to="gltf"))
    assert same_points(vertices(out / "a.gltf"), v)

    real = atomic._rename

    def killed_before_gltf(tmp, final, overwrite):
        if final.suffix == ".gltf":
            raise KeyboardInterrupt  # the process dies here
        real(tmp, final, overwrite)

    monkeypatch.setattr(atomic, "_rename", killed_before_gltf)
    plan = plan_batch([str(src)], out, BatchTransform(scale=(2, 2, 2)), to="gltf", overwrite=True)
    with pytest.raises(KeyboardInterrupt):
        run_batch(plan)
    monkeypatch.undo()
    assert same_points(vertices(out / "a.gltf"), v)  # old .gltf, old buffer: consistent

    plan = plan_batch([str(src)], out, BatchTransform(scale=(2, 2, 2)), to="gltf", overwrite=True)
    (r,) = run_batch(plan)
    assert r.status == "ok"
    assert same_points(vertices(out / "a.gltf"), 2 * v)
    bins = sorted(p.name for p in out.iterdir() if p.suffix == ".bin")
    assert bins == [p.name for p in _gltf_buffers(out / "a.gltf")]  # stale buffers removed


def test_skip_existing_redoes_a_gltf_whose_buffer_is_missing_or_short(tmp_path):
    src, out = tmp_path / "in", tmp_path / "out"
    v = box(src / "a.ply")
    box(src / "b.ply", offset=5.0)
    assert run("batch", str(src), "-o", str(out), "--to", "gltf").returncode == 0
    (buf_a,) = _gltf_buffers(out / "a.gltf")
    buf_a.unlink()
    (buf_b,) = _gltf_buffers(out / "b.gltf")
    buf_b.write_bytes(buf_b.read_bytes()[:10])
    report = tmp_path / "r.json"
    r = run("batch", str(src), "-o", str(out), "--to", "gltf", "--skip-existing",
            "--report", str(report))  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads(report.read_text())
    assert [f["status"] for f in doc["files"]] == ["ok", "ok"]
    assert same_points(vertices(out / "a.gltf"), v)
    assert same_points(vertices(out / "b.gltf"), v + [5.0, 0, 0])
    # complete now: kept
    r = run("batch", str(src), "-o", str(out), "--to", "gltf", "--skip-existing",
            "--report", str(report), "--overwrite")  # fmt: skip
    assert r.returncode == 2  # --overwrite and --skip-existing exclude each other
    report.unlink()
    r = run("batch", str(src), "-o", str(out), "--to", "gltf", "--skip-existing",
            "--report", str(report))  # fmt: skip
    assert [f["status"] for f in json.loads(report.read_text())["files"]] == ["skipped"] * 2


def test_skip_existing_redoes_a_truncated_glb(tmp_path):
    src, out = tmp_path / "in", tmp_path / "out"
    v = box(src / "a.stl")
    assert run("batch", str(src), "-o", str(out), "--to", "glb").returncode == 0
    data = (out / "a.glb").read_bytes()
    (out / "a.glb").write_bytes(data[: len(data) // 2])
    r = run("batch", str(src), "-o", str(out), "--to", "glb", "--skip-existing")
    assert r.returncode == 0 and "1 written" in r.stderr, r.stderr
    assert (out / "a.glb").read_bytes() == data and same_points(vertices(out / "a.glb"), v)


# --------------------------------------------------------------------------------------------
# every input gets its output or an entry


def test_a_symlink_beside_its_target_gets_its_own_output(tmp_path):
    src, out = tmp_path / "in", tmp_path / "out"
    v = box(src / "a.stl")
    (src / "link.stl").symlink_to("a.stl")
    report = tmp_path / "r.json"
    r = run("batch", str(src), "-o", str(out), "--translate", "1,0,0", "--report", str(report))
    assert r.returncode == 0, r.stderr
    assert files_below(out) == ["a.stl", "link.stl"]
    for name in ("a.stl", "link.stl"):
        assert same_points(vertices(out / name), v + [1.0, 0, 0])
    doc = json.loads(report.read_text())
    assert sorted(Path(f["input"]).name for f in doc["files"]) == ["a.stl", "link.stl"]


def test_an_input_given_twice_has_an_entry_saying_why(tmp_path):
    src, out = tmp_path / "in", tmp_path / "out"
    box(src / "a.stl")
    report = tmp_path / "r.json"
    r = run("batch", str(src / "a.stl"), str(src / "a.stl"), "-o", str(out),
            "--report", str(report))  # fmt: skip
    assert r.returncode == 0, r.stderr
    files = json.loads(report.read_text())["files"]
    assert [f["status"] for f in files] == ["ok", "skipped"]
    assert "same input path" in files[1]["note"] and "same input path" in r.stderr


def test_fifo_and_device_inputs_fail_with_a_reason_and_the_batch_goes_on(tmp_path):
    src, out = tmp_path / "in", tmp_path / "out"
    v = box(src / "a.stl")
    os.mkfifo(src / "pipe.stl")
    (src / "zero.ply").symlink_to("/dev/zero")
    report = tmp_path / "r.json"
    r = run("batch", str(src / "pipe.stl"), str(src / "zero.ply"), str(src / "a.stl"),
            "-o", str(out), "--report", str(report), timeout=30)  # fmt: skip
    assert r.returncode == 1
    assert "pipe.stl: a FIFO, not a regular file" in r.stderr
    assert "zero.ply: a device, not a regular file" in r.stderr
    assert "AttributeError" not in r.stderr
    assert files_below(out) == ["a.stl"] and same_points(vertices(out / "a.stl"), v)
    statuses = [f["status"] for f in json.loads(report.read_text())["files"]]
    assert statuses == ["failed", "failed", "ok"]
    # a folder holding one: reported too, not silently left out
    r = run("batch", str(src), "-o", str(tmp_path / "out2"), timeout=30)
    assert r.returncode == 1 and "pipe.stl: a FIFO" in r.stderr


# --------------------------------------------------------------------------------------------
# nothing escapes the output folder


def test_a_linked_folder_below_the_output_folder_is_refused(tmp_path):
    src, out, victim = tmp_path / "in", tmp_path / "out", tmp_path / "victim"
    box(src / "sub" / "a.stl")
    victim.mkdir()
    out.mkdir()
    (out / "sub").symlink_to("../victim")
    r = run("batch", str(src), "-o", str(out))
    assert r.returncode == 1 and "symbolic link" in r.stderr and str(out / "sub") in r.stderr
    assert os.listdir(victim) == []
    # the output folder itself may be a link: the user named it
    (tmp_path / "real").mkdir()
    (tmp_path / "named").symlink_to("real")
    r = run("batch", str(src), "-o", str(tmp_path / "named"))
    assert r.returncode == 0, r.stderr
    assert files_below(tmp_path / "real") == ["sub/a.stl"]


def test_apply_refuses_a_linked_folder_below_its_output_folder(tmp_path):
    box(tmp_path / "box.stl")
    scene = tmp_path / "scene.yaml"
    scene.write_text(
        "xformtree: 1\nframes:\n  - name: sub\n    children:\n"
        "      - name: box\n        translate: [1, 0, 0]\n        mesh: box.stl\n"
    )
    out, victim = tmp_path / "out", tmp_path / "victim"
    victim.mkdir()
    out.mkdir()
    (out / "sub").symlink_to("../victim")
    r = run("apply", str(scene), "-o", str(out), "--to", "stl")
    assert r.returncode == 1 and "symbolic link" in r.stderr and str(out / "sub") in r.stderr
    assert os.listdir(victim) == []


# --------------------------------------------------------------------------------------------
# results 32-bit floats cannot hold


@pytest.mark.parametrize("to", ["stl", "ply", "glb"])
def test_scale_that_overflows_float32_fails_the_file(tmp_path, to):
    src, out = tmp_path / "in", tmp_path / "out"
    box(src / "a.stl")
    r = run("batch", str(src), "-o", str(out), "--to", to, "--scale", "1e40")
    assert r.returncode == 1 and "overflow 32-bit floats" in r.stderr and "a.stl" in r.stderr
    assert not out.exists() or files_below(out) == []


def test_scale_that_collapses_the_mesh_fails_the_file(tmp_path):
    src, out = tmp_path / "in", tmp_path / "out"
    box(src / "a.stl")
    r = run("batch", str(src), "-o", str(out), "--scale", "1e-300")
    assert r.returncode == 1 and "collapses the geometry" in r.stderr and "a.stl" in r.stderr
    assert not out.exists() or files_below(out) == []
    r = run("batch", str(src), "-o", str(out), "--scale", "1e-3")  # small, not collapsed
    assert r.returncode == 0, r.stderr
    assert same_points(vertices(out / "a.stl"), 1e-3 * np.asarray(BOX.vertices))


# --------------------------------------------------------------------------------------------
# names, messages, listing


def test_a_long_valid_name_is_written(tmp_path):
    src, out = tmp_path / "in", tmp_path / "out"
    name = "n" * 240 + ".stl"  # 244 characters: valid (255 max); name + old suffix was not
    v = box(src / name)
    r = run("batch", str(src), "-o", str(out), "--translate", "0,1,0")
    assert r.returncode == 0, r.stderr
    assert same_points(vertices(out / name), v + [0, 1.0, 0])


def test_full_disk_names_the_output(tmp_path, monkeypatch):
    import errno

    from xformtree.jobs.batch import BatchTransform, plan_batch, run_batch

    src, out = tmp_path / "in", tmp_path / "out"
    box(src / "a.stl")
    plan = plan_batch([str(src)], out, BatchTransform())

    def full(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    out.mkdir()
    monkeypatch.setattr(atomic, "check_writable_folder", lambda folder: None)  # it fills later
    monkeypatch.setattr(atomic.os, "write", full)
    (r,) = run_batch(plan)
    monkeypatch.undo()
    assert r.status == "failed"
    assert r.error == f"{out / 'a.stl'}: cannot write: No space left on device"
    assert files_below(out) == []


def test_dry_run_escapes_tabs_and_newlines(tmp_path):
    src = tmp_path / "in"
    box(src / "a\tb\nc.stl")
    r = run("batch", str(src), "-o", str(tmp_path / "out"), "--dry-run")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 1 and len(lines[0].split("\t")) == 3
    status, shown_in, shown_out = lines[0].split("\t")
    assert status == "planned" and shown_in.endswith("a\\tb\\nc.stl")
    assert shown_out == str(tmp_path / "out" / "a\\tb\\nc.stl")


# --------------------------------------------------------------------------------------------
# concurrent runs, killed workers, temporaries


def test_concurrent_skip_existing_run_skips_what_the_other_just_wrote(tmp_path, monkeypatch):
    """Run B plans a.stl (absent), run A writes it before B renames: B skips it."""
    from xformtree.jobs.batch import BatchTransform, plan_batch, run_batch

    src, out = tmp_path / "in", tmp_path / "out"
    box(src / "a.stl")
    plan = plan_batch([str(src)], out, BatchTransform(), skip_existing=True)
    real = atomic.DeferredCommits.commit

    def other_run_wins(self):
        (out / "a.stl").write_bytes(b"written by the other run")
        return real(self)

    monkeypatch.setattr(atomic.DeferredCommits, "commit", other_run_wins)
    (r,) = run_batch(plan)
    assert r.status == "skipped", r.error
    assert (out / "a.stl").read_bytes() == b"written by the other run"
    assert files_below(out) == ["a.stl"]


KILLED_WORKER = """
import os, sys
from pathlib import Path
from xformtree.io import atomic
from xformtree.jobs import batch as lib

from xformtree.jobs.batch import pool

if pool._context().get_start_method() != "fork":
    sys.exit(3)  # no fork here: the patch would not reach the workers
real = atomic.write_bytes

def dies_mid_file(final, data, opts=None):
    if Path(final).name == "m2.stl":
        with open(atomic.temporary_name(final), "wb") as fh:
            fh.write(data[:10])
        os._exit(9)
    real(final, data, opts or atomic.WriteOptions())

atomic.write_bytes = dies_mid_file
src, out = sys.argv[1], sys.argv[2]
results = lib.run_batch(lib.plan_batch([src], out, lib.BatchTransform()), jobs=2)
print(" ".join(f"{Path(r.input).name}={r.status}" for r in results))
"""


def test_a_killed_worker_leaves_no_temporary_after_the_run(tmp_path):
    """A worker dies (os._exit) after writing half a temporary; the run removes it at its
    end instead of leaving it to the next run. (A fresh process, so workers are forked and
    inherit the patch that kills them.)"""
    src, out = tmp_path / "in", tmp_path / "out"
    for i in range(4):
        box(src / f"m{i}.stl", offset=float(i))
    r = subprocess.run([sys.executable, "-c", KILLED_WORKER, str(src), str(out)],
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    if r.returncode == 3:
        pytest.skip("no fork start method on this platform")
    assert r.returncode == 0, r.stderr
    assert "m2.stl=failed" in r.stdout and "m0.stl=ok" in r.stdout
    assert files_below(out) == ["m0.stl", "m1.stl", "m3.stl"]  # no temporary left


def test_host_ids_differ_for_hosts_sharing_a_long_prefix(monkeypatch):
    import socket

    prefix = "compute-node-of-the-big-cluster-rack-0042-"  # 42 characters
    ids = set()
    for name in (prefix + "a", prefix + "b"):
        monkeypatch.setattr(socket, "gethostname", lambda name=name: name)
        ids.add(temporaries._host_id())
    assert len(ids) == 2


def test_stale_cleaner_keeps_live_and_foreign_temporaries(tmp_path):
    """Another live process's temporary (same host) and another host's (same pid) stay."""
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        mark, run_id = atomic.TEMP_MARK, "abcdefabcdef"
        live = tmp_path / f"{mark}.{temporaries._HOST}.{sleeper.pid}.{run_id}.00000001.stl"
        foreign = tmp_path / f"{mark}.0123456789ab.{sleeper.pid + 999999}.{run_id}.00000002.stl"
        for p in (live, foreign):
            p.write_bytes(b"x")
        assert atomic.remove_stale_temporaries(tmp_path) == 0
        assert live.exists() and foreign.exists()
    finally:
        sleeper.kill()
        sleeper.wait()
    assert atomic.remove_stale_temporaries(tmp_path) == 1  # its process is gone now
    assert not live.exists() and foreign.exists()


# --------------------------------------------------------------------------------------------
# no command writes over a file it reads


def _scene_with_usda_mesh(tmp_path: Path) -> tuple[Path, Path]:
    from pxr import Usd, UsdGeom

    mesh = tmp_path / "box.usda"
    stage = Usd.Stage.CreateNew(str(mesh))
    geom = UsdGeom.Mesh.Define(stage, "/box")
    geom.CreatePointsAttr([tuple(p) for p in BOX.vertices])
    geom.CreateFaceVertexCountsAttr([3] * len(BOX.faces))
    geom.CreateFaceVertexIndicesAttr(BOX.faces.reshape(-1).tolist())
    stage.SetDefaultPrim(geom.GetPrim())
    stage.Save()
    scene = tmp_path / "scene.yaml"
    scene.write_text("xformtree: 1\nframes:\n  - name: box\n    mesh: box.usda\n")
    return scene, mesh


@pytest.mark.parametrize("alias", ["same", "symlink", "hardlink", "dotdot"])
def test_convert_never_writes_over_a_mesh_the_scene_reads(tmp_path, alias):
    scene, mesh = _scene_with_usda_mesh(tmp_path)
    before = mesh.read_bytes()
    target = {
        "same": mesh,
        "symlink": tmp_path / "alias.usda",
        "hardlink": tmp_path / "hard.usda",
        "dotdot": tmp_path / "sub" / ".." / "box.usda",
    }[alias]
    if alias == "symlink":
        target.symlink_to(mesh)
    elif alias == "hardlink":
        os.link(mesh, target)
    elif alias == "dotdot":
        (tmp_path / "sub").mkdir()
    r = run("convert", str(scene), str(target), "--overwrite")
    assert r.returncode == 1 and "never overwrites its input" in r.stderr, r.stderr
    assert mesh.read_bytes() == before


def test_plot_never_writes_over_a_file_the_scene_reads(tmp_path):
    pytest.importorskip("matplotlib")
    box(tmp_path / "box.stl")
    (tmp_path / "picture.png").symlink_to("box.stl")
    scene = tmp_path / "scene.yaml"
    scene.write_text("xformtree: 1\nframes:\n  - name: box\n    mesh: box.stl\n")
    before = (tmp_path / "box.stl").read_bytes()
    r = run("plot", str(scene), "-o", str(tmp_path / "picture.png"))
    assert r.returncode == 1 and "never overwrites its input" in r.stderr, r.stderr
    assert (tmp_path / "box.stl").read_bytes() == before


def test_long_gltf_names_keep_their_buffers_apart(tmp_path):
    """Two 240-character names sharing a 239-character prefix: each .gltf finds its own
    buffer, and rewriting one never removes the other's."""
    src, out = tmp_path / "in", tmp_path / "out"
    a, b = "g" * 239 + "a", "g" * 239 + "b"
    va = box(src / f"{a}.ply")
    vb = box(src / f"{b}.ply", offset=3.0)
    r = run("batch", str(src), "-o", str(out), "--to", "gltf")
    assert r.returncode == 0, r.stderr
    r = run("batch", str(src / f"{a}.ply"), "-o", str(out), "--to", "gltf", "--overwrite",
            "--translate", "0,0,1")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert same_points(vertices(out / f"{a}.gltf"), va + [0, 0, 1.0])
    assert same_points(vertices(out / f"{b}.gltf"), vb)
    bins = sorted(p.name for p in out.iterdir() if p.suffix == ".bin")
    named = [p.name for n in (a, b) for p in _gltf_buffers(out / f"{n}.gltf")]
    assert bins == sorted(named) and all(len(n.encode()) <= 255 for n in bins)
