"""``xft check SCENE``: validation. Each finding on its own line,
``LOCATION: error|warning: message``, then a summary; exit 1 if any error, else 0.

Findings are the command's data, so they go to stdout (json: one document with a
"findings" list). A scene that does not load is one error at the loader's location. USD
findings are located at the stage file and the prim path (``FILE: error: /prim: …``).
"""

from __future__ import annotations

from typing import Any

from ..options import scene_command
from ..render import format as _format
from ..render.output import write
from ..render.scene import join_lines

__all__ = ["check"]


@scene_command("check", formats=("text", "json"), precision=False, rounded=False)
def check(scene: str, time: float | None, fmt: str) -> int:
    """Validate SCENE (YAML or a USD stage): errors (a file that does not load — unknown
    parent or prototype, cycles, duplicate names, non-finite or singular matrix ops — missing
    meshes, matrices that are undefined) and warnings (non-orthonormal matrix ops, shear,
    negative or zero scale, mirrors, rotate/euler inputs near gimbal lock, non-unit
    quaternions). Exit 1 if there is any error.

    For USD also: errors for what USD only warns about (a missing sublayer, reference or
    payload, an xformOpOrder entry without an attribute); warnings for !resetXformStack! not
    first, unmatched !invert! ops and pivots, time-sampled transform ops, ops with only time
    samples (nothing at the default time), and a stage without upAxis or metersPerUnit.
    """
    from xformtree.scene.check import GIMBAL_DEG, ORTHONORMAL_TOL, check_scene

    findings = check_scene(scene, time)
    errors = sum(f.severity == "error" for f in findings)
    warnings = len(findings) - errors
    if fmt == "json":
        doc: dict[str, Any] = {
            "scene": scene,
            "time": time,
            "errors": errors,
            "warnings": warnings,
            "findings": [f.as_dict() for f in findings],
            "convention": {
                "angles": "degrees",
                "gimbal_lock_within_degrees": GIMBAL_DEG,
                "orthonormal_tolerance": ORTHONORMAL_TOL,
            },
        }
        write(_format.json_document(doc))
    else:
        lines = [_line(f) for f in findings]
        summary = (
            f"{scene}: {errors} error{'s' if errors != 1 else ''}, "
            f"{warnings} warning{'s' if warnings != 1 else ''}"
        )
        lines.append(summary if findings else f"{scene}: ok, no findings")
        lines.append(
            f"(angles in degrees; gimbal lock within {GIMBAL_DEG:g}° of the singular middle "
            f"angle; orthonormal within {ORTHONORMAL_TOL:g})"
        )
        write(join_lines(lines))
    return 1 if errors else 0


def _line(f: Any) -> str:
    loc = f.location()
    frame = f"{f.frame}: " if f.frame and f.file is not None else ""
    return f"{loc + ': ' if loc else ''}{f.severity}: {frame}{f.message}"
