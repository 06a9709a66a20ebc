"""Headless Chromium for the viewer tests: the page's status (from its DOM) and screenshots.

The page writes a JSON status into ``<pre id="xft-status">`` once it has rendered (errors
caught, the camera's clip-space matrix, where frames project); ``--dump-dom`` reads it.
Flags: headless, no sandbox (tests may run as root), no GPU (SwiftShader renders WebGL),
no network services, a fresh empty profile each run.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

WINDOW = (900, 700)
#: Headless, no sandbox, SwiftShader WebGL, no network services (shared with bench/view.py).
BASE_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
]
FLAGS = [
    *BASE_FLAGS,
    "--hide-scrollbars",
    f"--window-size={WINDOW[0]},{WINDOW[1]}",
    "--enable-logging=stderr",
    "--v=0",
]
SKIP_REASON = (
    "chromium not found: install the Debian package `chromium` (make test does it when run "
    "as root) to run the viewer tests"
)


def chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _run(page: Path, extra: list[str], hash_: str, wait_ms: int) -> subprocess.CompletedProcess:
    exe = chromium()
    assert exe is not None
    size = f"size={WINDOW[0]},{WINDOW[1] - 100}"  # the same picture in every run
    url = page.resolve().as_uri() + f"#{size}" + (f"&{hash_}" if hash_ else "")
    with tempfile.TemporaryDirectory(prefix="xft-chromium-") as profile:
        return subprocess.run(
            [exe, *FLAGS, f"--user-data-dir={profile}", f"--virtual-time-budget={wait_ms}",
             *extra, url],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )  # fmt: skip


def page_status(page: Path, hash_: str = "", wait_ms: int = 10000) -> tuple[dict, str]:
    """The page's status after it has run, and Chromium's stderr (console messages)."""
    proc = _run(page, ["--dump-dom"], hash_, wait_ms)
    m = re.search(r'<pre id="xft-status"[^>]*>(.*?)</pre>', proc.stdout, re.S)
    assert m, f"no status in the page's DOM; stderr:\n{proc.stderr[-3000:]}"
    text = m.group(1).replace("&quot;", '"').replace("&lt;", "<").replace("&gt;", ">")
    return json.loads(text.replace("&amp;", "&")), proc.stderr


def screenshot(page: Path, out: Path, hash_: str = "", wait_ms: int = 10000) -> np.ndarray:
    """(H, W, 3) uint8 pixels of the rendered page."""
    from PIL import Image

    proc = _run(page, [f"--screenshot={out}"], hash_, wait_ms)
    assert out.is_file(), proc.stderr[-3000:]
    return np.asarray(Image.open(out).convert("RGB"))


def console_errors(stderr: str) -> list[str]:
    """Console errors and uncaught exceptions Chromium logged for the page."""
    return [
        ln
        for ln in stderr.splitlines()
        if "CONSOLE" in ln and ("Uncaught" in ln or ":ERROR:" in ln or "Error" in ln)
    ]


def project(camera: list[float], viewport: list[int], points: np.ndarray) -> np.ndarray:
    """World points (n, 3) -> pixels (n, 2) from the top left, through a clip-space matrix
    given column-major (as three.js stores it)."""
    m = np.asarray(camera, dtype=np.float64).reshape(4, 4).T
    h = np.hstack([points, np.ones((len(points), 1))]) @ m.T
    ndc = h[:, :3] / h[:, 3:4]
    w, hgt = viewport
    return np.column_stack([(ndc[:, 0] + 1) / 2 * w, (1 - ndc[:, 1]) / 2 * hgt])
