"""Each FMU's Python under names of its own.

pythonfmu's builder bundles the slave script and its packages (``fmu_src``, ``fmu_glue`` and
pythonfmu's own Python part) under their plain names, and its library imports them from the
FMU's resources folder by those names.  Two of our FMUs in one process then share one entry in
``sys.modules`` per name: the second FMU runs the first one's copy of the code (two builds mix
silently), or fails when the first one's extraction folder is gone (``No module named
'fmu_glue.controller'``).  So every bundled module is renamed into a package whose name carries
the model identifier and a digest of all the bundled code: two FMUs share a module only when they
bundle the very same code, and no installed package has that name.

Each FMU carries only the code it runs: of ``fmu_src`` and ``fmu_glue``, the modules its slave
script reaches through its imports (read from the sources, ``carried``), so the plant carries no
law and a controller no other law.  And two things for start-up on the way: pythonfmu's build
tools (its builder and command line, which a running slave never uses but its package
``__init__`` imports) are left out, and every module goes with its bytecode for the building
Python (``__pycache__``, unchecked-hash pycs: the FMU's sources never change, and another Python
version compiles the sources as usual).
"""
from __future__ import annotations

import ast
import hashlib
import importlib.util
import py_compile
import re
import tempfile
from pathlib import Path

from ..runtime import FMI2_FACE as FACE_FILE
from ..runtime import FMI_LOGGING as LOGGING_FILE

BUNDLED = ("fmu_src", "fmu_glue", "pythonfmu")
TRACED = ("fmu_src", "fmu_glue")  # carried only as far as the slave's imports reach
SLAVE_MODULE = "resources/slavemodule.txt"
PER_PYTHON = "resources/site-packages/cp3"  # requirements.py's compiled requirements: each folder for one CPython, not compiled here
BUILD_TOOLS = ("builder.py", "csvbuilder.py", "deploy.py", "__main__.py")  # of pythonfmu; not run by a slave
PYTHONFMU_RUNTIME = b'''"""pythonfmu\'s runtime part, as a slave uses it (the build tools stay out of the FMU); and
Python's logging of the FMU's own modules to the host's FMI logger (_fmi_logging)."""
from ._version import __version__
from .enums import Fmi2Causality, Fmi2Initial, Fmi2Variability
from .fmi2slave import Fmi2Slave
from .variables import Boolean, Integer, Real, String
from .default_experiment import DefaultExperiment
from .._fmi_logging import install as _install_logging
'''
PYTHONFMU3_RUNTIME = b'''"""PythonFMU3\'s runtime part, as a slave uses it (the build tools stay out of the FMU); and
Python's logging of the FMU's own modules to the host's FMI logger (_fmi_logging)."""
from ._version import __version__
from .cosimulation import CoSimulation
from .modelexchange import ModelExchange, Fmi3UpdateDiscreteStatesResult
from .enums import Fmi3Causality, Fmi3Initial, Fmi3Status, Fmi3Variability
from .fmi3slave import Fmi3Slave, Fmi3SlaveBase, Fmi3StepResult
from .variables import Boolean, Enumeration, Int32, Int64, UInt64, Float64, String, Dimension
from .default_experiment import DefaultExperiment
from .variable_types import Float64Type, EnumerationType
from .unit import BaseUnit, Unit
from .._fmi_logging import install as _install_logging
'''
RUNTIMES = {"pythonfmu": PYTHONFMU_RUNTIME, "pythonfmu3": PYTHONFMU3_RUNTIME}
FMI_LOGGING = LOGGING_FILE.read_bytes()  # run by the FMUs, not by the project
FMI2_FACE = FACE_FILE.read_bytes()  # a PythonFMU3 model's, run by its FMU

def names(model_identifier: str, files: dict[str, bytes]) -> tuple[str, str]:
    """(slave module, package of the bundled code) for an FMU whose archive holds ``files``."""
    digest = hashlib.sha256()
    for name in sorted(n for n in files if n.startswith("resources/") and n.endswith(".py")):
        digest.update(name.encode() + b"\0" + files[name] + b"\0")
    module = f"{model_identifier}_{digest.hexdigest()[:16]}"
    return module, f"{module}_lib"


def carried(files: dict[str, bytes], script: str, traced: tuple[str, ...] = TRACED) -> set[str]:
    """The entries of ``traced`` packages that the slave script ``resources/<script>.py`` reaches by
    its imports, transitively: each module imported, each package on the way, and a name
    imported from a package when it is a module of it."""
    todo, seen = [f"resources/{script}.py"], set()
    while todo:
        entry = todo.pop()
        if entry in seen or entry not in files:
            continue
        seen.add(entry)
        package = entry.split("/")[1:-1]  # resources/fmu_src/plant.py -> [fmu_src]
        for node in ast.walk(ast.parse(files[entry], entry)):
            if isinstance(node, ast.ImportFrom):
                base = package[:len(package) - node.level + 1] if node.level else []
                module = base + (node.module.split(".") if node.module else [])
                names = [module, *(module + [alias.name] for alias in node.names)]
            elif isinstance(node, ast.Import):
                names = [alias.name.split(".") for alias in node.names]
            else:
                continue
            for name in names:
                if name and name[0] in traced:
                    todo += ["/".join(["resources", *name[:i], "__init__.py"]) for i in range(1, len(name) + 1)]
                    todo.append("/".join(["resources", *name]) + ".py")
    return {entry for entry in seen if entry.split("/")[1] in traced}


