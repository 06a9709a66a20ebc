"""xformtree.io.yaml.parser: YAML 1.2 core schema, exact locations, refusals, and the fast path.

Independent sources of the expected values:
- the YAML 1.2.2 specification, section 10.3.2 (core schema tag resolution), written out as
  the CORE table below;
- PyYAML's CSafeLoader (libyaml + PyYAML's YAML 1.1 resolver) on documents whose scalars
  mean the same in YAML 1.1 and 1.2, and its error marks for malformed YAML;
- line:column positions counted by hand, written next to each document.
Every document goes through both loaders (``fast=False``: libyaml events; ``fast=True``:
rapidyaml -> JSON unless it declines), which must agree.
"""

from __future__ import annotations

import importlib.util
import math
import os
import random
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from xformtree.errors import XformtreeError
from xformtree.io.yaml import exact
from xformtree.io.yaml import fast as fastpath
from xformtree.io.yaml import parser as yamlio
from xformtree.io.yaml.parser import YamlDoc, load_yaml, load_yaml_file, resolve_plain

ROOT = Path(__file__).resolve().parents[1]
INF = float("inf")


def both(src: str | bytes, name: str = "t.yaml") -> tuple[YamlDoc, YamlDoc]:
    """The document through the exact loader and through the fast path (which may decline)."""
    return load_yaml(src, name, fast=False), load_yaml(src, name, fast=True)


def same(a: object, b: object) -> bool:
    """Equal data, types included (1 vs 1.0 vs True) and mapping order; NaN equals NaN."""
    return repr(a) == repr(b)


def csafe(src: str) -> object:
    return yaml.load(src, Loader=yaml.CSafeLoader)


# --------------------------------------------------------------------------------------
# The core schema (YAML 1.2.2, 10.3.2), plain scalars
# --------------------------------------------------------------------------------------

NAN = float("nan")
CORE = [
    # null
    ("null", None),
    ("Null", None),
    ("NULL", None),
    ("~", None),
    # bool
    ("true", True),
    ("True", True),
    ("TRUE", True),
    ("false", False),
    ("False", False),
    ("FALSE", False),
    # int: [-+]?[0-9]+, 0o[0-7]+, 0x[0-9a-fA-F]+
    ("0", 0),
    ("-0", 0),
    ("+12", 12),
    ("-17", -17),
    ("010", 10),
    ("0o17", 15),
    ("0o0", 0),
    ("0x1F", 31),
    ("0xff", 255),
    ("123456789012345678901234567890", 123456789012345678901234567890),
    # float: [-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?
    ("1.5", 1.5),
    ("-1.5", -1.5),
    (".5", 0.5),
    ("+.5", 0.5),
    ("1.", 1.0),
    ("-1.", -1.0),
    ("0.0", 0.0),
    ("-0.0", -0.0),
    ("1e-9", 1e-9),
    ("1E3", 1000.0),
    ("+1e3", 1000.0),
    ("1e05", 100000.0),
    ("-.5e-2", -0.005),
    ("2.5e+3", 2500.0),
    ("1e999", INF),
    (".inf", INF),
    (".Inf", INF),
    (".INF", INF),
    ("+.inf", INF),
    ("-.inf", -INF),
    ("-.Inf", -INF),
    ("-.INF", -INF),
    (".nan", NAN),
    (".NaN", NAN),
    (".NAN", NAN),
    # strings: YAML 1.1 forms, near misses, and what Python's int()/float() would accept
    ("yes", "yes"),
    ("no", "no"),
    ("on", "on"),
    ("off", "off"),
    ("y", "y"),
    ("n", "n"),
    ("Yes", "Yes"),
    ("tRue", "tRue"),
    ("nULL", "nULL"),
    ("1_000", "1_000"),
    ("0b101", "0b101"),
    ("12:30", "12:30"),
    ("2001-12-14", "2001-12-14"),
    ("0x", "0x"),
    ("0o8", "0o8"),
    ("-0x1", "-0x1"),
    ("+0o7", "+0o7"),
    ("0x1_F", "0x1_F"),
    ("inf", "inf"),
    ("-inf", "-inf"),
    ("nan", "nan"),
    ("NaN", "NaN"),
    ("Infinity", "Infinity"),
    (".infinity", ".infinity"),
    ("1.2.3", "1.2.3"),
    ("1e", "1e"),
    ("e5", "e5"),
    (".e5", ".e5"),
    (".", "."),
    ("+", "+"),
    ("1.e5", 100000.0),  # [0-9]+ ( \. [0-9]* )? then the exponent
    ("1__0", "1__0"),
    ("\u0661\u0662", "\u0661\u0662"),  # Arabic-Indic digits: int() takes them, YAML does not
    ("1\u0662", "1\u0662"),
    ("1 2", "1 2"),
]


@pytest.mark.parametrize(("text", "expected"), CORE, ids=[t for t, _ in CORE])
def test_core_schema_plain_scalars(text, expected):
    assert same(resolve_plain(text), expected)
    for src, get in (
        (f"a: {text}\n", lambda d: d["a"]),
        (f"- {text}\n", lambda d: d[0]),
        (f"[{text}, x]\n", lambda d: d[0]),
        (f"{{k: {text}}}\n", lambda d: d["k"]),
    ):
        for doc in both(src):
            assert same(get(doc.data), expected), (src, doc.loader, doc.declined)


@pytest.mark.parametrize("text", [t for t, _ in CORE if t != "1 2"])
def test_quoted_and_block_scalars_are_strings(text):
    esc = text.replace("'", "''")
    for src in (f'a: "{text}"\n', f"a: '{esc}'\n", f"a: |-\n  {text}\n"):
        for doc in both(src):
            assert same(doc.data, {"a": text}), (src, doc.loader)


