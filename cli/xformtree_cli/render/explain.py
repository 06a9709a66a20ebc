"""Text and JSON rendering of ``xformtree.rotation.dialects.explain_rotation`` reports.

text: for people. Sections (Input, Conventions, Matrix, Quaternion, Axis-angle and rotation
vector, the Euler tables, Per application, Warnings) with aligned columns; numbers rounded
to ``precision`` decimals with trailing zeros trimmed, degrees and radians side by side.
json: the report itself, one document at full precision (it carries its "convention" keys).
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import Any

import click

from .format import format_number, json_document

__all__ = ["format_explain"]

_WRAP = 100


def _table(rows: Sequence[Sequence[str]], numeric_from: int, indent: str = "  ") -> list[str]:
    """Rows of cells as aligned lines: columns before ``numeric_from`` left-aligned, the
    others (numbers) right-aligned; two spaces between columns."""
    ncol = max(len(r) for r in rows)
    cells = [list(r) + [""] * (ncol - len(r)) for r in rows]
    widths = [max(len(r[c]) for r in cells) for c in range(ncol)]
    lines = []
    for r in cells:
        parts = [
            r[c].ljust(widths[c]) if c < numeric_from else r[c].rjust(widths[c])
            for c in range(ncol)
        ]
        lines.append((indent + "  ".join(parts)).rstrip())
    return lines


def _wrap(text: str, first: str = "  ", rest: str = "    ") -> list[str]:
    return textwrap.wrap(text, width=_WRAP, initial_indent=first, subsequent_indent=rest) or [
        first.rstrip()
    ]


def _pairs(pairs: Sequence[tuple[str, str]], indent: str = "  ") -> list[str]:
    """``label  value`` lines, labels padded to one width, long values wrapped under
    their first character."""
    width = max(len(k) for k, _ in pairs)
    out: list[str] = []
    for k, v in pairs:
        first = f"{indent}{k.ljust(width)}  "
        out += _wrap(v, first, " " * len(first))
    return out


def _nums(values: Sequence[float], p: int) -> list[str]:
    return [format_number(x, p) for x in values]


def _note(entry: dict[str, Any]) -> str:
    if entry["gimbal_lock"]:
        return "gimbal lock"
    return "near lock" if entry["near_gimbal_lock"] else ""


def _label(dialect: str, name: str, entry: dict[str, Any]) -> str:
    """A sequence's name in a dialect; Maya's with its enum value (what setAttr takes)."""
    return f"{name} ({entry['rotateOrder']})" if dialect == "maya" else name


def _euler_section(
    report: dict[str, Any], names: Sequence[str], title: str, p: int, labels: Sequence[str]
) -> list[str]:
    """One table for several dialects, one row per sequence (matched through each entry's
    scipy name) with a name column per dialect; where the dialects' triples differ, one
    row per distinct triple, each naming only the dialects that give it."""
    dialects = report["dialects"]
    by_scipy = [{e["scipy"]: (n, e) for n, e in dialects[d]["euler"].items()} for d in names]
    about = dialects[names[0]]["angle_order"] == "about x, y, z"
    cols = ["x", "y", "z"] if about else ["a1", "a2", "a3"]
    rows = [[*labels, *(c + "°" for c in cols), *(c + " rad" for c in cols), ""]]
    for key in by_scipy[0]:
        triples: list[tuple[list[float], dict[str, Any], list[str]]] = []
        for d, by in zip(names, by_scipy, strict=True):
            if key not in by:
                continue
            entry = by[key][1]
            same = [cells for degrees, _, cells in triples if degrees == entry["degrees"]]
            if not same:
                triples.append((entry["degrees"], entry, [""] * len(names)))
                same = [triples[-1][2]]
            same[0][names.index(d)] = _label(d, *by[key])
        for _, entry, cells in triples:
            rows.append(
                [*cells, *_nums(entry["degrees"], p), *_nums(entry["radians"], p), _note(entry)]
            )
    out = ["", title]
    for d in names:
        out += _wrap(f"{dialects[d]['title']}: {dialects[d]['names']}.")
    return out + _table(rows, numeric_from=len(labels))


def format_explain(report: dict[str, Any], fmt: str = "text", precision: int = 6) -> str:
    """Render an ``explain_rotation`` report as ``text`` (for people) or ``json``."""
    if fmt == "json":
        return json_document(report)
    if fmt != "text":
        raise click.UsageError(f"rot explain prints --format text or json, not {fmt}")
    p = precision
    inp = report["input"]
    conv = inp["convention"]
    lines: list[str] = ["Input"]
    given = " ".join(format_number(x, p) for x in inp["values"])
    unit = {"euler": conv.get("angles"), "axis-angle": conv.get("angles")}.get(
        inp["representation"], ""
    )
    if inp["representation"] == "rotvec":
        unit = f"length in {conv.get('angles')}"
    if inp["representation"] == "quat":
        unit = conv.get("quaternion", "")
    pairs = [
        ("given", f"{inp['representation']} {given}" + (f" ({unit})" if unit else "")),
        ("read as", inp["interpretation"]),
    ]
    if "det" in inp:
        pairs += [
            ("det", format_number(inp["det"], p)),
            ("max |MᵀM − I|", f"{inp['orthonormal_error']:.3g}"),
        ]
    lines += _pairs(pairs)
    lines += ["", "Conventions"]
    lines += _pairs([(k, str(v)) for k, v in report["convention"].items()])

    m = report["matrix"]
    rows = []
    for label, mat in (("active", m["active"]), ("passive", m["passive"])):
        for i, r in enumerate(mat):
            rows.append([label if i == 0 else "", *_nums(r, p)])
    lines += ["", "Rotation matrix (rows; active moves points, passive = transpose)"]
    lines += _table(rows, 1)

    q = report["quaternion"]
    rows = [
        ["w x y z", *_nums(q["wxyz"], p)],
        ["x y z w", *_nums(q["xyzw"], p)],
    ]
    if "input_non_canonical" in q:
        rows.append(["input w x y z", *_nums(q["input_non_canonical"]["wxyz"], p)])
    lines += ["", "Quaternion (unit, canonical: w >= 0)"]
    lines += _table(rows, 1)
    if "input_non_canonical" in q:
        lines += _wrap("The input had w < 0: −q is the same rotation, printed canonical above.")

    aa, rv = report["axis_angle"], report["rotvec"]
    axis = [format_number(x, p) for x in aa["axis"]]
    rows = [
        ["", "x", "y", "z", "angle"],
        ["axis-angle, degrees", *axis, format_number(aa["angle_degrees"], p)],
        ["axis-angle, radians", *axis, format_number(aa["angle_radians"], p)],
        ["rotation vector, degrees", *_nums(rv["degrees"], p)],
        ["rotation vector, radians", *_nums(rv["radians"], p)],
    ]
    lines += ["", "Axis-angle and rotation vector (right-hand rule, angle in [0°, 180°])"]
    lines += _table(rows, 1)

    lines += _euler_section(
        report,
        ["scipy", "transformations"],
        "Euler angles in sequence order (first angle applied first)",
        p,
        ["scipy", "tf"],
    )
    lines += _euler_section(
        report,
        ["usd", "maya", "blender"],
        "Euler angles about X, Y, Z (the name is the order of application)",
        p,
        ["USD", "Maya rotateOrder", "Blender"],
    )

    d = report["dialects"]
    blender = d["blender"]
    tf = d["transformations"]
    rows = [
        ["glTF", "node.rotation [x, y, z, w]", *_nums(d["gltf"]["rotation"], p)],
        ["USD", "xformOp:orient GfQuat (real, i, j, k)", *_nums(d["usd"]["orient_wxyz"], p)],
        ["Blender", "rotation_quaternion (w, x, y, z)", *_nums(blender["rotation_quaternion"], p)],
        [
            "Blender",
            "rotation_axis_angle (angle rad, x, y, z)",
            *_nums(blender["rotation_axis_angle"], p),
        ],
        [
            "Blender UI",
            "axis angle (angle °, x, y, z)",
            *_nums(blender["rotation_axis_angle_degrees"], p),
        ],
        ["scipy", "Rotation.as_quat() (x, y, z, w)", *_nums(d["scipy"]["as_quat_xyzw"], p)],
        ["transforms3d", "quaternion (w, x, y, z)", *_nums(tf["quaternion_wxyz"], p)],
        ["ROS", "geometry_msgs/Quaternion (x, y, z, w)", *_nums(tf["ros_quaternion_xyzw"], p)],
    ]
    lines += ["", "Per application"]
    lines += _table(rows, 2)

    lines += ["", "Warnings"]
    if report["warnings"]:
        for w in report["warnings"]:
            lines += _wrap(w, "  - ", "    ")
    else:
        lines.append("  none")
    return "\n".join(lines) + "\n"
