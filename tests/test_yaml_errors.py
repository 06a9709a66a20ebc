"""Every error of the YAML scene reader: message text and FILE:LINE:COL, exactly.

Each case is a small document; the expected location is read off the text by hand (1-based
line and column of the offending value; of the key for unknown or conflicting keys; of a
list's element; of the second occurrence of a duplicate; of one member of a cycle).
Findings (legal but suspicious input) are tested at the end: they are not errors.
"""

from __future__ import annotations

import textwrap

import pytest

from xformtree.errors import XformtreeError
from xformtree.io.yaml.read import MAX_FRAMES, load_yaml_scene

NAME_RULE = "expected a name matching [A-Za-z_][A-Za-z0-9_]*"
FRAME_KEYS = (
    "name, instance, mesh, children, translate, rotate, rotate_order, orient, axis_angle, "
    "euler, scale, pivot, ops, keyframes, interpolation"
)
TOP_KEYS = "name, parent, " + FRAME_KEYS[len("name, ") :]
ROT_FORMS = "expected exactly one rotation form (rotate, orient, axis_angle or euler)"
OP_KINDS = (
    "translate, scale, rotate_x, rotate_y, rotate_z, rotate_xyz, rotate_xzy, rotate_yxz, "
    "rotate_yzx, rotate_zxy, rotate_zyx, euler, orient, axis_angle, shear, matrix, about"
)


def write(tmp_path, text: str):
    path = tmp_path / "scene.yaml"
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


def error_of(tmp_path, text: str) -> str:
    """``LINE:COL: message`` of the error loading ``text`` (the file name checked too)."""
    path = write(tmp_path, text)
    with pytest.raises(XformtreeError) as info:
        load_yaml_scene(path)
    e = info.value
    assert e.file == str(path), e
    assert str(e) == f"{path}:{e.line}:{e.col}: {e.message}"
    return f"{e.line}:{e.col}: {e.message}"


