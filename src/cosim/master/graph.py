"""Dependency analysis of a system: algebraic loops and the Gauss-Seidel step order.

Port graph: a connection is an edge output -> input, a declared feedthrough an edge
input -> output of the same component (an output with ``depends_on=None`` depends on all
inputs). A strongly connected set of ports is an algebraic loop.

Component order: a component runs after every source whose value it feeds straight
through; a power bond puts the mechanics before the hydraulics where feedthrough allows.
Ties keep the order in which the components were added.
"""

from __future__ import annotations

import heapq
from typing import TYPE_CHECKING

from cosim.master.component import Component

if TYPE_CHECKING:
    from cosim.master.system import System


def feeds_through(comp: Component, input_name: str) -> bool:
    """True if some output of ``comp`` depends directly on input ``input_name``."""
    return any(p.depends_on is None or input_name in p.depends_on for p in comp.outputs)


def algebraic_loops(system: System) -> list[list[str]]:
    """Each algebraic loop as its ports (``comp.port``), in a stable order."""
    nodes: dict[tuple[str, str, str], int] = {}
    for name, comp in system.components.items():
        for p in comp.inputs:
            nodes[(name, "i", p.name)] = len(nodes)
        for p in comp.outputs:
            nodes[(name, "o", p.name)] = len(nodes)
    edges: list[tuple[int, int]] = []
    for c in system.connections:
        edges.append((nodes[(c.src, "o", c.src_port)], nodes[(c.dst, "i", c.dst_port)]))
    for name, comp in system.components.items():
        for out in comp.outputs:
            deps = [p.name for p in comp.inputs] if out.depends_on is None else out.depends_on
            for d in deps:
                if (name, "i", d) in nodes:
                    edges.append((nodes[(name, "i", d)], nodes[(name, "o", out.name)]))
    names = list(nodes)
    return [[f"{names[i][0]}.{names[i][2]}" for i in members]
            for members in strong_components(len(nodes), edges) if len(members) > 1]


def strong_components(n: int, edges: list[tuple[int, int]]) -> list[list[int]]:
    """The strongly connected components of the directed graph on nodes ``0..n-1`` (Tarjan's
    algorithm, iterative), each as its sorted nodes, ordered by their smallest node."""
    succ: list[list[int]] = [[] for _ in range(n)]
    for a, b in edges:
        succ[a].append(b)
    index = [-1] * n  # discovery order of each node
    low = [0] * n  # smallest discovery order reachable through the DFS subtree
    on_stack = [False] * n
    stack: list[int] = []
    found: list[list[int]] = []
    counter = 0
    for root in range(n):
        if index[root] >= 0:
            continue
        work = [(root, 0)]  # (node, next successor to visit)
        while work:
            v, k = work[-1]
            if k == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack[v] = True
            if k < len(succ[v]):
                work[-1] = (v, k + 1)
                w = succ[v][k]
                if index[w] < 0:
                    work.append((w, 0))
                elif on_stack[w]:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
            if low[v] == index[v]:
                members = []
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    members.append(w)
                    if w == v:
                        break
                found.append(sorted(members))
    return sorted(found)


def loop_groups(system: System, loops: list[list[str]]) -> list[list[str]]:
    """Components of each loop, loops sharing a component merged, in definition order."""
    groups: list[set[str]] = []
    for loop in loops:
        comps = {ref.partition(".")[0] for ref in loop}
        for g in [g for g in groups if g & comps]:
            comps |= g
            groups.remove(g)
        groups.append(comps)
    order = list(system.components)
    return [sorted(g, key=order.index) for g in groups]


def step_order(system: System, groups: list[list[str]]) -> list[list[str]]:
    """Gauss-Seidel schedule: a list of units, each one component or one loop group."""
    order = list(system.components)
    unit_of = {name: i for i, name in enumerate(order)}
    units: list[list[str]] = [[name] for name in order]
    for g in groups:
        gi = len(units)
        units.append(g)
        for name in g:
            units[unit_of[name]] = []
            unit_of[name] = gi
    succ: dict[int, set[int]] = {i: set() for i in range(len(units))}
    for c in system.connections:
        a, b = unit_of[c.src], unit_of[c.dst]
        if a != b and feeds_through(system.components[c.dst], c.dst_port):
            succ[a].add(b)
    for bond in system.bonds:
        a, b = unit_of[bond.mechanics], unit_of[bond.hydraulics]
        if a != b and not _reaches(succ, b, a):
            succ[a].add(b)
    live = [i for i, u in enumerate(units) if u]
    indeg = {i: 0 for i in live}
    for i in live:
        for j in succ[i]:
            indeg[j] += 1

    def rank(i: int) -> int:
        return min(order.index(n) for n in units[i])

    heap = [(rank(i), i) for i in live if indeg[i] == 0]
    heapq.heapify(heap)
    out: list[list[str]] = []
    while heap:
        _, i = heapq.heappop(heap)
        out.append(units[i])
        for j in succ[i]:
            indeg[j] -= 1
            if indeg[j] == 0:
                heapq.heappush(heap, (rank(j), j))
    return out


def _reaches(succ: dict[int, set[int]], a: int, b: int) -> bool:
    seen, stack = {a}, [a]
    while stack:
        i = stack.pop()
        if i == b:
            return True
        for j in succ[i] - seen:
            seen.add(j)
            stack.append(j)
    return False
