"""USD's diagnostics captured (never printed) and turned into errors and findings."""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator
from dataclasses import dataclass

from ...errors import XformtreeError
from ...scene.model import Finding

__all__ = ["diagnostics", "finding_of", "layer_finding", "tf_error"]


_NAMESPACE = re.compile(r"pxrInternal_\w+?__pxrReserved__::")
_TF_ERROR = re.compile(
    r"Error in '[^']*' at line \d+ in file \S+ : '(.*?)'\s*(?=\n\s*Error in |\Z)", re.S
)
_FILE_LINE = re.compile(r"(?P<file>[^\s@'<>]+?):(?P<line>\d+):(?P<col>\d+): (?P<msg>.*)", re.S)
_CONTEXT = re.compile(r"\s*\(instantiating stage on stage @[^@]*@ <0x[0-9a-f]+>\)\s*$")
_IN_PRIM = re.compile(r"^In <(?P<prim>[^>]*)>: ")
_AT_PRIM = re.compile(r"prim at path <(?P<prim>[^>]*)>")


def _clean(text: str) -> str:
    text = _NAMESPACE.sub("", text)
    text = _CONTEXT.sub("", text)
    return " ".join(text.split())


@dataclass
class _Diagnostics:
    """USD warnings captured while a block ran (commentary strings, cleaned)."""

    warnings: list[str]


@contextlib.contextmanager
def diagnostics(file: str, prim: str | None = None) -> Iterator[_Diagnostics]:
    """Capture USD's diagnostics (a UsdUtils.CoalescingDiagnosticDelegate: nothing is
    printed) and turn a Tf error raised inside the block into an XformtreeError naming
    ``file`` (and ``prim``), or the FILE:LINE:COL USD gives for a parse error."""
    from pxr import Tf, UsdUtils

    out = _Diagnostics([])
    delegate = UsdUtils.CoalescingDiagnosticDelegate()
    try:
        yield out
    except Tf.ErrorException as e:
        raise tf_error(e, file, prim) from None
    finally:
        for d in delegate.TakeUncoalescedDiagnostics():
            if "WARNING" in str(d.diagnosticCodeString) or "ERROR" in str(d.diagnosticCodeString):
                out.warnings.append(_clean(str(d.commentary)))
        del delegate


def tf_error(e: BaseException, file: str, prim: str | None) -> XformtreeError:
    """An XformtreeError from a Tf.ErrorException's text (one "Error in …" line per error)."""
    msgs = [_clean(m.group(1)) for m in _TF_ERROR.finditer(str(e))]
    if not msgs:
        msgs = [_clean(str(e)) or type(e).__name__]
    detail = [m for m in msgs if not m.startswith("Failed to open layer")] or msgs
    for m in detail:
        loc = _FILE_LINE.match(m)
        if loc:
            return XformtreeError(
                loc.group("msg").strip(),
                file=loc.group("file"),
                line=int(loc.group("line")),
                col=int(loc.group("col")),
            )
    message = "; ".join(detail)
    if prim is None and all(m.startswith("Failed to open layer") for m in msgs):
        message = "not a USD stage (USD: " + message + ")"
    elif prim is None and any("is not a valid" in m or "bootstrap" in m for m in detail):
        message = "not a USD stage (USD: " + message + ")"
    return XformtreeError(message, file=file, prim=prim)


def finding_of(text: str, file: str) -> Finding:
    """A captured USD warning as a Finding (code by what it says; all of them are errors
    for ``check``)."""
    frame = None
    m = _IN_PRIM.match(text) or _AT_PRIM.search(text)
    if m:
        frame = m.group("prim")
    body = _IN_PRIM.sub("", text)
    if "sublayer" in text:
        code = "missing-sublayer"
    elif "for reference" in text:
        code = "missing-reference"
    elif "for payload" in text:
        code = "missing-payload"
    elif "xformOp" in text and "Unable to get attribute" in text:
        code = "missing-op-attribute"
    else:
        code = "usd-warning"
    return Finding(code, "USD: " + body, frame=frame, file=file)


def layer_finding(text: str, file: str) -> Finding | None:
    """A layer USD could not open or parse (a sublayer, reference or payload: missing, a
    format without a plugin such as MaterialX ``.mtlx``, a parse error): USD skips it with
    a warning, and so do we. The finding names the layer (at USD's FILE:LINE:COL for a
    parse error); None for other warnings."""
    head, sep, reason = text.partition(" -- ")
    if not sep:
        return None
    frame = None
    m = _IN_PRIM.match(head)
    if m:
        frame = m.group("prim")
    reason = reason.rstrip(" .;").removesuffix("; skipping").rstrip(" .;")
    what = _IN_PRIM.sub("", head)
    loc = _FILE_LINE.match(reason)
    if loc:
        return Finding(
            "unreadable-layer",
            f"{loc.group('msg').strip()} (a layer of this stage, skipped; USD: {what})",
            frame=frame,
            file=loc.group("file"),
            line=int(loc.group("line")),
            col=int(loc.group("col")),
        )
    return Finding("unreadable-layer", f"USD: {what}: {reason} (skipped)", frame=frame, file=file)
