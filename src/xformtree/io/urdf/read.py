"""The URDF scene reader: a robot at one joint configuration as a :class:`Scene`.

Frames are the links, depth-first from the root link; paths are link names from the root
down (``/base_link/shoulder_link``). A link's local matrix is its parent joint's
``T(origin xyz)·Rz(yaw)·Ry(pitch)·Rx(roll)·motion(q)`` (see
:mod:`xformtree.io.urdf.kinematics`); its ops spell that product out for ``explain``:
``translate``, ``rotate_z``, ``rotate_y``, ``rotate_x`` (degrees, as every op), and the
joint's motion (``axis_angle`` for revolute and continuous joints, ``translate`` for
prismatic ones), labelled with the joint's name, type, axis, limits and value.

Joint values: ``joints`` maps actuated joint names to values, radians and meters (revolute
and continuous values in degrees with ``degrees=True``); unset joints are 0. An unknown
name, or one of a fixed or mimic joint, is an error; a value outside the joint's limits is
a warning (an error with ``strict=True``). Floating and planar joints are the identity,
with a warning. Missing mesh files are ``missing-mesh`` findings at the ``<mesh>``
element. ``package_dirs`` are the folders ``package://`` names are looked up in.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import XformtreeError, XformtreeWarning
from ...scene.model import Finding, Frame, Scene
from ...transform.ops import Op
from .kinematics import KinematicModel
from .meshes import LinkGeometry
from .parse import Joint, Robot, parse_urdf

__all__ = [
    "JointOp",
    "UrdfFrame",
    "UrdfScene",
    "load_robot",
    "load_urdf_scene",
    "read_joint_file",
]


@dataclass(frozen=True)
class JointOp(Op):
    """An op of a URDF link, with the line ``explain`` shows for it (``text``)."""

    text: str = ""

    def label(self) -> str:
        return self.text or super().label()


@dataclass
class UrdfFrame(Frame):
    """A link: ``joint`` is its parent joint (None for the root), ``value`` that joint's
    value (radians or meters; None without one), ``visual`` and ``collision`` its
    geometry as mesh sources (None without elements)."""

    joint: Joint | None = None
    value: float | None = None
    visual: LinkGeometry | None = None
    collision: LinkGeometry | None = None

    def notes(self, time: float | None = None) -> list[str]:
        """One line on the parent joint: type, axis, limits, value."""
        return [] if self.joint is None else [joint_text(self.joint, self.value)]

    def tree_notes(self, time: float | None = None) -> list[str]:
        return self.notes(time)


class UrdfScene(Scene):
    """A robot at one configuration: ``robot`` (the parsed URDF), ``model`` (its
    :class:`KinematicModel`) and ``q`` (J,), the actuated joint values (radians, meters)."""

    robot: Robot
    model: KinematicModel
    q: np.ndarray


def _num(x: float) -> str:
    s = f"{x + 0.0:.6g}"
    return "0" if s == "-0" else s


def _value_text(jtype: str, v: float) -> str:
    if jtype == "prismatic":
        return f"{_num(v)} m"
    return f"{_num(math.degrees(v))}°"


def joint_text(j: Joint, value: float | None) -> str:
    """``revolute joint elbow about (0, 1, 0), limits [-180°, 180°], q = 30°``."""
    text = f"{j.type} joint {j.name}"
    if j.type in ("revolute", "continuous", "prismatic"):
        text += (" along " if j.type == "prismatic" else " about ") + (
            "(" + ", ".join(_num(a) for a in j.axis) + ")"
        )
        if j.lower is not None and j.upper is not None:
            lo, hi = _value_text(j.type, j.lower), _value_text(j.type, j.upper)
            text += f", limits [{lo}, {hi}]"
        if j.mimic is not None:
            other, m, o = j.mimic
            text += f", mimics {other} (q = {_num(m)}·q_{other} + {_value_text(j.type, o)})"
        if value is not None:
            text += f", q = {_value_text(j.type, value)}"
    elif j.type in ("floating", "planar"):
        text += ": its motion is not modelled (identity)"
    return text


def _ops(j: Joint, value: float | None) -> list[Op]:
    src = j.source
    ops: list[Op] = [
        JointOp(
            "translate",
            tuple(j.xyz),
            source=src,
            text=f"origin xyz {Op('translate', j.xyz).label()[10:]}",
        )
    ]
    rpy = (
        (
            ("rotate_z", j.rpy[2], "yaw"),
            ("rotate_y", j.rpy[1], "pitch"),
            ("rotate_x", j.rpy[0], "roll"),
        )
        if any(j.rpy)
        else ()  # no rotation in the origin: no rpy ops
    )
    for kind, angle, what in rpy:
        deg = math.degrees(angle)
        ops.append(JointOp(kind, deg, source=src, text=f"origin rpy {what}: {kind} {_num(deg)}°"))
    label = joint_text(j, value)
    if j.type in ("revolute", "continuous"):
        v = {"axis": tuple(j.axis), "angle": math.degrees(value or 0.0)}
        ops.append(JointOp("axis_angle", v, source=src, text=label))
    elif j.type == "prismatic":
        t = tuple(float(a * (value or 0.0)) for a in j.axis)
        ops.append(JointOp("translate", t, source=src, text=label))
    return ops


def read_joint_file(path: str | os.PathLike[str]) -> dict[str, float]:
    """A YAML or JSON mapping ``joint name -> number`` from ``path`` (located errors)."""
    from ..yaml.parser import load_yaml, read_source

    p = os.fspath(path)
    try:
        data = read_source(p)  # a regular file, bounded
    except OSError as e:
        raise XformtreeError(f"cannot read joint values: {e.strerror}", file=p) from None
    if p.lower().endswith(".json"):
        try:
            doc: Any = json.loads(data)
        except json.JSONDecodeError as e:
            raise XformtreeError(
                f"malformed JSON: {e.msg}", file=p, line=e.lineno, col=e.colno
            ) from None
    else:  # YAML 1.2, as scenes are read (1e-3 is a number), with located errors
        doc = load_yaml(data, p).data
    if not isinstance(doc, dict):
        raise XformtreeError("expected a mapping of joint names to numbers", file=p)
    out: dict[str, float] = {}
    for k, v in doc.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise XformtreeError(f"joint {k}: {v!r}: expected a finite number", file=p)
        out[str(k)] = float(v)
    return out


def load_robot(path: str | os.PathLike[str]) -> Robot:
    """Read and check the URDF file ``path``."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as fh:
            data = fh.read()
    except OSError as e:
        raise XformtreeError(f"cannot read the URDF: {e.strerror}", file=p) from None
    return parse_urdf(data, p)


