"""Flat ``parent:`` references of top-level entries: by name or by /path, forward
references and chains of flat entries in one pass; what stays unplaced is diagnosed
(unknown, ambiguous, inside an instanced subtree, or a cycle)."""

from __future__ import annotations

import difflib

from .schema import _NAME_RE, NAME_PATTERN, _describe, _Values


class _Parents(_Values):
    """Attaches each flat entry to its parent def (``_Def.flat``)."""

    def _resolve_parents(self, n_authored: int) -> list[int]:
        """Attach every top-level `parent:` entry under its parent; returns the roots.

        By name: resolved at once (the name must be unique among the frames of `frames`).
        By /path: each reference walks down the tree as frames get placed under the root
        (a frame is placed once its parent is), waiting where a name is not there yet, so
        forward references and chains of flat entries cost one pass. What stays unplaced
        is diagnosed: unknown, ambiguous, inside an instanced subtree, or a cycle.
        """
        defs = self.defs
        roots = [d for d in self.top_defs if defs[d].ref is None]
        refs = [d for d in self.top_defs if defs[d].ref is not None]
        if not refs:
            return roots
        by_name: dict[str, list[int]] = {}
        for d in range(n_authored):
            by_name.setdefault(defs[d].name, []).append(d)
        path_refs: list[tuple[int, list[str]]] = []
        ambiguous: set[int] = set()
        for d in refs:
            rec = defs[d]
            ref = rec.ref
            assert ref is not None
            if ref.startswith("/"):
                comps = ref[1:].split("/")
                if not all(_NAME_RE.fullmatch(c) for c in comps):
                    raise self._err(
                        d,
                        ("parent",),
                        f"parent: found {_describe(ref)}, expected "
                        f"a /path of frame names ({NAME_PATTERN}), e.g. /car/body",
                    )
                path_refs.append((d, comps))
                continue
            if _NAME_RE.fullmatch(ref) is None:
                raise self._err(
                    d,
                    ("parent",),
                    f"parent: found {_describe(ref)}, expected a frame name or /path",
                )
            cands = by_name.get(ref)
            if not cands:
                raise self._err(d, ("parent",), self._unknown_parent_name(ref, by_name, n_authored))
            if len(cands) > 1:
                ambiguous.add(d)
                continue
            rec.fp = cands[0]
            tgt = defs[cands[0]]
            if tgt.flat is None:
                tgt.flat = []
            tgt.flat.append(d)

        placed = bytearray(n_authored)
        placed_parent = [-1] * n_authored
        cm: dict[int, dict[str, int]] = {}  # placed children by name, -1 = the root
        waiting: dict[tuple[int, str], list[tuple[int, list[str], int]]] = {}
        for d, comps in path_refs:
            waiting.setdefault((-1, comps[0]), []).append((d, comps, 0))
        stack = [(r, -1) for r in reversed(roots)]
        while stack:
            c, par = stack.pop()
            placed[c] = 1
            placed_parent[c] = par
            rec = defs[c]
            names = cm.get(par)
            if names is None:
                names = cm[par] = {}
            names.setdefault(rec.name, c)
            for k in reversed(rec.kids):
                stack.append((k, c))
            if rec.flat:
                for k in reversed(rec.flat):
                    stack.append((k, c))
            if not waiting:
                continue
            woken = waiting.pop((par, rec.name), None)
            if not woken:
                continue
            for rd, comps, pos in woken:
                node, pos = c, pos + 1
                while pos < len(comps):
                    nxt = cm.get(node, {}).get(comps[pos])
                    if nxt is None:
                        waiting.setdefault((node, comps[pos]), []).append((rd, comps, pos))
                        break
                    node, pos = nxt, pos + 1
                else:
                    tgt = defs[node]
                    if tgt.flat is None:
                        tgt.flat = []
                    tgt.flat.append(rd)
                    stack.append((rd, node))
        for d in refs:
            if not placed[d]:
                self._diagnose(d, placed, placed_parent, cm, by_name, ambiguous)
        for d in range(n_authored):
            flat = defs[d].flat
            if flat and len(flat) > 1:
                flat.sort()  # flat children in file order
        return roots

    def _unknown_parent_name(self, ref: str, by_name: dict[str, list[int]], n_authored: int):
        for d in range(n_authored, len(self.defs)):
            rec = self.defs[d]
            if rec.name == ref:
                return (
                    f"parent: `{ref}` is a frame of prototype `{rec.proto}`, inside "
                    "instanced subtrees: expected a frame written in `frames` (a parent "
                    "inside an instanced subtree is not allowed)"
                )
        close = difflib.get_close_matches(ref, list(by_name), n=1)
        hint = f" (did you mean `{close[0]}`?)" if close else ""
        return (
            f"parent: no frame is named `{ref}`{hint}: expected the name or /path of a "
            "frame in `frames`"
        )

    def _placed_path(self, d: int, placed_parent: list[int]) -> str:
        parts = []
        while d >= 0:
            parts.append(self.defs[d].name)
            d = placed_parent[d]
        return "/" + "/".join(reversed(parts))

    def _diagnose(
        self,
        start: int,
        placed: bytearray,
        placed_parent: list[int],
        cm: dict[int, dict[str, int]],
        by_name: dict[str, list[int]],
        ambiguous: set[int],
    ) -> None:
        """Raise the error that leaves top-level entry ``start`` without a place."""
        defs = self.defs
        chain: list[int] = []
        seen: dict[int, int] = {}
        cur = start
        while True:
            if cur in seen:
                members = chain[seen[cur] :]
                flat = [m for m in members if defs[m].ref is not None]
                at = min(flat)
                k = members.index(at)
                ring = members[k:] + members[:k]
                names = " -> ".join(defs[m].name for m in [*ring, at])
                raise self._err(
                    at,
                    ("parent",),
                    f"cycle among parent: references: {names} "
                    "(each frame's parent is the next): expected a tree",
                )
            seen[cur] = len(chain)
            chain.append(cur)
            rec = defs[cur]
            if rec.up >= 0:
                cur = rec.up
                continue
            if rec.fp >= 0:
                cur = rec.fp
                continue
            ref = rec.ref
            assert ref is not None
            if cur in ambiguous:
                cands = by_name[ref]
                shown = ", ".join(
                    self._placed_path(c, placed_parent)
                    if placed[c]
                    else f"{defs[c].name} (at line {self.doc.loc(self._yp(c))[0]})"
                    for c in cands
                )
                raise self._err(
                    cur,
                    ("parent",),
                    f"parent: {len(cands)} frames are named "
                    f"`{ref}` ({shown}): expected a /path that says which",
                )
            comps = ref[1:].split("/")
            node = -1
            i = 0
            while i < len(comps):
                nxt = cm.get(node, {}).get(comps[i])
                if nxt is None:
                    break
                node, i = nxt, i + 1
            missing = comps[i]
            where = "/" + "/".join(comps[:i])
            if node >= 0 and defs[node].instance is not None:
                proto = defs[node].instance
                if any(defs[k].name == missing for k in self.protos[proto].kids):  # type: ignore[index]
                    raise self._err(
                        cur,
                        ("parent",),
                        f"parent: {ref} is inside the instanced "
                        f"subtree of {where} (prototype `{proto}`): expected a "
                        "frame written in `frames` (a parent inside an instanced "
                        "subtree is not allowed)",
                    )
            waiting_on = [x for x in by_name.get(missing, ()) if defs[x].top and not placed[x]]
            if waiting_on:
                cur = waiting_on[0]  # its own reference is what fails
                continue
            there = sorted(cm.get(node, {}))
            if node < 0:
                hint = f"top-level frames: {', '.join(there)}" if there else "no top-level frames"
            else:
                hint = (
                    f"{where} has children {', '.join(there)}"
                    if there
                    else f"{where} has no children"
                )
            raise self._err(
                cur,
                ("parent",),
                f"parent: no frame has the path {ref} ({hint}): "
                "expected the /path of a frame in `frames`",
            )
