"""USD's diagnostics captured (never printed) and turned into errors and findings."""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator
from dataclasses import dataclass

from ...errors import XformtreeError
from ...scene.model import Finding

__all__ = ["diagnostics", "finding_of", "layer_failure", "tf_error"]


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


def layer_failure(text: str) -> XformtreeError | None:
    """A sublayer or referenced layer that exists but fails to parse: USD skips it with a
    warning; for us it is an error at USD's FILE:LINE:COL."""
    head, sep, reason = text.partition(" -- ")
    if not sep:
        return None
    reason = reason.rstrip(" .;").removesuffix("; skipping").rstrip(" .;")
    loc = _FILE_LINE.match(reason)
    what = head.split(" for ", 1)[0] if " for " in head else head
    if loc:
        return XformtreeError(
            f"{loc.group('msg').strip()} (a layer of this stage; USD: {_IN_PRIM.sub('', what)})",
            file=loc.group("file"),
            line=int(loc.group("line")),
            col=int(loc.group("col")),
        )
    return XformtreeError(f"USD: {_IN_PRIM.sub('', head)}: {reason}")
