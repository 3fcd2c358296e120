"""The sequential Gauss-Seidel scheme of the co-simulation literature."""
from __future__ import annotations

from ..errors import ConfigurationError, UsageError
from ..plan import Get, Set
from .ordered_jacobi import OrderedJacobi


class GaussSeidel(OrderedJacobi):
    """The components step one after another in an order, each with its sources' latest outputs
    (the sequential Gauss-Seidel scheme). ``order``, the option: instance names (comma-separated on the
    command line); those not named step after them, in the system's order; by default the
    system's order. Each component's inputs are set from its sources' outputs just before it
    steps: a component after its source in the order steps with the source's output at t + h,
    one before it with the output at t. The exchange at each communication point, which is what
    is recorded there, is ordered Jacobi's, and so is its refusal of an algebraic loop. It runs
    in the Python loop."""

    name = "gauss-seidel"

    def __init__(self, order: str | list[str] | tuple[str, ...] | None = None):
        named = order.split(",") if isinstance(order, str) else list(order or ())
        if len(set(named)) != len(named) or not all(isinstance(n, str) and n.strip() for n in named):
            raise UsageError(f"gauss-seidel's order {order!r} must name each instance once")
        self.named = [n.strip() for n in named]
        self._stepping: list[str] = []  # every instance, in stepping order (from the system, in order())
        self._sequence: list = []  # per component in stepping order: the reads and the writes that feed it

    def order(self, components: dict, connections: list) -> list:
        unknown = [n for n in self.named if n not in components]
        if unknown:
            raise ConfigurationError(f"gauss-seidel's order names {', '.join(map(repr, unknown))}, which the system "
                                     f"does not have (its instances: {', '.join(components)})")
        self._stepping = [*self.named, *(n for n in components if n not in self.named)]
        return super().order(components, connections)

    def step(self, point) -> None:
        if point.k == 0:  # the plan of this run
            self._sequence = self._feeds(point)
        for comp, reads, writes in self._sequence:
            for op in reads:
                point.read(op)
            for op in writes:
                point.write(op)
            point.step(comp)

    def _feeds(self, point) -> list:
        """(component, the reads of its sources, its writes) in stepping order."""
        by_name = {comp.instance: comp for comp in point.components}
        gets = [op for op in point.ops if isinstance(op, Get)]
        sequence = []
        for name in self._stepping:
            comp = by_name[name]
            writes = [op for op in point.ops if isinstance(op, Set) and op.comp is comp]
            needed = {i for op in writes for i in op.slots}
            reads = [op for op in gets if needed.intersection(range(op.slot, op.slot + _width(op)))]
            sequence.append((comp, reads, writes))
        return sequence


def _width(op: Get) -> int:
    return sum(op.comp.variable(name).size for name in op.names)


ALGORITHM = GaussSeidel
