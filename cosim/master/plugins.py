"""What a package's modules offer, one module each: the registries of the algorithms
(cosim/master/algorithms/) and of the result formats (cosim/master/formats/), where a new one is a
new file."""
from __future__ import annotations

import importlib
import pkgutil


def defined(package: str, path, name: str) -> list:
    """The ``name`` (``ALGORITHM``, ``FORMAT``) of every module of ``package`` (found along its
    ``__path__``, ``path``) that defines one, in the modules' order."""
    found = []
    for module in pkgutil.iter_modules(path):
        made = getattr(importlib.import_module(f"{package}.{module.name}"), name, None)
        if made is not None:
            found.append(made)
    return found
