"""The `cosim` subcommands, one module each: ``register(sub)`` adds its parser (its options and
``execute``, the function the parsed arguments are passed to), as pythonfmu's builder does."""
from . import build, compare, export, host_env, info, reference, robustness, run, sweep, validate

COMMANDS = (reference, build, run, info, validate, host_env, compare, sweep, robustness, export)  # in the order --help lists them
