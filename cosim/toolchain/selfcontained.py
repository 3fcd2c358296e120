"""A self-contained FMU's own Python: the build's libpython and the standard-library modules its
slave imports, under ``binaries/linux64/python/`` (a Python home: ``lib/libpython3.X.so.1.0``,
``lib/python3.X/``), so that the FMU runs where no CPython is installed.

Which modules: the ones the slave imports, found by tracing them.  A child process of the base
interpreter, started as the FMU's library starts its own (isolated, without site-packages),
imports the slave module and takes one instance through every method the FMU's library calls
(cosim/runtime/shim/python_slave.c); every module in ``sys.modules`` then that has a file in
the standard library goes in, extension modules included.  The ``encodings`` package goes in
whole: which codec the interpreter needs at start-up depends on the host's locale.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..master.errors import UsageError
from .bundle import SLAVE_MODULE, bytecode
from .hostenv import base_python
from .shim import BUNDLED_HOME, PLATFORM, libpython

TRACE = r'''
import json, sys
resources, module, model, *importable = sys.argv[1:]
sys.path.insert(0, resources)
sys.path.append(resources + "/site-packages")  # the model's pure-Python requirements (requirements.py)
sys.path.extend(importable)  # or all of them, as installed for this Python
import importlib
cls = getattr(importlib.import_module(module), model)
slave = cls(instance_name="trace", resources=resources, visible=False)
slave._get_log_queue()
reals = memoryview(bytearray(8 * max(1, len(slave._fmi_layout())))) if hasattr(slave, "_fmi_layout") else None
if reals is not None:
    slave._fmi_attach(reals, memoryview(bytearray(1)))
kinds = {"Real": "real", "Integer": "integer", "Boolean": "boolean", "String": "string", "Float64": "real", "Int32": "integer"}
by_type = {}
for v in slave.vars.values():
    by_type.setdefault(kinds[type(v).__name__], []).append(v.value_reference)
slave.setup_experiment(0.0, None, None)
slave.enter_initialization_mode()
slave.exit_initialization_mode()
for kind, vrs in by_type.items():
    values = getattr(slave, "get_" + kind)(vrs)
    getattr(slave, "set_" + kind)(vrs, values)
if reals is not None:
    slave._fmi_refresh()
state = slave._get_fmu_state()
for k in range(3):
    slave.do_step(k * 1e-3, 1e-3)
slave._set_fmu_state(cls._fmu_state_from_bytes(cls._fmu_state_to_bytes(state)))
slave.set_real(by_type["real"][:1], [float("nan")])  # a refusal: the error path's imports
slave.do_step(3e-3, 1e-3)
slave.terminate()
if reals is not None:
    slave._fmi_detach()
files = sorted({getattr(m, "__file__", None) or "" for m in list(sys.modules.values())} - {""})
print(json.dumps(files))
'''


def stdlib_folder() -> Path:
    return Path(sysconfig.get_paths()["stdlib"])


def traced_files(files: dict[str, bytes], model: str, importable: tuple[Path, ...] = ()) -> list[Path]:
    """The standard library's files the slave of FMU ``model`` with entries ``files`` imports
    (``importable``: folders of what else it imports, the model's requirements as installed for
    this Python)."""
    with tempfile.TemporaryDirectory(prefix="cosim-trace-") as work:
        for name, data in files.items():
            if name.startswith("resources/") and "__pycache__" not in name:
                target = Path(work, name)
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(data)
        module = files[SLAVE_MODULE].decode().strip()
        done = subprocess.run([base_python(), "-I", "-S", "-c", TRACE, str(Path(work, "resources")), module, model, *map(str, importable)],
                              capture_output=True, text=True)
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines() or [f"exit code {done.returncode}"]
        raise UsageError(f"{model}'s slave, run as the self-contained FMU will run it (with only what it carries), fails: "
                         f"{lines[-1]}; name each module it imports after the script, and each package in a --requirements file")
    stdlib = stdlib_folder().resolve()
    return [Path(f).resolve() for f in json.loads(done.stdout) if Path(f).resolve().is_relative_to(stdlib)]


def _stripped(library: Path) -> bytes:
    """The library without its symbol tables for debugging (a quarter of its size), when `strip`
    is at hand; else as it is."""
    strip = shutil.which("strip")
    if strip is None:
        return library.read_bytes()
    with tempfile.TemporaryDirectory(prefix="cosim-strip-") as work:
        out = Path(work) / library.name
        if subprocess.run([strip, "--strip-unneeded", "-o", str(out), str(library)], capture_output=True).returncode != 0:
            return library.read_bytes()
        return out.read_bytes()


def _module_name(path: Path) -> str:
    """An extension module's name from its file (``_json.cpython-311-x86_64-linux-gnu.so``: _json)."""
    return path.name.split(".")[0]


