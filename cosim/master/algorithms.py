"""The co-simulation algorithms: how the connections are transferred at each communication point.

An algorithm gives the transfer order of the connections (``order``) and cuts the ordered links
into groups (``groups``): within a group every read comes before every write, groups follow one
another.  A new algorithm is a class with those two methods and a ``name``, added to ALGORITHMS.
"""
from __future__ import annotations

from .ordering import order_connections


class GaussSeidel:
    """Connections in the topological order of the direct feedthrough, so that an output is read
    only after the inputs it depends on were set; consecutive links from one source component
    share one read (a read never moves past a write it depends on).  A real algebraic loop is
    refused with its variables named."""

    name = "gauss-seidel"

    def order(self, components: dict, connections: list) -> list:
        return order_connections(components, connections)

    def groups(self, links: list) -> list[list]:
        groups: list[list] = []
        for link in links:
            if groups and link[0] is groups[-1][-1][0] and link[2] is not link[0]:
                groups[-1].append(link)
            else:
                groups.append([link])
        return groups


class Jacobi:
    """Every connected output read first, then every input set: each connection one step late
    through any chain of direct feedthrough, and no algebraic loop to refuse."""

    name = "jacobi"

    def order(self, components: dict, connections: list) -> list:
        return list(connections)

    def groups(self, links: list) -> list[list]:
        return [list(links)] if links else []


ALGORITHMS = {algorithm.name: algorithm for algorithm in (GaussSeidel(), Jacobi())}
