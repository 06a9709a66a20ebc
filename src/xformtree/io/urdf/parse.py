"""URDF text -> a checked :class:`Robot` (links, joints, geometry), every element located.

The parser is the standard library's expat (no third-party XML stack): it reports the
line and column of every element, so each error names ``FILE:LINE:COL`` and the link or
joint. Only the elements that define the kinematic tree and its geometry are read
(``link``, ``joint``, ``origin``, ``axis``, ``limit``, ``mimic``, ``visual``,
``collision``, ``geometry``); everything else (materials, transmissions, gazebo, inertial)
is skipped. DTDs and entity declarations are refused (no entity expansion).

Conventions (the URDF specification): lengths in meters, angles in radians; ``origin``
is ``T(xyz)·R(rpy)`` with ``R = Rz(yaw)·Ry(pitch)·Rx(roll)`` (fixed axes x, y, z); a
missing ``axis`` is ``1 0 0``, a missing ``origin`` the identity; ``mimic`` has
``multiplier`` 1 and ``offset`` 0 by default.

Checked here, each an :class:`XformtreeError` at the element: malformed XML, a root
element that is not ``robot``, missing or duplicate link / joint names, unknown joint
types, numbers that are not 3 finite values, a zero axis, ``lower > upper``, a joint whose
parent or child link does not exist, a link with two parent joints, a joint whose parent
is its child, cycles (all members listed), more than one root link, mimic joints that name
an unknown or fixed joint, and mimic loops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from xml.parsers import expat

import numpy as np
from numpy.typing import NDArray

from ...errors import XformtreeError

__all__ = [
    "JOINT_TYPES",
    "MOVING_TYPES",
    "Element",
    "Geometry",
    "Joint",
    "Link",
    "Robot",
    "Visual",
    "parse_urdf",
    "parse_xml",
]

Array = NDArray[np.float64]

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Joint types that take a value (one degree of freedom).
MOVING_TYPES = ("revolute", "continuous", "prismatic")
_SHAPES = ("mesh", "box", "cylinder", "sphere")


@dataclass
class Element:
    """One XML element: tag, attributes, children, and its 1-based line and column."""

    tag: str
    attrib: dict[str, str]
    line: int
    col: int
    children: list[Element] = field(default_factory=list)

    def find(self, tag: str) -> Element | None:
        for c in self.children:
            if c.tag == tag:
                return c
        return None

    def findall(self, tag: str) -> list[Element]:
        return [c for c in self.children if c.tag == tag]


@dataclass(frozen=True)
class Geometry:
    """A visual's or collision's shape: ``kind`` mesh / box / cylinder / sphere.

    ``filename`` and ``scale`` (3,) for a mesh (the filename as written); ``size`` (3,) for
    a box; ``radius`` and ``length`` for a cylinder (along z); ``radius`` for a sphere.
    """

    kind: str
    filename: str | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    size: tuple[float, float, float] | None = None
    radius: float | None = None
    length: float | None = None
    source: tuple[str, int, int] | None = None


@dataclass(frozen=True)
class Visual:
    """A ``visual`` or ``collision`` element (``role``): its origin in the link frame
    (xyz meters, rpy radians) and its geometry."""

    role: str
    name: str | None
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    geometry: Geometry
    source: tuple[str, int, int]


@dataclass
class Link:
    name: str
    source: tuple[str, int, int]
    visuals: list[Visual] = field(default_factory=list)
    collisions: list[Visual] = field(default_factory=list)


@dataclass
class Joint:
    """A joint: ``parent`` and ``child`` link names, origin (xyz meters, rpy radians),
    unit ``axis``, limits (radians or meters; None when not given), ``mimic`` as
    (joint name, multiplier, offset)."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float | None
    upper: float | None
    mimic: tuple[str, float, float] | None
    source: tuple[str, int, int]


@dataclass
class Robot:
    """A checked robot: ``links`` depth-first from the root (children in joint order);
    ``parent_joint[link]`` is the joint whose child the link is (absent for the root)."""

    name: str
    file: str
    links: list[Link]
    joints: dict[str, Joint]
    parent_joint: dict[str, Joint]

    @property
    def root(self) -> str:
        return self.links[0].name


# --------------------------------------------------------------------------------------------
# XML


def parse_xml(data: bytes, file: str) -> Element:
    """The element tree of ``data`` with 1-based line:col; XformtreeError when malformed."""
    parser = expat.ParserCreate()
    stack: list[Element] = []
    root: list[Element] = []

    def start(tag: str, attrib: dict[str, str]) -> None:
        el = Element(tag, attrib, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)
        if stack:
            stack[-1].children.append(el)
        else:
            root.append(el)
        stack.append(el)

    def end(tag: str) -> None:
        stack.pop()

    def refuse_dtd(*args: object) -> None:
        raise XformtreeError(
            "a DTD or entity declaration: URDF files have none (entities are not expanded)",
            file=file,
            line=parser.CurrentLineNumber,
            col=parser.CurrentColumnNumber + 1,
        )

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.StartDoctypeDeclHandler = refuse_dtd
    parser.EntityDeclHandler = refuse_dtd
    try:
        parser.Parse(data, True)
    except expat.ExpatError as e:
        raise XformtreeError(
            f"malformed XML: {expat.ErrorString(e.code)}",
            file=file,
            line=e.lineno,
            col=e.offset + 1,
        ) from None
    return root[0]


