"""Scene paths that are not files are refused before any reader opens them (a link to
/dev/zero would be read without end), for every registered format; keyframes whose values
are near the float limits interpolate without overflow."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import xformtree
from xformtree.errors import XformtreeError

XFT = Path(sys.executable).with_name("xft")


@pytest.mark.parametrize("ext", sorted({e for r in xformtree.readers() for e in r.extensions}))
def test_a_device_behind_a_scene_name_is_refused_at_once(tmp_path, ext):
    link = tmp_path / f"scene{ext}"
    link.symlink_to("/dev/zero")
    proc = subprocess.run(
        [str(XFT), "world", str(link)], capture_output=True, text=True, timeout=30
    )
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr == (
        f"xformtree: error: {link}: not a regular file (a device): expected a scene file\n"
    )


def test_fifo_and_folder_are_refused(tmp_path):
    fifo = tmp_path / "robot.urdf"
    os.mkfifo(fifo)
    with pytest.raises(XformtreeError, match=r"not a regular file \(a FIFO\)"):
        xformtree.load(fifo)  # would block forever on open() otherwise
    folder = tmp_path / "stage.usda"
    folder.mkdir()
    with pytest.raises(XformtreeError, match=r"not a regular file \(a folder\)"):
        xformtree.load(folder)


def test_keys_near_the_float_limit_interpolate_without_overflow(tmp_path):
    scene = tmp_path / "far.yaml"
    scene.write_text(
        "frames:\n"
        "  - name: a\n"
        "    keyframes:\n"
        "      - {time: 0, translate: [-1e308, 0, 0]}\n"
        "      - {time: 10, translate: [1e308, 10, 0]}\n"
    )
    s = xformtree.load(scene)
    # by hand: (1 - u)·a + u·b with u = t / 10
    for t, x in [(0, -1e308), (5, 0.0), (7.5, 5e307), (10, 1e308)]:
        np.testing.assert_allclose(s.world_of("/a", t)[:3, 3], [x, t, 0], rtol=1e-15)
