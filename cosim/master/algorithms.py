"""The co-simulation algorithms: how the connections are transferred at each communication point.

An algorithm gives the transfer order of the connections (``order``) and cuts the ordered links
into groups (``groups``): within a group every read comes before every write, groups follow one
another; from them the master builds the plan of batched FMI calls (plan.py).  It owns each
communication point: ``exchange`` makes the transfers at t (by default the plan's, in order) and
``step`` takes every component from t to t + h (by default each in turn), both on a Point
(loops.py) that offers the plan's reads and writes and the components' steps.  An algorithm that
keeps both defaults only orders the transfers, and declares ``native``: the C loop (native/),
which makes exactly those calls, may run it.  One that overrides either runs in the Python loop.
A new algorithm is a subclass of FixedStep in a file of its own, passed to Master as an object (or
added to ALGORITHMS for the command line).
"""
from __future__ import annotations

from .ordering import order_connections


class FixedStep:
    """The base of the fixed-step algorithms: every connection in the given order, one group; the
    plan's transfers, then every component's step.  ``native`` is True unless a subclass
    overrides ``exchange`` or ``step`` (and does not say otherwise)."""

    name = "fixed-step"
    native = True

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "native" not in cls.__dict__ and ("exchange" in cls.__dict__ or "step" in cls.__dict__):
            cls.native = False

    def order(self, components: dict, connections: list) -> list:
        return list(connections)

    def groups(self, links: list) -> list[list]:
        return [list(links)] if links else []

    def exchange(self, point) -> None:
        """The transfers at ``point.t``."""
        point.transfer_all()

    def step(self, point) -> None:
        """Every component from ``point.t`` to ``point.t + point.h``."""
        point.step_all()


def native(algorithm) -> bool:
    """Whether the C loop may run ``algorithm``: it says so, or, an object of its own, it has
    neither ``exchange`` nor ``step``."""
    return getattr(algorithm, "native", not (hasattr(algorithm, "exchange") or hasattr(algorithm, "step")))


class GaussSeidel(FixedStep):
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


class Jacobi(FixedStep):
    """Every connected output read first, then every input set: each connection one step late
    through any chain of direct feedthrough, and no algebraic loop to refuse."""

    name = "jacobi"


ALGORITHMS = {algorithm.name: algorithm for algorithm in (GaussSeidel(), Jacobi())}