def test_empty_plain_values_are_null():
    for doc in both("a:\nb: {d: }\nc:\n  -\n"):
        assert same(doc.data, {"a": None, "b": {"d": None}, "c": [None]})


def test_yaml_11_and_12_differ_where_expected():
    """What PyYAML (YAML 1.1) reads otherwise; hand-written YAML 1.2 expectations."""
    src = "a: yes\nb: on\nc: no\nd: off\ne: 1e-9\nf: 0o17\ng: 010\nh: 1_000\ni: 12:30\n"
    expected = {"a": "yes", "b": "on", "c": "no", "d": "off", "e": 1e-9, "f": 15, "g": 10,
                "h": "1_000", "i": "12:30"}  # fmt: skip
    for doc in both(src):
        assert same(doc.data, expected)
    # …and PyYAML (1.1) really does read each of them differently
    old = csafe(src)
    assert old == {"a": True, "b": True, "c": False, "d": False, "e": "1e-9", "f": "0o17",
                   "g": 8, "h": 1000, "i": 750}  # fmt: skip


def test_tags():
    src = (
        "a: !!str 12\nb: !!int '12'\nc: !!float 1\nd: !!bool TRUE\ne: !!null ''\n"
        "f: ! 12\ng: !!map {x: 1}\nh: !!seq [1]\ni: !!float .inf\nj: !!str\n"
    )
    for doc in both(src):
        assert same(
            doc.data,
            {"a": "12", "b": 12, "c": 1.0, "d": True, "e": None, "f": "12", "g": {"x": 1},
             "h": [1], "i": INF, "j": ""},
        )  # fmt: skip


# --------------------------------------------------------------------------------------
# Random documents: both loaders against the generator's own data and against CSafeLoader
# --------------------------------------------------------------------------------------

_SPECIAL_WORDS = {"y", "n", "yes", "no", "on", "off", "true", "false", "null"}
_plain_str = st.from_regex(r"[A-Za-z][A-Za-z0-9_./-]{0,12}", fullmatch=True).filter(
    lambda s: s.lower() not in _SPECIAL_WORDS
)
_text = st.text(
    st.characters(blacklist_categories=("Cs", "Cc"), blacklist_characters="\ufeff\ufffe\uffff")
    | st.sampled_from("\t\n\\\"'#:- \u2028\u2029"),
    max_size=12,
)


def _float_text(x: float) -> str:
    """A spelling both YAML 1.1 and 1.2 read as this float (1.1 needs a dot and a signed
    exponent)."""
    r = repr(x)
    if "." in r and "e" not in r:
        return r
    return f"{x:.17e}"


@st.composite
def scalars(draw):
    """(YAML text, Python value)."""
    kind = draw(st.sampled_from(["int", "float", "bool", "null", "plain", "dq", "sq"]))
    if kind == "int":
        i = draw(st.integers(-(10**12), 10**12))
        return str(i), i
    if kind == "float":
        x = draw(st.floats(allow_nan=False, allow_infinity=False))
        t = _float_text(x)
        return t, float(t)
    if kind == "bool":
        b = draw(st.booleans())
        return ("true" if b else "false"), b
    if kind == "null":
        return draw(st.sampled_from(["~", "null"])), None
    if kind == "plain":
        s = draw(_plain_str)
        return s, s
    s = draw(_text)
    if kind == "sq" and not any(c in s for c in "\n\t\\\u2028\u2029"):
        return "'" + s.replace("'", "''") + "'", s
    return _dq(s), s


#: Double-quoted escapes for what must not appear raw: line breaks (LS and PS are line
#: breaks to libyaml) and tabs (raw tabs are legal there, but this keeps documents tab-free).
_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", "\u2028": "\\L",
            "\u2029": "\\P"}  # fmt: skip


def _dq(s: str) -> str:
    return '"' + "".join(_ESCAPES.get(c, c) for c in s) + '"'


_keys = st.one_of(_plain_str.map(lambda s: (s, s)), _text.map(lambda s: (_dq(s), s)))


# A tree as nested ("list", [items]) / ("map", [(keytext, key, item)]) / ("scalar", text, v)
_trees = st.recursive(
    scalars().map(lambda tv: ("scalar", tv[0], tv[1])),
    lambda children: st.one_of(
        st.lists(children, max_size=4).map(lambda xs: ("list", xs)),
        st.lists(st.tuples(_keys, children), max_size=4, unique_by=lambda kv: kv[0][1]).map(
            lambda kvs: ("map", [(kt, k, v) for (kt, k), v in kvs])
        ),
    ),
    max_leaves=12,
)


def value_of(tree) -> object:
    """The Python data a tree stands for (iterative)."""
    out: list = []
    work = [(tree, out, None)]
    while work:
        node, parent, key = work.pop()
        if node[0] == "scalar":
            v = node[2]
        elif node[0] == "list":
            v = []
            work.extend((c, v, None) for c in reversed(node[1]))
        else:
            v = {}
            for _, k, _ in node[1]:
                v[k] = None  # reserve the order
            work.extend((c, v, k) for _, k, c in reversed(node[1]))
        if isinstance(parent, dict):
            parent[key] = v
        else:
            parent.append(v)
    return out[0]


