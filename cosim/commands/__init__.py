"""The `cosim` subcommands, one module each: ``register(sub)`` adds its parser (its options and
``execute``, the function the parsed arguments are passed to), as pythonfmu's builder does."""
from __future__ import annotations

import importlib

MODULES = {"reference": "reference", "build": "build", "build-fmu": "build_fmu", "run": "run", "info": "info", "validate": "validate", "host-env": "host_env",
           "compare": "compare", "sweep": "sweep", "robustness": "robustness", "export": "export"}  # in the order --help lists them


def commands(name: str | None = None) -> list:
    """The module of the subcommand ``name``; every one (in --help's order) when ``name`` is None
    or names none of them."""
    chosen = [name] if name in MODULES else list(MODULES)
    return [importlib.import_module(f".{MODULES[n]}", __name__) for n in chosen]
