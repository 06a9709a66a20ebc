"""A stage's layers, checked once the stage is open and before any time query.

- Time rates: a layer whose ``timeCodesPerSecond`` or ``framesPerSecond`` is authored <= 0
  (or not finite) is refused before any time query: USD's layer offsets divide by them, and
  pxr loops forever listing time samples on such a stage (opening it and reading it at the
  default time are fine).
- Metrics: a sublayer or referenced layer whose authored ``upAxis`` or ``metersPerUnit``
  differs from the root layer's (USD does not convert them) is a finding naming both.

Layers are the ones the stage composes (``UsdStage.GetUsedLayers``: the root, its
sublayers, references and payloads, in the selected variants), root first, then by
identifier; the session layer is left out. Call it again after a variant selection, which
may bring in new layers.
"""

from __future__ import annotations

import math
from typing import Any

from ...errors import XformtreeError
from ...scene.model import Finding
from ...transform.ops import _num

__all__ = ["StageLayers", "stage_layers"]

_RATES = ("timeCodesPerSecond", "framesPerSecond")
_FALLBACK_UP, _FALLBACK_MPU = "Y", 0.01


class StageLayers:
    """The layers of a stage (root first) and what they author; ``layers`` keeps them open."""

    def __init__(self, layers: list[Any]) -> None:
        self.layers = layers

    def metric_findings(self) -> list[Finding]:
        """One finding per layer below the root whose upAxis or metersPerUnit differs from
        the root layer's (the root's authored value, else USD's fallback)."""
        if not self.layers:
            return []
        root = self.layers[0]
        root_up = _info(root, "upAxis")
        root_mpu = _info(root, "metersPerUnit")
        want = {
            "upAxis": str(root_up) if root_up is not None else _FALLBACK_UP,
            "metersPerUnit": float(root_mpu) if root_mpu is not None else _FALLBACK_MPU,
        }
        out: list[Finding] = []
        for layer in self.layers[1:]:
            for key, root_value in want.items():
                value = _info(layer, key)
                if value is None:
                    continue
                value = str(value) if key == "upAxis" else float(value)
                if value == root_value:
                    continue
                shown = _num(value) if key == "metersPerUnit" else value
                root_shown = _num(root_value) if key == "metersPerUnit" else root_value
                out.append(
                    Finding(
                        "layer-metrics",
                        f"layer {_name(layer)} authors {key} {shown}, the root layer "
                        f"{_name(root)} {root_shown}: USD does not convert between them",
                        file=_name(root),
                    )
                )
        return out


def _name(layer: Any) -> str:
    return str(layer.realPath or layer.identifier)


def _info(layer: Any, key: str) -> Any:
    root = layer.pseudoRoot
    return root.GetInfo(key) if root.HasInfo(key) else None


def stage_layers(stage: Any) -> StageLayers:
    """The layers ``stage`` composes (see the module docstring); XformtreeError for a
    layer with a time rate <= 0."""
    root = stage.GetRootLayer()
    session = stage.GetSessionLayer()
    others = [
        layer
        for layer in stage.GetUsedLayers()
        if layer != root and layer != session and not layer.anonymous
    ]
    layers = [root, *sorted(others, key=lambda layer: layer.identifier)]
    for layer in layers:
        _check_rates(layer)
    return StageLayers(layers)


def _check_rates(layer: Any) -> None:
    for key in _RATES:
        value = _info(layer, key)
        if value is None:
            continue
        rate = float(value)
        if not (math.isfinite(rate) and rate > 0):
            raise XformtreeError(
                f"{key} = {_num(rate)}: a stage's time rates must be numbers > 0 "
                "(USD cannot evaluate time samples with this one)",
                file=_name(layer),
            )
