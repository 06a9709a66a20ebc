"""Text and json of ``xft explain``: the chain of ops from the root to a frame.

Each frame's ops with each op's matrix (``about`` pivots expanded as T(p)·(ops)·T(-p), the
factors then their product), the local matrix and the running product down to the
frame's world matrix.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from xformtree.scene.report import TimeInfo

from .scene import convention, convention_text, matrix_json, shown, time_json, time_text
from .scene import matrix_lines as _matrix_lines

__all__ = ["render_chain"]


def render_chain(chain: Any, time: TimeInfo, fmt: str, precision: int, usd_layout: bool) -> str:
    """``xft explain``'s report (``scene.queries.ChainExplanation``) as text or json."""
    if fmt == "json":
        from . import format as _format

        return _format.json_document(_json(chain, usd_layout, time))
    return _text(chain, usd_layout, precision, time)


def _loc(source: Any) -> str | None:
    if not source:
        return None
    file, line, col = source
    return f"{file}:{line}:{col}"


def _json(chain: Any, usd_layout: bool, time: TimeInfo) -> dict[str, Any]:
    conv = convention(usd_layout)
    conv.update(
        {
            "angles": "degrees",
            "ops": "local = ops[0]·ops[1]·… (depth-0 ops; the last acts first); an about "
            "op is T(p)·(its ops)·T(-p), listed after it at depth + 1",
            "world": "world = world(parent)·local",
        }
    )
    nodes = []
    for node in chain.nodes:
        ops = [
            {
                "depth": s.depth,
                "label": s.label,
                "kind": s.kind,
                "role": s.role,
                "invert": s.invert,
                "source": _loc(s.source),
                "matrix": matrix_json(shown(s.matrix, usd_layout)),
            }
            for s in node.steps
        ]
        nodes.append(
            {
                "path": node.path,
                "name": node.name,
                "form": node.form,
                "source": _loc(node.source),
                "mesh": node.mesh,
                "instance_of": node.instance_of,
                "notes": node.notes,
                "ops": ops,
                "local": matrix_json(shown(node.local, usd_layout)),
                "world": matrix_json(shown(node.running, usd_layout)),
            }
        )
    return {
        "convention": conv,
        **time_json(time),
        "path": chain.path,
        "chain": nodes,
        "world": matrix_json(shown(chain.world, usd_layout)),
    }


def _mat(m: np.ndarray, usd_layout: bool, precision: int, indent: str) -> list[str]:
    return [str(s) for s in _matrix_lines(shown(m, usd_layout)[None], precision, indent)[0]]


def _text(chain: Any, usd_layout: bool, precision: int, time: TimeInfo) -> str:
    lines = [
        f"explain {chain.path}: {len(chain.nodes)} frame(s) from the root",
        f"{convention_text(usd_layout)}; {time_text(time)}; angles in degrees",
        "local = op 1 · op 2 · … (the last op acts on the point first); "
        "world = world(parent) · local",
    ]
    parent: str | None = None
    for k, node in enumerate(chain.nodes, start=1):
        where = _loc(node.source)
        extra = [node.form + " form"]
        if node.instance_of:
            extra.append(f"instance of {node.instance_of}")
        if node.mesh:
            extra.append(f"mesh {node.mesh}")
        if where:
            extra.append(where)
        lines += ["", f"{k}. {node.path}  ({', '.join(extra)})"]
        lines += [f"   note: {n}" for n in node.notes]
        top = [s for s in node.steps if s.depth == 0]
        lines += _steps_text(node.steps, usd_layout, precision)
        names = " · ".join(f"op {i}" for i in range(1, len(top) + 1)) or "identity (no ops)"
        lines.append(f"   local = {names}")
        lines += _mat(node.local, usd_layout, precision, "       ")
        lines.append(
            "   world = local" if parent is None else f"   world = world({parent}) · local"
        )
        lines += _mat(node.running, usd_layout, precision, "       ")
        parent = node.path
    lines += ["", f"world matrix of {chain.path}:"]
    lines += _mat(chain.world, usd_layout, precision, "  ")
    return "\n".join(lines) + "\n"


def _steps_text(steps: Any, usd_layout: bool, precision: int) -> list[str]:
    """Each op with its matrix; an ``about`` lists its factors (indented), then
    ``= product`` with the about's own matrix once its factors are done."""
    out: list[str] = []
    pending: list[Any] = []  # open about steps, innermost last
    n_top = 0

    def close(depth: int) -> None:
        while pending and pending[-1].depth >= depth:
            s = pending.pop()
            pad = "   " + "    " * s.depth + "    "
            out.append(f"{pad}= T(p) · … · T(-p){', inverted' if s.invert else ''}")
            out.extend(_mat(s.matrix, usd_layout, precision, pad + "  "))

    for s in steps:
        close(s.depth)
        pad = "   " + "    " * s.depth
        if s.depth == 0:
            n_top += 1
            label = f"op {n_top}: {s.label}"
        else:
            label = s.label
        where = _loc(s.source) if s.role == "op" else None
        if s.kind == "about":
            label += " = T(p) · (ops) · T(-p):"
        head = f"{pad}{label}" + (f"    [{where}]" if where else "")
        if s.kind == "about":
            out.append(head)
            pending.append(s)
            continue
        out.append(head)
        out.extend(_mat(s.matrix, usd_layout, precision, pad + "    "))
    close(0)
    return out
