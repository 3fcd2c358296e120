"""The master's inner loop as a precomputed plan of batched, raw FMI calls.

At each communication point the master must read some outputs, set some inputs, read what it
records and step every component.  The plan does each with as few FMI calls as the order
allows: the consecutive connections that read one component become one ``fmi2GetXxx`` (or
``fmi3GetXxx``) of all those value references; the inputs they feed become one ``SetXxx`` per
target component (an FMI 3.0 array is one value reference and as many slots as it has values);
recorded outputs ride along with their component's last transfer read when no input they
depend on is set after it (else one more read at the end).  The calls go straight to the FMU's
C functions through preallocated ctypes arrays (FMPy's convenience wrappers build arrays and
check statuses in Python on every call).

For the paper's loop that is six calls per step: plant outputs, controller inputs, controller
outputs (torque and everything recorded), plant torque, and the two steps.
"""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field
from typing import NamedTuple

from .kinds import Kind


class RawCall(NamedTuple):
    """One batched FMI call, ready to make as ``function(component, vrs, count, values, *tail)``
    (``tail``: FMI 3.0's count of values, which arrays make larger than the count of value
    references; nothing in FMI 2.0).  A Binary call takes the sizes before the values instead
    (``sizes``)."""

    function: object  # the FMU's C function, without FMPy's prototype
    component: ctypes.c_void_p
    vrs: object  # a ctypes array of value references
    count: ctypes.c_size_t
    values: object  # a ctypes array the values are read into or set from
    tail: tuple = ()
    name: str = ""  # the standard's name of the function: "fmi3GetFloat64"
    sizes: object = None  # a Binary call's ctypes array of sizes


@dataclass
class Get:
    comp: object
    type: str
    names: list
    slot: int = 0  # first slot its values go to
    call: RawCall | None = None


@dataclass
class Set:
    comp: object
    type: str
    names: list
    sources: list  # (instance, output name) feeding each input
    slots: list = field(default_factory=list)
    call: RawCall | None = None


def _raw(comp, get: bool, kind: Kind, names: list[str]) -> RawCall:
    variables = [comp.variable(n) for n in names]
    n = len(variables)
    values = sum(v.size for v in variables)
    function = comp.transfer_function(get, kind)
    tail = comp.standard.transfer_tail(values)
    sizes = (ctypes.c_size_t * values)() if kind.name == "Binary" else None
    return RawCall(comp.raw_function(function), comp.pointer(), (ctypes.c_uint * n)(*[v.value_reference for v in variables]),
                   ctypes.c_size_t(n), (kind.ctype * values)(), tail, function, sizes)


def size(comp, name: str) -> int:
    """How many values the variable ``name`` of ``comp`` holds (an FMI 3.0 array's elements)."""
    return comp.variable(name).size


def build(links, recorded, algorithm):
    """``links``: (src comp, src var, dst comp, dst var) in transfer order; ``recorded``:
    (column, comp, var).  Returns (ops, record_slots, slot_count); ops not yet bound."""
    ops: list = []
    for group in algorithm.groups(links):
        reads: dict = {}
        for src, out, _, _ in group:
            names = reads.setdefault((src.instance, out.type), Get(src, out.type, [])).names
            if out.name not in names:
                names.append(out.name)
        ops += reads.values()
        writes: dict = {}
        for src, out, dst, inp in group:
            op = writes.setdefault((dst.instance, inp.type), Set(dst, inp.type, [], []))
            op.names.append(inp.name)
            op.sources.append((src.instance, out.name))
        ops += writes.values()
    late: dict = {}
    for _, comp, var in recorded:
        last = max((i for i, op in enumerate(ops) if isinstance(op, Get) and op.comp is comp and op.type == var.type), default=None)
        if last is not None and var.causality == "output":
            set_after = {n for op in ops[last + 1:] if isinstance(op, Set) and op.comp is comp for n in op.names}
            depends = {i.name for i in comp.inputs} if var.dependencies is None else set(var.dependencies)
            if not depends & set_after:
                if var.name not in ops[last].names:
                    ops[last].names.append(var.name)
                continue
        names = late.setdefault((comp.instance, var.type), Get(comp, var.type, [])).names
        if var.name not in names:
            names.append(var.name)
    ops += late.values()
    column = {(comp.instance, var.name): k for k, (_, comp, var) in enumerate(recorded)}
    for op in ops:  # values in record order where possible, so a row is one copy of the slots
        if isinstance(op, Get):
            op.names.sort(key=lambda name, op=op: column.get((op.comp.instance, name), len(column)))
    latest: dict = {}  # (instance, variable) -> its first slot (an array's elements follow it)
    slot = 0
    for op in ops:
        if isinstance(op, Get):
            op.slot = slot
            for name in op.names:
                latest[(op.comp.instance, name)] = slot
                slot += size(op.comp, name)
        else:
            op.slots = [latest[source] + i for source, name in zip(op.sources, op.names) for i in range(size(op.comp, name))]
    record_slots = [latest[(comp.instance, var.name)] + i for _, comp, var in recorded for i in range(var.size)]
    return ops, record_slots, slot


def bind(ops) -> None:
    """Attach the raw C functions; the components must be instantiated."""
    for op in ops:
        op.call = _raw(op.comp, isinstance(op, Get), op.comp.variable(op.names[0]).kind, op.names)


def finite(values) -> bool:
    """True when every value is finite: one sum in the common case, exact when it trips."""
    total = sum(values)
    return total - total == 0.0 or all(math.isfinite(v) for v in values)
