"""The YAML 1.2 core schema of both loaders: plain scalars -> None, bool, int, float or str,
and the explicit tags honoured (see :mod:`xformtree.io.yaml.parser`)."""

from __future__ import annotations

import re
from typing import Any

__all__ = ["resolve_plain"]

_TAG = "tag:yaml.org,2002:"
_NOKEY = object()  # "not found"; in the exact loader, "the next scalar of this mapping is a key"

_INF, _NAN = float("inf"), float("nan")
#: Plain scalars whose value is not a number: every null/bool spelling, inf and nan.
_WORDS: dict[str, Any] = {"": None, "~": None, "null": None, "Null": None, "NULL": None}
_WORDS.update(dict.fromkeys(("true", "True", "TRUE"), True))
_WORDS.update(dict.fromkeys(("false", "False", "FALSE"), False))
for _s in (".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF"):
    _WORDS[_s] = _INF
for _s in ("-.inf", "-.Inf", "-.INF"):
    _WORDS[_s] = -_INF
for _s in (".nan", ".NaN", ".NAN"):
    _WORDS[_s] = _NAN
#: First characters of a plain scalar that may be a number.
_NUM_START = frozenset("0123456789+-.")
#: The characters of a core decimal int or float.
_NUM_CHARS = "0123456789+-.eE"
#: Octal and hexadecimal ints (core schema: no sign).
_RADIX = frozenset(("0o", "0x"))
_NUMBER = re.compile(r"0o([0-7]+)|0x([0-9a-fA-F]+)")


def resolve_plain(value: str) -> Any:
    """The YAML 1.2 core-schema value of a plain scalar (see the module docstring).

    Numbers: Python's float() grammar restricted to ASCII digits, sign, dot and exponent
    (no ``_``, no ``inf``/``nan`` words) is exactly the core float grammar; without a dot
    or an exponent it is the core int grammar ``[-+]?[0-9]+``. The exact loader inlines
    this function."""
    r = _WORDS.get(value, _NOKEY)
    if r is not _NOKEY:
        return r
    if value[:1] in _NUM_START:
        try:
            f = float(value)
        except ValueError:
            if value[:2] in _RADIX:
                m = _NUMBER.fullmatch(value)
                if m is not None:
                    return int(m.group(m.lastindex), 8 if value[1] == "o" else 16)
            return value
        if not value.strip(_NUM_CHARS):
            if "." in value or "e" in value or "E" in value:
                return f
            return int(value)
    return value


def _tag_name(tag: str) -> str:
    return "!!" + tag[len(_TAG) :] if tag.startswith(_TAG) else tag


def _resolve_tagged(value: str, tag: str) -> Any:
    """The value of an explicitly tagged scalar; ValueError (with a message) if it does not
    fit its tag or the tag is not supported."""
    if tag == "!" or tag == _TAG + "str":
        return value
    kind = tag[len(_TAG) :] if tag.startswith(_TAG) else None
    if kind not in ("int", "float", "bool", "null"):
        raise ValueError(
            f"unsupported tag {_tag_name(tag)} (supported: !!str, !!int, !!float, "
            "!!bool, !!null, !!map, !!seq)"
        )
    r = resolve_plain(value)
    ok = {
        "int": type(r) is int,
        "float": type(r) in (int, float),
        "bool": type(r) is bool,
        "null": r is None,
    }[kind]
    if not ok:
        raise ValueError(f"{value!r} is not a valid !!{kind}")
    return float(r) if kind == "float" else r
