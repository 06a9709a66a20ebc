"""A self-contained HTML viewer of a scene: ``view_html(scene)`` / ``write_view(scene, path)``.

The page holds everything it needs (three.js, bundled as package data, the viewer script
and the scene's data): it opens from disk with no network. Frames are axis triads (x red,
y green, z blue, 0.4 of the median parent-child distance long), with names and grey
lines to their parents; meshes are wireframes in their frames; an animated scene gets a
time slider (``time_range`` sampled evenly); a click on a frame shows its local and world
matrices (rows, column vectors: translation in the last column) and their decomposition.
Only the Scene API is used, so every reader's scenes look the same.
"""

from __future__ import annotations

import html
import json
import os
import re
from importlib import resources
from pathlib import Path

from ..scene.model import Scene
from .payload import MAX_SAMPLES, MAX_TRIANGLES, view_payload

__all__ = ["MAX_SAMPLES", "MAX_TRIANGLES", "view_html", "write_view"]

_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title} — xformtree view</title>
<style>
html, body {{ margin: 0; height: 100%; overflow: hidden; background: #1e1e1e;
  font: 13px system-ui, sans-serif; color: #e6e6e6; }}
#xft-canvas, #xft-labels {{ position: absolute; left: 0; top: 0; }}
#xft-labels {{ pointer-events: none; }}
#xft-bar {{ position: absolute; left: 8px; bottom: 8px; right: 8px; display: flex; gap: 8px;
  align-items: center; }}
#xft-time {{ flex: 1; }}
#xft-panel {{ position: absolute; right: 8px; top: 8px; max-width: 62ch; padding: 8px 10px;
  background: rgba(20, 20, 20, 0.92); border: 1px solid #444; border-radius: 4px; }}
#xft-panel h2 {{ font-size: 13px; margin: 0 0 4px; word-break: break-all; }}
#xft-panel h3 {{ font-size: 12px; margin: 8px 0 2px; color: #aaa; font-weight: normal; }}
#xft-panel pre {{ margin: 0; font: 12px ui-monospace, monospace; }}
#xft-help {{ position: absolute; left: 8px; top: 8px; max-width: 50%; color: #999; }}
</style>
</head>
<body>
<canvas id="xft-canvas"></canvas>
<canvas id="xft-labels"></canvas>
<div id="xft-help">{title}: {count} — drag to orbit, shift-drag to pan, wheel to zoom, click a
frame. Axes x red, y green, z blue; matrices as rows, column vectors.</div>
<div id="xft-panel" hidden><h2></h2><div class="parent"></div>
<h3>local matrix</h3><pre class="local"></pre>
<h3>world matrix</h3><pre class="world"></pre>
<h3>world decomposition (M = T·R·S)</h3><pre class="decomp"></pre></div>
<div id="xft-bar"><input id="xft-time" type="range" min="0" max="0" value="0" hidden>
<span id="xft-time-label"></span></div>
<pre id="xft-status" hidden>{{"ready": false, "errors": []}}</pre>
<script id="xft-three" type="text/plain">{three}</script>
<script id="xft-data" type="application/json">{data}</script>
<script type="module">{viewer}</script>
</body>
</html>
"""


def _js_text(text: str) -> str:
    """JavaScript that cannot end its <script> element early."""
    return re.sub(r"</(script)", r"<\\/\1", text, flags=re.IGNORECASE)


def _json_text(text: str) -> str:
    """JSON for a <script> element: every "<" (only ever inside strings) escaped."""
    return text.replace("<", "\\u003c")


def _asset(name: str) -> str:
    return resources.files(__name__).joinpath(name).read_text(encoding="utf-8")


def view_html(
    scene: Scene, *, samples: int | None = None, meshes: bool = True
) -> tuple[str, list[str]]:
    """The page for ``scene`` and the warnings met (meshes missing or left out).

    ``samples``: time samples of an animated scene (default up to ``MAX_SAMPLES``, fewer
    when many frames move); ``meshes=False`` shows the frames only.
    """
    payload, warnings = view_payload(scene, samples=samples, meshes=meshes)
    n = len(payload["names"])
    data = json.dumps(payload, separators=(",", ":"), allow_nan=False)
    page = _PAGE.format(
        title=html.escape(payload["source"]),
        count=f"{n} frame{'s' if n != 1 else ''}",
        three=_js_text(_asset("three.module.min.js")),
        data=_json_text(data),
        viewer=_js_text(_asset("viewer.js")),
    )
    return page, warnings


def write_view(
    scene: Scene, path: str | os.PathLike[str], *, samples: int | None = None, meshes: bool = True
) -> list[str]:
    """Write the page atomically to ``path`` (its folder made if missing; never over the
    scene or its meshes); returns the warnings (see :func:`view_html`)."""
    from ..io import outputs
    from ..io.atomic import write_bytes

    out = Path(path).resolve()
    outputs.refuse_reads([out], outputs.ReadFiles(outputs.scene_files(scene)))
    page, warnings = view_html(scene, samples=samples, meshes=meshes)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(path, page.encode("utf-8"))
    return warnings
