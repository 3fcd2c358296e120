"""What a native tool needs to run our FMUs on this machine (`cosim host-env`).

pythonfmu's binary runs the FMU's Python code in the interpreter of the process that loads it.
A Python host (FMPy, libcosimpy) has one already.  On Linux our FMUs' own library loads one into
a native host (status_shim.c), so nothing is needed; on Windows the host must have the
python3x.dll folder on PATH and PYTHONHOME set.  The equivalent environment on Linux (LD_PRELOAD,
PYTHONHOME) remains for unusual setups.  Our FMUs import nothing beyond the standard library:
their model, glue and pythonfmu's own Python part travel inside each FMU.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from fmpy import read_model_description

from ..master.archive import extract_archive
from .shim import libpython


def native_environment() -> dict[str, str]:
    """The variables a native host needs, as {name: value}."""
    lib = libpython()
    if lib is None:
        raise RuntimeError("this Python is built without a shared libpython; native hosts cannot load pythonfmu FMUs with it")
    env = {"PYTHONHOME": sys.base_prefix}
    if sys.platform == "win32":
        env["PATH"] = f"{lib.parent}{os.pathsep}%PATH%"
    elif sys.platform == "darwin":
        env["DYLD_INSERT_LIBRARIES"] = str(lib)
    else:
        env["LD_PRELOAD"] = str(lib)
    return env


def shell_lines(env: dict[str, str]) -> list[str]:
    if sys.platform == "win32":
        return [f"set {k}={v}" for k, v in env.items()]
    return [f"export {k}={v}" for k, v in env.items()]


def base_python() -> str:
    """The interpreter a native host gets: this one's base installation, not a virtual env."""
    return getattr(sys, "_base_executable", None) or sys.executable


def import_check(fmu: str | Path) -> str | None:
    """Load the FMU's slave the way pythonfmu does, in the base interpreter in isolated mode (no
    site-packages, no user paths): None if it imports and instantiates, else the error."""
    with tempfile.TemporaryDirectory(prefix="cosim-hostenv-") as work:
        extract_archive(fmu, work, required="modelDescription.xml")
        resources = Path(work) / "resources"
        module = (resources / "slavemodule.txt").read_text().strip()
        model = read_model_description(str(Path(work) / "modelDescription.xml")).coSimulation.modelIdentifier
        code = (
            "import sys; sys.path.insert(0, sys.argv[1]); import importlib; "
            f"m = importlib.import_module({module!r}); getattr(m, {model!r})(instance_name='check')"
        )
        done = subprocess.run([base_python(), "-I", "-S", "-c", code, str(resources)], capture_output=True, text=True)
    if done.returncode == 0:
        return None
    lines = done.stderr.strip().splitlines()
    return lines[-1] if lines else f"exit code {done.returncode}"