# --------------------------------------------------------------------------------------------
# values


def _err(file: str, el: Element, message: str) -> XformtreeError:
    return XformtreeError(message, file=file, line=el.line, col=el.col)


def _numbers(file: str, el: Element, attr: str, n: int, default: tuple[float, ...]) -> tuple:
    text = el.attrib.get(attr)
    if text is None:
        return default
    parts = text.split()
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise _err(file, el, f"<{el.tag} {attr}={text!r}>: expected {n} finite numbers")
    return values


def _number(file: str, el: Element, attr: str, default: float | None) -> float | None:
    got = _numbers(file, el, attr, 1, (default,) if default is not None else ())
    return got[0] if got else None


def _name(file: str, el: Element, what: str) -> str:
    name = el.attrib.get("name", "").strip()
    if not name:
        raise _err(file, el, f"a <{el.tag}> without a name: every {what} needs one")
    return name


def _origin(file: str, el: Element) -> tuple[tuple, tuple]:
    origin = el.find("origin")
    if origin is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    zero = (0.0, 0.0, 0.0)
    return _numbers(file, origin, "xyz", 3, zero), _numbers(file, origin, "rpy", 3, zero)


def _positive(file: str, el: Element, attr: str) -> float:
    v = _number(file, el, attr, None)
    if v is None or v <= 0:
        raise _err(file, el, f"<{el.tag}> needs {attr} > 0")
    return v


def _geometry(file: str, owner: str, el: Element) -> Geometry:
    geom = el.find("geometry")
    shapes = [c for c in geom.children if c.tag in _SHAPES] if geom is not None else []
    if geom is None or len(shapes) != 1:
        where = geom if geom is not None else el
        raise _err(
            file, where, f"link {owner}: <{el.tag}> needs one <geometry> with one of {_SHAPES}"
        )
    s = shapes[0]
    src = (file, s.line, s.col)
    if s.tag == "mesh":
        filename = s.attrib.get("filename", "").strip()
        if not filename:
            raise _err(file, s, f"link {owner}: <mesh> without a filename")
        scale = _numbers(file, s, "scale", 3, (1.0, 1.0, 1.0))
        return Geometry("mesh", filename=filename, scale=scale, source=src)
    if s.tag == "box":
        size = _numbers(file, s, "size", 3, ())
        if not size or min(size) <= 0:
            raise _err(file, s, f"link {owner}: <box> needs size with 3 numbers > 0")
        return Geometry("box", size=size, source=src)
    if s.tag == "cylinder":
        return Geometry(
            "cylinder",
            radius=_positive(file, s, "radius"),
            length=_positive(file, s, "length"),
            source=src,
        )
    return Geometry("sphere", radius=_positive(file, s, "radius"), source=src)


def _link(file: str, el: Element) -> Link:
    name = _name(file, el, "link")
    link = Link(name, (file, el.line, el.col))
    for role, out in (("visual", link.visuals), ("collision", link.collisions)):
        for v in el.findall(role):
            xyz, rpy = _origin(file, v)
            geom = _geometry(file, name, v)
            out.append(Visual(role, v.attrib.get("name"), xyz, rpy, geom, (file, v.line, v.col)))
    return link


def _joint(file: str, el: Element) -> Joint:
    name = _name(file, el, "joint")
    jtype = el.attrib.get("type", "")
    if jtype not in JOINT_TYPES:
        raise _err(file, el, f"joint {name}: type {jtype!r}: expected one of {JOINT_TYPES}")
    ends = {}
    for end in ("parent", "child"):
        e = el.find(end)
        link = e.attrib.get("link", "").strip() if e is not None else ""
        if not link:
            raise _err(file, e if e is not None else el, f"joint {name}: needs <{end} link=...>")
        ends[end] = link
    xyz, rpy = _origin(file, el)
    axis = (1.0, 0.0, 0.0)
    ax = el.find("axis")
    if ax is not None and jtype in MOVING_TYPES:  # other joints ignore their axis
        axis = _numbers(file, ax, "xyz", 3, axis)
        norm = math.sqrt(sum(a * a for a in axis))
        if norm < 1e-12:
            raise _err(file, ax, f"joint {name}: zero axis: a joint axis needs a direction")
        axis = tuple(a / norm for a in axis)
    lower = upper = None
    lim = el.find("limit")
    if lim is not None and jtype in ("revolute", "prismatic"):
        lower, upper = _number(file, lim, "lower", 0.0), _number(file, lim, "upper", 0.0)
        if lower > upper:  # type: ignore[operator]
            raise _err(file, lim, f"joint {name}: lower limit {lower:g} > upper limit {upper:g}")
    mimic = None
    mi = el.find("mimic")
    if mi is not None:
        other = mi.attrib.get("joint", "").strip()
        if not other:
            raise _err(file, mi, f"joint {name}: <mimic> needs joint=...")
        mimic = (other, _number(file, mi, "multiplier", 1.0), _number(file, mi, "offset", 0.0))
    return Joint(
        name,
        jtype,
        ends["parent"],
        ends["child"],
        xyz,
        rpy,
        axis,
        lower,
        upper,
        mimic,  # type: ignore[arg-type]
        (file, el.line, el.col),
    )