def render(tree, flow_choices) -> str:
    """YAML text for a tree, each container block or flow as `flow_choices` says (flow
    inside flow only), iteratively: the work stack holds text pieces and nodes to expand."""
    pieces: list[str] = []
    work: list = [("node", tree, 0, False, "top")]
    while work:
        item = work.pop()
        if isinstance(item, str):
            pieces.append(item)
            continue
        _, node, indent, in_flow, ctx = item
        kind = node[0]
        if kind == "scalar":
            pieces.append(node[1])
            if not in_flow:
                pieces.append("\n")
            continue
        children = node[1]
        flow = in_flow or not children or next(flow_choices)
        if flow:
            opener, closer = ("[", "]") if kind == "list" else ("{", "}")
            todo: list = [opener]
            for i, c in enumerate(children):
                if i:
                    todo.append(", ")
                if kind == "list":
                    todo.append(("node", c, 0, True, "flow"))
                else:
                    todo.append(f"{c[0]}: ")
                    todo.append(("node", c[2], 0, True, "flow"))
            todo.append(closer)
            if not in_flow:
                todo.append("\n")
            work.extend(reversed(todo))
            continue
        pad = " " * indent
        todo = []
        if ctx != "top":
            todo.append("\n")
        for c in children:
            if kind == "list":
                todo.append(f"{pad}- ")
                todo.append(("node", c, indent + 2, False, "block"))
            else:
                todo.append(f"{pad}{c[0]}: ")
                todo.append(("node", c[2], indent + 2, False, "block"))
        work.extend(reversed(todo))
    return "".join(pieces)


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(tree=_trees, styles=st.lists(st.booleans(), min_size=64, max_size=64))
def test_random_documents_both_loaders_agree_with_the_data(tree, styles):
    src = render(tree, iter(styles * 4))
    expected = value_of(tree)
    exact, fast = both(src)
    assert same(exact.data, expected), src
    assert same(fast.data, expected), (src, fast.declined)
    # PyYAML reads these documents alike (no 1.1/1.2 ambiguity was generated)
    assert same(csafe(src), expected), src


def test_random_documents_exercise_the_fast_path():
    """The property test above must exercise the fast path, not only its declines."""
    loaders = {"fast": 0, "exact": 0}

    @settings(max_examples=100, derandomize=True, database=None)
    @given(tree=_trees, styles=st.lists(st.booleans(), min_size=64, max_size=64))
    def run(tree, styles):
        loaders[load_yaml(render(tree, iter(styles * 4)), "t.yaml", fast=True).loader] += 1

    run()
    assert loaders["fast"] >= 30, loaders


# --------------------------------------------------------------------------------------
# Locations
# --------------------------------------------------------------------------------------

LOC_DOC = (
    "xformtree: 1\n"  # line 1
    "frames:\n"  # line 2
    "  - name: base\n"  # line 3: '-' col 3, 'name' col 5, 'base' col 11
    "    translate: [0.4, 0.9, -0.3]\n"  # 4: key col 5, '[' 16, 0.4 17, 0.9 22, -0.3 27
    "    children:\n"  # line 5: key col 5
    "      - {name: arm, rotate: [0, 30, 0]}\n"  # 6: '{' 9, 'name' 10, arm 16, rotate 21,
    #                                               '[' 29, 0 30, 30 33, 0 37
    "  - name: cam\n"  # line 7: 'name' col 5
    "    parent: /base/arm\n"  # line 8: key col 5, value col 13
    "    scale:\n"  # line 9: key col 5; the empty value right after ':' (col 11)
)
LOC_CASES = [
    ((), False, (1, 1)),
    (("xformtree",), False, (1, 12)),
    (("xformtree",), True, (1, 1)),
    (("frames",), True, (2, 1)),
    (("frames",), False, (3, 3)),
    (("frames", 0), False, (3, 5)),
    (("frames", 0, "name"), False, (3, 11)),
    (("frames", 0, "name"), True, (3, 5)),
    (("frames", 0, "translate"), True, (4, 5)),
    (("frames", 0, "translate"), False, (4, 16)),
    (("frames", 0, "translate", 0), False, (4, 17)),
    (("frames", 0, "translate", 1), False, (4, 22)),
    (("frames", 0, "translate", 2), False, (4, 27)),
    (("frames", 0, "translate", -1), False, (4, 27)),
    (("frames", 0, "children"), True, (5, 5)),
    (("frames", 0, "children", 0), False, (6, 9)),
    (("frames", 0, "children", 0, "name"), True, (6, 10)),
    (("frames", 0, "children", 0, "name"), False, (6, 16)),
    (("frames", 0, "children", 0, "rotate"), True, (6, 21)),
    (("frames", 0, "children", 0, "rotate"), False, (6, 29)),
    (("frames", 0, "children", 0, "rotate", 1), False, (6, 33)),
    (("frames", 0, "children", 0, "rotate", 2), False, (6, 37)),
    (("frames", 1), False, (7, 5)),
    (("frames", -1), False, (7, 5)),
    (("frames", 1, "parent"), True, (8, 5)),
    (("frames", 1, "parent"), False, (8, 13)),
    (("frames", 1, "scale"), True, (9, 5)),
    (("frames", 1, "scale"), False, (9, 11)),
    # past what exists: the deepest existing prefix
    (("frames", 0, "nope"), False, (3, 5)),
    (("frames", 0, "nope"), True, (3, 5)),
    (("frames", 7), False, (3, 3)),
    (("frames", 0, "translate", 5), False, (4, 16)),
    (("frames", 0, "translate", "x"), False, (4, 16)),
    (("frames", 0, "name", "deeper"), False, (3, 11)),
    (("frames", 0, "translate", 0), True, (4, 17)),  # key=True on a list element: the value
]


@pytest.mark.parametrize(("path", "key", "expected"), LOC_CASES)
def test_loc(path, key, expected):
    for doc in both(LOC_DOC, "scene.yaml"):
        assert doc.loc(path, key=key) == expected, (doc.loader, path, key)
        err = doc.error(path, "bad value", key=key)
        assert isinstance(err, XformtreeError)
        assert (err.file, err.line, err.col) == ("scene.yaml", *expected)
        assert str(err) == f"scene.yaml:{expected[0]}:{expected[1]}: bad value"


