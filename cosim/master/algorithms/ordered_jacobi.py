"""Jacobi stepping with the exchange in dependency order: the master's default."""
from __future__ import annotations

from ..ordering import order_connections
from . import FixedStep


class OrderedJacobi(FixedStep):
    """Each input set from its source's output at the same point, in dependency order; then every
    component steps from t: the Jacobi (parallel) scheme of the literature with the couplings at
    each point solved in dependency order, as OMSimulator's fixed-step master does. The order is
    that of the direct feedthrough: an output is
    read only after the inputs it depends on were set, so an output that feeds through carries
    the new input at once. A cycle of direct feedthrough is an algebraic loop, refused with its
    variables named."""

    name = "ordered-jacobi"

    def order(self, components: dict, connections: list) -> list:
        return order_connections(components, connections)

    def groups(self, links: list) -> list[list]:
        """Consecutive links from one source component share one read (a read never moves past a
        write it depends on)."""
        groups: list[list] = []
        for link in links:
            if groups and link[0] is groups[-1][-1][0] and link[2] is not link[0]:
                groups[-1].append(link)
            else:
                groups.append([link])
        return groups


ALGORITHM = OrderedJacobi
