"""``xft view`` of a 10,000-frame scene: time to write the page, and time until it has
rendered in headless Chromium (goal: under 3 s). Prints both, and the page's own clock.

Chromium is driven over the DevTools protocol on a pipe (``--remote-debugging-pipe``): the
page's status element is polled until it says ready, so the time is real (no virtual time).
Run: ``.venv/bin/python bench/view.py`` (needs the Debian package ``chromium``).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

N_FRAMES = 10_000
GOAL_S = 3.0
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from view_browser import BASE_FLAGS  # noqa: E402  (the viewer tests' Chromium flags)

FLAGS = [*BASE_FLAGS, "--window-size=1200,900"]


def scene_yaml(n: int) -> str:
    """A tree of n frames: 100 arms of 100 links, each turned and shifted a little."""
    lines = ["frames:"]
    for i in range(n):
        arm, link = divmod(i, 100)
        if link == 0:
            lines.append(f"  - {{name: arm{arm}, translate: [{arm % 10 * 3}, 0, {arm // 10 * 3}]}}")
        else:
            parent = f"arm{arm}" if link == 1 else f"l{arm}_{link - 1}"
            lines.append(
                f"  - {{name: l{arm}_{link}, parent: {parent}, translate: [0, 0.2, 0], "
                f"rotate: [0, {link % 7}, {link % 5}]}}"
            )
    return "\n".join(lines) + "\n"


class DevTools:
    """The DevTools protocol over Chromium's pipe (fd 3 in, fd 4 out, \\0-separated JSON)."""

    def __init__(self, exe: str, url: str, profile: str) -> None:
        to_child_r, self.to_child = os.pipe()
        self.from_child, from_child_w = os.pipe()

        # The shell puts the pipe ends on fds 3 and 4, where Chromium expects them.
        cmd = [exe, *FLAGS, f"--user-data-dir={profile}", "--remote-debugging-pipe", url]
        self.proc = subprocess.Popen(
            ["sh", "-c", f'exec "$@" 3<&{to_child_r} 4>&{from_child_w}', "sh", *cmd],
            pass_fds=(to_child_r, from_child_w),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(to_child_r)
        os.close(from_child_w)
        self.buf = b""
        self.next_id = 0

    def call(self, method: str, session: str | None = None, **params: object) -> dict:
        self.next_id += 1
        msg: dict = {"id": self.next_id, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        os.write(self.to_child, json.dumps(msg).encode() + b"\0")
        while True:
            while b"\0" not in self.buf:
                chunk = os.read(self.from_child, 1 << 16)
                if not chunk:
                    raise RuntimeError("chromium closed the pipe")
                self.buf += chunk
            raw, self.buf = self.buf.split(b"\0", 1)
            reply = json.loads(raw)
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(reply["error"])
                return reply["result"]

    def close(self) -> None:
        """Ask the browser to quit (it takes its helper processes with it), then wait."""
        try:
            os.write(
                self.to_child, json.dumps({"id": 0, "method": "Browser.close"}).encode() + b"\0"
            )
            self.proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        os.close(self.to_child)
        os.close(self.from_child)


def open_in_chromium(exe: str, page: Path) -> tuple[float, dict]:
    with tempfile.TemporaryDirectory(prefix="xft-bench-", ignore_cleanup_errors=True) as profile:
        start = time.perf_counter()
        dt = DevTools(exe, page.resolve().as_uri(), profile)
        try:
            session = None
            while session is None:
                targets = dt.call("Target.getTargets")["targetInfos"]
                pages = [t for t in targets if t["type"] == "page" and t["url"].endswith(".html")]
                if pages:
                    session = dt.call(
                        "Target.attachToTarget", targetId=pages[0]["targetId"], flatten=True
                    )["sessionId"]
            expr = "(document.getElementById('xft-status') || {}).textContent || ''"
            while True:
                res = dt.call("Runtime.evaluate", session, expression=expr, returnByValue=True)
                text = res["result"].get("value", "")
                status = json.loads(text) if text.startswith("{") else {}
                if status.get("ready"):
                    return time.perf_counter() - start, status
                if time.perf_counter() - start > 60:
                    raise RuntimeError("the page did not become ready in 60 s")
                time.sleep(0.02)
        finally:
            dt.close()


def main() -> int:
    exe = shutil.which("chromium")
    if exe is None:
        print("bench/view.py: chromium not found (apt-get install chromium); skipped")
        return 0
    xft = Path(sys.executable).with_name("xft")
    with tempfile.TemporaryDirectory(prefix="xft-view-") as tmp:
        scene = Path(tmp) / "big.yaml"
        scene.write_text(scene_yaml(N_FRAMES))
        page = Path(tmp) / "big.html"
        t0 = time.perf_counter()
        subprocess.run([str(xft), "view", str(scene), "-o", str(page)], check=True)
        build = time.perf_counter() - t0
        open_in_chromium(exe, page)  # warm the disk cache and Chromium's own files once
        opened, status = open_in_chromium(exe, page)
        size_mb = page.stat().st_size / 1e6
    print(f"xft view, {N_FRAMES} frames: page ({size_mb:.1f} MB) written in {build:.2f} s")
    print(
        f"headless Chromium: rendered {status['frames']} frames {opened:.2f} s after launch "
        f"(page clock {status['ms'] / 1000:.2f} s); goal < {GOAL_S:.0f} s: "
        f"{'met' if opened < GOAL_S else 'NOT met'}"
    )
    if status["errors"]:
        print(f"page errors: {status['errors']}")
        return 1
    return 0 if opened < GOAL_S else 1


if __name__ == "__main__":
    raise SystemExit(main())