def test_loc_on_the_fast_path_is_lazy_and_leaves_data_alone():
    doc = load_yaml(LOC_DOC, "scene.yaml", fast=True)
    assert doc.loader == "fast"
    data = doc.data
    assert doc._shadows is None  # nothing computed yet
    assert doc.loc(("frames", 1, "parent")) == (8, 13)
    assert doc.data is data


def test_loc_through_an_alias_points_into_the_anchor():
    src = "base: &t [1, 2, 3]\nother: *t\n"
    # line 1: '&' col 7, '[' col 10, 1 at 11, 2 at 14, 3 at 17; line 2: '*' col 8
    for doc in both(src):
        assert doc.loader == "exact"  # aliases decline the fast path
        assert doc.data == {"base": [1, 2, 3], "other": [1, 2, 3]}
        assert doc.data["other"] is doc.data["base"]  # shared, as PyYAML does
        assert doc.loc(("other",)) == (2, 8)
        assert doc.loc(("other", 1)) == (1, 14)
        assert doc.loc(("base",)) == (1, 7)  # a node's mark starts at its anchor


def test_loc_deep_in_a_1000_level_nested_document():
    """docs/reference.md: nested `children` at least 1,000 levels deep (2,000+ YAML levels)."""
    n = 1000
    lines = ["frames:"]
    for i in range(n):
        pad = "  " + "    " * i
        lines.append(f"{pad}- name: f{i}")
        if i < n - 1:
            lines.append(f"{pad}  children:")
    src = "\n".join(lines) + "\n"
    for doc in both(src):
        assert doc.loader == "exact"  # past rapidyaml's emitter depth: declined
        node, path = doc.data["frames"][0], ("frames", 0)
        for i in range(1, n):  # iterative walk down
            assert node["name"] == f"f{i - 1}"
            node = node["children"][0]
            path += ("children", 0)
        assert node == {"name": f"f{n - 1}"}
        # the last line: pad = 2 + 4 * 999 spaces, '-' after it, 'name' 2 later
        col = 2 + 4 * (n - 1) + 1
        assert doc.loc(path) == (2 * n, col + 2)
        assert doc.loc((*path, "name")) == (2 * n, col + 8)
        assert doc.loc((*path, "name"), key=True) == (2 * n, col + 2)


def test_1000_level_flow_nesting():
    n = 1000
    src = "{name: f, children: [" * n + "]}" * n + "\n"
    for doc in both(src):
        node = doc.data
        for _ in range(n - 1):
            node = node["children"][0]
        assert node == {"name": "f", "children": []}


# --------------------------------------------------------------------------------------
# Refusals: message and exact line:column, identical through both loaders
# --------------------------------------------------------------------------------------

ERRORS = [
    # (source, line, col, words in the message)
    ("a: 1\nb: 2\na: 3\n", 3, 1, ["duplicate key 'a'", "first at line 1, column 1"]),
    ("x:\n  - {k: 1, k: 2}\n", 2, 12, ["duplicate key 'k'", "line 2, column 6"]),
    ("a: 1\nb:\n  c: [1]\n  c: 2\n", 4, 3, ["duplicate key 'c'"]),
    ("1: a\n1: b\n", 2, 1, ["duplicate key 1"]),
    ("", 1, 1, ["empty document"]),
    ("# only a comment\n\n# and another\n", 1, 1, ["empty document"]),
    ("---\n", 1, 1, ["empty document"]),
    ("--- # c\n...\n", 1, 1, ["empty document"]),
    ("a: 1\n---\nb: 2\n", 2, 1, ["second YAML document"]),
    ("a: 1\n---\n", 2, 1, ["second YAML document"]),  # even an empty one
    ("--- \na: 1\n...\n--- \nb: 2\n", 4, 1, ["second YAML document"]),
    ("? [a, b]\n: 1\n", 1, 3, ["key must be a scalar", "sequence"]),
    ("{[a]: 1}\n", 1, 2, ["key must be a scalar"]),
    ("? {a: 1}\n: x\n", 1, 3, ["key must be a scalar", "mapping"]),
    ("a: &x [1]\n*x : 2\n", 2, 1, ["key must be a scalar", "*x"]),
    ("a: !foo x\n", 1, 4, ["unsupported tag !foo"]),
    ("a: !!set {b}\n", 1, 4, ["unsupported tag !!set"]),
    ("a: !!map [1]\n", 1, 4, ["unsupported tag !!map on a sequence"]),
    ("a: !!int 1.5\n", 1, 4, ["'1.5' is not a valid !!int"]),
    ("a: !!bool yes\n", 1, 4, ["'yes' is not a valid !!bool"]),
    ("a: !!null 0\n", 1, 4, ["is not a valid !!null"]),
    ("a: *nope\n", 1, 4, ["unknown alias *nope"]),
    ("a: &x [1, *x]\n", 1, 11, ["*x refers to a node that contains it"]),
    ("a: " + "1" * 5000 + "\n", 1, 4, ["integer too long"]),
    ("a: b: c\n", 1, 5, ["malformed YAML", "mapping values are not allowed"]),
    ("a:\n\tb: 1\n", 2, 1, ["malformed YAML", "cannot start any token"]),
    ("a: [1, 2\n", 2, 1, ["malformed YAML", "flow sequence started at line 1, column 4"]),
]


@pytest.mark.parametrize(("src", "line", "col", "words"), ERRORS, ids=range(len(ERRORS)))
def test_errors(src, line, col, words, capfd):
    for fast in (False, True):
        with pytest.raises(XformtreeError) as ei:
            load_yaml(src, "bad.yaml", fast=fast)
        e = ei.value
        assert (e.file, e.line, e.col) == ("bad.yaml", line, col), (fast, str(e))
        for w in words:
            assert w in e.message, (fast, e.message)
        assert "\n" not in str(e)
    out, err = capfd.readouterr()
    assert out == "" and err == ""  # rapidyaml's own error printing is silenced