# --------------------------------------------------------------------------------------------
# the tree


def _located(file: str, src: tuple[str, int, int], message: str) -> XformtreeError:
    return XformtreeError(message, file=file, line=src[1], col=src[2])


def _check_mimics(file: str, joints: dict[str, Joint]) -> None:
    for j in joints.values():
        if j.mimic is None:
            continue
        other = joints.get(j.mimic[0])
        if other is None:
            raise _located(file, j.source, f"joint {j.name}: mimics unknown joint {j.mimic[0]!r}")
        if j.type not in MOVING_TYPES or other.type not in MOVING_TYPES:
            raise _located(
                file,
                j.source,
                f"joint {j.name} ({j.type}) mimics {other.name} ({other.type}): mimic joints "
                f"and the joints they follow must be one of {MOVING_TYPES}",
            )
    for j in joints.values():  # follow each mimic chain; a repeat is a loop
        seen = [j.name]
        cur = j
        while cur.mimic is not None:
            cur = joints[cur.mimic[0]]
            if cur.name in seen:
                loop = seen[seen.index(cur.name) :] + [cur.name]
                raise _located(file, j.source, f"mimic loop: {' -> '.join(loop)}")
            seen.append(cur.name)


def _tree(file: str, links: dict[str, Link], joints: dict[str, Joint]) -> Robot:
    parent_joint: dict[str, Joint] = {}
    children: dict[str, list[str]] = {name: [] for name in links}
    for j in joints.values():
        for end in (j.parent, j.child):
            if end not in links:
                raise _located(file, j.source, f"joint {j.name}: unknown link {end!r}")
        if j.parent == j.child:
            raise _located(file, j.source, f"joint {j.name}: link {j.child} is its own parent")
        first = parent_joint.get(j.child)
        if first is not None:
            raise _located(
                file,
                j.source,
                f"link {j.child} has two parents: joint {first.name} (line {first.source[1]}) "
                f"and joint {j.name}",
            )
        parent_joint[j.child] = j
        children[j.parent].append(j.child)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) > 1:
        second = links[roots[1]]
        raise _located(
            file,
            second.source,
            f"more than one root link ({', '.join(roots)}): a URDF robot is one tree; "
            "a joint is missing",
        )
    order: list[str] = []
    stack = roots[::-1]
    while stack:
        name = stack.pop()
        order.append(name)
        stack.extend(reversed(children[name]))
    if len(order) != len(links):
        done = set(order)
        start = next(name for name in links if name not in done)
        cycle = [start]
        cur = parent_joint[start].parent
        while cur not in cycle:
            cycle.append(cur)
            cur = parent_joint[cur].parent
        cycle = cycle[cycle.index(cur) :][::-1]
        j = parent_joint[cycle[0]]
        raise _located(file, j.source, f"cycle in the joints: {' -> '.join(cycle + cycle[:1])}")
    _check_mimics(file, joints)
    return Robot("", file, [links[n] for n in order], joints, parent_joint)


def parse_urdf(data: bytes, file: str) -> Robot:
    """Parse and check URDF ``data`` (read from ``file``, named in errors)."""
    root = parse_xml(data, file)
    if root.tag != "robot":
        raise _err(file, root, f"root element <{root.tag}>: a URDF file has <robot>")
    links: dict[str, Link] = {}
    joints: dict[str, Joint] = {}
    for el in root.children:
        if el.tag == "link":
            link = _link(file, el)
            if link.name in links:
                raise _err(file, el, f"duplicate link name {link.name!r}")
            links[link.name] = link
        elif el.tag == "joint":
            joint = _joint(file, el)
            if joint.name in joints:
                raise _err(file, el, f"duplicate joint name {joint.name!r}")
            joints[joint.name] = joint
    if not links:
        raise _err(file, root, "a robot without links")
    robot = _tree(file, links, joints)
    robot.name = root.attrib.get("name", "")
    return robot
