"""``xft relative SCENE FROM TO``: the matrix mapping coordinates in FROM to TO, W_TO⁻¹·W_FROM,
with its decomposition (M = T·R·S·H)."""

from __future__ import annotations

from typing import Any

import click
import numpy as np

from ..options import (
    Command,
    debug_option,
    euler_order_option,
    format_option,
    load_scene,
    precision_option,
    scene_argument,
    time_option,
    usd_layout_option,
)
from ..render import format as _format
from .world import (
    DECOMPOSITION_COLUMNS,
    MATRIX_COLUMNS,
    convention,
    convention_text,
    decomposition_csv,
    decomposition_lines,
    join_lines,
    jsonable,
    matrix_json,
    matrix_lines,
    shown,
    time_text,
    warn_decomposition,
    write,
)

__all__ = ["relative"]


@click.command("relative", cls=Command)
@scene_argument
@click.argument("from_path", metavar="FROM")
@click.argument("to_path", metavar="TO")
@euler_order_option
@usd_layout_option
@time_option
@format_option
@precision_option
@debug_option
def relative(
    scene: str,
    from_path: str,
    to_path: str,
    order: str,
    usd_layout: bool,
    time: float | None,
    fmt: str,
    precision: int,
) -> None:
    """The matrix that maps coordinates in frame FROM to frame TO: p_TO = M·p_FROM with
    M = W_TO⁻¹·W_FROM, and its decomposition. / is the world frame.

    \b
    xft relative samples/robot_arm.yaml /base/shoulder/elbow/gripper /base
    """
    from xformtree.scene.queries import decompose_matrices, relative_matrix

    sc = load_scene(scene)
    m = relative_matrix(sc, from_path, to_path, time)
    dec = decompose_matrices(m[None], order)
    warn_decomposition(dec, [f"{from_path} -> {to_path}"])
    out = shown(m, usd_layout)
    if fmt == "json":
        doc: dict[str, Any] = {"from": from_path, "to": to_path, "matrix": matrix_json(out)}
        doc.update(
            jsonable(dec.row(0))
            or dict.fromkeys(("translate", "quat_wxyz", "euler", "scale", "shear"))
        )
        doc["convention"] = convention(usd_layout, decompose=True)
        doc["time"] = time
        write(_format.json_document(doc))
    elif fmt == "csv":
        values = np.concatenate([out.reshape(16), decomposition_csv(dec)[0]])
        header = _format.csv_header(["from", "to", *MATRIX_COLUMNS, *DECOMPOSITION_COLUMNS])
        write(header + f"{from_path},{to_path}," + _format.csv_rows(values[None]))
    else:
        head = [
            f"maps coordinates in {from_path} to {to_path}: p_to = M·p_from, M = W_to⁻¹·W_from",
            f"{convention_text(usd_layout)}; {time_text(time)}",
            f"decomposition M = T·R·S·H: quaternion w x y z, Euler {dec.seq.scipy} "
            f"({'extrinsic' if dec.seq.extrinsic else 'intrinsic'}) in degrees, shear xy xz yz",
        ]
        body = [*matrix_lines(out[None], precision)[0], *decomposition_lines(dec, precision)[0]]
        write(join_lines(head) + join_lines(body))