MALFORMED = [
    "a: [1, 2\n",
    "a: b: c\n",
    "- a\nb: 1\n",
    "a: 'x\n",
    '{a: 1\nb: "x\n',
    "a:\n  - b\n  c: 1\n",
    "a: @x\n",
    "a: `x\n",
    "[1, 2]]\n",
    "a:\n  b: 1\n c: 2\n",
    "name: ]base\n",
    "a: [x:]\n",
    "a: [%0, 1]\n",
    "key: value:\n",
    "a: 1 # c\n  b: 2\n",
    "a: |\n  x\n y: 1\n",
    'a: "\\q"\n',
    "- [a, b\n- c\n",
]


@pytest.mark.parametrize("src", MALFORMED)
def test_malformed_yaml_is_located_where_csafeloader_says(src, capfd):
    with pytest.raises(yaml.MarkedYAMLError) as ei:
        csafe(src)
    mark = ei.value.problem_mark
    for fast in (False, True):
        with pytest.raises(XformtreeError) as ex:
            load_yaml(src, "bad.yaml", fast=fast)
        assert (ex.value.line, ex.value.col) == (mark.line + 1, mark.column + 1), fast
        assert ex.value.message.startswith("malformed YAML: ")
        assert ei.value.problem in ex.value.message
    assert capfd.readouterr() == ("", "")


def test_invalid_utf8_is_located():
    src = b"a: 1\nb: '\xc3\x28'\n"  # 0xc3 must be followed by a continuation byte
    for fast in (False, True):
        with pytest.raises(XformtreeError) as ei:
            load_yaml(src, "bad.yaml", fast=fast)
        assert (ei.value.line, ei.value.col) == (2, 5)
        assert "invalid UTF-8 (byte 0xc3)" in ei.value.message
    with pytest.raises(XformtreeError) as ei:
        load_yaml(b"x: \xc3\xa9\xc3\xa9 \xff\n", "bad.yaml")  # after two 2-byte characters
    assert (ei.value.line, ei.value.col) == (1, 7)


def test_control_characters_are_located():
    for fast in (False, True):
        with pytest.raises(XformtreeError) as ei:
            load_yaml(b"a: 1\nbb: x\x01\n", "bad.yaml", fast=fast)
        assert (ei.value.line, ei.value.col) == (2, 6)
        assert "#x0001" in ei.value.message and "control characters" in ei.value.message


def test_lone_surrogate_in_a_str_source():
    with pytest.raises(XformtreeError) as ei:
        load_yaml("a: 1\nb: x\ud800\n", "bad.yaml")
    assert (ei.value.line, ei.value.col) == (2, 5)
    assert "U+D800" in ei.value.message