def check_limits(
    model: KinematicModel, q: np.ndarray, strict: bool, where: str | None = None
) -> None:
    """Warn (or, ``strict``, raise) for values of ``q`` (N, J) outside their limits."""
    for name, row in model.outside_limits(q):
        j = model.robot.joints[name]
        v = float(np.atleast_2d(q)[row, model.column[name]])
        assert j.lower is not None and j.upper is not None
        msg = (
            f"joint {name}: {_value_text(j.type, v)} is outside its limits "
            f"[{_value_text(j.type, j.lower)}, {_value_text(j.type, j.upper)}]"
        )
        if strict:
            raise XformtreeError(
                msg, file=where or model.robot.file, line=None if where else j.source[1]
            )
        warnings.warn(msg, XformtreeWarning, stacklevel=2)


def load_urdf_scene(
    path: str | os.PathLike[str],
    *,
    joints: Mapping[str, float] | None = None,
    package_dirs: Sequence[str] = (),
    degrees: bool = False,
    strict: bool = False,
) -> UrdfScene:
    """Read the URDF ``path`` as a scene at the joint values ``joints`` (see the module
    docstring for units, limits and errors)."""
    robot = load_robot(path)
    model = KinematicModel(robot)
    q = model.configuration(joints, degrees=degrees)
    check_limits(model, q[None, :], strict)
    values = model.link_values(q[None, :])[0]
    local = model.local_matrices(q)
    findings: list[Finding] = []
    frames: list[Frame] = []
    parents = model.parents.tolist()
    paths: list[str] = []
    for i, link in enumerate(robot.links):
        p = parents[i]
        paths.append(("" if p < 0 else paths[p]) + "/" + link.name)
        j = model.joints[i]
        value = float(values[i]) if model.source[i] >= 0 else None
        if j is not None and j.type in ("floating", "planar"):
            warnings.warn(
                f"{j.source[0]}:{j.source[1]}:{j.source[2]}: joint {j.name} is {j.type}: "
                "its motion is not modelled (the identity)",
                XformtreeWarning,
                stacklevel=2,
            )
        visual = (
            LinkGeometry(link.name, link.visuals, robot.file, package_dirs)
            if link.visuals
            else None
        )
        collision = (
            LinkGeometry(link.name, link.collisions, robot.file, package_dirs)
            if link.collisions
            else None
        )
        for geom in (visual, collision):
            for e, f in geom.missing() if geom is not None else ():
                s = e.geometry.source or e.source
                findings.append(
                    Finding(
                        "missing-mesh",
                        f"link {link.name}: {e.role} mesh file not found: {f}",
                        paths[i],
                        s[0],
                        s[1],
                        s[2],
                    )
                )
        frames.append(
            UrdfFrame(
                path=paths[i],
                name=link.name,
                parent=p,
                ops=_ops(j, value) if j is not None else [],
                source=link.source,
                form="urdf",
                joint=j,
                value=value,
                visual=visual,
                collision=collision,
                mesh=visual if visual is not None else collision,
            )
        )
    scene = UrdfScene(
        frames,
        local,
        up_axis="Z",
        source=robot.file,
        findings=findings,
        default_time="static (URDF has no animation; joint values as given)",
    )
    scene.robot, scene.model, scene.q = robot, model, q
    return scene
