"""Prototypes: their definitions, cycles among them (an error at one member, all listed)
and the number of frames their instancing expands to (refused past ``MAX_FRAMES``)."""

from __future__ import annotations

from typing import Any

from .records import _Proto
from .schema import (
    _NAME_RE,
    _NO,
    _PROTO_KEYS,
    _TOP_SET,
    MAX_FRAMES,
    NAME_PATTERN,
    _describe,
    _unknown_key_message,
    _Values,
)


class _Prototypes(_Values):
    """Reads `prototypes` into ``protos``; checks the instancing graph."""

    def _read_prototypes(self, protos: Any) -> None:
        if protos is _NO:
            return
        if type(protos) is not dict:
            raise self._at(
                ("prototypes",),
                f"prototypes: found {_describe(protos)}, expected "
                "a mapping of prototype names to {mesh, children}",
            )
        for order, (name, body) in enumerate(protos.items()):
            path = ("prototypes", name)
            if type(name) is not str or _NAME_RE.fullmatch(name) is None:
                raise self._at(
                    path,
                    f"prototype name: found {_describe(name)}, expected a "
                    f"name matching {NAME_PATTERN}",
                    key=True,
                )
            if type(body) is not dict:
                raise self._at(
                    path,
                    f"prototype `{name}`: found {_describe(body)}, expected "
                    "a mapping with mesh and/or children",
                )
            for k in body:
                if k not in _PROTO_KEYS:
                    msg = _unknown_key_message(k, _PROTO_KEYS, f"prototype `{name}`")
                    if k in _TOP_SET:
                        msg += " (a prototype has no name or transform of its own)"
                    raise self._at(path + (k,), msg, key=True)
            p = _Proto(name, order)
            if "mesh" in body:
                p.mesh = self._mesh_value(body["mesh"], path + ("mesh",))
            kids = body.get("children", [])
            if type(kids) is not list:
                raise self._at(
                    path + ("children",),
                    f"children: found {_describe(kids)}, expected a list of frames",
                )
            self._check_sibling_names(kids, path + ("children",), f"prototype `{name}`")
            self.protos[name] = p

    def _mesh_value(self, v: Any, path: tuple[Any, ...]) -> str:
        if type(v) is not str or not v:
            raise self._at(
                path,
                f"mesh: found {_describe(v)}, expected a file path (relative to this YAML file)",
            )
        return v

    def _check_prototype_graph(self, n_authored: int) -> None:
        """Cycles among prototypes (error at one member, all listed); expansion size."""
        defs = self.defs
        edges: dict[str, list[int]] = {name: [] for name in self.protos}
        for d in range(n_authored, len(defs)):
            rec = defs[d]
            if rec.instance is not None:
                edges[rec.proto].append(d)  # type: ignore[index]
        size: dict[str, int] = {}  # frames under one instance of each prototype
        state: dict[str, int] = {}  # 1 on the stack, 2 done
        for start in self.protos:
            if start in state:
                continue
            stack: list[list[Any]] = [[start, 0, -1]]  # [proto, next edge, edge taken into it]
            state[start] = 1
            while stack:
                top = stack[-1]
                name, i, _ = top
                out = edges[name]
                if i < len(out):
                    top[1] = i + 1
                    e = out[i]
                    nxt = defs[e].instance
                    st = state.get(nxt)  # type: ignore[arg-type]
                    if st == 1:
                        self._prototype_cycle(stack, nxt, e)  # type: ignore[arg-type]
                    if st is None:
                        state[nxt] = 1  # type: ignore[index]
                        stack.append([nxt, 0, e])
                    continue
                stack.pop()
                state[name] = 2
        # sizes in dependency order (every prototype's instances are done before it)
        order = self._topological(edges)
        for name in order:
            total = 0
            for d in self._proto_defs(name):
                inst = self.defs[d].instance
                total += 1 + (size[inst] if inst is not None else 0)
            size[name] = total
        total = n_authored + self.n_virtual
        worst, worst_n = -1, -1
        for d in range(n_authored):
            inst = defs[d].instance
            if inst is not None:
                n = size[inst]
                total += n
                if n > worst_n:
                    worst, worst_n = d, n
        if total > MAX_FRAMES and worst >= 0:  # frames written out are never refused here
            raise self._err(
                worst,
                ("instance",),
                f"the scene expands to {total} frames "
                f"(instance of `{defs[worst].instance}`: {worst_n + 1} frames each): "
                f"expected at most {MAX_FRAMES}",
            )
        self.proto_size = size

    def _prototype_cycle(self, stack: list[list[Any]], back_to: str, edge: int) -> None:
        names = [f[0] for f in stack]
        j = names.index(back_to)
        members = names[j:]
        into = [f[2] for f in stack[j + 1 :]] + [edge]  # into[i]: member i -> member i + 1
        k = min(range(len(members)), key=lambda i: self.protos[members[i]].order)
        cyc = members[k:] + members[:k]
        chain = " -> ".join([*cyc, cyc[0]])
        raise self._err(
            into[k],
            ("instance",),
            f"cycle among prototypes: {chain}: expected prototypes that do not instance themselves",
        )

    def _proto_defs(self, name: str) -> list[int]:
        """All defs of prototype ``name`` (children at any depth)."""
        out: list[int] = []
        stack = list(reversed(self.protos[name].kids))
        while stack:
            d = stack.pop()
            out.append(d)
            stack.extend(reversed(self.defs[d].kids))
        return out

    def _topological(self, edges: dict[str, list[int]]) -> list[str]:
        """Prototypes, each after every prototype it instances (the graph is acyclic)."""
        deps = {n: {self.defs[e].instance for e in out} for n, out in edges.items()}
        users: dict[str, list[str]] = {n: [] for n in edges}
        for n, ds in deps.items():
            for m in ds:
                users[m].append(n)  # type: ignore[index]
        left = {n: len(ds) for n, ds in deps.items()}
        ready = [n for n, c in left.items() if c == 0]
        order = []
        while ready:
            n = ready.pop()
            order.append(n)
            for u in users[n]:
                left[u] -= 1
                if left[u] == 0:
                    ready.append(u)
        return order
