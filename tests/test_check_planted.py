"""``check`` on a generated USD stage: hundreds of random clean prims and one prim for
each finding kind planted among them. What check reports is compared with what the test
finds by itself with pxr: attribute queries (xformOpOrder, op values, time samples) read
with the rules written out here, and UsdGeom.XformCache's local and world matrices for
the non-finite ones. The same findings come out when every frame is checked op by op.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pxr")
from pxr import Gf, Sdf, Usd, UsdGeom, Vt  # noqa: E402

from xformtree.io.usd.read import load_usd_scene  # noqa: E402
from xformtree.scene.check import check_loaded, check_scene  # noqa: E402

N_CLEAN = 300
GIMBAL = 0.1  # degrees from the singular middle angle (the documented threshold)
INF = float("inf")


def _op(prim, name: str, type_name, value=None, samples=None):
    attr = prim.CreateAttribute(name, type_name)
    if value is not None:
        attr.Set(value)
    for t, v in (samples or {}).items():
        attr.Set(v, Usd.TimeCode(t))
    return attr


def _order(prim, tokens: list[str]) -> None:
    prim.CreateAttribute("xformOpOrder", Sdf.ValueTypeNames.TokenArray, False).Set(
        Vt.TokenArray(tokens)
    )


def make_stage(path) -> dict[str, str]:
    """The stage (no upAxis authored) and the prim planted for each finding code."""
    rng = np.random.default_rng(7)
    stage = Usd.Stage.CreateNew(str(path))
    t = Sdf.ValueTypeNames
    stage.DefinePrim("/World", "Xform")
    for i in range(N_CLEAN):  # random TRS, a few levels deep
        parent = "/World" if i < 10 else f"/World/c{rng.integers(0, 10)}"
        prim = stage.DefinePrim(f"{parent}/c{i}", "Xform")
        _op(prim, "xformOp:translate", t.Double3, Gf.Vec3d(*rng.normal(size=3).tolist()))
        angles = rng.uniform(-180, 180, 3)
        angles[1] = rng.uniform(-80, 80)  # away from a lock
        _op(prim, "xformOp:rotateXYZ", t.Float3, Gf.Vec3f(*angles.tolist()))
        _op(prim, "xformOp:scale", t.Float3, Gf.Vec3f(*rng.uniform(0.5, 2, 3).tolist()))
        _order(prim, ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"])
    planted: dict[str, str] = {}

    def plant(code: str, name: str, ops: list[tuple], order: list[str] | None = None):
        prim = stage.DefinePrim(f"/World/c3/{name}", "Xform")
        for op in ops:
            _op(prim, *op)
        _order(prim, order if order is not None else [op[0] for op in ops])
        planted[f"{code} {name}"] = str(prim.GetPath())
        return prim

    plant("gimbal-lock", "gimbal", [("xformOp:rotateZXY", t.Float3, Gf.Vec3f(89.96, 5, 10))])
    plant(
        "gimbal-lock",
        "trs_gimbal",
        [
            ("xformOp:translate", t.Double3, Gf.Vec3d(1, 2, 3)),
            ("xformOp:rotateYXZ", t.Float3, Gf.Vec3f(-90.03, 40, -20)),
            ("xformOp:scale", t.Float3, Gf.Vec3f(1, -2, -1)),
        ],
    )
    plant(
        "negative-scale",
        "sr_gimbal",
        [
            ("xformOp:scale", t.Float3, Gf.Vec3f(-3, 1, -1)),
            ("xformOp:rotateXZY", t.Float3, Gf.Vec3f(10, 269.95, 30)),
        ],
    )
    plant("singular", "flat", [("xformOp:scale", t.Double3, Gf.Vec3d(0, 1, 1))])
    plant("negative-scale", "turned", [("xformOp:scale", t.Float3, Gf.Vec3f(-1, -1, 1))])
    plant("mirror", "mirrored", [("xformOp:scale", t.Float3, Gf.Vec3f(-1, 2, 1))])
    shear = Gf.Matrix4d(1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1)
    plant("non-orthonormal", "sheared", [("xformOp:transform", t.Matrix4d, shear)])
    plant(
        "reset-not-first",
        "late_reset",
        [("xformOp:translate", t.Double3, Gf.Vec3d(1, 0, 0))],
        ["xformOp:translate", "!resetXformStack!"],
    )
    plant(
        "unmatched-invert",
        "half_pair",
        [("xformOp:translate:p", t.Double3, Gf.Vec3d(1, 0, 0))],
        ["!invert!xformOp:translate:p"],
    )
    plant("unmatched-pivot", "pivot", [("xformOp:translate:pivot", t.Float3, Gf.Vec3f(0, 1, 0))])
    keys = {0: Gf.Matrix4d(1), 10: Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(0, 0, 1), 90))}
    plant("time-sampled-transform", "keyed", [("xformOp:transform", t.Matrix4d, None, keys)])
    plant(
        "no-default-value",
        "samples_only",
        [("xformOp:translate", t.Double3, None, {0: Gf.Vec3d(0), 5: Gf.Vec3d(1, 0, 0)})],
    )
    plant("non-unit-quaternion", "long_quat", [("xformOp:orient", t.Quatf, Gf.Quatf(2, 0, 0, 0))])
    plant("missing-op-attribute", "no_attr", [], ["xformOp:translate:gone"])
    plant(
        "singular",
        "inverse_of_flat",
        [("xformOp:scale", t.Double3, Gf.Vec3d(1, 0, 1))],
        ["!invert!xformOp:scale"],
    )
    far = plant("non-finite", "far", [("xformOp:translate", t.Double3, Gf.Vec3d(INF, 0, 0))])
    stage.DefinePrim(far.GetPath().AppendChild("below"), "Xform")
    stage.Save()
    return planted


def expected(path) -> set[tuple[str, str]]:
    """(code, prim) of every finding, by the rules, from pxr's own answers."""
    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.XformCache()
    out: set[tuple[str, str]] = set()
    out |= {("missing-up-axis", None), ("missing-meters-per-unit", None)}  # not authored
    for prim in stage.Traverse():
        p = str(prim.GetPath())
        xf = UsdGeom.Xformable(prim)
        order = [str(x) for x in (xf.GetXformOpOrderAttr().Get() or [])]
        if "!resetXformStack!" in order[1:]:
            out.add(("reset-not-first", p))
        names = [o.removeprefix("!invert!") for o in order]
        for o, name in zip(order, names, strict=True):
            if o == "!resetXformStack!":
                continue
            attr = prim.GetAttribute(name)
            if o.startswith("!invert!") and order.count(name) == 0:
                out.add(("unmatched-invert", p))
            if name.endswith("pivot") and "!invert!" + name not in order:
                out.add(("unmatched-pivot", p))
            if not attr:
                out.add(("missing-op-attribute", p))
                continue
            samples = attr.GetNumTimeSamples()
            value = attr.Get()
            if samples and not attr.HasAuthoredValue() or (samples and value is None):
                out.add(("no-default-value", p))
            if name.startswith("xformOp:transform") and samples > 1:
                out.add(("time-sampled-transform", p))
            if value is None:
                continue
            kind = name.split(":")[1]
            if kind == "orient":
                q = (value.GetReal(), *value.GetImaginary())
                if abs(math.sqrt(sum(x * x for x in q)) - 1) > 1e-6:
                    out.add(("non-unit-quaternion", p))
            if kind.startswith("rotate") and len(kind) == len("rotateXYZ"):
                middle = value["XYZ".index(kind[-2])]
                d = (middle - 90) % 180
                if min(d, 180 - d) <= GIMBAL:
                    out.add(("gimbal-lock", p))
            if kind == "scale":
                s = list(value)
                if 0 in s:
                    out.add(("singular", p))  # a warning, or an error when inverted
                neg = sum(x < 0 for x in s)
                if neg:
                    out.add(("mirror" if neg % 2 else "negative-scale", p))
            if kind == "transform":
                a = np.array(value)[:3, :3]
                if np.abs(a.T @ a - np.eye(3)).max() > 1e-6:
                    out.add(("non-orthonormal", p))
                if np.linalg.det(a) < 0:
                    out.add(("mirror", p))
            if kind != "orient" and not np.isfinite(np.array(value, dtype=float)).all():
                out.add(("undefined", p))  # the op's matrix
        if xf:
            try:
                local = np.array(cache.GetLocalTransformation(prim)[0])
            except Exception:  # a singular !invert!: USD cannot compute it
                local = np.full((4, 4), np.nan)
            world = np.array(cache.GetLocalToWorldTransform(prim))
            if not np.isfinite(local).all() or not np.isfinite(world).all():
                out.add(("non-finite", p))
    return out


