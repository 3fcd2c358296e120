"""Execution order at a communication point from the declared output dependencies.

Nodes are "instance.variable".  Edges: every connection (output -> input) and, inside an FMU,
every input an output depends on (direct feedthrough; no ``dependencies`` attribute means all
inputs).  A topological order of the connections makes ordered Jacobi's exchange exact; a cycle is a real
algebraic loop and is reported with its variables.
"""
from __future__ import annotations

from .errors import AlgebraicLoopError


def feedthrough_edges(components: dict) -> list[tuple[str, str]]:
    edges = []
    for name, comp in components.items():
        inputs = [v.name for v in comp.inputs]
        for out in comp.outputs:
            deps = inputs if out.dependencies is None else out.dependencies
            edges += [(f"{name}.{d}", f"{name}.{out.name}") for d in deps]
    return edges


def order_connections(components: dict, connections: list) -> list:
    """``connections`` sorted so that every source is final before it is read."""
    edges = feedthrough_edges(components) + [(c.src, c.dst) for c in connections]
    successors: dict[str, list[str]] = {}
    indegree: dict[str, int] = {}
    for a, b in edges:
        successors.setdefault(a, []).append(b)
        indegree[b] = indegree.get(b, 0) + 1
        indegree.setdefault(a, 0)
    ready = [n for n, d in indegree.items() if d == 0]
    rank = {}
    while ready:
        node = ready.pop()
        rank[node] = len(rank)
        for nxt in successors.get(node, ()):
            indegree[nxt] -= 1
            if indegree[nxt] == 0:
                ready.append(nxt)
    if len(rank) < len(indegree):
        raise AlgebraicLoopError(_loop_text(components, _cycle(successors, set(indegree) - set(rank))))
    return sorted(connections, key=lambda c: rank[c.src])


def _loop_text(components: dict, loop: list[str]) -> str:
    """The algebraic loop ``loop`` and the ways out of it: the outputs on it whose FMUs declare no
    dependencies (read as every input, which is often not so), and the Jacobi algorithm."""
    undeclared = [node for node in loop[:-1] if any(f"{name}.{out.name}" == node and out.dependencies is None
                                                    for name, comp in components.items() for out in comp.outputs)]
    text = "algebraic loop (a cycle of direct feedthrough) through " + " -> ".join(loop) + ". Ways out: "
    if undeclared:
        text += (f"{', '.join(undeclared)} declare{'s' if len(undeclared) == 1 else ''} no dependencies, which FMI reads as "
                 "depending on every input; where an output does not follow an input at the same instant (a state), its "
                 "FMU can say so (a pythonfmu model built with cosim build-fmu: its output_dependencies); or ")
    return text + "the Jacobi algorithm (--algorithm jacobi), which takes every connection one step late"


def _cycle(successors: dict, remaining: set) -> list[str]:
    """One cycle among the ``remaining`` nodes, closed (first node repeated at the end).

    Every node left over by Kahn's algorithm has a predecessor that is also left over, so
    walking predecessors must revisit a node: that stretch is a cycle."""
    predecessors: dict[str, list[str]] = {}
    for a, nexts in successors.items():
        for b in nexts:
            if a in remaining and b in remaining:
                predecessors.setdefault(b, []).append(a)
    node = min(remaining)
    seen: list[str] = []
    while node not in seen:
        seen.append(node)
        node = min(predecessors[node])
    loop = seen[seen.index(node):] + [node]
    return loop[::-1]