IMPORTERS = ("import_module",)  # importlib.import_module("model"): a literal name is renamed too


def _line_starts(source: bytes) -> list[int]:
    starts, at = [0], 0
    for line in source.splitlines(keepends=True):
        at += len(line)
        starts.append(at)
    return starts


def _renamed(name: str, package: str, bundled: tuple[str, ...]) -> str | None:
    return f"{package}.{name}" if name.split(".")[0] in bundled else None


def _rewrite(source: bytes, package: str, where: str, bundled: tuple[str, ...] = BUNDLED) -> bytes:
    """``source`` with every import of a ``bundled`` module moved under ``package``, in place (each
    line keeps its number, for the tracebacks): ``from model import x`` as ``from <package>.model
    import x``; ``import model`` as ``import <package>.model as model`` (``import model.sub``
    binds ``model`` as before, ``import pkg.sub as s`` binds ``s``); ``importlib.import_module``
    of a literal name as of the renamed one.  Relative imports need nothing."""
    tree = ast.parse(source, where)
    starts = _line_starts(source)
    edits = []  # (start, end, text): byte offsets in source

    def span(node) -> tuple[int, int]:
        return starts[node.lineno - 1] + node.col_offset, starts[node.end_lineno - 1] + node.end_col_offset

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and _renamed(node.module, package, bundled):
            begin, _ = span(node)
            found = re.compile(rb"from(?:\s|\\\r?\n)+(" + re.escape(node.module.encode()) + rb")\b").match(source, begin)
            edits.append((found.start(1), found.end(1), _renamed(node.module, package, bundled)))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                new = _renamed(alias.name, package, bundled)
                if new is None:
                    continue
                top = alias.name.split(".")[0]
                text = f"{new} as {alias.asname}" if alias.asname else \
                    f"{new} as {top}" if "." not in alias.name else f"{new}, {package}.{top} as {top}"
                edits.append((*span(alias), text))
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) and \
                isinstance(node.args[0].value, str) and \
                (node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", None)) in IMPORTERS:
            new = _renamed(node.args[0].value, package, bundled)
            if new is not None:
                edits.append((*span(node.args[0]), repr(new)))
    out = source
    for begin, finish, text in sorted(edits, reverse=True):
        out = out[:begin] + text.encode() + out[finish:]
    return out


def bytecode(entries: dict[str, bytes]) -> dict[str, bytes]:
    """{__pycache__ entry: unchecked-hash pyc} for every .py entry, compiled by this Python."""
    pycs = {}
    with tempfile.TemporaryDirectory(prefix="cosim-pyc-") as work:
        for name, data in entries.items():
            if not name.endswith(".py"):
                continue
            source = Path(work) / name
            source.parent.mkdir(parents=True, exist_ok=True)
            source.write_bytes(data)
            pyc = Path(importlib.util.cache_from_source(str(source)))
            py_compile.compile(str(source), cfile=str(pyc), dfile=name, doraise=True,
                               invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH)
            pycs[pyc.relative_to(work).as_posix()] = pyc.read_bytes()
    return pycs


def isolate(files: dict[str, bytes], model_identifier: str, bundled: tuple[str, ...] = BUNDLED,
            traced: tuple[str, ...] = TRACED) -> dict[str, bytes]:
    """The archive entries ``files`` with the bundled Python (the top-level modules and packages
    ``bundled`` of the resources folder) moved under names of its own, of ``traced`` only what
    the slave script reaches, pythonfmu's build tools left out, and the bytecode of every module
    added."""
    script = files[SLAVE_MODULE].decode().strip()
    keep = carried(files, script, traced)
    files = {n: d for n, d in files.items() if not (n.split("/")[0] == "resources" and n.split("/")[1] in traced) or n in keep}
    module, package = names(model_identifier, files)
    out = {}
    for name, data in files.items():
        parts = name.split("/")
        if parts[0] == "resources" and parts[1] in RUNTIMES and len(parts) == 3:
            if parts[2] in BUILD_TOOLS:
                continue
            if parts[2] == "__init__.py":
                data = RUNTIMES[parts[1]] + f"_install_logging({module!r}, {package!r})\n".encode()
                out[f"resources/{package}/_fmi_logging.py"] = FMI_LOGGING
        if name == SLAVE_MODULE:
            data, name = module.encode(), name
        elif name == f"resources/{script}.py":
            data, name = _rewrite(data, package, name, bundled), f"resources/{module}.py"
            if "pythonfmu3" in bundled:  # the slave library drives the model through its face (fmi2_face.py)
                data += (f"\n\nfrom {package}._fmi2_face import face as _fmi2_face  # noqa: E402 (cosim build-fmu)\n"
                         f"{model_identifier} = _fmi2_face({model_identifier})\n").encode()
                out[f"resources/{package}/_fmi2_face.py"] = FMI2_FACE
        elif parts[0] == "resources" and len(parts) > 1 and (parts[1] if len(parts) > 2 else parts[1].removesuffix(".py")) in bundled \
                and (len(parts) > 2 or name.endswith(".py")):
            if name.endswith(".py"):
                data = _rewrite(data, package, name, bundled)
            name = "/".join(["resources", package, *parts[1:]])
        out[name] = data
    out[f"resources/{package}/__init__.py"] = b'"""The Python this FMU bundles, under a name of its own."""\n'
    out.update(bytecode({n: d for n, d in out.items() if n.startswith("resources/") and not n.startswith(PER_PYTHON)}))
    return out
