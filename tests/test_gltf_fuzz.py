"""Mutated glTF files never crash the reader: every value of the feature file replaced
(one to three at a time) by values of the wrong type or range, then loaded, sampled,
checked and its meshes read; anything but an XformtreeError fails the test, naming the
mutation. ``XFORMTREE_FUZZ=N`` runs N mutations (``make fuzz``), 300 by default."""

from __future__ import annotations

import copy
import json
import os
import random
from pathlib import Path

import pytest

import xformtree
from xformtree.errors import XformtreeError
from xformtree.scene.check import check_loaded

FEATURES = Path(__file__).parent / "data" / "gltf" / "features.gltf"
VALUES = [None, True, -1, 0, 1, 2.5, 1e308, "x", [], [1], [0, 0, 0], {}, {"a": 1}, [None], [-1, 99]]


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k != "uri":
                yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, (*prefix, i))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_mutations_give_located_errors_or_scenes(tmp_path: Path) -> None:
    base = json.loads(FEATURES.read_text())
    paths = [p for p in _paths(base) if p]
    rng = random.Random(0)
    n = int(os.environ.get("XFORMTREE_FUZZ", "300"))
    file = tmp_path / "m.gltf"
    for it in range(n):
        doc = copy.deepcopy(base)
        done = []
        for _ in range(rng.randint(1, 3)):
            p = rng.choice(paths)
            target = doc
            try:
                for k in p[:-1]:
                    target = target[k]
                target[p[-1]] = copy.deepcopy(rng.choice(VALUES))
                done.append((p, target[p[-1]]))
            except (KeyError, IndexError, TypeError):
                continue
        file.write_text(json.dumps(doc))
        try:
            scene = xformtree.load(file, animation=rng.choice([None, 0, 1]))
            scene.world()
            scene.world(1.3)
            scene.paths()
            check_loaded(scene, 1.0)
            for f in scene.frames:
                if f.mesh_source is not None:
                    f.mesh_source.load()
        except XformtreeError:
            pass
        except Exception as e:  # noqa: BLE001 - the point of the test
            pytest.fail(f"mutation {it} {done}: {type(e).__name__}: {e}")