@pytest.fixture(scope="module")
def planted_stage(tmp_path_factory):
    path = tmp_path_factory.mktemp("planted") / "planted.usda"
    return path, make_stage(path)


def test_check_finds_every_planted_problem_and_nothing_else(planted_stage):
    path, planted = planted_stage
    want = expected(path)
    found = check_scene(path)
    got = {(f.code, f.frame) for f in found}
    assert got == want, (got - want, want - got)
    for what, prim in planted.items():  # one of each kind, where it was planted
        assert (what.split()[0], prim) in got, what
    by_code = {f.code for f in found if f.severity == "error"}
    assert by_code == {"missing-op-attribute", "singular", "undefined", "non-finite"}


def test_check_and_world_agree_on_the_matrices(planted_stage):
    path, _ = planted_stage
    scene = load_usd_scene(path)
    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.XformCache()
    paths = [scene.path(i) for i in range(len(scene))]
    local_ok, world_ok, want = [], [], []
    for p in paths:
        prim = stage.GetPrimAtPath(p)
        try:
            local_ok.append(np.isfinite(np.array(cache.GetLocalTransformation(prim)[0])).all())
        except Exception:  # a singular !invert!: USD cannot compute it
            local_ok.append(False)
        want.append(np.array(cache.GetLocalToWorldTransform(prim)).T)
        world_ok.append(np.isfinite(want[-1]).all())
    local_ok, world_ok, want = np.array(local_ok), np.array(world_ok), np.array(want)
    world = np.asarray(scene.world())
    assert (np.isfinite(world).all(axis=(1, 2)) == world_ok).all()
    np.testing.assert_allclose(world[world_ok], want[world_ok], atol=1e-9)
    found = check_loaded(scene)
    bad_local = {f.frame for f in found if f.message == "local matrix is not finite"}
    assert bad_local == {paths[i] for i in np.flatnonzero(~local_ok)}
    below = np.flatnonzero(local_ok & ~world_ok)
    (world_finding,) = [f for f in found if f.message.startswith("world matrix is not finite")]
    assert world_finding.frame == paths[below[0]]
    assert f"(and {len(below) - 1} frames below)" in world_finding.message or len(below) == 1


def test_screened_check_equals_the_op_by_op_check(planted_stage, monkeypatch):
    path, _ = planted_stage
    for time in (None, 5.0):
        screened = check_scene(path, time)
        with monkeypatch.context() as m:
            m.setattr(type(load_usd_scene(path)), "op_table", lambda self, time=None: None)
            every = check_scene(path, time)
        assert screened == every
