"""What a package's modules offer, one module each: the registries of the algorithms
(cosim/master/algorithms/), of the model exchange solvers (cosim/master/solvers/) and of the
result formats (cosim/master/formats/), where a new one is a new file; and the one reading of
``NAME[:OPTION=VALUE...]`` that names an algorithm or a solver with its options."""
from __future__ import annotations

import importlib
import inspect
import pkgutil

from .errors import UsageError


def defined(package: str, path, name: str) -> list:
    """The ``name`` (``ALGORITHM``, ``SOLVER``, ``FORMAT``) of every module of ``package`` (found
    along its ``__path__``, ``path``) that defines one, in the modules' order."""
    found = []
    for module in pkgutil.iter_modules(path):
        made = getattr(importlib.import_module(f"{package}.{module.name}"), name, None)
        if made is not None:
            found.append(made)
    return found


def options(factory) -> list[str]:
    """The options a factory takes: its keyword arguments."""
    return [p.name for p in inspect.signature(factory).parameters.values() if p.kind is p.KEYWORD_ONLY or p.default is not p.empty]


def described(factory) -> str:
    """What a factory makes: its docstring's first paragraph, on one line."""
    return " ".join(inspect.getdoc(factory).split("\n\n")[0].split())


def summary(factory) -> str:
    """What a factory makes, in its docstring's first sentence."""
    return described(factory).split(". ")[0].rstrip(".")


def make(spec: str, known: dict, what: str):
    """A new object from ``spec``: a name of ``known`` ({name: factory}), then any options as
    ``:OPTION=VALUE`` ("jacobi", "cvode:rtol=1e-8"), each handed to the factory as the text given;
    a UsageError naming ``what``, the value and the rule."""
    name, *given = spec.split(":")
    if name not in known:
        said = f"{what} {name!r}" if spec == name else f"{what} {spec!r}: {name!r}"
        raise UsageError(f"{said} is not one of {', '.join(known)}")
    factory, allowed, chosen = known[name], options(known[name]), {}
    for item in given:
        option, equals, value = item.partition("=")
        if not allowed:
            raise UsageError(f"{what} {spec!r}: {name} takes no options")
        if not equals or option not in allowed:
            raise UsageError(f"{what} {spec!r}: {item!r} is not OPTION=VALUE of an option of {name} (its options: {', '.join(allowed)})")
        chosen[option] = value
    return factory(**chosen)