CASES = [
    # ---- the document ------------------------------------------------------------------
    pytest.param(
        "- a\n",
        "1:1: the document: found a list of 1 item, expected a mapping with keys xformtree, "
        "up_axis, meters_per_unit, interpolation, prototypes, frames",
        id="root-not-mapping",
    ),
    pytest.param(
        "frame: []\n",
        "1:1: unknown key `frame` in the document (did you mean `frames`?): expected one of "
        "xformtree, up_axis, meters_per_unit, interpolation, prototypes, frames",
        id="root-unknown-key",
    ),
    pytest.param(
        "xformtree: 2\nframes: []\n",
        "1:12: xformtree: found schema version 2, expected 1",
        id="version-2",
    ),
    pytest.param(
        "xformtree: '1'\nframes: []\n",
        "1:12: xformtree: found schema version the string '1', expected 1",
        id="version-string",
    ),
    pytest.param(
        "xformtree: true\nframes: []\n",
        "1:12: xformtree: found schema version true, expected 1",
        id="version-bool",
    ),
    pytest.param(
        "up_axis: X\nframes: []\n",
        "1:10: up_axis: found the string 'X', expected Y or Z",
        id="up-axis",
    ),
    pytest.param(
        "meters_per_unit: 0\nframes: []\n",
        "1:18: meters_per_unit: found 0, expected a number > 0",
        id="mpu-zero",
    ),
    pytest.param(
        "meters_per_unit: -0.01\nframes: []\n",
        "1:18: meters_per_unit: found -0.01, expected a number > 0",
        id="mpu-negative",
    ),
    pytest.param(
        "meters_per_unit: '0.01'\nframes: []\n",
        "1:18: meters_per_unit: found the string '0.01', expected a number",
        id="mpu-string",
    ),
    pytest.param(
        "up_axis: Y\n",
        "1:1: the document has no `frames`: expected a list of frames (`frames: []` for an "
        "empty scene)",
        id="no-frames",
    ),
    pytest.param(
        "frames: {a: 1}\n",
        "1:9: frames: found a mapping, expected a list of frames",
        id="frames-not-list",
    ),
    # ---- frame entries -------------------------------------------------------------------
    pytest.param(
        """
        frames:
          - car
        """,
        "2:5: frame entry: found the string 'car', expected a mapping with a `name`",
        id="entry-not-mapping",
    ),
    pytest.param(
        """
        frames:
          - translate: [1, 2, 3]
        """,
        f"2:5: frame entry has no `name`: {NAME_RULE}",
        id="no-name",
    ),
    pytest.param(
        """
        frames:
          - name: wheel-1
        """,
        f"2:11: name: found the string 'wheel-1', {NAME_RULE}",
        id="bad-name",
    ),
    pytest.param(
        """
        frames:
          - name: 7
        """,
        f"2:11: name: found 7, {NAME_RULE}",
        id="name-number",
    ),
    pytest.param(
        """
        frames:
          - name: car
            rotation: [0, 90, 0]
        """,
        f"3:5: unknown key `rotation` in frame `car` (did you mean `rotate`?): expected one of "
        f"{TOP_KEYS}",
        id="unknown-key",
    ),
    pytest.param(
        """
        frames:
          - name: car
            children:
              - name: body
                colour: red
        """,
        f"5:9: unknown key `colour` in frame `body`: expected one of {FRAME_KEYS}",
        id="unknown-key-nested",
    ),
    pytest.param(
        """
        frames:
          - name: car
            children: {name: body}
        """,
        "3:15: children: found a mapping, expected a list of frames",
        id="children-not-list",
    ),
    pytest.param(
        """
        frames:
          - name: car
            mesh: 3
        """,
        "3:11: mesh: found 3, expected a file path (relative to this YAML file)",
        id="mesh-not-string",
    ),
    # ---- duplicate names (at the second occurrence) ------------------------------------------
    pytest.param(
        """
        frames:
          - name: car
            children:
              - name: wheel
              - name: door
              - name: wheel
        """,
        "6:15: duplicate name `wheel` among the children of `car` (first at 4:15): expected "
        "names unique among siblings",
        id="duplicate-nested",
    ),
    pytest.param(
        """
        frames:
          - name: car
          - name: truck
          - {name: car, translate: [1, 0, 0]}
        """,
        "4:12: duplicate name `car` among the top-level frames (first at 2:11): expected names "
        "unique among siblings",
        id="duplicate-top-level",
    ),
    pytest.param(
        """
        frames:
          - name: car
            children:
              - name: door
          - name: door
            parent: car
        """,
        "5:11: duplicate name `door` among the children of `car` (first at 4:15): expected "
        "names unique among siblings",
        id="duplicate-flat-vs-nested",
    ),
    pytest.param(
        """
        prototypes:
          wheel:
            children: [{name: hub}]
        frames:
          - name: w
            instance: wheel
            children: [{name: hub}]
        """,
        "7:23: duplicate name `hub` among the children of `w` (first at 3:23): expected names "
        "unique among siblings",
        id="duplicate-instance-vs-own",
    ),
    # ---- numbers -----------------------------------------------------------------------------
    pytest.param(
        """
        frames:
          - name: a
            translate: [1, 2]
        """,
        "3:16: translate: found a list of 2 items, expected a list of 3 numbers [x, y, z]",
        id="translate-length",
    ),
    pytest.param(
        """
        frames:
          - name: a
            translate: 5
        """,
        "3:16: translate: found 5, expected a list of 3 numbers [x, y, z]",
        id="translate-scalar",
    ),
    pytest.param(
        """
        frames:
          - name: a
            translate: [1, "2", 3]
        """,
        "3:20: translate[1]: found the string '2', expected a number",
        id="string-not-number",
    ),
    pytest.param(
        """
        frames:
          - name: a
            translate: [1, 2, true]
        """,
        "3:23: translate[2]: found true, expected a number",
        id="bool-not-number",
    ),
    pytest.param(
        """
        frames:
          - name: a
            translate: [yes, 0, 0]
        """,
        "3:17: translate[0]: found the string 'yes', expected a number",
        id="yes-is-a-string",
    ),
    pytest.param(
        """
        frames:
          - name: a
            pivot: [0, .nan, 0]
        """,
        "3:16: pivot[1]: found .nan, expected a finite number",
        id="nan",
    ),
    pytest.param(
        """
        frames:
          - name: a
          - name: b
            children:
              - {name: c, translate: [0, 0, -.inf]}
        """,
        "5:37: translate[2]: found -.inf, expected a finite number",
        id="inf-nested",
    ),
    pytest.param(
        "frames:\n  - name: a\n    translate: [0, 1" + "0" * 400 + ", 0]\n",
        "3:20: translate[1]: found an integer too large for a float, expected a finite number",
        id="huge-integer",
    ),
    pytest.param(
        """
        frames:
          - name: a
            scale: big
        """,
        "3:12: scale: found the string 'big', expected a number or a list of 3 numbers [x, y, z]",
        id="scale-string",
    ),
    pytest.param(
        """
        frames:
          - name: a
            scale: .inf
        """,
        "3:12: scale: found .inf, expected a finite number",
        id="scale-inf",
    ),
    pytest.param(
        """
        frames:
          - name: a
            translate: [1.0e308, 0, 0]
            pivot: [1.0e308, 0, 0]
            scale: -1
        """,
        "2:5: frame `a`: its local matrix is not finite (the numbers overflow): expected "
        "numbers of moderate size",
        id="local-overflow",
    ),
    # ---- rotations -----------------------------------------------------------------------------
    pytest.param(
        """
        frames:
          - name: a
            rotate: [0, 90, 0]
            orient: [1, 0, 0, 0]
        """,
        f"4:5: `rotate` and `orient` on one frame: {ROT_FORMS}",
        id="two-rotation-forms",
    ),
    pytest.param(
        """
        frames:
          - name: a
            axis_angle: {axis: [0, 0, 1], angle: 5}
            euler: {angles: [1, 2, 3], seq: xyz}
        """,
        f"4:5: `axis_angle` and `euler` on one frame: {ROT_FORMS}",
        id="two-rotation-forms-2",
    ),
    pytest.param(
        """
        frames:
          - name: a
            rotate: {angles: [1, 2, 3], seq: xyz}
        """,
        "3:14: unknown key `angles` in rotate: expected one of euler, seq",
        id="rotate-mapping-key",
    ),
    pytest.param(
        """
        frames:
          - name: a
            rotate: {euler: [1, 2, 3]}
        """,
        "3:13: rotate: missing key `seq`, expected [x, y, z] degrees about X, Y, Z, or "
        "{euler: [a1, a2, a3], seq: XYZ}",
        id="rotate-mapping-no-seq",
    ),
    pytest.param(
        """
        frames:
          - name: a
            rotate: {euler: [1, 2, 3], seq: xyzx}
        """,
        "3:37: rotate.seq: unknown Euler sequence 'xyzx': expected one of the 12 sequences "
        "(xyz … zyz, xyx … zxz) spelled xyz (extrinsic), XYZ (intrinsic), sxyz or rxyz",
        id="bad-seq",
    ),
    pytest.param(
        """
        frames:
          - name: a
            rotate: [0, 0, 90]
            rotate_order: XYZ
        """,
        "4:19: rotate_order: found the string 'XYZ', expected one of xyz, xzy, yxz, yzx, zxy, zyx",
        id="rotate-order-value",
    ),
    pytest.param(
        """
        frames:
          - name: a
            rotate_order: zyx
            orient: [1, 0, 0, 0]
        """,
        "3:5: rotate_order with orient: expected rotate_order only with rotate: [x, y, z] "
        "(angles about X, Y, Z)",
        id="rotate-order-with-orient",
    ),
    pytest.param(
        """
        frames:
          - name: a
            translate: [0, 0, 1]
            rotate_order: zyx
        """,
        "4:5: rotate_order without rotate: expected rotate_order only with rotate: [x, y, z] "
        "(angles about X, Y, Z)",
        id="rotate-order-alone",
    ),
    pytest.param(
        """
        frames:
          - name: a
            orient: [0, 0, 0, 0]
        """,
        "3:13: orient: found a zero quaternion, expected a non-zero quaternion",
        id="zero-quaternion",
    ),
    pytest.param(
        """
        frames:
          - name: a
            orient: [1, 0, 0]
        """,
        "3:13: orient: found a list of 3 items, expected a list of 4 numbers [w, x, y, z]",
        id="orient-length",
    ),
    pytest.param(
        """
        frames:
          - name: a
            axis_angle: {axis: [0, 0, 0], angle: 30}
        """,
        "3:24: axis_angle.axis: found a zero axis, expected a non-zero axis",
        id="zero-axis",
    ),
    pytest.param(
        """
        frames:
          - name: a
            axis_angle: {axis: [0, 0, 1]}
        """,
        "3:17: axis_angle: missing key `angle`, expected {axis: [x, y, z], angle: degrees}",
        id="axis-angle-no-angle",
    ),
    pytest.param(
        """
        frames:
          - name: a
            axis_angle: {axis: [0, 0, 1], angle: .nan}
        """,
        "3:42: axis_angle.angle: found .nan, expected a finite number",
        id="axis-angle-nan",
    ),
    # ---- TRS vs ops, and ops -------------------------------------------------------------------
    pytest.param(
        """
        frames:
          - name: a
            translate: [1, 0, 0]
            ops: [{rotate_x: 90}]
        """,
        "4:5: `ops` and TRS keys (translate) on one frame: expected either the TRS keys or `ops`",
        id="trs-and-ops",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops: [{rotate_x: 90}]
            scale: 2
        """,
        "4:5: `ops` and TRS keys (scale) on one frame: expected either the TRS keys or `ops`",
        id="ops-and-trs",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops: {translate: [1, 0, 0]}
        """,
        "3:10: ops: found a mapping, expected a list of ops such as [{translate: [x, y, z]}, "
        "{rotate_y: 30}]",
        id="ops-not-list",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - translate: [1, 0, 0]
              - rotate_y
        """,
        "5:9: ops[1]: found the string 'rotate_y', expected an op mapping such as "
        "{translate: [x, y, z]}",
        id="op-not-mapping",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - rotate_w: 30
        """,
        f"4:9: unknown op kind `rotate_w` in an op (did you mean `rotate_z`?): expected one of "
        f"{OP_KINDS}",
        id="unknown-op",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - {translate: [1, 0, 0], scale: 2}
        """,
        "4:32: ops[0]: two op kinds (translate, scale) in one op: expected one op kind per list "
        "element",
        id="two-op-kinds",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - {rotate_x: 30, invert: yes}
        """,
        "4:32: ops[0].invert: found the string 'yes', expected true or false",
        id="invert-not-bool",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - {invert: true}
        """,
        f"4:9: ops[0]: only `invert`, expected an op kind: {OP_KINDS}",
        id="only-invert",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - about: [0, 1, 0]
        """,
        "4:9: ops[0]: `about` without `ops`: expected about: [x, y, z] with ops: [...]",
        id="about-without-ops",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - ops: [{rotate_x: 30}]
        """,
        "4:9: ops[0]: `ops` without `about`: expected about: [x, y, z] with ops: [...]",
        id="ops-without-about",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - about: [0, 1, 0]
                ops: [{rotate_x: 30}]
                scale: 2
        """,
        "6:9: `scale` in an `about` op: expected only about, ops and invert",
        id="about-extra-key",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - about: [0, 1, 0]
                ops:
                  - about: [1, 0, 0]
                    ops: [{rotate_z: .inf}]
        """,
        "7:30: ops[0].ops[0].ops[0].rotate_z: found .inf, expected a finite number",
        id="nested-about-inf",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - matrix: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]
        """,
        "4:60: ops[0].matrix: last row [0, 0, 1, 1] is not affine: expected [0, 0, 0, 1]",
        id="matrix-not-affine",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - matrix: [[1, 0, 0, 5], [0, 1, 0, 0], [2, 0, 0, 0], [0, 0, 0, 1]]
        """,
        "4:17: ops[0].matrix: found a singular matrix (its 3x3 part has no inverse), expected "
        "an invertible affine matrix",
        id="matrix-singular",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - matrix: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        """,
        "4:17: ops[0].matrix: found a list of 3 items, expected 4 rows of 4 numbers "
        "(column-vector convention, translation in the last column)",
        id="matrix-3x3",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - matrix: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, .nan], [0, 0, 0, 1]]
        """,
        "4:56: ops[0].matrix[2][3]: found .nan, expected a finite number",
        id="matrix-nan",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - {scale: [1, 0, 1], invert: true}
        """,
        "4:36: invert: the op (scale (1, 0, 1)) is singular: expected an op with an inverse",
        id="invert-singular",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - shear: {xy: 0.5, xw: 1}
        """,
        "4:26: unknown key `xw` in ops[0].shear: expected one of xy, xz, yx, yz, zx, zy",
        id="shear-key",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - euler: {angles: [1, 2, 3]}
        """,
        "4:16: ops[0].euler: missing key `seq`, expected {angles: [a1, a2, a3], seq: XYZ}",
        id="euler-op-no-seq",
    ),
    pytest.param(
        """
        frames:
          - name: a
            ops:
              - orient: [0, 0, 0, 0]
        """,
        "4:17: ops[0].orient: found a zero quaternion, expected a non-zero quaternion",
        id="op-zero-quaternion",
    ),
    # ---- keyframes -----------------------------------------------------------------------------
    pytest.param(
        """
        frames:
          - name: a
            keyframes: []
        """,
        "3:16: keyframes: found an empty list, expected a list of keys {time: t, translate: …, "
        "rotate: …}",
        id="keyframes-empty",
    ),
    pytest.param(
        """
        frames:
          - name: a
            keyframes:
              - {time: 0, translate: [0, 0, 0]}
              - [1, 0, 0]
        """,
        "5:9: keyframes[1]: found a list of 3 items, expected a key mapping {time: t, …}",
        id="key-not-mapping",
    ),
    pytest.param(
        """
        frames:
          - name: a
            keyframes:
              - {translate: [0, 0, 0]}
        """,
        "4:9: keyframes[0] has no `time`: expected a number (keys in increasing time)",
        id="key-no-time",
    ),
    pytest.param(
        """
        frames:
          - name: a
            keyframes:
              - {time: 0, translate: [0, 0, 0]}
              - {time: 12, translate: [1, 0, 0]}
              - {time: 12, translate: [2, 0, 0]}
        """,
        "6:16: keyframes[2].time: found 12 after 12, expected strictly increasing times",
        id="times-not-increasing",
    ),
    pytest.param(
        """
        frames:
          - name: a
            keyframes:
              - {time: "0", translate: [0, 0, 0]}
        """,
        "4:16: keyframes[0].time: found the string '0', expected a number",
        id="time-string",
    ),
    pytest.param(
        """
        frames:
          - name: a
            keyframes:
              - {time: 0, translate: [0, 0, 0], rotate: [0, 0, 0]}
              - {time: 1, translate: [1, 0, 0]}
        """,
        "5:9: keyframes[1] has channels (translate) unlike the first key (translate, rotation): "
        "expected the same channels in every key",
        id="channels-differ",
    ),
    pytest.param(
        """
        frames:
          - name: a
            keyframes:
              - {time: 0, translate: [0, 0, 0], colour: red}
        """,
        "4:41: unknown key `colour` in key 0: expected one of time, translate, rotate, orient, "
        "axis_angle, euler, scale, pivot",
        id="key-unknown-key",
    ),
    pytest.param(
        """
        frames:
          - name: a
            keyframes:
              - {time: 0, translate: [0, 0, 0], orient: [1, 0, 0, 0], rotate: [0, 0, 0]}
        """,
        f"4:63: `orient` and `rotate` on one key: {ROT_FORMS}",
        id="key-two-rotation-forms",
    ),
    pytest.param(
        """
        frames:
          - name: a
            translate: [0, 1, 0]
            keyframes:
              - {time: 0, rotate: [0, 0, 0]}
        """,
        "3:5: static `translate` on a keyed frame: expected it in each key (a keyed frame has "
        "no static TRS keys)",
        id="keyed-with-static-trs",
    ),
    pytest.param(
        """
        frames:
          - name: a
            keyframes:
              - {time: 0, rotate: [0, 0, 0]}
            ops: []
        """,
        "5:5: `ops` and `keyframes` on one frame: expected one of them (keys are TRS)",
        id="keyed-with-ops",
    ),
    pytest.param(
        """
        frames:
          - name: a
            rotate_order: zyx
            keyframes:
              - {time: 0, orient: [1, 0, 0, 0]}
        """,
        "3:5: rotate_order on a frame without rotate: [x, y, z] keys: expected rotate_order "
        "only with rotate keys (angles about X, Y, Z)",
        id="keyed-rotate-order-unused",
    ),
    pytest.param(
        """
        frames:
          - name: a
            keyframes:
              - {time: 0, orient: [1, 0, 0, 0]}
              - {time: 1, orient: [0, 0, 0, 0]}
        """,
        "5:27: keyframes[1].orient: found a zero quaternion, expected a non-zero quaternion",
        id="key-zero-quaternion",
    ),
    pytest.param(
        """
        frames:
          - name: a
            keyframes:
              - {time: 0, translate: [0, 0, 0]}
              - {time: 1, translate: [0, .inf, 0]}
        """,
        "5:34: keyframes[1].translate[1]: found .inf, expected a finite number",
        id="key-inf",
    ),
    # ---- flat parents --------------------------------------------------------------------------
    pytest.param(
        """
        frames:
          - name: car
            children:
              - name: door
                parent: car
        """,
        "5:9: `parent:` on a nested frame: expected it only on top-level entries of `frames` "
        "(nest the frame under its parent instead)",
        id="parent-nested",
    ),
    pytest.param(
        """
        frames:
          - name: car
          - name: cam
            parent: [car]
        """,
        "4:13: parent: found a list of 1 item, expected a frame name or /path",
        id="parent-not-string",
    ),
    pytest.param(
        """
        frames:
          - name: car
          - name: cam
            parent: carr
        """,
        "4:13: parent: no frame is named `carr` (did you mean `car`?): expected the name or "
        "/path of a frame in `frames`",
        id="parent-unknown-name",
    ),
    pytest.param(
        """
        frames:
          - name: car
            children: [{name: body}]
          - name: cam
            parent: /car/bodi
        """,
        "5:13: parent: no frame has the path /car/bodi (/car has children body): expected the "
        "/path of a frame in `frames`",
        id="parent-unknown-path",
    ),
    pytest.param(
        """
        frames:
          - name: car
          - name: cam
            parent: /truck
        """,
        "4:13: parent: no frame has the path /truck (top-level frames: car): expected the "
        "/path of a frame in `frames`",
        id="parent-unknown-root",
    ),
    pytest.param(
        """
        frames:
          - name: car
          - name: cam
            parent: /car//x
        """,
        "4:13: parent: found the string '/car//x', expected a /path of frame names "
        "([A-Za-z_][A-Za-z0-9_]*), e.g. /car/body",
        id="parent-bad-path",
    ),
    pytest.param(
        """
        frames:
          - name: car
            children: [{name: wheel}]
          - name: truck
            children: [{name: wheel}]
          - name: bolt
            parent: wheel
        """,
        "7:13: parent: 2 frames are named `wheel` (/car/wheel, /truck/wheel): expected a /path "
        "that says which",
        id="parent-ambiguous",
    ),
    pytest.param(
        """
        prototypes:
          wheel:
            children: [{name: hub}]
        frames:
          - name: car
            children: [{name: fl, instance: wheel}]
          - name: cap
            parent: /car/fl/hub
        """,
        "8:13: parent: /car/fl/hub is inside the instanced subtree of /car/fl (prototype "
        "`wheel`): expected a frame written in `frames` (a parent inside an instanced subtree "
        "is not allowed)",
        id="parent-in-instance-path",
    ),
    pytest.param(
        """
        prototypes:
          wheel:
            children: [{name: hub}]
        frames:
          - name: car
            children: [{name: fl, instance: wheel}]
          - name: cap
            parent: hub
        """,
        "8:13: parent: `hub` is a frame of prototype `wheel`, inside instanced subtrees: "
        "expected a frame written in `frames` (a parent inside an instanced subtree is not "
        "allowed)",
        id="parent-in-instance-name",
    ),
    pytest.param(
        """
        frames:
          - name: a
            parent: c
          - name: b
            parent: a
          - name: c
            parent: b
        """,
        "3:13: cycle among parent: references: a -> c -> b -> a (each frame's parent is the "
        "next): expected a tree",
        id="cycle-three",
    ),
    pytest.param(
        """
        frames:
          - name: root
          - name: a
            parent: a
        """,
        "4:13: cycle among parent: references: a -> a (each frame's parent is the next): "
        "expected a tree",
        id="cycle-self",
    ),
    pytest.param(
        """
        frames:
          - name: a
            parent: b
            children:
              - name: b
        """,
        "3:13: cycle among parent: references: a -> b -> a (each frame's parent is the next): "
        "expected a tree",
        id="cycle-through-nested",
    ),
    pytest.param(
        """
        frames:
          - name: r
          - name: x
            parent: /r/y
          - name: y
            parent: /r/x
        """,
        "4:13: cycle among parent: references: x -> y -> x (each frame's parent is the next): "
        "expected a tree",
        id="cycle-by-path",
    ),
    pytest.param(
        """
        frames:
          - name: r
          - name: x
            parent: /r/y
          - name: y
            parent: /q
        """,
        "6:13: parent: no frame has the path /q (top-level frames: r): expected the /path of a "
        "frame in `frames`",
        id="unplaced-because-of-another",
    ),
    # ---- prototypes ------------------------------------------------------------------------------
    pytest.param(
        """
        prototypes:
          wheel: {}
        frames:
          - {name: a, instance: whel}
        """,
        "4:25: instance: no prototype is named `whel` (did you mean `wheel`?): expected one of "
        "wheel",
        id="unknown-prototype",
    ),
    pytest.param(
        """
        frames:
          - {name: a, instance: wheel}
        """,
        "2:25: instance: no prototype is named `wheel`: expected a prototype name (this file "
        "defines no `prototypes`)",
        id="no-prototypes",
    ),
    pytest.param(
        """
        prototypes:
          wheel:
            children:
              - {name: hub, instance: hub}
          hub:
            children:
              - {name: spoke, instance: wheel}
        frames: []
        """,
        "4:31: cycle among prototypes: wheel -> hub -> wheel: expected prototypes that do not "
        "instance themselves",
        id="prototype-cycle",
    ),
    pytest.param(
        """
        prototypes:
          a: {}
          fractal:
            children:
              - name: x
                children:
                  - {name: again, instance: fractal}
        frames: []
        """,
        "7:37: cycle among prototypes: fractal -> fractal: expected prototypes that do not "
        "instance themselves",
        id="prototype-self-cycle",
    ),
    pytest.param(
        """
        prototypes:
          wheel:
            name: w
        frames: []
        """,
        "3:5: unknown key `name` in prototype `wheel`: expected one of mesh, children (a "
        "prototype has no name or transform of its own)",
        id="prototype-name",
    ),
    pytest.param(
        """
        prototypes:
          wheel:
            translate: [0, 0, 1]
        frames: []
        """,
        "3:5: unknown key `translate` in prototype `wheel`: expected one of mesh, children (a "
        "prototype has no name or transform of its own)",
        id="prototype-transform",
    ),
    pytest.param(
        """
        prototypes:
          wheel: meshes/wheel.obj
        frames: []
        """,
        "2:10: prototype `wheel`: found the string 'meshes/wheel.obj', expected a mapping with "
        "mesh and/or children",
        id="prototype-not-mapping",
    ),
    pytest.param(
        """
        prototypes:
          big-wheel: {}
        frames: []
        """,
        f"2:3: prototype name: found the string 'big-wheel', {NAME_RULE}",
        id="prototype-bad-name",
    ),
    pytest.param(
        """
        prototypes: [wheel]
        frames: []
        """,
        "1:13: prototypes: found a list of 1 item, expected a mapping of prototype names to "
        "{mesh, children}",
        id="prototypes-not-mapping",
    ),
    pytest.param(
        """
        prototypes:
          wheel: {mesh: wheel.obj}
        frames:
          - {name: a, instance: wheel, mesh: other.obj}
        """,
        "4:32: mesh: frame `a` instances prototype `wheel`, which has a mesh: expected one mesh "
        "(the prototype's)",
        id="instance-with-mesh",
    ),
    pytest.param(
        """
        prototypes:
          wheel:
            children:
              - name: hub
                parent: x
        frames: []
        """,
        "5:9: `parent:` on a nested frame: expected it only on top-level entries of `frames` "
        "(nest the frame under its parent instead)",
        id="parent-in-prototype",
    ),
]


