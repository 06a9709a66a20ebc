"""Bad URDF input: located errors (FILE:LINE:COL, link and joint names), never a traceback;
missing meshes a warning for world, an error for check and apply; joint values checked."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import xformtree
from xformtree.errors import XformtreeError, XformtreeWarning

XFT = Path(sys.executable).with_name("xft")
DATA = Path(__file__).parent / "data" / "urdf"


def xft(*args, stdin=None):
    proc = subprocess.run(
        [str(XFT), *map(str, args)], input=stdin, capture_output=True, text=True, timeout=60
    )
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


LINKS = '<link name="a"/>\n<link name="b"/>\n<link name="c"/>\n'


def _joint(name, parent, child, jtype="revolute", extra=""):
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/>'
        f'<child link="{child}"/>{extra}</joint>\n'
    )


def _write(tmp_path, body, name="r.urdf"):
    p = tmp_path / name
    p.write_text(f'<?xml version="1.0"?>\n<robot name="r">\n{body}</robot>\n')
    return p


CASES = [
    ("malformed", '<link name="a">\n', "malformed XML", None),
    ("unknown parent", LINKS + _joint("j1", "zz", "b"), "joint j1: unknown link 'zz'", 6),
    (
        "two parents",
        LINKS + _joint("j1", "a", "b") + _joint("j2", "c", "b"),
        "link b has two parents: joint j1 (line 6) and joint j2",
        7,
    ),
    (
        "cycle",
        LINKS + _joint("j0", "a", "b") + _joint("j1", "b", "c") + _joint("j2", "c", "b"),
        "two parents",
        8,
    ),
    (
        "zero axis",
        LINKS + _joint("j1", "a", "b", extra='<axis xyz="0 0 0"/>'),
        "joint j1: zero axis",
        6,
    ),
    (
        "lower > upper",
        LINKS + _joint("j1", "a", "b", extra='<limit lower="1" upper="-1"/>'),
        "joint j1: lower limit 1 > upper limit -1",
        6,
    ),
    (
        "mimic loop",
        LINKS
        + _joint("j1", "a", "b", extra='<mimic joint="j2"/>')
        + _joint("j2", "b", "c", extra='<mimic joint="j1"/>'),
        "mimic loop: j1 -> j2 -> j1",
        6,
    ),
    (
        "mimic unknown",
        LINKS + _joint("j1", "a", "b", extra='<mimic joint="q"/>') + _joint("j2", "b", "c"),
        "joint j1: mimics unknown joint 'q'",
        6,
    ),
    ("bad type", LINKS + _joint("j1", "a", "b", jtype="hinge"), "type 'hinge'", 6),
    ("no name", "<link/>\n", "a <link> without a name", 3),
    (
        "bad numbers",
        LINKS + _joint("j1", "a", "b", extra='<origin xyz="1 2"/>'),
        "expected 3 finite numbers",
        6,
    ),
    ("two roots", LINKS + _joint("j1", "a", "b"), "more than one root link", 5),
    ("duplicate link", '<link name="a"/>\n<link name="a"/>\n', "duplicate link name 'a'", 4),
    ("not a robot", None, "a URDF file has <robot>", 2),
]


@pytest.mark.parametrize("case,body,message,line", CASES, ids=[c[0] for c in CASES])
def test_located_errors(tmp_path, case, body, message, line):
    if body is None:
        p = tmp_path / "r.urdf"
        p.write_text('<?xml version="1.0"?>\n<model/>\n')
    else:
        p = _write(tmp_path, body)
    with pytest.raises(XformtreeError) as info:
        xformtree.load(p)
    e = info.value
    assert message in e.message, e.message
    assert e.file == str(p)
    if line is not None:
        assert e.line == line, (e.line, e.message)
        assert e.col is not None and e.col >= 1
    res = xft("world", p)
    assert res.returncode == 1
    assert res.stderr.startswith(f"xformtree: error: {p}:"), res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_a_real_cycle_lists_its_members(tmp_path):
    body = (
        '<link name="root"/><link name="a"/><link name="b"/>\n'
        + _joint("j0", "root", "x", "fixed")
        + _joint("ja", "b", "a")
        + _joint("jb", "a", "b")
    ).replace('"x"', '"root2"')
    body = '<link name="root2"/>\n' + body
    p = _write(tmp_path, body)
    with pytest.raises(XformtreeError, match=r"cycle in the joints: (a -> b -> a|b -> a -> b)"):
        xformtree.load(p)


def test_missing_meshes_warn_for_world_and_fail_check_and_apply(tmp_path):
    p = DATA / "simple_mechanism.urdf"
    res = xft("world", p)
    assert res.returncode == 0
    assert "warning" in res.stderr and "cone.stl" in res.stderr
    assert f"{p}:12:11" in res.stderr  # the <mesh> element
    res = xft("check", p)
    assert res.returncode == 1 and "cone.stl" in res.stdout + res.stderr
    res = xft("apply", p, "-o", tmp_path / "out")
    assert res.returncode == 1 and "cone.stl" in res.stderr


def test_joint_values_unknown_fixed_mimic_and_limits(tmp_path):
    arm = Path(__file__).parent.parent / "samples" / "arm6.urdf"
    with pytest.raises(XformtreeError, match="unknown joint 'nope'"):
        xformtree.load(arm, joints={"nope": 1.0})
    with pytest.raises(XformtreeError, match="finger_right takes no value: it mimics finger_left"):
        xformtree.load(arm, joints={"finger_right": 0.01})
    with pytest.raises(XformtreeError, match="gripper_mount takes no value: it is a fixed joint"):
        xformtree.load(arm, joints={"gripper_mount": 0.01})
    with pytest.warns(XformtreeWarning, match="elbow: 171.887° is outside its limits"):
        xformtree.load(arm, joints={"elbow": 3.0})
    with pytest.raises(XformtreeError, match="outside its limits"):
        xformtree.load(arm, joints={"elbow": 3.0}, strict=True)
    res = xft("world", arm, "tool0", "--joint", "nope=3")
    assert res.returncode == 1 and "unknown joint 'nope'" in res.stderr
    res = xft("world", arm, "--joint", "elbow=200")
    assert res.returncode == 0 and "warning: joint elbow: 200° is outside" in res.stderr
    res = xft("world", arm, "--joint", "elbow=200", "--strict")
    assert res.returncode == 1
    res = xft("world", arm, "--joint", "elbow")
    assert res.returncode == 2  # usage: not NAME=NUMBER
    res = xft(
        "world", Path(__file__).parent.parent / "samples" / "robot_arm.yaml", "--joint", "a=1"
    )
    assert res.returncode == 1 and "joints" in res.stderr


def test_floating_joint_is_identity_with_a_warning(tmp_path):
    p = _write(tmp_path, '<link name="a"/><link name="b"/>\n' + _joint("f", "a", "b", "floating"))
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        scene = xformtree.load(p)
    assert any("joint f is floating" in str(w.message) for w in got)
    assert (scene.world()[1] == __import__("numpy").eye(4)).all()


def test_joints_file_yaml_and_json(tmp_path):
    arm = Path(__file__).parent.parent / "samples" / "arm6.urdf"
    (tmp_path / "q.yaml").write_text("elbow: 45\nshoulder_pan: 30\n")
    (tmp_path / "q.json").write_text('{"elbow": 45, "shoulder_pan": 30}')
    a = xft("world", arm, "/**/tool0", "--joints", tmp_path / "q.yaml", "--format", "csv")
    b = xft("world", arm, "/**/tool0", "--joints", tmp_path / "q.json", "--format", "csv")
    c = xft("world", arm, "/**/tool0", "--joint", "elbow=45", "--joint", "shoulder_pan=30",
            "--format", "csv")  # fmt: skip
    assert a.returncode == b.returncode == c.returncode == 0, a.stderr + b.stderr
    assert a.stdout == b.stdout == c.stdout
    (tmp_path / "bad.json").write_text('{"elbow": "x"}')
    res = xft("world", arm, "--joints", tmp_path / "bad.json")
    assert res.returncode == 1 and "expected a finite number" in res.stderr


def test_joints_yaml_is_read_as_yaml_1_2_with_located_errors(tmp_path):
    """``1e-3`` is a number in YAML 1.2 (a string in YAML 1.1); a syntax error names its
    line and column; a device is refused instead of read without end."""
    arm = Path(__file__).parent.parent / "samples" / "arm6.urdf"
    (tmp_path / "q.yaml").write_text("elbow: 1e-3\n")
    a = xft("world", arm, "/**/tool0", "--joints", tmp_path / "q.yaml", "--format", "csv")
    b = xft("world", arm, "/**/tool0", "--joint", "elbow=0.001", "--format", "csv")
    assert a.returncode == b.returncode == 0, a.stderr
    assert a.stdout == b.stdout
    (tmp_path / "bad.yaml").write_text("elbow: [1,\n")
    res = xft("world", arm, "--joints", tmp_path / "bad.yaml")
    assert res.returncode == 1 and f"{tmp_path / 'bad.yaml'}:2:1: malformed YAML" in res.stderr
    res = xft("world", arm, "--joints", "/dev/zero")
    assert res.returncode == 1 and "not a regular file" in res.stderr
