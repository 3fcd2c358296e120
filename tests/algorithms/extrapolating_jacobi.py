"""A master algorithm written as a user writes one, in one file and touching no other
(docs/extending.md): Jacobi, with each input, which the FMU holds over the step, set to its
source's value extrapolated linearly from the last two exchanges to the middle of the step,
y(t_k) + (y(t_k) - y(t_k-1)) / 2: the held value is then the step's mean to second order.  It
makes its own exchange, so it runs in the Python loop."""
from cosim.master import Jacobi
from cosim.master.plan import Set


class ExtrapolatingJacobi(Jacobi):
    name = "jacobi-extrapolating"

    def exchange(self, point) -> None:
        if point.k == 0:
            self.before = {}  # slot -> the value it held at the last exchange
        for op in point.ops:  # Jacobi's order: the reads, the writes, then what is recorded late
            if not isinstance(op, Set):
                point.read(op)
                continue
            now = [point.slots[i] for i in op.slots]
            point.write(op, [y + (y - self.before.get(i, y)) / 2 for i, y in zip(op.slots, now)])
            self.before.update(zip(op.slots, now))