@pytest.mark.parametrize("text, expected", CASES)
def test_error_message_and_location(tmp_path, text, expected):
    assert error_of(tmp_path, text) == expected


def test_expansion_bound(tmp_path):
    # Each prototype instances the next one 10 times: p0 expands to ~11^6 frames. Refused
    # before anything is expanded (so quickly), at the instance that carries the expansion.
    lines = ["prototypes:"]
    for k in range(6):
        kids = ", ".join(
            f"{{name: c{j}" + (f", instance: p{k + 1}}}" if k < 5 else "}") for j in range(10)
        )
        lines.append(f"  p{k}: {{children: [{kids}]}}")
    lines += ["frames:", "  - {name: car, instance: p0}"]
    text = "\n".join(lines) + "\n"
    size = 10  # frames under one instance of p5
    for _ in range(5):
        size = 10 * (1 + size)
    assert size + 1 > MAX_FRAMES
    assert error_of(tmp_path, text) == (
        f"9:27: the scene expands to {size + 1} frames (instance of `p0`: {size + 1} frames "
        f"each): expected at most {MAX_FRAMES}"
    )


def test_errors_are_value_errors_with_file(tmp_path):
    path = write(tmp_path, "frames: [{name: a, translate: [1, 2]}]\n")
    with pytest.raises(ValueError, match=r"translate: found a list of 2 items"):
        load_yaml_scene(path)


