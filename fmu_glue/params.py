"""Flatten fmu_src parameter dataclasses into FMI variable names and build them back.

Per-joint pairs become ``name[1]``, ``name[2]`` (joints count from 1, as in the paper); the
adaptive-law triples become ``name[0]`` .. ``name[2]`` (the paper's a0, a1, a2); a nested
dataclass becomes a prefix (``nominal.m1``).  A field called ``lam`` is exposed as ``lambda``.
"""
from __future__ import annotations

import dataclasses

RENAMED = {"lam": "lambda"}


def _base(length: int) -> int:
    """First index: joints count from 1, the adaptive coefficients a0..a2 from 0."""
    return 1 if length == 2 else 0


def flatten(obj, prefix: str = "") -> dict:
    """{fmi_name: value} for every scalar in the dataclass instance ``obj``."""
    flat = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        name = prefix + RENAMED.get(f.name, f.name)
        if dataclasses.is_dataclass(value):
            flat.update(flatten(value, name + "."))
        elif isinstance(value, tuple):
            base = _base(len(value))
            flat.update({f"{name}[{i + base}]": v for i, v in enumerate(value)})
        else:
            flat[name] = value
    return flat


def build(cls, values: dict, prefix: str = "", template=None):
    """An instance of dataclass ``cls`` whose fields are read from ``values`` (see flatten)."""
    template = template if template is not None else cls()
    kwargs = {}
    for f in dataclasses.fields(cls):
        current = getattr(template, f.name)
        name = prefix + RENAMED.get(f.name, f.name)
        if dataclasses.is_dataclass(current):
            kwargs[f.name] = build(type(current), values, name + ".", current)
        elif isinstance(current, tuple):
            base = _base(len(current))
            kwargs[f.name] = tuple(values[f"{name}[{i + base}]"] for i in range(len(current)))
        else:
            kwargs[f.name] = values[name]
    return cls(**kwargs)