def extension_modules(traced: list[Path]) -> set[str]:
    """The names of the extension modules among ``traced`` files."""
    return {_module_name(p) for p in traced if p.suffix in (".so", ".pyd")}


@dataclass(frozen=True)
class CarriedPython:
    """The CPython a self-contained FMU carries: its shared library, its standard library
    (``lib/python3.M``) and its minor version."""

    library: Path
    stdlib: Path
    minor: int


def this_python() -> CarriedPython:
    lib = libpython()
    if lib is None:
        raise RuntimeError("this Python has no shared libpython to carry")
    return CarriedPython(lib, stdlib_folder().resolve(), sys.version_info.minor)


def target_python(library: str | Path) -> CarriedPython:
    """The CPython of another machine (another architecture's, say) from its ``libpython3.M.so``:
    its standard library is the nearest ``lib/python3.M`` above it (the rule the FMU's library
    itself follows), as a Debian or a ``make install`` layout has it."""
    import re

    from ..master.errors import UsageError

    path = Path(library).expanduser().absolute()
    found = re.fullmatch(r"libpython3\.(\d+)\.so(\.[\d.]+)?", path.name)
    if not path.is_file() or not found:
        raise UsageError(f"--target-python {str(path)!r} must name a CPython's shared library, libpython3.X.so.1.0")
    minor = int(found.group(1))
    for folder in list(path.parents)[:4]:
        stdlib = folder / "lib" / f"python3.{minor}"
        if (stdlib / "os.py").is_file():
            return CarriedPython(path, stdlib.resolve(), minor)
    raise UsageError(f"--target-python {str(path)!r}: no lib/python3.{minor}/os.py above it, so its standard library is not to be found")


def _target_file(traced: Path, here: Path, carried: CarriedPython) -> Path | None:
    """The carried Python's file for a traced file of this one's standard library: the same path
    for a module's source, the same module's library in lib-dynload for an extension module
    (None where the carried Python has it built in)."""
    relative = traced.relative_to(here)
    if traced.suffix == ".so":
        return next(iter(sorted((carried.stdlib / relative.parent).glob(f"{_module_name(traced)}.*so"))), None)
    return carried.stdlib / relative


def python_entries(files: dict[str, bytes], model: str, platform: str = PLATFORM, traced: list[Path] | None = None,
                   carried: CarriedPython | None = None) -> dict[str, bytes]:
    """The archive entries of the Python the self-contained FMU ``model`` with entries ``files``
    carries, under binaries/``platform``/; ``traced``: traced_files() of it, when known;
    ``carried``: that Python (default this one), whose files stand for the traced ones of this
    one (bytecode goes along only where it is this one's version)."""
    carried = carried or this_python()
    here = stdlib_folder().resolve()
    version = f"python3.{carried.minor}"
    home = f"binaries/{platform}/{BUNDLED_HOME}"
    chosen = set(traced if traced is not None else traced_files(files, model))
    chosen |= {p.resolve() for p in (here / "encodings").glob("*.py")}
    chosen |= {here / "os.py", here / "LICENSE.txt"}  # the landmark of a Python home; the PSF license travels along
    entries = {}
    for path in sorted(chosen):
        source = path if carried.stdlib == here else _target_file(path, here, carried)
        if source is not None and source.exists():
            entries[f"{home}/lib/{version}/{source.relative_to(carried.stdlib).as_posix()}"] = source.read_bytes()
    if carried.minor == sys.version_info.minor:
        entries.update(bytecode({n: d for n, d in entries.items() if n.endswith(".py")}))
    entries[f"{home}/lib/{carried.library.name}"] = _stripped(carried.library)
    return entries