# ---- findings: legal input that is worth saying ----------------------------------------------


def test_non_unit_quaternion_is_a_finding_and_normalized(tmp_path):
    path = write(
        tmp_path,
        """
        frames:
          - name: a
            orient: [2, 0, 0, 0]
          - name: b
            ops: [{orient: [0, 0, 0, 0.5]}]
        """,
    )
    scene = load_yaml_scene(path)
    got = [(f.code, f.frame, f.line, f.col, f.message) for f in scene.findings]
    assert got == [
        (
            "non-unit-quaternion",
            "/a",
            3,
            13,
            "orient: authored quaternion has length 2, not 1: normalized",
        ),
        (
            "non-unit-quaternion",
            "/b",
            5,
            20,
            "ops[0].orient: authored quaternion has length 0.5, not 1: normalized",
        ),
    ]
    assert all(f.file == str(path) for f in scene.findings)
    # normalized: (2, 0, 0, 0) is the identity; (0, 0, 0, 0.5) is 180° about Z
    assert (scene.local()[0] == [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]).all()
    assert (
        abs(scene.local()[1] - [[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]).max()
        < 1e-15
    )
    assert scene.frames[1].ops[0].value == (0.0, 0.0, 0.0, 1.0)


def test_nearly_unit_quaternion_is_no_finding(tmp_path):
    # 0.7071068² · 2 = 1.0000000 (to 1e-7): authored to 7 digits, as people do
    path = write(tmp_path, "frames: [{name: a, orient: [0.7071068, 0, 0.7071068, 0]}]\n")
    assert load_yaml_scene(path).findings == []


def test_non_unit_axis_is_a_finding(tmp_path):
    path = write(
        tmp_path,
        """
        frames:
          - name: a
            axis_angle: {axis: [0, 0, 3], angle: 90}
        """,
    )
    scene = load_yaml_scene(path)
    [f] = scene.findings
    assert (f.code, f.frame, f.line, f.col) == ("non-unit-axis", "/a", 3, 24)
    assert f.message == "axis_angle.axis: authored axis has length 3, not 1: normalized"
    rz90 = [[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    assert abs(scene.local()[0] - rz90).max() < 1e-15


def test_missing_mesh_is_a_finding_not_an_error(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "there.obj").write_text("v 0 0 0\n")
    path = write(
        tmp_path,
        """
        prototypes:
          p: {mesh: meshes/gone.obj}
        frames:
          - {name: a, mesh: meshes/there.obj}
          - {name: b, mesh: meshes/missing.obj}
          - {name: c, instance: p}
          - {name: d, instance: p}
        """,
    )
    scene = load_yaml_scene(path)
    got = [(f.code, f.frame, f.line, f.col) for f in scene.findings]
    assert got == [("missing-mesh", "/c", 2, 13), ("missing-mesh", "/b", 5, 21)]
    gone = tmp_path / "meshes" / "gone.obj"
    assert scene.findings[0].message == f"mesh file not found: meshes/gone.obj (looked for {gone})"
    assert [f.mesh.file for f in scene.frames] == [
        str(tmp_path / "meshes" / "there.obj"),
        str(tmp_path / "meshes" / "missing.obj"),
        str(gone),
        str(gone),
    ]


def test_user_strings_with_newlines_stay_on_one_line(tmp_path):
    # a key or path holding a newline (a quoted "\n") is shown with repr(), so that every
    # message stays one line (the fuzz test's finding)
    assert error_of(tmp_path, 'frames:\n  - {name: ok, "x\\ny": 1}\n') == (
        f"2:16: unknown key `'x\\ny'` in frame `ok`: expected one of {TOP_KEYS}"
    )
    assert error_of(tmp_path, 'frames:\n  - {name: ok, instance: "a`b"}\n') == (
        "2:26: instance: no prototype is named `'a`b'`: expected a prototype name (this file "
        "defines no `prototypes`)"
    )
    path = write(tmp_path, 'frames:\n  - {name: ok, mesh: "a\\nb"}\n')
    [f] = load_yaml_scene(path).findings
    assert "\n" not in f.message and f.message.startswith("mesh file not found: 'a\\nb' ")