def billion_laughs(levels: int = 9) -> str:
    lines = ['lol1: &lol1 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(2, levels + 1):
        lines.append(f"lol{i}: &lol{i} [" + ",".join([f"*lol{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def test_billion_laughs_is_refused_fast():
    """Sizes (nodes): lol1 10, lol2 91, lol3 820, lol4 7381, lol5 66430, lol6 597871; the
    aliases have added 672,543 nodes after lol6 and the first *lol6 in lol7 adds 597,870
    more: past 10^6, refused there (line 7, the '*' after "lol7: &lol7 [" at col 14)."""
    src = billion_laughs()
    for fast in (False, True):
        t0 = time.perf_counter()
        with pytest.raises(XformtreeError) as ei:
            load_yaml(src, "bomb.yaml", fast=fast)
        assert time.perf_counter() - t0 < 0.5
        assert (ei.value.line, ei.value.col) == (7, 14)
        assert "alias bomb" in ei.value.message and "1,000,000" in ei.value.message


def test_alias_expansion_past_100x_the_document_is_refused():
    """One anchor of 401 nodes aliased 400 times: own nodes 1 (root) + 2 keys + 401 + 1 +
    400 = 805, added 400 x 400 = 160,000 > 99 x 805: refused, at the first of the (equal)
    aliases (line 2: "b: [" puts it at col 5)."""
    src = "a: &a [" + ", ".join(["0"] * 400) + "]\nb: [" + ", ".join(["*a"] * 400) + "]\n"
    with pytest.raises(XformtreeError) as ei:
        load_yaml(src, "bomb.yaml")
    assert (ei.value.line, ei.value.col) == (2, 5)
    assert "160,805 nodes, more than 100x its own 805" in ei.value.message
    # the same anchor aliased 50 times (own 455, added 20,000 < 99 x 455) is fine
    src = "a: &a [" + ", ".join(["0"] * 400) + "]\nb: [" + ", ".join(["*a"] * 50) + "]\n"
    doc = load_yaml(src, "ok.yaml")
    assert len(doc.data["b"]) == 50 and doc.data["b"][49] is doc.data["a"]


def test_deep_flow_nesting_is_refused_in_bounded_time():
    src = "[" * 30000 + "]" * 30000
    t0 = time.perf_counter()
    with pytest.raises(XformtreeError) as ei:
        load_yaml(src, "deep.yaml")
    assert time.perf_counter() - t0 < 3.0
    assert "flow collections nested too deeply" in ei.value.message
    assert ei.value.line == 1 and 10_000 < ei.value.col < 30_000


@pytest.mark.parametrize("shape", ["list", "mapping"])
def test_deep_flow_nesting_is_refused_at_a_depth_independent_of_the_file_size(shape):
    """The superlinear part of libyaml's scan (flow levels past the fast path's 64) is
    bounded by a constant: a 5 MB file a million levels deep is refused at the same level
    as a 60 kB one, in a fraction of a second, not after scanning ~2x deeper for each
    doubling of its size."""
    if shape == "list":
        small, big = "[" * 30000 + "]" * 30000, "[" * 10**6 + "]" * 10**6
    else:
        small, big = "{a: " * 12000 + "1" + "}" * 12000, "{a: " * 10**6 + "1" + "}" * 10**6
    where = []
    for src in (small, big):
        t0 = time.perf_counter()
        with pytest.raises(XformtreeError) as ei:
            load_yaml(src + "\n", "deep.yaml")
        assert time.perf_counter() - t0 < 5.0  # generous: ~0.4 s here
        assert "flow collections nested too deeply" in ei.value.message
        where.append((ei.value.line, ei.value.col, ei.value.message))
    assert where[0] == where[1]


def test_nesting_limit(monkeypatch):
    monkeypatch.setattr(exact, "MAX_DEPTH", 50)
    ok = "".join("  " * i + "a:\n" for i in range(49)) + "  " * 49 + "b: 1\n"  # 50 maps
    assert load_yaml(ok, "t.yaml").data is not None
    deep = "".join("  " * i + "a:\n" for i in range(50)) + "  " * 50 + "b: 1\n"  # 51
    with pytest.raises(XformtreeError) as ei:
        load_yaml(deep, "t.yaml")
    assert "nested deeper than 50 levels" in ei.value.message
    assert ei.value.line == 51


def test_libyaml_nesting_limit_is_restored():
    api = exact._NEST_API
    if api is None:
        pytest.skip("libyaml without a nesting limit")
    before = api[0]()
    load_yaml("".join(f"a{i}: [[1]]\n" for i in range(10)), "t.yaml", fast=False)
    load_yaml("a: [[1]]\n", "t.yaml", fast=True)
    with pytest.raises(XformtreeError):
        load_yaml("a: [\n", "t.yaml")
    assert api[0]() == before


# --------------------------------------------------------------------------------------
# The fast path: when it is taken, when it declines, and that it agrees
# --------------------------------------------------------------------------------------

TAKEN = [
    "a: 1\nb: [1.5, -2, x, 'y z', \"w\", true, false, null]\n",
    "--- \na: {b: [1, 2]}\n",  # one leading document marker
    "# header\n\n---\na: 1\n",
    "\ufeffa: 1\n",  # a BOM
    "a: |-\n  line\n  two\nb: >-\n  folded\n  text\n",
    "a: x  # a comment with `ticks`, *stars*, &amp; and !bangs\n",
    "a: 'it''s'\nb: \"tab\\tand \\u00e9\"\nc: é\n",
    "a: multi\n  line plain\n",
    "? explicit\n: value\n",
    "a: [b, {c: d}, [e]]\n",
    "- -1\n- -x\n- a:b\n- 1_000\n- 0b11\n- yes\n",
    "mesh: a*b.obj\nurl: http://x/y?z#frag\n",
    "[1, 2, 3]\n",
    "a: 123456789012345678901234567890\n",
    "a: 1\r\nb: [x,\r\n  y]\r\nc: 'q\r\n\r\n  r'\r\nd: |-\r\n  l1\r\n  l2\r\n",  # CRLF
]


@pytest.mark.parametrize("src", TAKEN)
def test_fast_path_taken(src):
    exact, fast = both(src)
    assert fast.loader == "fast", fast.declined
    assert same(fast.data, exact.data)


DECLINED = [
    "a: True\n",
    "a: ~\n",
    "a: 0x1F\n",
    "a: 0o17\n",
    "a: 010\n",
    "a: +1\n",
    "a: .inf\n",
    "a: inf\n",  # rapidyaml writes plain inf as ".inf"
    "a: -inf\n",
    "a: NULL\n",
    "1: a\n",  # an int key (JSON keys are strings)
    "true: a\n",
    "a: 'True'\n",  # a quoted string that looks like a bool: a false alarm, still right
    "a: &x 1\nb: *x\n",
    "a: !!str 1\n",
    "a: |\n  line\n",  # ends with a line break (see _JSON_TRAILING_SPACE)
    "%YAML 1.2\n---\na: 1\n",
    "a: 1\n...\n",
    "a:\tb\n",
    "a: 1\rb: 2\r",  # lone CRs
    "a: 'x\u2028y'\n",  # LS and NEL: line breaks to libyaml (YAML 1.1), not to rapidyaml
    "a: 'x\x85y'\n",
    "a: [?x]\n",  # a key in libyaml's (YAML 1.1) flow reading, a string in rapidyaml's
    'a: ""\n',
    "a: 'x \"y\" z'\n",
    "s: | #-\n n\n",  # rapidyaml takes the '-' in the comment for a chomping indicator
    "s: |\n  n",  # a block scalar at the end without a line break
    "{\na\n\n}\n",  # rapidyaml keeps a line break libyaml folds away
    "[" * 70 + "]" * 70 + "\n",  # past rapidyaml's emitter depth
    "a: -.inf\n",
    "~\n",
    "hello\n",  # a scalar document
    "--- |-\n# c\n",  # a comment to libyaml, content to rapidyaml
    "# a 'quote' before a `tick`: a false alarm in a comment\na: 1\n",
]


@pytest.mark.parametrize("src", DECLINED)
def test_fast_path_declines_and_the_exact_loader_decides(src):
    exact, fast = both(src)
    assert fast.loader == "exact" and fast.declined, src
    assert same(fast.data, exact.data)


@pytest.mark.parametrize(
    "src",
    [
        "a: 1\na: 2\n",
        ": 1\n",
        "a: @x\n",
        "name: ]x\n",
        "a: [x:]\n",
        "a:\n\tb: 1\n",
        "a: x\u2028y\n",  # libyaml: a line break, then `y` without a colon
        "a: x\x85y\n",
    ],
)
def test_fast_path_never_accepts_what_the_exact_loader_refuses(src, capfd):
    assert yamlio._fast_load(src.encode())[1] is not None
    with pytest.raises(XformtreeError):
        load_yaml(src, "t.yaml", fast=True)
    assert capfd.readouterr() == ("", "")


def _bench_module():
    spec = importlib.util.spec_from_file_location("yaml_load", ROOT / "bench" / "yaml_load.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_generated_scene_takes_the_fast_path_with_the_same_data():
    text = _bench_module().generate_scene(3000, seed=1)
    assert len(text) > yamlio.FAST_MIN_BYTES
    fast = load_yaml(text, "scene.yaml")
    exact = load_yaml(text, "scene.yaml", fast=False)
    assert fast.loader == "fast", fast.declined
    assert same(fast.data, exact.data)
    assert same(exact.data, csafe(text))  # the generator writes nothing 1.1 reads otherwise
    frames = fast.data["frames"]
    last = len(frames) - 1
    line, col = fast.loc(("frames", last, "name"))
    assert text.splitlines()[line - 1][col - 1 :] == frames[last]["name"]


def _mutants(base: str, n: int, seed: int):
    """Random edits of `base`: deleted, inserted or swapped characters and lines."""
    chars = list(" \n-:#[]{},'\"?|>.0123456789aeE+_~") + ["  ", ": ", "- ", "null", "\n  "]
    rng = random.Random(seed)
    for _ in range(n):
        s = base
        for _ in range(rng.randint(1, 3)):
            k, i = rng.random(), rng.randrange(len(s) + 1)
            if k < 0.3:
                s = s[:i] + s[i + rng.randint(1, 4) :]
            elif k < 0.75:
                s = s[:i] + rng.choice(chars) + s[i:]
            else:
                lines = s.split("\n")
                a, b = rng.randrange(len(lines)), rng.randrange(len(lines))
                lines[a], lines[b] = lines[b], lines[a]
                s = "\n".join(lines)
        yield s


def test_mutated_scenes_the_fast_path_accepts_load_identically(capfd):
    """Differential fuzz: whenever the fast path accepts a mutant, the exact loader must
    accept it too and give the same data. (While developing, a few million mutants of the
    samples, LF and CRLF, and of random token soups showed no difference under the final
    rules; every rule in _fast_load was added for a difference such runs found.)"""
    base = LOC_DOC + "lit: |-\n  a\n  b\nq: 'x y'  # c\nf: {a: [1, 2.5], b: null}\n"
    taken = 0
    for s in _mutants(base, 1500, seed=3):
        src = s.encode()
        data, why = yamlio._fast_load(src)
        if why is not None:
            continue
        taken += 1
        exact = load_yaml(src, "m.yaml", fast=False)  # raises if the exact loader refuses
        assert same(exact.data, data), s
    assert taken > 300  # the fast path was really exercised
    assert capfd.readouterr() == ("", "")


def test_small_sources_skip_the_fast_path_by_default():
    small = load_yaml("a: 1\n", "t.yaml")
    assert small.loader == "exact" and small.declined is None
    big = load_yaml("a: [1, 2, 3]\n" + "".join(f"k{i}: [1, 2, 3]\n" for i in range(8000)), "t")
    assert big.loader == "fast"


def test_load_yaml_file(tmp_path):
    p = tmp_path / "scene.yaml"
    p.write_bytes("name: é\nvalue: [1, 2]\n".encode())
    doc = load_yaml_file(p)
    assert doc.data == {"name": "é", "value": [1, 2]}
    assert doc.name == str(p)
    assert doc.loc(("value", 1)) == (2, 12)
    p.write_bytes(b"a: 1\nb: \xff\n")
    with pytest.raises(XformtreeError) as ei:
        load_yaml_file(p)
    assert (ei.value.file, ei.value.line, ei.value.col) == (str(p), 2, 4)


@pytest.mark.parametrize("kind", ["zero", "urandom", "fifo", "directory"])
def test_only_regular_files_are_read(tmp_path, kind):
    """Devices, FIFOs and directories are refused before a byte is read (a FIFO without
    a writer would block a plain open(); /dev/zero would be read forever)."""
    p = tmp_path / "scene.yaml"
    if kind in ("zero", "urandom"):
        p.symlink_to(f"/dev/{kind}")
        what = "a device"
    elif kind == "fifo":
        os.mkfifo(p)
        what = "a FIFO"
    else:
        p.mkdir()
        what = "a folder"
    t0 = time.perf_counter()
    with pytest.raises(XformtreeError) as ei:
        load_yaml_file(p)
    assert time.perf_counter() - t0 < 5.0
    assert ei.value.file == str(p) and ei.value.line is None
    assert ei.value.message == f"not a regular file ({what}): expected a YAML file"


def test_a_symlink_to_a_regular_file_is_read(tmp_path):
    (tmp_path / "real.yaml").write_text("a: [1, 2]\n")
    link = tmp_path / "link.yaml"
    link.symlink_to(tmp_path / "real.yaml")
    assert load_yaml_file(link).data == {"a": [1, 2]}


def test_files_over_the_size_limit_are_refused_unread(tmp_path, monkeypatch):
    p = tmp_path / "big.yaml"
    p.write_bytes(b"a: 1\n" * 100)  # 500 bytes
    assert yamlio.read_source(p, limit=500) == b"a: 1\n" * 100
    with pytest.raises(XformtreeError) as ei:
        yamlio.read_source(p, limit=499)
    assert ei.value.file == str(p)
    assert ei.value.message == "file larger than 499 bytes: refused"
    monkeypatch.setattr(yamlio, "MAX_FILE_BYTES", 100)
    with pytest.raises(XformtreeError, match="file larger than 100 bytes"):
        load_yaml_file(p)
    p.write_bytes(b"a: 1\n")
    assert load_yaml_file(p).data == {"a": 1}
    assert "536,870,912 bytes (512 MiB)" in str(yamlio._too_big("f", 512 << 20))


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_yaml_file(tmp_path / "missing.yaml")


def test_fast_path_without_rapidyaml(monkeypatch):
    monkeypatch.setattr(fastpath, "_ryml", False)
    doc = load_yaml("a: 1\n", "t.yaml", fast=True)
    assert doc.loader == "exact" and doc.declined == "rapidyaml is not installed"
    assert doc.data == {"a": 1}


def test_floats_round_trip_exactly():
    rng = random.Random(5)
    xs = [rng.uniform(-1e3, 1e3) for _ in range(200)] + [5e-324, 1.7976931348623157e308]
    src = "v: [" + ", ".join(repr(x) for x in xs) + "]\n"
    for doc in both(src):
        assert doc.data["v"] == xs
        assert all(type(v) is float for v in doc.data["v"])
    assert math.isnan(load_yaml("a: .nan\n", "t").data["a"])


# --------------------------------------------------------------------------------------
# The fast path on big scenes: the `frames` items parsed in chunks
# --------------------------------------------------------------------------------------


def _items(template: str, n: int = 60) -> str:
    return "".join(template.format(i=i) for i in range(n))


CHUNKED = {
    "items at 2": "xformtree: 1\nframes:\n"
    + _items("  - name: n{i}\n    translate: [{i}, 0.5, -2]\n    mesh: m/{i}.obj\n")
    + "up_axis: Z\n",
    "items at 0, comments and blank lines": "frames:\n# first\n"
    + _items("- name: n{i}\n\n  # note {i}\n  rotate: [0, {i}, 0]\n")
    + "# the end\n",
    "items on the next line, prototypes after": "frames:\n"
    + _items("  -\n    name: n{i}\n    ops:\n      - rotate_x: {i}\n")
    + "prototypes:\n  w:\n    mesh: w.obj\n",
    "block scalars and multi-line flow": "frames:\n"
    + _items("  - name: n{i}\n    note: |-\n      - {i}\n      - x\n    v: [1,\n      2]\n"),
    "flow items": "frames:\n" + _items("  - {{name: n{i}, translate: [{i}, 0, 0]}}\n"),
}
NOT_CHUNKED = {
    "a quoted multi-line scalar": "frames:\n" + _items("  - name: n{i}\n    note: 'a\n  - b'\n"),
    "a plain scalar with a bracket": "frames:\n" + _items("  - name: n{i}\n    mesh: a[{i}.obj\n"),
    "two frames keys": "frames:\n" + _items("  - name: n{i}\n") + "frames:\n",
    "a nested frames list only": "scene:\n  frames:\n" + _items("    - name: n{i}\n"),
}


def _count_parts(monkeypatch) -> list[int]:
    parts: list[int] = []
    real = fastpath._one_part

    def spy(ryml, body, leading):
        parts.append(len(body))
        return real(ryml, body, leading)

    monkeypatch.setattr(fastpath, "_one_part", spy)
    monkeypatch.setattr(fastpath, "CHUNK_BYTES", 256)
    return parts


@pytest.mark.parametrize("name", list(CHUNKED))
def test_frames_items_parsed_in_chunks_give_the_same_data(monkeypatch, name):
    src = CHUNKED[name]
    exact_doc = load_yaml(src, "t.yaml", fast=False)
    parts = _count_parts(monkeypatch)
    doc = load_yaml(src, "t.yaml", fast=True)
    assert doc.loader == "fast", doc.declined
    assert same(doc.data, exact_doc.data)
    assert same(doc.data, csafe(src))  # the same data PyYAML reads (no 1.1/1.2 differences)
    assert len(parts) > 3  # the rest, then several chunks
    assert doc.loc(("frames", 59)) == exact_doc.loc(("frames", 59))


@pytest.mark.parametrize("name", list(NOT_CHUNKED))
def test_frames_lists_that_cannot_be_split_are_parsed_whole(monkeypatch, name):
    src = NOT_CHUNKED[name]
    exact_doc = None
    try:
        exact_doc = load_yaml(src, "t.yaml", fast=False)
    except XformtreeError as e:
        exact_error = (e.line, e.col, e.message)
    parts = _count_parts(monkeypatch)
    if exact_doc is None:
        with pytest.raises(XformtreeError) as ei:
            load_yaml(src, "t.yaml", fast=True)
        assert (ei.value.line, ei.value.col, ei.value.message) == exact_error
        return
    doc = load_yaml(src, "t.yaml", fast=True)
    assert same(doc.data, exact_doc.data)
    assert len(parts) <= 1  # whole, or declined before rapidyaml


def test_chunked_random_scenes_match_the_exact_loader(monkeypatch):
    spec = importlib.util.spec_from_file_location(
        "yaml_load", Path(__file__).parents[1] / "bench" / "yaml_load.py"
    )
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    parts = _count_parts(monkeypatch)
    monkeypatch.setattr(fastpath, "CHUNK_BYTES", 4096)
    for seed in range(3):
        src = bench.generate_scene(400, seed=seed)
        doc = load_yaml(src, "t.yaml", fast=True)
        assert doc.loader == "fast", doc.declined
        assert same(doc.data, load_yaml(src, "t.yaml", fast=False).data)
    assert len(parts) > 3 * 5
